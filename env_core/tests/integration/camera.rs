//! Camera renderer: exact depth, back-projection, segmentation ids, shading,
//! wrist mounts, argument checking, RLBench's intrinsics and the front
//! camera's view of every task's working region.

use env_core::arm::Side;
use env_core::camera::{
    hand_from_wrist_camera, render, scene_cameras, set_pixel_major_reference, Camera, CameraConfig,
    CameraImage, Intrinsics, AMBIENT, CAMERA_NAMES, DIFFUSE, LIGHT_DIRECTION,
};
use env_core::robot::HOME_Q;
use env_core::scene::{
    Scene, SEGMENT_FIRST_OBJECT, SEGMENT_LEFT_ARM, SEGMENT_RIGHT_ARM, SEGMENT_TABLE,
};
use env_core::sim::Sim;
use env_core::tasks::TaskKind;
use env_core::SimError;
use nalgebra::{Isometry3, Point3};

const BOX_COLOR: [f32; 3] = [0.8, 0.5, 0.2];

/// Home pose with one box of half side 0.05 m centred at (0.4, 0, 0.1): its top
/// face is at z = 0.15, away from both arms.
fn scene_with_box() -> (Scene, u16) {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let i = scene.add_box(
        "box",
        [0.05; 3],
        &Isometry3::translation(0.4, 0.0, 0.1),
        500.0,
        BOX_COLOR,
        true,
    );
    (scene, SEGMENT_FIRST_OBJECT + i as u16)
}

