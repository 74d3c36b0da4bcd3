//! PyO3 bindings of `env_core`, shipped as `bimanual._native`.
//!
//! A thin layer: argument conversion, error mapping and the GIL. Arrays come
//! in as read-only NumPy views (no copy for contiguous float64) and go out as
//! NumPy arrays that take ownership of the Rust buffer (no copy either).

use env_core::arm::Side;
use env_core::kinematics::{IkOptions, Kinematics};
use env_core::motion::MoveOutcome;
use env_core::robot::{self, ARM_DOF};
use env_core::scene;
use env_core::sim::{self, KeyframeAction, Sim};
use env_core::snapshot::Snapshot;
use env_core::tasks::TaskKind;
use env_core::SimError;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

/// (position (3,), quaternion xyzw (4,)) as NumPy arrays.
type PoseArrays<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// (voxels (C, S, S, S), bounds (2, 3)) as NumPy arrays.
type VoxelsAndBounds<'py> = (
    Bound<'py, numpy::PyArray4<f32>>,
    Bound<'py, numpy::PyArray2<f32>>,
);

mod observation;

create_exception!(
    _native,
    IKError,
    PyValueError,
    "Inverse kinematics found no joint configuration for the pose."
);

fn to_py(err: SimError) -> PyErr {
    match err {
        SimError::IkFailed(_) => IKError::new_err(err.to_string()),
        SimError::RobotDescription { .. } => PyRuntimeError::new_err(err.to_string()),
        _ => PyValueError::new_err(err.to_string()),
    }
}

fn side(name: &str) -> PyResult<Side> {
    Side::parse(name).map_err(to_py)
}

fn fixed<const N: usize>(a: &PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<[f64; N]> {
    let s = a
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what} must be a contiguous array")))?;
    let out: [f64; N] = s.try_into().map_err(|_| {
        PyValueError::new_err(format!("{what} must have shape ({N},), got ({},)", s.len()))
    })?;
    if let Some(i) = out.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}[{i}] is {}: values must be finite",
            out[i]
        )));
    }
    Ok(out)
}

/// Forward kinematics of the Panda TCP in the arm's base frame.
/// Returns (position (3,), quaternion xyzw (4,)).
#[pyfunction]
fn fk<'py>(py: Python<'py>, q: PyReadonlyArray1<'py, f64>) -> PyResult<PoseArrays<'py>> {
    let q: [f64; ARM_DOF] = fixed(&q, "q")?;
    let kin = KIN.get_or_init(|| Kinematics::panda().expect("compiled-in URDF parses"));
    let p = env_core::convert::pose7(&kin.fk(&q));
    Ok((
        PyArray1::from_slice(py, &p[..3]),
        PyArray1::from_slice(py, &p[3..]),
    ))
}

static KIN: std::sync::OnceLock<Kinematics> = std::sync::OnceLock::new();

/// Inverse kinematics of the TCP pose (base frame) from `q_seed`; raises
/// IKError when no configuration within the joint limits reaches it.
#[pyfunction]
#[pyo3(signature = (position, quaternion, q_seed, *, seed = 0))]
fn ik<'py>(
    py: Python<'py>,
    position: PyReadonlyArray1<'py, f64>,
    quaternion: PyReadonlyArray1<'py, f64>,
    q_seed: PyReadonlyArray1<'py, f64>,
    seed: u64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p: [f64; 3] = fixed(&position, "position")?;
    let q: [f64; 4] = fixed(&quaternion, "quaternion")?;
    let s: [f64; ARM_DOF] = fixed(&q_seed, "q_seed")?;
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm < sim::MIN_QUATERNION_NORM {
        return Err(PyValueError::new_err("quaternion has zero norm"));
    }
    let target = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])),
    );
    let kin = KIN.get_or_init(|| Kinematics::panda().expect("compiled-in URDF parses"));
    let sol = py
        .detach(|| {
            kin.ik(
                &target,
                &s,
                &IkOptions {
                    rng_seed: seed,
                    ..IkOptions::default()
                },
            )
        })
        .map_err(to_py)?;
    Ok(PyArray1::from_slice(py, &sol))
}

