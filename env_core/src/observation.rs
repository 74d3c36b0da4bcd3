//! The policy's observation, assembled in Rust: render the three cameras,
//! back-project them to world points, attach per-pixel features (RGB and the
//! attention maps computed in Python), and voxelise into VoxAct-B's grid.
//!
//! The voxel bounds follow VoxAct-B: a cube centred on the task object, found
//! from that object's points in the front camera's segmentation, computed once
//! per episode (at the first observation after reset), with the task's
//! half-width (0.3 m for open_jar, 0.4 m otherwise). The centre is the midpoint
//! of those points' bounding box, not VoxAct-B's mean: the front camera faces
//! the cabinet's back, so the mean of what it sees sat ~12 cm behind the
//! cabinet's middle and a quarter of the drawer tasks' keyframes (the pulled
//! drawer, the handle approach) fell outside the 0.4 m crop; the box midpoint
//! does not depend on which faces are in view and keeps them all inside.
//! With `crop = false` the fixed workspace cube below is used instead.

use nalgebra::{Isometry3, Point3};
use rayon::prelude::*;

use crate::camera::{self, CameraConfig, CameraImage, PointCloud};
use crate::error::{Result, SimError};
use crate::scene::{FrameObserver, Scene};
use crate::voxel::{VoxelGridSpec, VoxelStats, Voxelizer};

/// The proprioceptive vector `low_dim` of the observation, entry by entry: per arm (left
/// first) the gripper's open state (0 / 1) and both finger positions (metres, 0 closed),
/// then PerAct's time feature `(1 - step / (MAX_EPISODE_STEPS - 1)) * 2 - 1`.
pub const LOW_DIM_FIELDS: [&str; 7] = [
    "left_gripper_open",
    "left_finger_0",
    "left_finger_1",
    "right_gripper_open",
    "right_finger_0",
    "right_finger_1",
    "time",
];

/// The fixed voxel bounds without cropping: a 1 m cube over the table and
/// both arms' shared workspace.
pub const WORKSPACE_CENTRE: [f32; 3] = [0.4, 0.0, 0.4];
pub const WORKSPACE_HALF_WIDTH: f32 = 0.5;

/// The cameras at chosen recorded frames (by ordinal), for demonstrations: the images of the
/// frames a policy will learn from. A render error is kept and returned by [`take`](Self::take),
/// never dropped.
pub struct FrameCapture {
    ordinals: Vec<usize>,
    cameras: CameraConfig,
    captures: Vec<(usize, Vec<CameraImage>)>,
    error: Option<SimError>,
}

impl FrameCapture {
    pub fn new(mut ordinals: Vec<usize>, cameras: CameraConfig) -> Self {
        ordinals.sort_unstable();
        ordinals.dedup();
        Self {
            ordinals,
            cameras,
            captures: Vec::new(),
            error: None,
        }
    }

    /// The images captured since the last call, or the first render error.
    pub fn take(&mut self) -> Result<Vec<(usize, Vec<CameraImage>)>> {
        if let Some(e) = self.error.take() {
            self.captures.clear();
            return Err(e);
        }
        Ok(std::mem::take(&mut self.captures))
    }
}

impl FrameObserver for FrameCapture {
    fn on_frame(&mut self, scene: &Scene, ordinal: usize) {
        if self.error.is_some() || self.ordinals.binary_search(&ordinal).is_err() {
            return;
        }
        match camera::scene_cameras(scene, &self.cameras).and_then(|c| camera::render(scene, &c)) {
            Ok(images) => self.captures.push((ordinal, images)),
            Err(e) => self.error = Some(e),
        }
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}

/// Renders and voxelises; keeps the last render and the episode's crop.
pub struct Observer {
    pub cameras: CameraConfig,
    images: Vec<CameraImage>,
    clouds: Vec<PointCloud>,
    /// The buffers of the images and clouds an `invalidate` retired, for the next render.
    spare_images: Vec<CameraImage>,
    spare_clouds: Vec<PointCloud>,
    crop_centre: Option<[f32; 3]>,
    voxelizer: CloudVoxelizer,
}

impl Default for Observer {
    fn default() -> Self {
        Self::new(CameraConfig::default())
    }
}

impl Observer {
    pub fn new(cameras: CameraConfig) -> Self {
        Self {
            cameras,
            images: Vec::new(),
            clouds: Vec::new(),
            spare_images: Vec::new(),
            spare_clouds: Vec::new(),
            crop_centre: None,
            voxelizer: CloudVoxelizer::default(),
        }
    }

