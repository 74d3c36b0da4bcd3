//! Cameras: pinhole RGB, depth and segmentation images of the scene by ray
//! casting its Rapier colliders, and back-projection to world-frame point clouds
//! (what the voxeliser eats).
//!
//! # Conventions
//! * Optical frame (OpenCV): x right, y down, z forward along the optical axis.
//!   [`Camera::world_from_camera`] maps optical-frame coordinates to the world.
//! * Pixel `(u, v)` (column, row) has its centre at image coordinate `(u, v)`:
//!   its ray passes through `((u - cx) / fx, (v - cy) / fy, 1)` in the optical
//!   frame, so a centred camera has `cx = (width - 1) / 2`. Images are row-major,
//!   pixel index `v * width + u`.
//! * Depth is the z-depth along the optical axis in metres (not the distance
//!   along the ray), `0.0` where the ray hits nothing. Segmentation is the hit
//!   collider's [`Appearance::segment`], `0` (background) where nothing is hit.
//! * RGB is the collider's colour, Lambertian-shaded by one directional light
//!   plus ambient light: `colour * (AMBIENT + DIFFUSE * max(0, n . LIGHT))`, no
//!   shadows; background pixels are black.
//!
//! # What is visible
//! Every enabled, non-sensor collider that has an entry in `Scene::appearance`;
//! others (sensors, colliders a task registered no appearance for) are invisible.
//! Rays see outer surfaces; a camera inside a shape sees that shape's inside.
//!
//! # Speed
//! Rapier's broad phase is empty before the first step and stale after
//! teleports, so each render snapshots the colliders itself: per camera, every
//! collider's oriented bounding box is projected into the image (clipped at a
//! 1 mm near plane) and binned into 8 x 8 pixel tiles, nearest first. The image
//! is rendered tile by tile: each candidate of a tile is cast, in the collider's
//! frame, for the tile's pixels its rectangle covers, and a pixel skips the
//! candidates whose box lies behind its nearest hit so far. Cuboids are cast in
//! closed form for a tile row of rays at once (SIMD lanes), cylinders and convex
//! polyhedra in closed form per ray, other shapes with parry. Tile rows of all
//! cameras are rendered in parallel with rayon. The images are bit for bit those
//! of the pixel-by-pixel loop this replaced ([`set_pixel_major_reference`]).
//! Three 128 x 128 cameras take ~0.65 ms on the 2-core dev machine, ~1.9 ms on
//! one thread (`cargo bench -p env_bench --bench camera`).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::Ray;
use rapier3d::parry::shape::{ConvexPolyhedron, Shape};
use rayon::prelude::*;
use wide::f32x8;

use crate::arm::Side;
use crate::convert::to_pose;
use crate::error::{Result, SimError};
use crate::scene::{Appearance, Scene};

/// Names of the cameras of [`scene_cameras`], in its order.
pub const CAMERA_NAMES: [&str; 3] = ["front", "wrist_left", "wrist_right"];

/// Largest accepted image side: beyond this a size is a unit mistake, not a camera.
pub const MAX_IMAGE_SIDE: usize = 4096;

/// Front camera: beyond the far side of the working region, above it,
/// looking back at the robots (RLBench's `front`, about 1.1 m in front of
/// and 0.8-1 m above the workspace). Aimed so that every task's whole
/// working region stays in view: the cabinet from its (back) feet to its
/// top at every placement, the jar's spawn region, and the hand-over at its
/// highest (`tests/integration/camera.rs` checks it).
pub const FRONT_EYE: [f64; 3] = [1.65, 0.0, 0.8];
/// The point the front camera's optical axis goes through.
pub const FRONT_TARGET: [f64; 3] = [0.3, 0.0, 0.0];
/// RLBench's fields of view (deg): 40 for the front camera (fx = fy =
/// 175.8 px at 128 px), 60 for the wrist cameras (110.9 px).
pub const FRONT_FOV_DEG: f64 = 40.0;
pub const WRIST_FOV_DEG: f64 = 60.0;

/// Wrist camera position in the hand frame (m): beside the hand on its +x side,
/// outside the hand's collision box (|x| <= 0.025), just above the finger roots.
pub const WRIST_OFFSET: [f64; 3] = [0.05, 0.0, 0.04];
/// Tilt (rad) of the wrist camera's optical axis from the hand's z axis toward
/// the gripper axis, so that the axis crosses it 0.05 / tan(0.2) ~ 0.25 m in
/// front of the camera and the fingertips and the grasp region are in view.
pub const WRIST_TILT: f64 = 0.2;

/// Direction towards the light (world frame, unit): from above, slightly from
/// the front camera's side, so that the faces it sees are lit.
pub const LIGHT_DIRECTION: [f32; 3] = [0.4364358, 0.2182179, 0.8728716];
/// Ambient and diffuse weights of the shading; they sum to 1 so that a face
/// facing the light shows the collider's colour exactly.
pub const AMBIENT: f32 = 0.35;
pub const DIFFUSE: f32 = 0.65;

/// Side of the square pixel tiles the colliders are binned into.
const TILE: usize = 8;
/// Near plane (m): boxes crossing it are clipped there before projection, so
/// surfaces closer than this to the camera plane may be missed.
const NEAR: f32 = 1e-3;

/// Pinhole intrinsics (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub width: usize,
    pub height: usize,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// A centred camera with square pixels and horizontal field of view `fov_deg`.
    pub fn from_fov(width: usize, height: usize, fov_deg: f64) -> Result<Self> {
        check_size(width, height)?;
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(SimError::InvalidArgument(format!(
                "camera field of view {fov_deg} deg is outside (0, 180)"
            )));
        }
        let f = width as f64 / 2.0 / (fov_deg.to_radians() / 2.0).tan();
        Ok(Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        })
    }

    /// The 3 x 3 camera matrix K (row-major): pixel = K * (x/z, y/z, 1).
    pub fn k(&self) -> [[f64; 3]; 3] {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Checks what a hand-made `Intrinsics` could get wrong.
    pub fn validate(&self) -> Result<()> {
        check_size(self.width, self.height)?;
        let ok = self.fx.is_finite() && self.fy.is_finite() && self.fx > 0.0 && self.fy > 0.0;
        if !ok || !self.cx.is_finite() || !self.cy.is_finite() {
            return Err(SimError::InvalidArgument(format!(
                "camera intrinsics need finite fx, fy > 0 and finite cx, cy (got {self:?})"
            )));
        }
        Ok(())
    }
}

fn check_size(width: usize, height: usize) -> Result<()> {
    let ok = |s: usize| (1..=MAX_IMAGE_SIDE).contains(&s);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(SimError::InvalidArgument(format!(
            "camera size {width} x {height} must be 1..={MAX_IMAGE_SIDE} on each side"
        )))
    }
}

/// A pinhole camera: intrinsics and its pose (optical frame, OpenCV axes).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub name: String,
    pub intrinsics: Intrinsics,
    pub world_from_camera: Isometry3<f64>,
}

impl Camera {
    /// A camera at `eye` whose optical axis goes through `target`, with image
    /// "up" (-y) as close to `up` as possible.
    pub fn look_at(
        name: &str,
        intrinsics: Intrinsics,
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
    ) -> Result<Self> {
        let eye = Vector3::from(eye);
        let z = Vector3::from(target) - eye;
        let x = z.cross(&Vector3::from(up));
        let (Some(z), Some(x)) = (z.try_normalize(1e-9), x.try_normalize(1e-9)) else {
            return Err(SimError::InvalidArgument(format!(
                "camera '{name}': target must differ from eye and the view direction must not be parallel to up"
            )));
        };
        let rotation = rotation_from_axes(x, z.cross(&x), z);
        Ok(Self {
            name: name.to_string(),
            intrinsics,
            world_from_camera: Isometry3::from_parts(eye.into(), rotation),
        })
    }