fn camera(eye: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Camera {
    Camera::look_at(
        "test",
        Intrinsics::from_fov(64, 48, 70.0).unwrap(),
        eye,
        target,
        up,
    )
    .unwrap()
}

fn render_one(scene: &Scene, camera: Camera) -> CameraImage {
    render(scene, &[camera]).unwrap().remove(0)
}

#[test]
fn depth_is_z_depth_and_exact() {
    let (scene, id) = scene_with_box();
    // Straight down from 0.5 m above the table: the box top is 0.35 m away, the
    // table 0.5 m, for every pixel (z-depth, not range).
    let img = render_one(
        &scene,
        camera([0.4, 0.0, 0.5], [0.4, 0.0, 0.0], [1.0, 0.0, 0.0]),
    );
    let (mut on_box, mut on_table) = (0, 0);
    for (&d, &s) in img.depth.iter().zip(&img.segmentation) {
        if s == id {
            assert!((d - 0.35).abs() < 1e-3, "box depth {d}");
            on_box += 1;
        } else {
            assert_eq!(s, SEGMENT_TABLE);
            assert!((d - 0.5).abs() < 1e-3, "table depth {d}");
            on_table += 1;
        }
    }
    assert!(
        on_box > 100 && on_table > 100,
        "{on_box} box / {on_table} table pixels"
    );
    // Looking away from everything: all background.
    let sky = render_one(
        &scene,
        camera([0.4, 0.0, 0.5], [0.4, 0.0, 2.0], [1.0, 0.0, 0.0]),
    );
    assert!(sky.depth.iter().all(|&d| d == 0.0) && sky.segmentation.iter().all(|&s| s == 0));
    assert!(sky.rgb.iter().all(|&c| c == 0));
}

#[test]
fn point_cloud_lies_on_the_surfaces() {
    let (scene, id) = scene_with_box();
    let cameras = scene_cameras(&scene, &CameraConfig::default()).unwrap();
    let images = render(&scene, &cameras).unwrap();
    for img in &images {
        let cloud = img.point_cloud();
        let hits = img.depth.iter().filter(|&&d| d > 0.0).count();
        assert_eq!(cloud.points.len(), hits);
        assert_eq!(
            (cloud.rgb.len(), cloud.segment.len(), cloud.pixel.len()),
            (hits, hits, hits)
        );
        let k = img.camera.intrinsics;
        let camera_from_world = img.camera.world_from_camera.inverse();
        let kk = k.k();
        for i in 0..hits {
            let [x, y, z] = cloud.points[i];
            let px = cloud.pixel[i] as usize;
            assert_eq!(cloud.segment[i], img.segmentation[px]);
            assert_eq!(cloud.rgb[i][1], img.rgb[3 * px + 1] as f32 / 255.0);
            if cloud.segment[i] == SEGMENT_TABLE && x < 1.04 && x > -0.24 && y.abs() < 0.79 {
                assert!(
                    z.abs() < 1e-4,
                    "{}: table point at z = {z}",
                    img.camera.name
                );
            }
            if cloud.segment[i] == id {
                let d = [x - 0.4, y, z - 0.1];
                assert!(d.iter().all(|c| c.abs() < 0.05 + 1e-4), "box point {d:?}");
            }
            // K projects the point back onto its pixel.
            let p = camera_from_world * Point3::new(x as f64, y as f64, z as f64);
            let u = kk[0][0] * p.x / p.z + kk[0][2];
            let v = kk[1][1] * p.y / p.z + kk[1][2];
            assert!(
                (u - (px % k.width) as f64).abs() < 1e-2
                    && (v - (px / k.width) as f64).abs() < 1e-2
            );
        }
    }
    // The front camera sees the table top and the box top.
    let front = images[0].point_cloud();
    assert!(
        front
            .segment
            .iter()
            .filter(|&&s| s == SEGMENT_TABLE)
            .count()
            > 1000
    );
    assert!(front
        .points
        .iter()
        .zip(&front.segment)
        .any(|(p, &s)| s == id && (p[2] - 0.15).abs() < 1e-4));
}

#[test]
fn segmentation_ids_match_segment_names() {
    let (scene, id) = scene_with_box();
    let names = scene.segment_names();
    assert_eq!(names[id as usize], "box");
    let cameras = scene_cameras(&scene, &CameraConfig::default()).unwrap();
    assert_eq!(
        cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        CAMERA_NAMES
    );
    let images = render(&scene, &cameras).unwrap();
    let count = |img: &CameraImage, s: u16| img.segmentation.iter().filter(|&&x| x == s).count();
    for img in &images {
        assert!(img.segmentation.iter().all(|&s| (s as usize) < names.len()));
    }
    let front = &images[0];
    for s in [0, SEGMENT_TABLE, SEGMENT_LEFT_ARM, SEGMENT_RIGHT_ARM, id] {
        assert!(
            count(front, s) > 20,
            "front camera: {} pixels of {}",
            count(front, s),
            names[s as usize]
        );
    }
    // The robots' left (+y) is on the right of the front image: it faces them.
    let mean_column = |s: u16| {
        let w = front.camera.intrinsics.width;
        let cols: Vec<usize> = (0..front.segmentation.len())
            .filter(|&i| front.segmentation[i] == s)
            .map(|i| i % w)
            .collect();
        cols.iter().sum::<usize>() as f64 / cols.len() as f64
    };
    assert!(mean_column(SEGMENT_LEFT_ARM) > mean_column(SEGMENT_RIGHT_ARM));
    // Each wrist camera sees its own fingers at the bottom of the image, and the table.
    for (img, own) in [
        (&images[1], SEGMENT_LEFT_ARM),
        (&images[2], SEGMENT_RIGHT_ARM),
    ] {
        let w = img.camera.intrinsics.width;
        let bottom = &img.segmentation[img.segmentation.len() - 8 * w..];
        assert!(
            bottom.iter().filter(|&&s| s == own).count() > 50,
            "{}",
            img.camera.name
        );
        assert!(
            count(img, SEGMENT_TABLE) > img.segmentation.len() / 2,
            "{}",
            img.camera.name
        );
    }
}

#[test]
fn shading_is_lambertian() {
    let (scene, id) = scene_with_box();
    let light = LIGHT_DIRECTION;
    let expected = |shade: f32| BOX_COLOR.map(|c| (c * shade * 255.0).round() as u8);
    let box_pixels = |img: &CameraImage| -> Vec<[u8; 3]> {
        (0..img.segmentation.len())
            .filter(|&i| img.segmentation[i] == id)
            .map(|i| [img.rgb[3 * i], img.rgb[3 * i + 1], img.rgb[3 * i + 2]])
            .collect()
    };
    let close = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(&x, y)| x.abs_diff(y) <= 1);
    // Top face, normal +z: lit by the light's z component.
    let top = render_one(
        &scene,
        camera([0.4, 0.0, 0.5], [0.4, 0.0, 0.0], [1.0, 0.0, 0.0]),
    );
    let lit = expected(AMBIENT + DIFFUSE * light[2]);
    let px = box_pixels(&top);
    assert!(
        !px.is_empty() && px.iter().all(|&p| close(p, lit)),
        "{:?} vs {lit:?}",
        px[0]
    );
    // Face toward the robots, normal -x, turned away from the light: ambient only.
    let back = render_one(
        &scene,
        camera([0.1, 0.0, 0.1], [0.4, 0.0, 0.1], [0.0, 0.0, 1.0]),
    );
    let unlit = expected(AMBIENT);
    let px = box_pixels(&back);
    assert!(
        !px.is_empty() && px.iter().all(|&p| close(p, unlit)),
        "{:?} vs {unlit:?}",
        px[0]
    );
    // Face toward the front camera, normal +x: cos = light x.
    let front = render_one(
        &scene,
        camera([0.8, 0.0, 0.1], [0.4, 0.0, 0.1], [0.0, 0.0, 1.0]),
    );
    let side = expected(AMBIENT + DIFFUSE * light[0]);
    let px = box_pixels(&front);
    assert!(
        !px.is_empty() && px.iter().all(|&p| close(p, side)),
        "{:?} vs {side:?}",
        px[0]
    );
}