    /// Forgets the last render (call whenever the scene moves): a stale image can never
    /// reach the voxeliser. The episode's crop stays.
    pub fn invalidate(&mut self) {
        self.retire_render();
    }

    /// Forgets the episode's crop (call at reset).
    pub fn reset(&mut self) {
        self.crop_centre = None;
        self.retire_render();
    }

    /// Renders the three cameras at the scene's current state and caches the
    /// images and their world-frame point clouds.
    pub fn render(&mut self, scene: &Scene) -> Result<&[CameraImage]> {
        let cams = camera::scene_cameras(scene, &self.cameras)?;
        // Into the last render's buffers (kept by `invalidate` as spares).
        let mut images = if self.images.is_empty() {
            std::mem::take(&mut self.spare_images)
        } else {
            std::mem::take(&mut self.images)
        };
        camera::render_into(scene, &cams, &mut images)?;
        self.images = images;
        // One cloud per camera, in parallel, into the last render's buffers.
        let mut clouds = if self.clouds.is_empty() {
            std::mem::take(&mut self.spare_clouds)
        } else {
            std::mem::take(&mut self.clouds)
        };
        clouds.resize_with(self.images.len(), PointCloud::default);
        self.images
            .par_iter()
            .zip(clouds.par_iter_mut())
            .for_each(|(image, cloud)| image.point_cloud_into(cloud));
        self.clouds = clouds;
        Ok(&self.images)
    }

    /// Empties `images` and `clouds` (nothing stale can be read or voxelised) but keeps
    /// their buffers for the next render.
    fn retire_render(&mut self) {
        if !self.images.is_empty() {
            self.spare_images = std::mem::take(&mut self.images);
        }
        if !self.clouds.is_empty() {
            self.spare_clouds = std::mem::take(&mut self.clouds);
        }
    }

    pub fn images(&self) -> &[CameraImage] {
        &self.images
    }

    pub fn clouds(&self) -> &[PointCloud] {
        &self.clouds
    }

    /// Midpoint of the bounding box of the front camera's points of segment
    /// `segment`, if it sees any (see the module doc for why not the mean).
    fn front_centre_of(&self, segment: u16) -> Option<[f32; 3]> {
        let front = self.clouds.first()?;
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let mut any = false;
        for (p, &s) in front.points.iter().zip(&front.segment) {
            if s == segment {
                for i in 0..3 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
                any = true;
            }
        }
        any.then(|| std::array::from_fn(|i| 0.5 * (lo[i] + hi[i])))
    }

    /// The voxel grid of this episode: VoxAct-B's crop around the segment
    /// `task_segment` (fixed at its first call after a reset), or the
    /// workspace cube. A task object the front camera cannot see falls back
    /// to the workspace centre with the task's half-width.
    pub fn grid_spec(
        &mut self,
        task_segment: Option<u16>,
        half_width: f32,
        crop: bool,
        size: usize,
    ) -> Result<VoxelGridSpec> {
        let spec = if crop {
            if self.crop_centre.is_none() {
                if self.clouds.is_empty() {
                    return Err(SimError::InvalidArgument(
                        "render the cameras before asking for the crop".into(),
                    ));
                }
                self.crop_centre = Some(
                    task_segment
                        .and_then(|s| self.front_centre_of(s))
                        .unwrap_or(WORKSPACE_CENTRE),
                );
            }
            VoxelGridSpec::cube(self.crop_centre.expect("set above"), half_width, size)
        } else {
            VoxelGridSpec::cube(WORKSPACE_CENTRE, WORKSPACE_HALF_WIDTH, size)
        };
        spec.map_err(|e| SimError::InvalidArgument(e.to_string()))
    }

    /// Sets the episode's crop centre (a restored snapshot's), or forgets it.
    pub fn set_crop_centre(&mut self, centre: Option<[f32; 3]>) {
        self.crop_centre = centre;
    }