    /// `world_from_camera` as a row-major 4 x 4 homogeneous matrix.
    pub fn world_from_camera_matrix(&self) -> [[f64; 4]; 4] {
        let m = self.world_from_camera.to_homogeneous();
        std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
    }

    fn validate(&self) -> Result<()> {
        self.intrinsics.validate()?;
        let t = self.world_from_camera.translation.vector;
        let q = self.world_from_camera.rotation.coords;
        if t.iter().chain(q.iter()).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SimError::InvalidArgument(format!(
                "camera '{}' has a non-finite pose",
                self.name
            )))
        }
    }
}

/// The rotation whose columns are the given (orthonormal) axes.
fn rotation_from_axes(x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

/// Image size and fields of view of the scene cameras.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraConfig {
    pub width: usize,
    pub height: usize,
    /// Horizontal field of view of the front camera (deg).
    pub front_fov_deg: f64,
    /// Horizontal field of view of the wrist cameras (deg): wide, since they
    /// sit a few centimetres from the fingers.
    pub wrist_fov_deg: f64,
    /// The front camera's eye and the point its optical axis goes through
    /// (world frame, m), image up towards world +z.
    pub front_eye: [f64; 3],
    pub front_target: [f64; 3],
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 128,
            height: 128,
            front_fov_deg: FRONT_FOV_DEG,
            wrist_fov_deg: WRIST_FOV_DEG,
            front_eye: FRONT_EYE,
            front_target: FRONT_TARGET,
        }
    }
}

/// Pose of a wrist camera's optical frame in the hand frame: on the hand's +x
/// side, optical axis along the gripper (+z of the hand) tilted by `WRIST_TILT`
/// toward it; image x along the hand's y (the finger motion), image down
/// toward the gripper axis, so the fingers appear at the bottom of the image.
pub fn hand_from_wrist_camera() -> Isometry3<f64> {
    let (s, c) = WRIST_TILT.sin_cos();
    let z = Vector3::new(-s, 0.0, c);
    let y = Vector3::new(-c, 0.0, -s);
    let rotation = rotation_from_axes(y.cross(&z), y, z);
    Isometry3::from_parts(Translation3::from(Vector3::from(WRIST_OFFSET)), rotation)
}

/// The scene's cameras, in the order of [`CAMERA_NAMES`]: the fixed front
/// camera and one on each hand, at the hands' current poses.
pub fn scene_cameras(scene: &Scene, cfg: &CameraConfig) -> Result<Vec<Camera>> {
    let front = Intrinsics::from_fov(cfg.width, cfg.height, cfg.front_fov_deg)?;
    let wrist = Intrinsics::from_fov(cfg.width, cfg.height, cfg.wrist_fov_deg)?;
    let mut cameras = vec![Camera::look_at(
        CAMERA_NAMES[0],
        front,
        cfg.front_eye,
        cfg.front_target,
        [0.0, 0.0, 1.0],
    )?];
    for (side, name) in [
        (Side::Left, CAMERA_NAMES[1]),
        (Side::Right, CAMERA_NAMES[2]),
    ] {
        let pose = scene.arm(side).hand_pose(&scene.world) * hand_from_wrist_camera();
        cameras.push(Camera {
            name: name.to_string(),
            intrinsics: wrist,
            world_from_camera: pose,
        });
    }
    Ok(cameras)
}

/// One camera's rendering. Images are row-major, `height x width`.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraImage {
    pub camera: Camera,
    /// `height * width * 3` bytes, RGB interleaved.
    pub rgb: Vec<u8>,
    /// z-depth (m) along the optical axis; `0.0` = no hit.
    pub depth: Vec<f32>,
    /// Appearance segment id; `0` = no hit (background).
    pub segmentation: Vec<u16>,
}

/// World-frame points of one camera's hit pixels, with their features.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f32; 3]>,
    /// RGB in [0, 1].
    pub rgb: Vec<[f32; 3]>,
    pub segment: Vec<u16>,
    /// Pixel index `v * width + u` each point came from, to attach per-pixel
    /// features (attention maps) later.
    pub pixel: Vec<u32>,
}

impl CameraImage {
    /// Back-projects every pixel with depth > 0 to the world frame (in f64,
    /// rounded to f32 at the end), in pixel order.
    pub fn point_cloud(&self) -> PointCloud {
        let mut cloud = PointCloud::default();
        self.point_cloud_into(&mut cloud);
        cloud
    }

    /// [`CameraImage::point_cloud`] into `cloud`, reusing its buffers: what the env does
    /// every step (fresh buffers cost a page fault per 4 KB written).
    pub fn point_cloud_into(&self, cloud: &mut PointCloud) {
        let pose = &self.camera.world_from_camera;
        let r = pose.rotation.to_rotation_matrix().into_inner();
        back_project_into(
            &self.camera.intrinsics,
            &r,
            &pose.translation.vector,
            &self.rgb,
            &self.depth,
            &self.segmentation,
            cloud,
        );
    }
}

/// Back-projection of one camera's images, given as plain data: the rotation
/// matrix and translation of `world_from_camera`. [`CameraImage::point_cloud`]
/// calls it with the matrix of its pose, and a stored image (intrinsics and the
/// 4 x 4 matrix of `render_cameras`) goes through exactly the same arithmetic,
/// so a dataset rebuilds the env's points bit for bit. `segmentation` may be
/// empty (segments are then 0). Image lengths must match the intrinsics.
pub fn back_project(
    k: &Intrinsics,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    rgb: &[u8],
    depth: &[f32],
    segmentation: &[u16],
) -> PointCloud {
    let mut cloud = PointCloud::default();
    back_project_into(k, r, t, rgb, depth, segmentation, &mut cloud);
    cloud
}

/// `b / 255` for every byte `b`, exactly as computed (a table lookup instead of a division
/// per channel in the back-projection's inner loop).
static UNIT_COLOUR: [f32; 256] = {
    let mut t = [0.0f32; 256];
    let mut b = 0;
    while b < 256 {
        t[b] = b as f32 / 255.0;
        b += 1;
    }
    t
};

/// Image rows per task of a parallel back-projection.
const BACK_PROJECT_ROWS: usize = 16;