#[test]
fn wrist_cameras_follow_the_hands() {
    let (mut scene, _) = scene_with_box();
    let cfg = CameraConfig::default();
    let before = scene_cameras(&scene, &cfg).unwrap();
    let mut q = HOME_Q;
    q[0] += 0.5;
    q[3] += 0.4;
    scene.arms[Side::Left.index()].teleport(&mut scene.world, &q, 0.02);
    let after = scene_cameras(&scene, &cfg).unwrap();
    assert_eq!(before[0], after[0], "the front camera is fixed");
    assert_eq!(before[2], after[2], "the right arm did not move");
    let expected = scene.arm(Side::Left).hand_pose(&scene.world) * hand_from_wrist_camera();
    let moved = &after[1].world_from_camera;
    assert!((moved.translation.vector - expected.translation.vector).norm() < 1e-9);
    assert!(moved.rotation.angle_to(&expected.rotation) < 1e-9);
    assert!(
        (moved.translation.vector - before[1].world_from_camera.translation.vector).norm() > 0.05
    );
    // The rendering follows too: the fingers are still at the bottom of the image.
    let img = render_one(&scene, after[1].clone());
    let w = img.camera.intrinsics.width;
    let bottom = &img.segmentation[img.segmentation.len() - 8 * w..];
    assert!(bottom.iter().filter(|&&s| s == SEGMENT_LEFT_ARM).count() > 50);
}

#[test]
fn rendering_is_deterministic() {
    let (scene, _) = scene_with_box();
    let cameras = scene_cameras(&scene, &CameraConfig::default()).unwrap();
    assert_eq!(
        render(&scene, &cameras).unwrap(),
        render(&scene, &cameras).unwrap()
    );
}

fn invalid<T>(r: Result<T, SimError>) -> bool {
    matches!(r, Err(SimError::InvalidArgument(_)))
}

#[test]
fn bad_configurations_are_errors() {
    let scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let base = CameraConfig::default();
    for cfg in [
        CameraConfig { width: 0, ..base },
        CameraConfig { height: 0, ..base },
        CameraConfig {
            width: 1 << 20,
            ..base
        },
        CameraConfig {
            front_fov_deg: 0.0,
            ..base
        },
        CameraConfig {
            wrist_fov_deg: 180.0,
            ..base
        },
        CameraConfig {
            front_fov_deg: f64::NAN,
            ..base
        },
        CameraConfig {
            wrist_fov_deg: -30.0,
            ..base
        },
    ] {
        assert!(invalid(scene_cameras(&scene, &cfg)), "{cfg:?}");
    }
    let good = Intrinsics::from_fov(32, 32, 60.0).unwrap();
    assert_eq!(
        good.k(),
        [[good.fx, 0.0, 15.5], [0.0, good.fy, 15.5], [0.0, 0.0, 1.0]]
    );
    for k in [
        Intrinsics { fx: 0.0, ..good },
        Intrinsics {
            fy: f64::INFINITY,
            ..good
        },
        Intrinsics {
            cx: f64::NAN,
            ..good
        },
        Intrinsics { width: 0, ..good },
    ] {
        let cam = Camera {
            name: "bad".into(),
            intrinsics: k,
            world_from_camera: Isometry3::identity(),
        };
        assert!(invalid(render(&scene, &[cam])), "{k:?}");
    }
    let mut nan_pose = Camera {
        name: "bad".into(),
        intrinsics: good,
        world_from_camera: Isometry3::identity(),
    };
    nan_pose.world_from_camera.translation.x = f64::NAN;
    assert!(invalid(render(&scene, &[nan_pose])));
    assert!(invalid(Camera::look_at(
        "bad",
        good,
        [0.0; 3],
        [0.0; 3],
        [0.0, 0.0, 1.0]
    )));
    assert!(invalid(Camera::look_at(
        "bad",
        good,
        [0.0; 3],
        [0.0, 0.0, -1.0],
        [0.0, 0.0, 1.0]
    )));
    assert!(render(&scene, &[]).unwrap().is_empty());
}