    /// This episode's crop centre, once the first observation after reset fixed it.
    pub fn crop_centre(&self) -> Option<[f32; 3]> {
        self.crop_centre
    }

    /// Voxelises the last render into `out` (channel-first, `10 + k` channels).
    /// `attention` holds `k` maps per camera, `(cameras, k, height, width)`
    /// row-major, values for every pixel; empty when `k == 0`.
    pub fn voxelize_into(
        &mut self,
        spec: &VoxelGridSpec,
        attention: &[f32],
        k: usize,
        out: &mut [f32],
    ) -> Result<VoxelStats> {
        let pixels = self.cameras.width * self.cameras.height;
        self.voxelizer
            .voxelize(&self.clouds, pixels, attention, k, spec, None, out)
    }
}

/// Point clouds of several cameras + per-pixel attention maps -> one voxel grid:
/// the attention lookup (each point takes the map values of the pixel it came
/// from) and the voxeliser, with their scratch kept between calls. The env's
/// [`Observer`] and the dataset's observation builder (`bimanual._native.ObservationBuilder`)
/// both go through this, so training sees what the env shows a policy.
#[derive(Debug, Default)]
pub struct CloudVoxelizer {
    voxelizer: Option<Voxelizer>,
    points: Vec<[f32; 3]>,
    rgb: Vec<[f32; 3]>,
    attention: Vec<f32>,
}

impl CloudVoxelizer {
    /// `attention` is `(clouds, k, pixels)` row-major (`pixels` per camera image),
    /// empty when `k == 0`. `transform`, if given, moves every point (in f64) before
    /// voxelising: the SE(3) augmentation of PerAct, which perturbs the scene inside
    /// fixed bounds. Output: `(10 + k) * size^3` floats, every one written.
    #[allow(clippy::too_many_arguments)]
    pub fn voxelize(
        &mut self,
        clouds: &[PointCloud],
        pixels: usize,
        attention: &[f32],
        k: usize,
        spec: &VoxelGridSpec,
        transform: Option<&Isometry3<f64>>,
        out: &mut [f32],
    ) -> Result<VoxelStats> {
        let per_camera = k * pixels;
        if attention.len() != clouds.len() * per_camera {
            return Err(SimError::InvalidArgument(format!(
                "attention must have shape ({}, {k}, pixels = {pixels}) = {} values, got {}",
                clouds.len(),
                clouds.len() * per_camera,
                attention.len()
            )));
        }
        if let Some(i) = attention.iter().position(|v| !v.is_finite()) {
            return Err(SimError::InvalidArgument(format!(
                "attention value {i} is {}: values must be finite",
                attention[i]
            )));
        }
        self.points.clear();
        self.rgb.clear();
        self.attention.clear();
        for (c, cloud) in clouds.iter().enumerate() {
            if let Some(&px) = cloud.pixel.iter().find(|&&px| px as usize >= pixels) {
                return Err(SimError::InvalidArgument(format!(
                    "camera {c}: pixel index {px} outside an image of {pixels} pixels"
                )));
            }
            match transform {
                None => self.points.extend_from_slice(&cloud.points),
                Some(t) => self.points.extend(cloud.points.iter().map(|p| {
                    let q = t * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    [q.x as f32, q.y as f32, q.z as f32]
                })),
            }
            self.rgb.extend_from_slice(&cloud.rgb);
            if k > 0 {
                let maps = &attention[c * per_camera..(c + 1) * per_camera];
                for &px in &cloud.pixel {
                    for head in 0..k {
                        self.attention.push(maps[head * pixels + px as usize]);
                    }
                }
            }
        }
        let reuse = self
            .voxelizer
            .as_ref()
            .is_some_and(|v| v.spec() == spec && v.k() == k);
        if !reuse {
            self.voxelizer = Some(
                Voxelizer::new(*spec, k).map_err(|e| SimError::InvalidArgument(e.to_string()))?,
            );
        }
        let vox = self.voxelizer.as_mut().expect("set above");
        vox.voxelize_to_slice(&self.points, &self.rgb, &self.attention, out)
            .map_err(|e| SimError::InvalidArgument(e.to_string()))
    }
}