/// [`back_project`] into `cloud` (its previous contents are replaced, its buffers reused).
/// The points are the pixels with depth > 0 (a NaN depth is no point either), in pixel
/// order. Blocks of rows run in parallel, each into its own part of the outputs.
pub fn back_project_into(
    k: &Intrinsics,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    rgb: &[u8],
    depth: &[f32],
    segmentation: &[u16],
    cloud: &mut PointCloud,
) {
    // World point of pixel (u, v) at depth z: t + z (R (x_u, y_v, 1)), split
    // into a per-column and a per-row term.
    let w = k.width;
    let columns: Vec<[f64; 3]> = (0..w)
        .map(|u| (r.column(0) * ((u as f64 - k.cx) / k.fx)).into())
        .collect();
    let block = w * BACK_PROJECT_ROWS;
    let rows = depth.len() / w.max(1);
    let counts: Vec<usize> = depth[..rows * w]
        .chunks(block)
        .map(|b| b.iter().filter(|&&d| d > 0.0).count())
        .collect();
    let n = counts.iter().sum();
    cloud.points.resize(n, [0.0; 3]);
    cloud.rgb.resize(n, [0.0; 3]);
    cloud.segment.resize(n, 0);
    cloud.pixel.resize(n, 0);
    // Each block's part of the four outputs.
    let mut parts = Vec::with_capacity(counts.len());
    let (mut points, mut colours) = (&mut cloud.points[..], &mut cloud.rgb[..]);
    let (mut segments, mut pixels) = (&mut cloud.segment[..], &mut cloud.pixel[..]);
    for (b, &m) in counts.iter().enumerate() {
        let (p, rest) = std::mem::take(&mut points).split_at_mut(m);
        points = rest;
        let (c, rest) = std::mem::take(&mut colours).split_at_mut(m);
        colours = rest;
        let (s, rest) = std::mem::take(&mut segments).split_at_mut(m);
        segments = rest;
        let (x, rest) = std::mem::take(&mut pixels).split_at_mut(m);
        pixels = rest;
        parts.push((b * BACK_PROJECT_ROWS, p, c, s, x));
    }
    let t = [t.x, t.y, t.z];
    parts
        .into_par_iter()
        .for_each(|(v0, points, colours, segments, pixels)| {
            let mut out = points
                .iter_mut()
                .zip(colours.iter_mut())
                .zip(segments.iter_mut().zip(pixels.iter_mut()));
            for v in v0..(v0 + BACK_PROJECT_ROWS).min(rows) {
                // The same arithmetic as it always was (`t + (column + row) * d` per axis,
                // in f64), so stored images rebuild the env's points bit for bit.
                let row_term: [f64; 3] =
                    (r.column(1) * ((v as f64 - k.cy) / k.fy) + r.column(2)).into();
                let row = v * w;
                let colour_row = rgb[3 * row..3 * (row + w)].chunks_exact(3);
                for (u, ((&d, col), c)) in depth[row..row + w]
                    .iter()
                    .zip(&columns)
                    .zip(colour_row)
                    .enumerate()
                {
                    if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                        continue; // no hit (or a NaN)
                    }
                    let Some(((p, colour), (segment, pixel))) = out.next() else {
                        return; // counted above: never
                    };
                    let d = d as f64;
                    *p = std::array::from_fn(|a| (t[a] + (col[a] + row_term[a]) * d) as f32);
                    *colour = [c[0], c[1], c[2]].map(|b| UNIT_COLOUR[b as usize]);
                    *segment = segmentation.get(row + u).copied().unwrap_or(0);
                    *pixel = (row + u) as u32;
                }
            }
        });
}

/// How a shape is ray cast. The Panda and the boxes are cuboids, capsules and
/// cylinders, the jar's body a convex prism; cuboids, cylinders and convex
/// polyhedra get closed-form casts: parry clips a generic line against boxes and
/// runs GJK on cylinders and polyhedra, which was most of a render's time and is
/// centimetres off at grazing angles. Everything else (capsules) goes through
/// parry.
#[derive(Clone)]
enum Kind {
    Cuboid {
        half_extents: Vector,
    },
    Cylinder {
        half_height: f32,
        radius: f32,
    },
    /// A convex polyhedron as its face planes `(outward normal, offset)`: a point `p` is
    /// inside iff `normal . p <= offset` for every face. (Parry's GJK cast took ~5,000
    /// instructions per ray on the jar's 16-sided body, 10 % of an observation's work.)
    Convex {
        planes: Vec<(Vector, f32)>,
    },
    Parry,
}

impl Kind {
    fn of(shape: &dyn Shape) -> Self {
        if let Some(c) = shape.as_cuboid() {
            Kind::Cuboid {
                half_extents: c.half_extents,
            }
        } else if let Some(c) = shape.as_cylinder() {
            Kind::Cylinder {
                half_height: c.half_height,
                radius: c.radius,
            }
        } else if let Some(c) = shape.as_convex_polyhedron() {
            Kind::Convex {
                planes: convex_planes(c),
            }
        } else {
            Kind::Parry
        }
    }
}

/// The face planes of a convex polyhedron (its faces' normals, offset through a vertex).
fn convex_planes(c: &ConvexPolyhedron) -> Vec<(Vector, f32)> {
    let (points, adjacent) = (c.points(), c.vertices_adj_to_face());
    c.faces()
        .iter()
        .map(|f| {
            let v = points[adjacent[f.first_vertex_or_edge as usize] as usize];
            (f.normal, f.normal.dot(v))
        })
        .collect()
}

/// A visible collider, snapshotted once per render.
struct Primitive<'a> {
    shape: &'a dyn Shape,
    kind: Kind,
    pose: Pose,
    local_aabb: Aabb,
    appearance: Appearance,
    /// For a cuboid, each face's world normal and colours (see [`face_normal`]).
    faces: [FaceShade; 6],
}

/// A box face's world normal, and its colour seen from outside (`front`, the normal
/// against the ray) and from inside (`back`): what [`shade`] computes for it, once per
/// render instead of once per pixel.
#[derive(Clone, Copy, Default)]
struct FaceShade {
    normal: Vector,
    front: [u8; 3],
    back: [u8; 3],
}

impl Primitive<'_> {
    /// The first hit (time of impact < `max_toi`, normal in the collider's frame,
    /// facing the ray) of a ray in the collider's frame.
    fn cast_local(&self, ray: &Ray, max_toi: f32) -> Option<(f32, Vector)> {
        let hit = match &self.kind {
            &Kind::Cuboid { half_extents } => cast_cuboid(half_extents, ray),
            &Kind::Cylinder {
                half_height,
                radius,
            } => cast_cylinder(half_height, radius, ray),
            Kind::Convex { planes } => cast_convex(planes, ray),
            Kind::Parry => self
                .shape
                .cast_local_ray_and_get_normal(ray, max_toi, false)
                .map(|h| (h.time_of_impact, h.normal)),
        };
        hit.filter(|h| h.0 < max_toi)
    }
}

fn visible_primitives(scene: &Scene, light: Vector) -> Vec<Primitive<'_>> {
    let mut handles: Vec<_> = scene.appearance.iter().collect();
    handles.sort_by_key(|(h, _)| h.0);
    handles
        .into_iter()
        .filter_map(|(h, appearance)| {
            let c = scene.world.colliders.get(*h)?;
            (c.is_enabled() && !c.is_sensor()).then(|| {
                let kind = Kind::of(c.shape());
                let pose = *c.position();
                let mut faces = [FaceShade::default(); 6];
                if matches!(kind, Kind::Cuboid { .. }) {
                    for (f, face) in faces.iter_mut().enumerate() {
                        let n = pose.rotation * face_normal(f as u8);
                        *face = FaceShade {
                            normal: n,
                            front: shaded(n, light, appearance.color),
                            back: shaded(-n, light, appearance.color),
                        };
                    }
                }
                Primitive {
                    shape: c.shape(),
                    kind,
                    pose,
                    local_aabb: c.shape().compute_local_aabb(),
                    appearance: *appearance,
                    faces,
                }
            })
        })
        .collect()
}

/// A collider some pixels of a tile may see: the pixel rectangle its box
/// projects to, and a lower bound on the z-depth of any of its points.
#[derive(Clone, Copy)]
struct Candidate {
    /// Index into `View::local`.
    slot: u32,
    min_depth: f32,
    /// Inclusive pixel bounds: columns `rect[0]..=rect[1]`, rows `rect[2]..=rect[3]`.
    rect: [u16; 4],
}