#[test]
fn the_cameras_have_rlbench_intrinsics() {
    let scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cams = scene_cameras(&scene, &CameraConfig::default()).unwrap();
    assert_eq!(
        (cams[0].intrinsics.width, cams[0].intrinsics.height),
        (128, 128)
    );
    // RLBench: front 40 deg (fx = fy = 175.8 px), wrists 60 deg (110.9 px).
    assert!(
        (cams[0].intrinsics.fx - 175.85).abs() < 0.05,
        "{}",
        cams[0].intrinsics.fx
    );
    for c in &cams[1..] {
        assert!(
            (c.intrinsics.fx - 110.85).abs() < 0.05,
            "{}",
            c.intrinsics.fx
        );
    }
}

/// Points that bound every task's working region: the jar's spawn region
/// up to its lid lifted off; each cabinet at the corners of its placement
/// range, turned either way, at the largest scale, from its feet to its top
/// and with its top drawer pulled out; the hand-over cube at its highest.
fn working_region() -> Vec<nalgebra::Point3<f64>> {
    use env_core::tasks::{
        hand_over_item as hand, open_drawer as drawer, open_jar as jar, put_item_in_drawer as put,
    };
    use nalgebra::Vector3;
    let mut points = Vec::new();
    let lid_lifted = (jar::LID_BOTTOM + jar::LID_HEIGHT) * 1.01 + 0.12;
    for x in jar::JAR_X {
        for y in jar::JAR_Y {
            for z in [0.0, lid_lifted] {
                points.push(Point3::new(x, y, z));
            }
        }
    }
    for x in hand::CUBE_X {
        for y in hand::CUBE_Y {
            for dz in [-1.0, 1.0] {
                points.push(Point3::new(x, y, hand::CUBE_HALF * (1.0 + dz) + hand::LIFT));
            }
        }
    }
    let s = 1.01;
    let (w, d, h) = (
        drawer::CABINET_WIDTH * s,
        drawer::CABINET_DEPTH * s,
        drawer::CABINET_HEIGHT * s,
    );
    for (xs, ys) in [
        (drawer::CABINET_X, drawer::CABINET_Y),
        (put::CABINET_X, put::CABINET_Y),
    ] {
        for (cx, cy) in xs.iter().flat_map(|&x| ys.map(|y| (x, y))) {
            for yaw in [-drawer::MAX_YAW, drawer::MAX_YAW] {
                let frame = Isometry3::new(
                    Vector3::new(cx, cy, 0.0),
                    Vector3::z() * (std::f64::consts::PI + yaw),
                );
                for x in [-d / 2.0, d / 2.0 + put::PULL * s] {
                    for y in [-w / 2.0, w / 2.0] {
                        for z in [0.0, h] {
                            points.push(frame * Point3::new(x, y, z));
                        }
                    }
                }
            }
        }
    }
    points
}

#[test]
fn every_tasks_working_region_stays_in_the_front_view() {
    let scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let front = scene_cameras(&scene, &CameraConfig::default())
        .unwrap()
        .remove(0);
    let k = front.intrinsics;
    let camera_from_world = front.world_from_camera.inverse();
    for p in working_region() {
        let c = camera_from_world * p;
        let (u, v) = (k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy);
        assert!(
            c.z > 0.0
                && (0.0..=(k.width - 1) as f64).contains(&u)
                && (0.0..=(k.height - 1) as f64).contains(&v),
            "{p:?} projects to ({u:.1}, {v:.1})"
        );
    }
}