fn outcome_dict<'py>(
    py: Python<'py>,
    o: &MoveOutcome,
    pe: f64,
    re: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("outcome", o.name())?;
    d.set_item("detail", o.detail())?;
    d.set_item("position_error", pe)?;
    d.set_item("rotation_error", re)?;
    Ok(d)
}

/// The bimanual simulator of one task (Rust core).
#[pyclass(module = "bimanual._native", name = "Sim")]
struct PySim {
    inner: Sim,
}

#[pymethods]
impl PySim {
    /// `jar_thread`: open_jar's lid screwed on until turned 90 degrees (not
    /// in the reference; an error for the other tasks).
    #[new]
    #[pyo3(signature = (task, *, jar_thread = false))]
    fn new(task: &str, jar_thread: bool) -> PyResult<Self> {
        let task = TaskKind::parse(task).map_err(to_py)?;
        let options = env_core::tasks::TaskOptions { jar_thread };
        Ok(Self {
            inner: Sim::with_options(task, options).map_err(to_py)?,
        })
    }

    /// The whole simulation state as bytes (`env_core::snapshot`: the episode's inputs so
    /// far, replayed by `set_state`, which restores it bit for bit).
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.snapshot().to_bytes())
    }

    /// Restores a state from `get_state` of a simulator of the same task and options.
    fn set_state(&mut self, py: Python<'_>, state: &[u8]) -> PyResult<()> {
        let snap = Snapshot::from_bytes(state).map_err(to_py)?;
        let inner = &mut self.inner;
        py.detach(|| inner.restore(&snap)).map_err(to_py)
    }

    /// A new simulator in a state from `get_state` (its task and options included).
    #[staticmethod]
    fn from_state(py: Python<'_>, state: &[u8]) -> PyResult<Self> {
        let snap = Snapshot::from_bytes(state).map_err(to_py)?;
        Ok(Self {
            inner: py.detach(|| Sim::from_snapshot(&snap)).map_err(to_py)?,
        })
    }

    /// Pickling and `copy.deepcopy` go through the state bytes.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let state = slf.borrow().get_state(py);
        Ok((slf.get_type().getattr("from_state")?, (state,)))
    }

    /// Starts an episode; `acting_arm` None derives it from the seed.
    #[pyo3(signature = (seed, acting_arm = None))]
    fn reset(&mut self, py: Python<'_>, seed: u64, acting_arm: Option<&str>) -> PyResult<()> {
        let acting = acting_arm.map(side).transpose()?;
        let inner = &mut self.inner;
        py.detach(|| inner.reset(seed, acting)).map_err(to_py)
    }

    /// Executes one keyframe action (18 float64 values) and returns the report.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let values = action
            .as_slice()
            .map_err(|_| PyValueError::new_err("action must be a contiguous array"))?;
        let action = KeyframeAction::from_slice(values).map_err(to_py)?;
        let inner = &mut self.inner;
        let report = py.detach(|| inner.step(&action));
        let d = PyDict::new(py);
        for s in Side::BOTH {
            let a = &report.arms[s.index()];
            d.set_item(
                s.name(),
                outcome_dict(py, &a.outcome, a.position_error, a.rotation_error)?,
            )?;
        }
        d.set_item("invalid_action", report.invalid_action.clone())?;
        d.set_item("failure", report.failure())?;
        d.set_item("physics_steps", report.physics_steps)?;
        Ok(d)
    }

    /// Records a control frame every `n` physics steps (0 disables); survives resets.
    fn set_record_every(&mut self, n: usize) {
        self.inner.set_record_every(n);
    }

    /// The control frames recorded since the last call, as arrays (T, ...).
    fn take_frames<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let frames = self.inner.take_frames();
        frames_dict(py, &frames)
    }

    /// The current state as one frame, in `take_frames`' layout (leading axis 1): the frame a
    /// recording starts with, right after the reset.
    fn current_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        frames_dict(py, &[self.inner.scene.frame()])
    }

    /// Sets the cameras' image size (pixels); takes effect at the next render.
    fn set_image_size(&mut self, width: usize, height: usize) -> PyResult<()> {
        env_core::camera::Intrinsics::from_fov(width, height, 60.0).map_err(to_py)?;
        self.inner.observer.cameras.width = width;
        self.inner.observer.cameras.height = height;
        Ok(())
    }

    /// Renders the three cameras (front, wrist_left, wrist_right) at the current
    /// state: rgb (3, H, W, 3) uint8, depth (3, H, W) float32 metres (0 = no hit),
    /// segmentation (3, H, W) uint16, intrinsics (3, 3, 3), extrinsics (3, 4, 4)
    /// world-from-camera (OpenCV optical frame), names, points (3, H, W, 3) float32.
    /// `render()` then `camera_images()`.
    fn render_cameras<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.render(py)?;
        self.camera_images(py)
    }

    /// Renders the three cameras at the current state and keeps the images and their
    /// point clouds in the simulator, for `voxelize` and `camera_images`, without
    /// copying them out (what a voxel observation without attention needs).
    fn render(&mut self, py: Python<'_>) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.observer.render(&inner.scene).map(|_| ()))
            .map_err(to_py)
    }

    /// The images of the last render, as `render_cameras` returns them; an error if
    /// nothing was rendered since the last step or reset.
    fn camera_images<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let images = self.inner.observer.images();
        if images.is_empty() {
            return Err(PyValueError::new_err(
                "nothing rendered since the last step: call render() first",
            ));
        }
        let n = images.len();
        let (w, h) = (
            self.inner.observer.cameras.width,
            self.inner.observer.cameras.height,
        );
        let d = PyDict::new(py);
        let rgb: Vec<u8> = images.iter().flat_map(|i| i.rgb.iter().copied()).collect();
        d.set_item("rgb", PyArray1::from_vec(py, rgb).reshape([n, h, w, 3])?)?;
        let depth: Vec<f32> = images
            .iter()
            .flat_map(|i| i.depth.iter().copied())
            .collect();
        d.set_item("depth", PyArray1::from_vec(py, depth).reshape([n, h, w])?)?;
        let seg: Vec<u16> = images
            .iter()
            .flat_map(|i| i.segmentation.iter().copied())
            .collect();
        d.set_item(
            "segmentation",
            PyArray1::from_vec(py, seg).reshape([n, h, w])?,
        )?;
        let k: Vec<f64> = images
            .iter()
            .flat_map(|i| i.camera.intrinsics.k().concat())
            .collect();
        d.set_item("intrinsics", PyArray1::from_vec(py, k).reshape([n, 3, 3])?)?;
        let e: Vec<f64> = images
            .iter()
            .flat_map(|i| i.camera.world_from_camera_matrix().concat())
            .collect();
        d.set_item("extrinsics", PyArray1::from_vec(py, e).reshape([n, 4, 4])?)?;
        d.set_item(
            "names",
            images
                .iter()
                .map(|i| i.camera.name.clone())
                .collect::<Vec<_>>(),
        )?;
        // Organised point clouds: the world point of every pixel (0 where nothing was hit).
        let mut points = vec![0.0f32; n * h * w * 3];
        for (c, cloud) in self.inner.observer.clouds().iter().enumerate() {
            for (p, &px) in cloud.points.iter().zip(&cloud.pixel) {
                let at = (c * h * w + px as usize) * 3;
                points[at..at + 3].copy_from_slice(p);
            }
        }
        d.set_item(
            "points",
            PyArray1::from_vec(py, points).reshape([n, h, w, 3])?,
        )?;
        Ok(d)
    }

    /// World-frame point clouds of the last render, one dict per camera:
    /// points (n, 3) float32, rgb (n, 3) float32 in [0, 1], segment (n,) uint16,
    /// pixel (n,) uint32 (v * width + u).
    fn point_clouds<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .observer
            .clouds()
            .iter()
            .map(|c| {
                let d = PyDict::new(py);
                let n = c.points.len();
                d.set_item(
                    "points",
                    PyArray1::from_vec(py, c.points.concat()).reshape([n, 3])?,
                )?;
                d.set_item(
                    "rgb",
                    PyArray1::from_vec(py, c.rgb.concat()).reshape([n, 3])?,
                )?;
                d.set_item("segment", PyArray1::from_slice(py, &c.segment))?;
                d.set_item("pixel", PyArray1::from_slice(py, &c.pixel))?;
                Ok(d)
            })
            .collect()
    }

    /// Voxelises the last render into a (10 + k, S, S, S) float32 grid over this
    /// episode's bounds (VoxAct-B's task-object crop, or the workspace cube with
    /// crop=False). `attention`: (3, k, H, W) float32 maps of the rendered images,
    /// or None for the RGB-only grid. Returns (voxels, bounds (2, 3): min, max).
    #[pyo3(signature = (size, crop, attention = None))]
    fn voxelize<'py>(
        &mut self,
        py: Python<'py>,
        size: usize,
        crop: bool,
        attention: Option<numpy::PyReadonlyArray4<'py, f32>>,
    ) -> PyResult<VoxelsAndBounds<'py>> {
        let n = self.inner.observer.images().len();
        if n == 0 {
            return Err(PyValueError::new_err(
                "render_cameras() must be called before voxelize()",
            ));
        }
        let (w, h) = (
            self.inner.observer.cameras.width,
            self.inner.observer.cameras.height,
        );
        let (maps, k): (&[f32], usize) = match &attention {
            Some(a) => {
                let shape = a.shape();
                if shape[0] != n || shape[2] != h || shape[3] != w {
                    return Err(PyValueError::new_err(format!(
                        "attention must have shape ({n}, k, {h}, {w}), got {shape:?}"
                    )));
                }
                (
                    a.as_slice()
                        .map_err(|_| PyValueError::new_err("attention must be C-contiguous"))?,
                    shape[1],
                )
            }
            None => (&[], 0),
        };
        let spec = self.inner.voxel_spec(crop, size).map_err(to_py)?;
        let channels = env_core::voxel::BASE_CHANNELS + k;
        // SAFETY: the voxeliser overwrites every element of its output (empty voxels
        // with zeros), and on error the array is dropped without reaching Python; so
        // no uninitialised value is ever read. Skipping `zeros` saves a 5.5 MB fill.
        let out = unsafe { numpy::PyArray4::<f32>::new(py, [channels, size, size, size], false) };
        {
            let mut view = out.readwrite();
            let slice = view
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let inner = &mut self.inner;
            py.detach(|| inner.observer.voxelize_into(&spec, maps, k, slice))
                .map_err(to_py)?;
        }
        let bounds = numpy::PyArray2::from_vec2(py, &[spec.min.to_vec(), spec.max.to_vec()])
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((out, bounds))
    }

    /// Renders the cameras whenever the recorded frame with one of these ordinals
    /// (0 = the first frame recorded after reset) is recorded. Call after reset.
    fn set_capture_frames(&mut self, ordinals: Vec<usize>) -> PyResult<()> {
        self.inner.set_capture_frames(ordinals).map_err(to_py)
    }

    /// The captured images since the last call: frame (M,) int64 ordinals, rgb
    /// (M, 3, H, W, 3) uint8, depth (M, 3, H, W) float32, segmentation (M, 3, H, W) uint16,
    /// intrinsics (M, 3, 3, 3) and extrinsics (M, 3, 4, 4) world-from-camera, as `render_cameras`.
    fn take_captures<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let caps = self.inner.take_captures().map_err(to_py)?;
        let m = caps.len();
        let (w, h) = (
            self.inner.observer.cameras.width,
            self.inner.observer.cameras.height,
        );
        let n = env_core::camera::CAMERA_NAMES.len();
        let d = PyDict::new(py);
        let frames: Vec<i64> = caps.iter().map(|(f, _)| *f as i64).collect();
        d.set_item("frame", PyArray1::from_vec(py, frames))?;
        let rgb: Vec<u8> = caps
            .iter()
            .flat_map(|(_, im)| im.iter().flat_map(|i| i.rgb.iter().copied()))
            .collect();
        d.set_item("rgb", PyArray1::from_vec(py, rgb).reshape([m, n, h, w, 3])?)?;
        let depth: Vec<f32> = caps
            .iter()
            .flat_map(|(_, im)| im.iter().flat_map(|i| i.depth.iter().copied()))
            .collect();
        d.set_item(
            "depth",
            PyArray1::from_vec(py, depth).reshape([m, n, h, w])?,
        )?;
        let seg: Vec<u16> = caps
            .iter()
            .flat_map(|(_, im)| im.iter().flat_map(|i| i.segmentation.iter().copied()))
            .collect();
        d.set_item(
            "segmentation",
            PyArray1::from_vec(py, seg).reshape([m, n, h, w])?,
        )?;
        let k: Vec<f64> = caps
            .iter()
            .flat_map(|(_, im)| im.iter().flat_map(|i| i.camera.intrinsics.k().concat()))
            .collect();
        d.set_item(
            "intrinsics",
            PyArray1::from_vec(py, k).reshape([m, n, 3, 3])?,
        )?;
        let e: Vec<f64> = caps
            .iter()
            .flat_map(|(_, im)| {
                im.iter()
                    .flat_map(|i| i.camera.world_from_camera_matrix().concat())
            })
            .collect();
        d.set_item(
            "extrinsics",
            PyArray1::from_vec(py, e).reshape([m, n, 4, 4])?,
        )?;
        Ok(d)
    }

    /// This episode's voxel crop: (centre (3,), half-width) of VoxAct-B's cube around
    /// the task object, fixed by the first render after reset (renders if none yet).
    fn crop<'py>(&mut self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray1<f32>>, f64)> {
        if self.inner.observer.images().is_empty() {
            let inner = &mut self.inner;
            py.detach(|| inner.observer.render(&inner.scene).map(|_| ()))
                .map_err(to_py)?;
        }
        self.inner
            .voxel_spec(true, env_core::voxel::DEFAULT_GRID_SIZE)
            .map_err(to_py)?;
        let centre = self
            .inner
            .observer
            .crop_centre()
            .expect("voxel_spec(crop = true) fixes the crop");
        Ok((
            PyArray1::from_slice(py, &centre),
            self.inner.task.crop_half_width(),
        ))
    }

    /// Advances the physics `n` steps with the current motor targets.
    fn step_physics(&mut self, py: Python<'_>, n: usize) {
        let inner = &mut self.inner;
        py.detach(|| inner.step_physics(n));
    }

    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        arm: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &self.inner.joint_positions(side(arm)?),
        ))
    }

    fn joint_velocities<'py>(
        &self,
        py: Python<'py>,
        arm: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &self.inner.joint_velocities(side(arm)?),
        ))
    }

    fn finger_positions<'py>(
        &self,
        py: Python<'py>,
        arm: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            &self.inner.finger_positions(side(arm)?),
        ))
    }

    fn gripper_open(&self, arm: &str) -> PyResult<bool> {
        Ok(self.inner.gripper_open(side(arm)?))
    }

    fn tcp_pose<'py>(&self, py: Python<'py>, arm: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.inner.tcp_pose(side(arm)?)))
    }

    fn base_pose<'py>(&self, py: Python<'py>, arm: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.inner.base_pose(side(arm)?)))
    }

    /// World positions of the arm's link frames, (11, 3): link0..link7, hand, fingers.
    fn link_positions<'py>(
        &self,
        py: Python<'py>,
        arm: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let s = side(arm)?;
        let a = self.inner.scene.arm(s);
        let q = a.q(&self.inner.scene.world);
        let f = a.fingers(&self.inner.scene.world);
        let rows: Vec<Vec<f64>> = a
            .link_poses_at(&q, (f[0] + f[1]) / 2.0)
            .iter()
            .map(|p| p.translation.vector.iter().copied().collect())
            .collect();
        numpy::PyArray2::from_vec2(py, &rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// World poses (x, y, z, qx, qy, qz, qw) of the scene's objects, by name.
    fn object_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let scene = &self.inner.scene;
        for o in &scene.objects {
            let p = env_core::convert::pose7(&env_core::convert::from_pose(
                scene.world.bodies[o.body].position(),
            ));
            d.set_item(&o.name, PyArray1::from_slice(py, &p))?;
        }
        Ok(d)
    }

    fn held_object(&self, arm: &str) -> PyResult<Option<String>> {
        Ok(self.inner.held_object(side(arm)?))
    }

    fn state_vector<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.state_vector())
    }

    /// The scripted expert's next keyframe action (18,), or None when its plan is done.
    fn expert_action<'py>(&mut self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .expert_action()
            .map(|a| PyArray1::from_vec(py, a.to_vec()))
    }

    /// Names of the segmentation ids, indexed by id (0 = background).
    fn segment_names(&self) -> Vec<String> {
        self.inner.scene.segment_names()
    }

    #[getter]
    fn task_object(&self) -> String {
        self.inner.task_object().to_string()
    }

    /// This episode's variation as the task drew it (colour, scale, placement).
    #[getter]
    fn variation(&self) -> String {
        self.inner.variation().to_string()
    }

    #[getter]
    fn task(&self) -> &'static str {
        self.inner.task.name()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }

    #[getter]
    fn acting_arm(&self) -> &'static str {
        self.inner.acting_arm().name()
    }

    #[getter]
    fn instruction(&self) -> String {
        self.inner.instruction()
    }

    /// The reference benchmark's success check.
    #[getter]
    fn success(&self) -> bool {
        self.inner.success()
    }

    /// The stricter success check (docs/tasks.md).
    #[getter]
    fn success_strict(&self) -> bool {
        self.inner.success_strict()
    }

    /// Whether open_jar's lid is on a thread (the `jar_thread` option).
    #[getter]
    fn jar_thread(&self) -> bool {
        self.inner.options().jar_thread
    }

    /// Worst slip (m) of an object held in `arm`'s hand since reset.
    fn max_slip(&self, arm: &str) -> PyResult<f64> {
        Ok(self.inner.max_slip(side(arm)?))
    }

    #[getter]
    fn episode_step(&self) -> usize {
        self.inner.episode_step()
    }

    #[getter]
    fn truncated(&self) -> bool {
        self.inner.truncated()
    }

    #[getter]
    fn time(&self) -> f64 {
        self.inner.scene.time
    }

    #[getter]
    fn physics_steps(&self) -> u64 {
        self.inner.scene.steps
    }

    fn __repr__(&self) -> String {
        format!(
            "Sim(task='{}', seed={}, acting_arm='{}')",
            self.inner.task.name(),
            self.inner.seed(),
            self.inner.acting_arm().name()
        )
    }
}