/// The camera seen from a collider's frame: the ray of pixel `(dx, dy)` (optical
/// frame direction `(dx, dy, 1)`) is `origin + t (axes[0] dx + axes[1] dy + axes[2])`,
/// so the shape is cast against in its own frame without transforming each ray.
struct LocalCamera {
    primitive: u32,
    origin: Vector,
    axes: [Vector; 3],
}

/// One camera's set-up for a render: the colliders it may see, binned by tile
/// nearest first.
struct View {
    axes: [Vector; 3],
    /// Optical-frame ray x of each column, `(u - cx) / fx`, for whole tiles (the columns
    /// past the image repeat the last one).
    dx: Vec<f32>,
    local: Vec<LocalCamera>,
    tiles_x: usize,
    /// The candidates of every tile, tile after tile (row-major), each tile's nearest
    /// first; tile `i`'s are `candidates[tile_start[i]..tile_start[i + 1]]`.
    candidates: Vec<Candidate>,
    tile_start: Vec<u32>,
}

/// The 12 edges of a box, as indices into `Aabb::vertices`.
const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (4, 5),
    (5, 6),
    (6, 7),
    (7, 4),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// The pixel rectangle a box (corners in the optical frame) can cover, after
/// clipping it at `z = NEAR` so that boxes around or beside the camera (the
/// wrist cameras' own hand) only claim the part of the image they reach.
fn projected_rect(corners: &[Vector; 8], k: &Intrinsics) -> Option<[u16; 4]> {
    let mut points: Vec<Vector> = corners.iter().copied().filter(|c| c.z >= NEAR).collect();
    for (a, b) in BOX_EDGES {
        let (a, b) = (corners[a], corners[b]);
        if (a.z < NEAR) != (b.z < NEAR) {
            points.push(a + (b - a) * ((NEAR - a.z) / (b.z - a.z)));
        }
    }
    let (mut u0, mut u1, mut v0, mut v1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for c in &points {
        let (u, v) = (
            k.fx * (c.x / c.z) as f64 + k.cx,
            k.fy * (c.y / c.z) as f64 + k.cy,
        );
        (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
    }
    let (a, b) = pixel_range(u0, u1, k.width)?;
    let (c, d) = pixel_range(v0, v1, k.height)?;
    Some([a, b, c, d].map(|x| x as u16))
}

/// Integer pixel coordinates in `[lo - 1, hi + 1]` (one pixel of slack for f32
/// rounding), clipped to `0..n`; `None` if empty or not a number.
fn pixel_range(lo: f64, hi: f64, n: usize) -> Option<(usize, usize)> {
    let (a, b) = (
        (lo - 1.0).ceil().max(0.0),
        (hi + 1.0).floor().min(n as f64 - 1.0),
    );
    (a <= b).then_some((a as usize, b as usize))
}

impl View {
    fn new(camera: &Camera, primitives: &[Primitive]) -> Self {
        let k = &camera.intrinsics;
        let pose = to_pose(&camera.world_from_camera);
        let camera_from_world = pose.inverse();
        let axes = [Vector::X, Vector::Y, Vector::Z].map(|a| pose.rotation * a);
        let mut local = Vec::with_capacity(primitives.len());
        let mut binned = Vec::with_capacity(primitives.len());
        for (i, p) in primitives.iter().enumerate() {
            let corners = p
                .local_aabb
                .vertices()
                .map(|c| camera_from_world.transform_point(p.pose.transform_point(c)));
            if corners.iter().any(|c| !c.is_finite()) {
                continue; // unbounded shapes (half-spaces) are not part of the scene
            }
            let Some(rect) = projected_rect(&corners, k) else {
                continue;
            };
            let min_depth = corners
                .iter()
                .map(|c| c.z)
                .fold(f32::INFINITY, f32::min)
                .max(0.0);
            binned.push(Candidate {
                slot: local.len() as u32,
                min_depth,
                rect,
            });
            local.push(LocalCamera {
                primitive: i as u32,
                origin: p.pose.inverse_transform_point(pose.translation),
                axes: axes.map(|a| p.pose.rotation.inverse() * a),
            });
        }
        binned.sort_by(|a, b| {
            a.min_depth
                .total_cmp(&b.min_depth)
                .then(a.slot.cmp(&b.slot))
        });
        // Counting sort into tiles (one allocation, not one growing list per tile).
        let tiles_x = k.width.div_ceil(TILE);
        let n_tiles = tiles_x * k.height.div_ceil(TILE);
        let tiles_of = |c: &Candidate| {
            let [u0, u1, v0, v1] = c.rect.map(|x| x as usize);
            (v0 / TILE..=v1 / TILE)
                .flat_map(move |ty| (u0 / TILE..=u1 / TILE).map(move |tx| ty * tiles_x + tx))
        };
        let mut tile_start = vec![0u32; n_tiles + 1];
        for c in &binned {
            for t in tiles_of(c) {
                tile_start[t + 1] += 1;
            }
        }
        for t in 0..n_tiles {
            tile_start[t + 1] += tile_start[t];
        }
        let mut fill: Vec<u32> = tile_start[..n_tiles].to_vec();
        let dummy = Candidate {
            slot: 0,
            min_depth: 0.0,
            rect: [0; 4],
        };
        let mut candidates = vec![dummy; tile_start[n_tiles] as usize];
        for c in &binned {
            for t in tiles_of(c) {
                candidates[fill[t] as usize] = *c;
                fill[t] += 1;
            }
        }
        // Padded to whole tiles (the padding's rays are cast and never kept).
        let dx = (0..tiles_x * TILE)
            .map(|u| ((u.min(k.width - 1) as f64 - k.cx) / k.fx) as f32)
            .collect();
        Self {
            axes,
            dx,
            local,
            tiles_x,
            candidates,
            tile_start,
        }
    }

    /// The candidates of tile `tile` (row-major), nearest first.
    fn tile(&self, tile: usize) -> &[Candidate] {
        &self.candidates[self.tile_start[tile] as usize..self.tile_start[tile + 1] as usize]
    }
}

/// First boundary point of a ray with a convex polyhedron given by its face planes
/// (Cyrus-Beck clipping: the ray's interval inside every half-space): time of impact and the
/// outward normal of the face entered; from inside, the exit point and its face's normal. As
/// parry's non-solid casts, without GJK's iterations.
fn cast_convex(planes: &[(Vector, f32)], ray: &Ray) -> Option<(f32, Vector)> {
    let (mut near, mut far) = (f32::NEG_INFINITY, f32::INFINITY);
    let (mut near_normal, mut far_normal) = (Vector::ZERO, Vector::ZERO);
    for &(n, offset) in planes {
        let along = n.dot(ray.dir);
        let gap = offset - n.dot(ray.origin); // >= 0: the origin is on the inner side
        if along == 0.0 {
            if gap < 0.0 {
                return None; // parallel to the face, outside it
            }
            continue;
        }
        let t = gap / along;
        if along < 0.0 {
            if t > near {
                (near, near_normal) = (t, n);
            }
        } else if t < far {
            (far, far_normal) = (t, n);
        }
    }
    if near.partial_cmp(&far).is_none_or(|o| o.is_gt()) || far < 0.0 {
        return None;
    }
    if near >= 0.0 {
        Some((near, near_normal))
    } else {
        Some((far, far_normal))
    }
}

/// First boundary point of a ray with a box centred at the origin (slab test):
/// time of impact and the normal of the face hit, against the ray direction;
/// from inside, the exit point. As parry's non-solid casts.
fn cast_cuboid(half_extents: Vector, ray: &Ray) -> Option<(f32, Vector)> {
    cast_cuboid_face(half_extents, ray).map(|(t, face)| (t, face_normal(face)))
}

/// [`cast_cuboid`] with the face as an index (see [`face_normal`]), so that a render can
/// look up what it precomputed per face instead of rotating and shading the normal.
#[inline(always)]
fn cast_cuboid_face(half_extents: Vector, ray: &Ray) -> Option<(f32, u8)> {
    let inv = ray.dir.recip();
    let a = (-half_extents - ray.origin) * inv;
    let b = (half_extents - ray.origin) * inv;
    let (lo, hi) = (a.min(b), a.max(b));
    let (near, far) = (lo.max_element(), hi.min_element());
    if near.partial_cmp(&far).is_none_or(|o| o.is_gt()) || far < 0.0 {
        return None;
    }
    // The face: the axis whose slab is entered last (or left first, from inside); its
    // normal points against the ray's direction along that axis.
    let face = |axis: u8, d: f32| 2 * axis + d.is_sign_negative() as u8;
    let d = ray.dir;
    let (t, slabs) = if near >= 0.0 { (near, lo) } else { (far, hi) };
    let f = if t == slabs.x {
        face(0, d.x)
    } else if t == slabs.y {
        face(1, d.y)
    } else {
        face(2, d.z)
    };
    Some((t, f))
}

/// The outward normal of face `face` of a box, in the box's frame: face `2 a` faces
/// `-a`, face `2 a + 1` faces `+a` (`-signum` of the ray's direction along `a`, which
/// the cast read; a ray along `-0.0` counts as negative, as `signum` has it).
fn face_normal(face: u8) -> Vector {
    let mut normal = Vector::ZERO;
    normal[(face / 2) as usize] = if face % 2 == 1 { 1.0 } else { -1.0 };
    normal
}

/// Same as [`cast_cuboid`] for a cylinder of axis y (parry's convention).
fn cast_cylinder(half_height: f32, radius: f32, ray: &Ray) -> Option<(f32, Vector)> {
    let (o, d) = (ray.origin, ray.dir);
    // Interval of the ray between the cap planes, and the normals at its ends.
    let (mut near, mut far) = if d.y != 0.0 {
        let (a, b) = ((-half_height - o.y) / d.y, (half_height - o.y) / d.y);
        let cap = Vector::new(0.0, -d.y.signum(), 0.0);
        ((a.min(b), cap), (a.max(b), -cap))
    } else if o.y.abs() <= half_height {
        (
            (f32::NEG_INFINITY, Vector::ZERO),
            (f32::INFINITY, Vector::ZERO),
        )
    } else {
        return None;
    };
    // Intersected with the interval inside the infinite cylinder.
    let a = d.x * d.x + d.z * d.z;
    let b = o.x * d.x + o.z * d.z;
    let c = o.x * o.x + o.z * o.z - radius * radius;
    let side = |t: f32| Vector::new(o.x + t * d.x, 0.0, o.z + t * d.z) / radius;
    if a > 0.0 {
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let (t0, t1) = ((-b - sq) / a, (-b + sq) / a);
        if t0 > near.0 {
            near = (t0, side(t0));
        }
        if t1 < far.0 {
            far = (t1, side(t1));
        }
    } else if c > 0.0 {
        return None;
    }
    if near.0 > far.0 {
        None
    } else if near.0 >= 0.0 {
        Some(near)
    } else {
        (far.0 >= 0.0).then_some((far.0, -far.1))
    }
}

/// Renders every camera from one snapshot of the scene (rayon over the rows of
/// all cameras). Errors on a camera with invalid intrinsics or pose.
pub fn render(scene: &Scene, cameras: &[Camera]) -> Result<Vec<CameraImage>> {
    let mut images = Vec::new();
    render_into(scene, cameras, &mut images)?;
    Ok(images)
}

/// [`render`] into `images` (replaced, one per camera), reusing their buffers: what the
/// env does every step (fresh buffers cost a page fault per 4 KB written).
pub fn render_into(scene: &Scene, cameras: &[Camera], images: &mut Vec<CameraImage>) -> Result<()> {
    for c in cameras {
        c.validate()?;
    }
    let light = Vector::from_array(LIGHT_DIRECTION).normalize();
    let primitives = visible_primitives(scene, light);
    images.truncate(cameras.len());
    for (i, c) in cameras.iter().enumerate() {
        let n = c.intrinsics.width * c.intrinsics.height;
        if i == images.len() {
            images.push(CameraImage {
                camera: c.clone(),
                rgb: Vec::new(),
                depth: Vec::new(),
                segmentation: Vec::new(),
            });
        }
        // Background pixels are not written below: they are 0 in every image.
        let img = &mut images[i];
        img.camera = c.clone();
        img.rgb.clear();
        img.rgb.resize(3 * n, 0);
        img.depth.clear();
        img.depth.resize(n, 0.0);
        img.segmentation.clear();
        img.segmentation.resize(n, 0);
    }
    if pixel_major_reference() {
        images
            .par_iter_mut()
            .for_each(|img| render_pixel_major(&primitives, light, img));
    } else {
        images
            .par_iter_mut()
            .for_each(|img| render_tile_major(&primitives, light, img));
    }
    Ok(())
}

static PIXEL_MAJOR_REFERENCE: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// Renders with the pixel-by-pixel loop this module used before the tile-by-tile one
/// (every pixel walks its tile's candidates), for tests and benchmarks that compare the
/// two: the images are the same, bit for bit. Process-wide; off by default.
#[doc(hidden)]
pub fn set_pixel_major_reference(on: bool) {
    PIXEL_MAJOR_REFERENCE.store(on, std::sync::atomic::Ordering::Relaxed);
}

fn pixel_major_reference() -> bool {
    PIXEL_MAJOR_REFERENCE.load(std::sync::atomic::Ordering::Relaxed)
}

/// The nearest hit of each pixel of one tile so far: time of impact (`f32::MAX` while
/// none), the candidate's slot and the normal in the collider's frame.
struct TileHits {
    t: [f32; TILE * TILE],
    slot: [u32; TILE * TILE],
    /// The face of a cuboid ([`face_normal`]), or [`NO_FACE`] for other shapes, whose
    /// normal is in `normal`.
    face: [u8; TILE * TILE],
    normal: [Vector; TILE * TILE],
}

/// [`TileHits::face`] of a hit on a shape other than a cuboid.
const NO_FACE: u8 = u8::MAX;

/// One camera, tile by tile: each tile's candidates in turn (nearest first), each cast
/// for the pixels of the tile its rectangle covers (one dispatch on the shape per
/// candidate, not per pixel). Per pixel this makes the same casts, with the same rays and
/// the same `max_toi`, in the same order, as [`render_pixel_major`]: a pixel stops at the
/// first candidate whose box lies behind its nearest hit, and since the candidates come
/// nearest first it skips every one after. So the images are the same, bit for bit.
fn render_tile_major(primitives: &[Primitive], light: Vector, img: &mut CameraImage) {
    let view = View::new(&img.camera, primitives);
    let k = img.camera.intrinsics;
    let w = k.width;
    let dy: Vec<f32> = (0..k.height)
        .map(|v| ((v as f64 - k.cy) / k.fy) as f32)
        .collect();
    img.rgb
        .par_chunks_mut(3 * w * TILE)
        .zip(img.depth.par_chunks_mut(w * TILE))
        .zip(img.segmentation.par_chunks_mut(w * TILE))
        .enumerate()
        .for_each(|(ty, ((rgb, depth), seg))| {
            let v0 = ty * TILE;
            let rows = depth.len() / w;
            let mut hits = TileHits {
                t: [f32::MAX; TILE * TILE],
                slot: [u32::MAX; TILE * TILE],
                face: [NO_FACE; TILE * TILE],
                normal: [Vector::ZERO; TILE * TILE],
            };
            for tx in 0..view.tiles_x {
                let u0 = tx * TILE;
                let cols = TILE.min(w - u0);
                hits.t.fill(f32::MAX);
                hits.slot.fill(u32::MAX);
                // The farthest nearest hit of the tile's pixels (f32::MAX while any has
                // none): a candidate behind it is behind every pixel's, and so are all
                // later ones.
                let mut farthest = f32::MAX;
                for c in view.tile(ty * view.tiles_x + tx) {
                    if c.min_depth >= farthest {
                        break;
                    }
                    let (cu0, cu1) = (
                        (c.rect[0] as usize).max(u0),
                        (c.rect[1] as usize).min(u0 + cols - 1),
                    );
                    let (cv0, cv1) = (
                        (c.rect[2] as usize).max(v0),
                        (c.rect[3] as usize).min(v0 + rows - 1),
                    );
                    if cu0 > cu1 || cv0 > cv1 {
                        continue;
                    }
                    let l = &view.local[c.slot as usize];
                    let p = &primitives[l.primitive as usize];
                    let span = Span {
                        u: (cu0, cu1),
                        v: (cv0, cv1),
                        u0,
                        v0,
                        dx: &view.dx,
                        dy: &dy,
                    };
                    let wrote = match &p.kind {
                        &Kind::Cuboid { half_extents } => {
                            span.cast_cuboid(c, l, half_extents, &mut hits)
                        }
                        &Kind::Cylinder {
                            half_height,
                            radius,
                        } => span.cast(c, l, &mut hits, |ray, _| {
                            cast_cylinder(half_height, radius, ray).map(|(t, n)| (t, n, NO_FACE))
                        }),
                        Kind::Convex { planes } => span.cast(c, l, &mut hits, |ray, _| {
                            cast_convex(planes, ray).map(|(t, n)| (t, n, NO_FACE))
                        }),
                        Kind::Parry => span.cast(c, l, &mut hits, |ray, max_toi| {
                            p.shape
                                .cast_local_ray_and_get_normal(ray, max_toi, false)
                                .map(|h| (h.time_of_impact, h.normal, NO_FACE))
                        }),
                    };
                    if wrote {
                        farthest = (0..rows)
                            .flat_map(|r| &hits.t[r * TILE..r * TILE + cols])
                            .fold(0.0f32, |a, &b| a.max(b));
                    }
                }
                for r in 0..rows {
                    let dyv = dy[v0 + r];
                    for q in 0..cols {
                        let slot = hits.slot[r * TILE + q];
                        if slot == u32::MAX {
                            continue;
                        }
                        let u = u0 + q;
                        let i = r * w + u;
                        let p = &primitives[view.local[slot as usize].primitive as usize];
                        let (dx, face) = (view.dx[u], hits.face[r * TILE + q]);
                        let colour = if face == NO_FACE {
                            shade(p, &view, light, dx, dyv, hits.normal[r * TILE + q])
                        } else {
                            shade_face(p, &view, dx, dyv, face)
                        };
                        rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
                        depth[i] = hits.t[r * TILE + q];
                        seg[i] = p.appearance.segment;
                    }
                }
            }
        });
}

/// The pixels of one tile a candidate's rectangle covers.
struct Span<'a> {
    /// Inclusive image columns and rows.
    u: (usize, usize),
    v: (usize, usize),
    /// The tile's first column and row.
    u0: usize,
    v0: usize,
    dx: &'a [f32],
    dy: &'a [f32],
}

impl Span<'_> {
    /// Casts the candidate for every covered pixel still in front of its box (as the
    /// pixel-major loop's `break` and `max_toi`), keeping the nearer hits. Whether any
    /// hit was kept.
    #[inline(always)]
    fn cast(
        &self,
        c: &Candidate,
        l: &LocalCamera,
        hits: &mut TileHits,
        cast: impl Fn(&Ray, f32) -> Option<(f32, Vector, u8)>,
    ) -> bool {
        let mut wrote = false;
        for v in self.v.0..=self.v.1 {
            let dy = self.dy[v];
            let row = (v - self.v0) * TILE;
            for u in self.u.0..=self.u.1 {
                let j = row + u - self.u0;
                let max_toi = hits.t[j];
                if c.min_depth >= max_toi {
                    continue;
                }
                let ray = Ray::new(
                    l.origin,
                    l.axes[0] * self.dx[u] + l.axes[1] * dy + l.axes[2],
                );
                if let Some((t, normal, face)) = cast(&ray, max_toi).filter(|h| h.0 < max_toi) {
                    hits.t[j] = t;
                    hits.slot[j] = c.slot;
                    hits.face[j] = face;
                    hits.normal[j] = normal;
                    wrote = true;
                }
            }
        }
        wrote
    }

    /// [`Span::cast`] for a cuboid, a tile row of rays at a time ([`cuboid_lanes`]: each
    /// lane computes what [`cast_cuboid_face`] computes for its ray, bit for bit). The
    /// lanes of the row outside the rectangle are cast too and never kept.
    #[inline(always)]
    fn cast_cuboid(
        &self,
        c: &Candidate,
        l: &LocalCamera,
        half_extents: Vector,
        hits: &mut TileHits,
    ) -> bool {
        let (lo_off, hi_off) = (-half_extents - l.origin, half_extents - l.origin);
        let dx: &[f32; TILE] = self.dx[self.u0..self.u0 + TILE]
            .try_into()
            .expect("padded to whole tiles");
        let mut wrote = false;
        for v in self.v.0..=self.v.1 {
            let (t, face, hit) = cuboid_lanes(lo_off, hi_off, &l.axes, dx, self.dy[v]);
            let row = (v - self.v0) * TILE;
            for u in self.u.0..=self.u.1 {
                let (q, j) = (u - self.u0, row + u - self.u0);
                let max_toi = hits.t[j];
                if c.min_depth >= max_toi || hit >> q & 1 == 0 || t[q] >= max_toi {
                    continue;
                }
                hits.t[j] = t[q];
                hits.slot[j] = c.slot;
                hits.face[j] = face.face(q);
                wrote = true;
            }
        }
        wrote
    }
}