/// The env renders and back-projects into the buffers of its last render: what comes out
/// must not depend on what was in them. A render of one scene into the buffers of another
/// (one camera more, every pixel hit) equals a fresh render, image for image and point for
/// point.
#[test]
fn rendering_into_reused_buffers_equals_a_fresh_render() {
    let (scene, _) = scene_with_box();
    let empty = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cfg = CameraConfig::default();
    let cams = scene_cameras(&scene, &cfg).unwrap();
    let mut images = Vec::new();
    // Previous contents: one camera more, each at the scene's image size looking straight
    // down at the table, so every pixel was hit (the scene's cameras see background too).
    let down = Camera::look_at(
        "down",
        cams[0].intrinsics,
        [0.4, 0.0, 0.5],
        [0.4, 0.0, 0.0],
        [1.0, 0.0, 0.0],
    )
    .unwrap();
    let previous = vec![down; cams.len() + 1];
    env_core::camera::render_into(&scene, &previous, &mut images).unwrap();
    assert!(images.iter().all(|i| i.depth.iter().all(|&d| d > 0.0)));
    let mut clouds: Vec<_> = images.iter().map(CameraImage::point_cloud).collect();
    for s in [&empty, &scene] {
        env_core::camera::render_into(s, &cams, &mut images).unwrap();
        let fresh = render(s, &cams).unwrap();
        assert_eq!(images.len(), fresh.len());
        for (i, (got, want)) in images.iter().zip(&fresh).enumerate() {
            assert_eq!(got, want, "camera {i}");
            got.point_cloud_into(&mut clouds[i]);
            assert_eq!(clouds[i], want.point_cloud(), "camera {i}'s points");
        }
    }
}

/// The tile-by-tile render gives the pixel-by-pixel one's images, bit for bit, in every
/// task's scene (after reset and along the expert's first moves), at the env's image
/// size and at one that is not a whole number of tiles.
#[test]
fn tile_major_render_matches_pixel_major_bit_for_bit() {
    // The switch is process-wide: a test rendering meanwhile gets the reference's images,
    // which are the same.
    let same = |a: &CameraImage, b: &CameraImage, what: &str| {
        assert_eq!(a.rgb, b.rgb, "{what}: rgb");
        assert_eq!(a.segmentation, b.segmentation, "{what}: segmentation");
        let bits = |d: &[f32]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.depth), bits(&b.depth), "{what}: depth");
    };
    // A camera inside a box sees its inner faces (shaded from the inside).
    let (scene, _) = scene_with_box();
    let inside = [camera([0.4, 0.0, 0.1], [0.5, 0.1, 0.0], [0.0, 0.0, 1.0])];
    set_pixel_major_reference(true);
    let reference = render(&scene, &inside);
    set_pixel_major_reference(false);
    same(
        &reference.unwrap()[0],
        &render(&scene, &inside).unwrap()[0],
        "inside a box",
    );
    let sizes = [(128, 128), (61, 45)];
    for task in TaskKind::ALL {
        let mut sim = Sim::new(task).unwrap();
        sim.reset(7, None).unwrap();
        for step in 0..3 {
            for &(width, height) in &sizes {
                let cfg = CameraConfig {
                    width,
                    height,
                    ..CameraConfig::default()
                };
                let cameras = scene_cameras(&sim.scene, &cfg).unwrap();
                set_pixel_major_reference(true);
                let reference = render(&sim.scene, &cameras);
                set_pixel_major_reference(false);
                let (reference, tiled) =
                    (reference.unwrap(), render(&sim.scene, &cameras).unwrap());
                for (a, b) in reference.iter().zip(&tiled) {
                    let what = format!(
                        "{} step {step} {}x{height} {}",
                        task.name(),
                        width,
                        a.camera.name
                    );
                    same(a, b, &what);
                    assert!(
                        a.segmentation.iter().any(|&s| s != 0),
                        "{what}: nothing in view"
                    );
                }
            }
            let Some(action) = sim.expert_action() else {
                break;
            };
            sim.step(&action);
        }
    }
}