/// Frames as NumPy arrays with a leading time axis, field by field as
/// `env_core::scene::FRAME_FIELDS` lists them.
fn frames_dict<'py>(
    py: Python<'py>,
    frames: &[env_core::scene::Frame],
) -> PyResult<Bound<'py, PyDict>> {
    let t = frames.len();
    let flat = |f: &dyn Fn(&env_core::scene::Frame) -> Vec<f64>| -> Vec<f64> {
        frames.iter().flat_map(f).collect()
    };
    let d = PyDict::new(py);
    let arr = |v: Vec<f64>, shape: &[usize]| -> PyResult<Bound<'py, PyAny>> {
        Ok(PyArray1::from_vec(py, v).reshape(shape)?.into_any())
    };
    d.set_item("time", arr(flat(&|f| vec![f.time]), &[t])?)?;
    d.set_item(
        "joint_positions",
        arr(flat(&|f| f.joint_positions.concat()), &[t, 2, 7])?,
    )?;
    d.set_item(
        "joint_velocities",
        arr(flat(&|f| f.joint_velocities.concat()), &[t, 2, 7])?,
    )?;
    d.set_item(
        "finger_positions",
        arr(flat(&|f| f.finger_positions.concat()), &[t, 2, 2])?,
    )?;
    d.set_item("tcp_pose", arr(flat(&|f| f.tcp_pose.concat()), &[t, 2, 7])?)?;
    let open: Vec<bool> = frames.iter().flat_map(|f| f.gripper_open).collect();
    d.set_item(
        "gripper_open",
        PyArray1::from_vec(py, open).reshape([t, 2])?,
    )?;
    let held: Vec<i32> = frames.iter().flat_map(|f| f.held_object).collect();
    d.set_item("held_object", PyArray1::from_vec(py, held).reshape([t, 2])?)?;
    let kf: Vec<i32> = frames.iter().map(|f| f.keyframe_index).collect();
    d.set_item("keyframe_index", PyArray1::from_vec(py, kf))?;
    Ok(d)
}