/// [`cast_cuboid_face`] for the rays of one tile row (`origin`, direction
/// `axes[0] dx + axes[1] dy + axes[2]`), with `lo_off = -half_extents - origin` and
/// `hi_off = half_extents - origin`: per lane the time of impact, the face and (bit `q`
/// of the mask) whether the ray hits. The same IEEE operations, lane by lane: products,
/// sums and quotients are exact-rounded in SIMD as in scalar code, and every `min`,
/// `max` and branch of the scalar cast is a comparison and a select here (a comparison
/// with a NaN is false in both).
#[inline(always)]
fn cuboid_lanes(
    lo_off: Vector,
    hi_off: Vector,
    axes: &[Vector; 3],
    dx: &[f32; TILE],
    dy: f32,
) -> ([f32; TILE], LaneFaces, u32) {
    let dx = f32x8::new(*dx);
    let splat = f32x8::splat;
    // As `axes[0] * dx + axes[1] * dy + axes[2]`, component by component.
    let d = [0, 1, 2].map(|a| splat(axes[0][a]) * dx + splat(axes[1][a] * dy) + splat(axes[2][a]));
    let inv = d.map(|x| splat(1.0) / x);
    let a = [0, 1, 2].map(|i| splat(lo_off[i]) * inv[i]);
    let b = [0, 1, 2].map(|i| splat(hi_off[i]) * inv[i]);
    // glam's `min` / `max`: `if a < b { a } else { b }`, `if a > b { a } else { b }`.
    let min = |x: f32x8, y: f32x8| x.simd_lt(y).select(x, y);
    let max = |x: f32x8, y: f32x8| x.simd_gt(y).select(x, y);
    let lo = [0, 1, 2].map(|i| min(a[i], b[i]));
    let hi = [0, 1, 2].map(|i| max(a[i], b[i]));
    let near = max(lo[0], max(lo[1], lo[2]));
    let far = min(hi[0], min(hi[1], hi[2]));
    let hit = near.simd_le(far) & far.simd_ge(splat(0.0));
    let entering = near.simd_ge(splat(0.0));
    let t = entering.select(near, far);
    // The axis: the first whose entry (or exit) is the time of impact.
    let on0 = t.simd_eq(entering.select(lo[0], hi[0]));
    let on1 = t.simd_eq(entering.select(lo[1], hi[1]));
    let along = on0.select(d[0], on1.select(d[1], d[2]));
    let faces = LaneFaces {
        on0: on0.to_bitmask(),
        on1: on1.to_bitmask(),
        negative: along.is_sign_negative().to_bitmask(),
    };
    (t.to_array(), faces, hit.to_bitmask())
}

/// The faces [`cuboid_lanes`] hit, as bit masks over the lanes (decoded only for the
/// lanes a render keeps).
struct LaneFaces {
    /// The time of impact is the x slab's entry (or exit) time.
    on0: u32,
    /// ... the y slab's (read where `on0` is not set; else the z slab's).
    on1: u32,
    /// The ray's direction along the face's axis is negative (`-0.0` included).
    negative: u32,
}

impl LaneFaces {
    /// Lane `q`'s face ([`face_normal`]).
    #[inline(always)]
    fn face(&self, q: usize) -> u8 {
        let axis = if self.on0 >> q & 1 == 1 {
            0
        } else if self.on1 >> q & 1 == 1 {
            1
        } else {
            2
        };
        2 * axis + (self.negative >> q & 1) as u8
    }
}

/// The colour of a hit: the collider's colour, Lambertian-shaded on the face the ray sees
/// (`normal` in the collider's frame).
#[inline(always)]
fn shade(p: &Primitive, view: &View, light: Vector, dx: f32, dy: f32, normal: Vector) -> [u8; 3] {
    let n = p.pose.rotation * normal;
    // Two-sided: shade the face the ray sees.
    let dir = view.axes[0] * dx + view.axes[1] * dy + view.axes[2];
    shaded(
        if n.dot(dir) > 0.0 { -n } else { n },
        light,
        p.appearance.color,
    )
}