/// Channel offsets of the voxel grid with `k` attention heads: `rgb` (3), `attention` (k),
/// `xyz` (3), `grid_position` (3), `occupancy` (1), and the `total`, `10 + k`.
#[pyfunction]
fn voxel_channels(py: Python<'_>, k: usize) -> PyResult<Bound<'_, PyDict>> {
    let c = env_core::voxel::Channels::for_k(k);
    let d = PyDict::new(py);
    d.set_item("rgb", c.rgb)?;
    d.set_item("attention", c.attention)?;
    d.set_item("xyz", c.xyz)?;
    d.set_item("grid_position", c.grid_pos)?;
    d.set_item("occupancy", c.occupancy)?;
    d.set_item("total", c.total)?;
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PySim>()?;
    m.add_class::<observation::PyObservationBuilder>()?;
    m.add_function(wrap_pyfunction!(observation::voxelize, m)?)?;
    m.add("VOXEL_BASE_CHANNELS", env_core::voxel::BASE_CHANNELS)?;
    m.add_function(wrap_pyfunction!(fk, m)?)?;
    m.add_function(wrap_pyfunction!(ik, m)?)?;
    m.add("IKError", py.get_type::<IKError>())?;
    m.add("ACTION_DIM", sim::ACTION_DIM)?;
    m.add("ARM_ACTION_DIM", sim::ARM_ACTION_DIM)?;
    m.add("MAX_EPISODE_STEPS", sim::MAX_EPISODE_STEPS)?;
    m.add("WORKSPACE_MIN", scene::WORKSPACE_MIN.to_vec())?;
    m.add("WORKSPACE_MAX", scene::WORKSPACE_MAX.to_vec())?;
    m.add("PHYSICS_DT", scene::DT)?;
    m.add("HOME_Q", robot::HOME_Q.to_vec())?;
    let arm = robot::ArmModel::panda().map_err(to_py)?;
    m.add("JOINT_LOWER", arm.lower().to_vec())?;
    m.add("JOINT_UPPER", arm.upper().to_vec())?;
    m.add("FINGER_MAX", arm.gripper.upper)?;
    let tasks: Vec<(&str, &str)> = TaskKind::ALL
        .iter()
        .map(|t| (t.name(), t.env_id()))
        .collect();
    m.add("TASKS", tasks)?;
    m.add("ARMS", Side::BOTH.map(|s| s.name()).to_vec())?;
    m.add("CAMERAS", env_core::camera::CAMERA_NAMES.to_vec())?;
    m.add("MAX_IMAGE_SIDE", env_core::camera::MAX_IMAGE_SIDE)?;
    m.add("MAX_VOXEL_SIZE", env_core::voxel::MAX_GRID_SIZE)?;
    m.add("DEFAULT_VOXEL_SIZE", env_core::voxel::DEFAULT_GRID_SIZE)?;
    m.add(
        "LOW_DIM_FIELDS",
        env_core::observation::LOW_DIM_FIELDS.to_vec(),
    )?;
    let frame_fields: Vec<(&str, &str, Vec<usize>)> = env_core::scene::FRAME_FIELDS
        .iter()
        .map(|(n, d, shape)| (*n, *d, shape.to_vec()))
        .collect();
    m.add("FRAME_FIELDS", frame_fields)?;
    let crop = PyDict::new(py);
    for t in TaskKind::ALL {
        crop.set_item(t.name(), t.crop_half_width())?;
    }
    m.add("CROP_HALF_WIDTH", crop)?;
    let chiral: Vec<&str> = TaskKind::ALL
        .iter()
        .filter(|t| t.chiral())
        .map(|t| t.name())
        .collect();
    m.add("CHIRAL_TASKS", chiral)?;
    m.add_function(wrap_pyfunction!(voxel_channels, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