/// [`shade`] for face `face` of a cuboid, from the colours [`visible_primitives`]
/// computed with the same arithmetic.
#[inline(always)]
fn shade_face(p: &Primitive, view: &View, dx: f32, dy: f32, face: u8) -> [u8; 3] {
    let f = &p.faces[face as usize];
    let dir = view.axes[0] * dx + view.axes[1] * dy + view.axes[2];
    if f.normal.dot(dir) > 0.0 {
        f.back
    } else {
        f.front
    }
}

/// `color` lit by `light` on a face of world normal `n`.
#[inline(always)]
fn shaded(n: Vector, light: Vector, color: [f32; 3]) -> [u8; 3] {
    let shade = AMBIENT + DIFFUSE * n.dot(light).max(0.0);
    color.map(|c| ((c * shade).clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
}

/// One camera, pixel by pixel: each pixel walks its tile's candidates, nearest first.
/// The reference for [`render_tile_major`] ([`set_pixel_major_reference`]).
fn render_pixel_major(primitives: &[Primitive], light: Vector, img: &mut CameraImage) {
    let view = View::new(&img.camera, primitives);
    let k = img.camera.intrinsics;
    img.rgb
        .par_chunks_mut(3 * k.width)
        .zip(img.depth.par_chunks_mut(k.width))
        .zip(img.segmentation.par_chunks_mut(k.width))
        .enumerate()
        .for_each(|(v, ((rgb, depth), seg))| {
            let dy = ((v as f64 - k.cy) / k.fy) as f32;
            let tile_row = (v / TILE) * view.tiles_x;
            for (u, &dx) in view.dx[..k.width].iter().enumerate() {
                let (uu, vv) = (u as u16, v as u16);
                // (time of impact, slot, local normal); the time of impact is the
                // z-depth since the optical-frame direction has z = 1.
                let mut best: Option<(f32, u32, Vector)> = None;
                for c in view.tile(tile_row + u / TILE) {
                    let max_toi = best.map_or(f32::MAX, |b| b.0);
                    if c.min_depth >= max_toi {
                        break;
                    }
                    if uu < c.rect[0] || uu > c.rect[1] || vv < c.rect[2] || vv > c.rect[3] {
                        continue;
                    }
                    let l = &view.local[c.slot as usize];
                    let ray = Ray::new(l.origin, l.axes[0] * dx + l.axes[1] * dy + l.axes[2]);
                    let hit = primitives[l.primitive as usize].cast_local(&ray, max_toi);
                    if let Some((t, normal)) = hit {
                        best = Some((t, c.slot, normal));
                    }
                }
                if let Some((t, slot, normal)) = best {
                    let p = &primitives[view.local[slot as usize].primitive as usize];
                    rgb[3 * u..3 * u + 3].copy_from_slice(&shade(p, &view, light, dx, dy, normal));
                    depth[u] = t;
                    seg[u] = p.appearance.segment;
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::HOME_Q;
    use rand::{Rng, SeedableRng};
    use rapier3d::parry::query::RayCast;
    use rapier3d::parry::shape::{Cuboid, Cylinder};

    /// A ray from within 0.3 m of the origin toward a point within 0.12 m of it
    /// (most hit a shape of ~0.1 m there), with a direction of random length.
    fn random_ray(rng: &mut impl Rng) -> Ray {
        let mut v = |s: f32| {
            Vector::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let (origin, target) = (v(0.3), v(0.12));
        let scale = 0.5 + v(1.0).x.abs() * 2.0;
        Ray::new(origin, (target - origin) * scale)
    }

    /// The closed-form casts: the cuboid's agrees with parry's, the cylinder's with
    /// the geometry.
    #[test]
    fn closed_form_casts_are_exact() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let cuboid = Cuboid::new(Vector::new(0.05, 0.1, 0.02));
        let cylinder = Cylinder::new(0.04, 0.09);
        let (mut hits, mut cylinder_hits) = (0, 0);
        for _ in 0..20_000 {
            let ray = random_ray(&mut rng);
            let ours = cast_cuboid(cuboid.half_extents, &ray);
            let theirs = cuboid.cast_local_ray_and_get_normal(&ray, f32::MAX, false);
            assert_eq!(ours.is_some(), theirs.is_some(), "{ray:?}");
            if let (Some((t, n)), Some(h)) = (ours, theirs) {
                assert!(
                    (t - h.time_of_impact).abs() < 1e-5 && (n - h.normal).length() < 1e-5,
                    "{ray:?}"
                );
                hits += 1;
            }
            let ours = cast_cylinder(cylinder.half_height, cylinder.radius, &ray);
            let radial = |p: Vector| (p.x * p.x + p.z * p.z).sqrt();
            let o = ray.origin;
            if radial(o) < cylinder.radius && o.y.abs() < cylinder.half_height {
                // From inside: the exit point, on the boundary.
                let (t, _) = ours.expect("a ray from inside leaves");
                let p = ray.point_at(t);
                let on_side = (radial(p) - cylinder.radius).abs() < 1e-5
                    && p.y.abs() <= cylinder.half_height + 1e-5;
                let on_cap = (p.y.abs() - cylinder.half_height).abs() < 1e-5
                    && radial(p) <= cylinder.radius + 1e-5;
                assert!(t > 0.0 && (on_side || on_cap), "{ray:?}");
                continue;
            }
            // Parry's GJK cast is centimetres off at grazing angles: check against the
            // geometry. No sample of the ray before the hit (or at all, on a miss)
            // lies inside; the hit is on the surface, with that surface's normal.
            let inside = |p: Vector| {
                radial(p) < cylinder.radius - 1e-5 && p.y.abs() < cylinder.half_height - 1e-5
            };
            let end = ours.map_or(3.0, |h| h.0);
            assert!(
                (0..1000).all(|i| !inside(ray.point_at(end * i as f32 / 1000.0))),
                "{ray:?}"
            );
            if let Some((t, n)) = ours {
                let p = ray.point_at(t);
                let eps = 1e-5;
                let on_cap = (p.y.abs() - cylinder.half_height).abs() < eps
                    && radial(p) < cylinder.radius + eps;
                let on_side = (radial(p) - cylinder.radius).abs() < eps
                    && p.y.abs() < cylinder.half_height + eps;
                let cap_normal = Vector::new(0.0, p.y.signum(), 0.0);
                let side_normal = Vector::new(p.x, 0.0, p.z) / radial(p);
                let ok = |e: Vector| (n - e).length() < 1e-4;
                assert!(
                    (on_cap && ok(cap_normal)) || (on_side && ok(side_normal)),
                    "{ray:?}: {n:?}"
                );
                cylinder_hits += 1;
            }
        }
        assert!(cylinder_hits > 5000, "{cylinder_hits}");
        assert!(hits > 5000, "{hits}");
    }

    /// The convex cast against the geometry itself (the jar's 16-sided prism, turned): a
    /// ray from outside never passes through the inside before its hit, and hits a face with
    /// that face's normal; a ray from inside leaves through the boundary. Where parry's GJK
    /// cast finds the hit too, most (80 %) agree with it to 0.1 mm.
    #[test]
    fn convex_casts_are_exact() {
        let corners: Vec<Vector> = (0..16)
            .flat_map(|i| {
                let a = std::f32::consts::TAU * (i as f32 + 0.5) / 16.0;
                let r = 0.036 / (std::f32::consts::PI / 16.0).cos();
                [-0.04f32, 0.03].map(|z| Vector::new(r * a.cos(), r * a.sin(), z))
            })
            .collect();
        let prism = ConvexPolyhedron::from_convex_hull(&corners).unwrap();
        let planes = convex_planes(&prism);
        let slack = |p: Vector| {
            planes
                .iter()
                .map(|&(n, o)| n.dot(p) - o)
                .fold(f32::MIN, f32::max)
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut hits, mut agreed, mut from_inside) = (0, 0, 0);
        for _ in 0..20_000 {
            let ray = random_ray(&mut rng);
            let ours = cast_convex(&planes, &ray);
            if slack(ray.origin) < 0.0 {
                let (t, _) = ours.expect("a ray from inside leaves");
                assert!(t >= 0.0 && slack(ray.point_at(t)).abs() < 1e-5, "{ray:?}");
                from_inside += 1;
                continue;
            }
            let end = ours.map_or(3.0, |h| h.0);
            assert!(
                (0..1000).all(|i| slack(ray.point_at(end * i as f32 / 1000.0)) > -1e-5),
                "{ray:?} passes through the inside"
            );
            let Some((t, n)) = ours else { continue };
            let p = ray.point_at(t);
            assert!(
                slack(p).abs() < 1e-5,
                "{ray:?}: {p:?} is not on the surface"
            );
            let face = planes
                .iter()
                .any(|&(m, o)| (m.dot(p) - o).abs() < 1e-5 && (m - n).length() < 1e-6);
            assert!(face && n.dot(ray.dir) <= 0.0, "{ray:?}: {n:?}");
            hits += 1;
            // GJK stops within its tolerance, millimetres off near edges (the geometric
            // checks above are the exact ones): 80 % of its hits agree to 0.1 mm.
            if let Some(h) = prism.cast_local_ray_and_get_normal(&ray, f32::MAX, false) {
                agreed += (((h.time_of_impact - t) * ray.dir.length()).abs() < 1e-4) as usize;
            }
        }
        assert!(
            hits > 2000 && agreed > hits * 3 / 4,
            "{hits} hits, {agreed} agreed"
        );
        assert!(from_inside > 10, "{from_inside}");
    }

    /// Tiles and early exits never hide a collider: the same images as casting
    /// every world-frame ray against every collider.
    #[test]
    fn culling_matches_brute_force() {
        let mut q = HOME_Q;
        q[1] += 0.3;
        q[3] += 0.5;
        let mut scene = Scene::new(&HOME_Q, &q).unwrap();
        scene.add_box(
            "box",
            [0.03, 0.05, 0.04],
            &Isometry3::translation(0.4, -0.1, 0.04),
            500.0,
            [0.9, 0.2, 0.1],
            true,
        );
        let cfg = CameraConfig {
            width: 64,
            height: 48,
            ..CameraConfig::default()
        };
        let cameras = scene_cameras(&scene, &cfg).unwrap();
        let light = Vector::from_array(LIGHT_DIRECTION).normalize();
        let primitives = visible_primitives(&scene, light);
        for img in render(&scene, &cameras).unwrap() {
            let k = img.camera.intrinsics;
            let pose = to_pose(&img.camera.world_from_camera);
            let mut mismatches = 0;
            for i in 0..k.width * k.height {
                let (u, v) = ((i % k.width) as f64, (i / k.width) as f64);
                let d = Vector::new(((u - k.cx) / k.fx) as f32, ((v - k.cy) / k.fy) as f32, 1.0);
                let ray = Ray::new(pose.translation, pose.rotation * d);
                let nearest = primitives
                    .iter()
                    .filter_map(|p| {
                        p.cast_local(&ray.inverse_transform_by(&p.pose), f32::MAX)
                            .map(|h| (h.0, p.appearance.segment))
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let (t, s) = nearest.unwrap_or((0.0, 0));
                // f32 rays: the two casts round differently, ~1e-5 of the depth
                // (the front camera looks from ~1.8 m).
                if s != img.segmentation[i] || (t - img.depth[i]).abs() > 2e-5 * t.max(1.0) {
                    mismatches += 1;
                }
            }
            assert_eq!(
                mismatches, 0,
                "{}: {mismatches} pixels differ",
                img.camera.name
            );
        }
    }
}
