//! The episode-level simulator: reset from a seed, keyframe actions for both
//! arms, and the state the environment reports. This is the boundary the
//! Python bindings wrap; everything here is plain data.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::arm::Side;
use crate::convert::pose7;
use crate::error::{Result, SimError};
use crate::kinematics::JointVector;
use crate::motion::{self, MotionConfig, MoveOutcome};
use crate::observation::{FrameCapture, Observer};
use crate::robot::HOME_Q;
use crate::scene::Scene;
use crate::snapshot::{Op, Snapshot};
use crate::tasks::{self, Task, TaskKind, TaskOptions};

pub use crate::action::{
    ArmAction, KeyframeAction, ACTION_DIM, ARM_ACTION_DIM, MIN_QUATERNION_NORM,
};

/// Keyframe actions per episode before truncation (VoxAct-B's evaluation budget).
pub const MAX_EPISODE_STEPS: usize = 25;

/// What happened to one arm during a keyframe step.
#[derive(Debug, Clone)]
pub struct ArmReport {
    pub outcome: MoveOutcome,
    /// Distance of the TCP from the commanded pose after the step (m, rad).
    pub position_error: f64,
    pub rotation_error: f64,
}

/// What happened during a keyframe step.
#[derive(Debug, Clone)]
pub struct StepReport {
    pub arms: [ArmReport; 2],
    /// Set when the action was well-formed but could not be executed (target
    /// outside the workspace); nothing moved.
    pub invalid_action: Option<String>,
    pub physics_steps: u64,
}

impl StepReport {
    /// Why the episode cannot go on, if it cannot: an invalid or unreachable
    /// target, or a failed plan, ends the episode as a failure (PerAct's rule).
    pub fn failure(&self) -> Option<String> {
        if let Some(r) = &self.invalid_action {
            return Some(format!("invalid_action: {r}"));
        }
        Side::BOTH
            .iter()
            .find_map(|&s| match &self.arms[s.index()].outcome {
                o @ (MoveOutcome::Unreachable(_) | MoveOutcome::PlanningFailed(_)) => {
                    Some(format!("{} arm {}: {}", s.name(), o.name(), o.detail()))
                }
                _ => None,
            })
    }
}

/// A bimanual episode simulator for one task.
pub struct Sim {
    pub task: TaskKind,
    pub motion: MotionConfig,
    pub scene: Scene,
    /// Cameras and voxel grid of the observation.
    pub observer: Observer,
    task_impl: Box<dyn Task>,
    options: TaskOptions,
    seed: u64,
    acting: Side,
    episode_step: usize,
    rng: ChaCha8Rng,
    /// The state-changing calls since the reset, for snapshots (`snapshot.rs`).
    history: Vec<Op>,
}

impl Sim {
    /// A simulator for `task` with the reference's scene, reset with seed 0.
    pub fn new(task: TaskKind) -> Result<Self> {
        Self::with_options(task, TaskOptions::default())
    }

    /// A simulator for `task` with scene `options` (an error names an option
    /// that does not apply to the task), reset with seed 0.
    pub fn with_options(task: TaskKind, options: TaskOptions) -> Result<Self> {
        options.validate(task)?;
        let scene = Scene::new(&HOME_Q, &HOME_Q)?;
        let mut sim = Self {
            task,
            motion: MotionConfig::default(),
            scene,
            observer: Observer::default(),
            task_impl: tasks::make(task, options),
            options,
            seed: 0,
            acting: Side::Left,
            episode_step: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
            history: Vec::new(),
        };
        sim.reset(0, None)?;
        Ok(sim)
    }

    /// The acting arm an episode gets when none is requested: even seeds
    /// left, odd seeds right, so that a run of seeds alternates.
    pub fn default_acting_arm(seed: u64) -> Side {
        if seed.is_multiple_of(2) {
            Side::Left
        } else {
            Side::Right
        }
    }

    /// Starts a new episode. The world is rebuilt from scratch so that the
    /// same seed always gives the same episode, bit for bit.
    pub fn reset(&mut self, seed: u64, acting: Option<Side>) -> Result<()> {
        let record_every = self.scene.record_every;
        self.scene = Scene::new(&HOME_Q, &HOME_Q)?;
        self.scene.record_every = record_every;
        self.seed = seed;
        self.acting = acting.unwrap_or_else(|| Self::default_acting_arm(seed));
        self.episode_step = 0;
        self.history.clear();
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.task_impl = tasks::make(self.task, self.options);
        self.observer.reset();
        self.task_impl
            .build(&mut self.scene, self.acting, &mut self.rng)
    }

    /// Segmentation id of the task object, if the scene has it.
    pub fn task_segment(&self) -> Option<u16> {
        let name = self.task_impl.task_object();
        self.scene
            .segment_names()
            .iter()
            .position(|n| n == name)
            .map(|i| i as u16)
    }

    /// This episode's voxel grid (VoxAct-B's crop around the task object,
    /// or the fixed workspace cube). Needs a render first.
    pub fn voxel_spec(&mut self, crop: bool, size: usize) -> Result<crate::voxel::VoxelGridSpec> {
        let segment = self.task_segment();
        self.observer
            .grid_spec(segment, self.task.crop_half_width() as f32, crop, size)
    }

    /// The scripted expert's next keyframe for the current state, if its plan
    /// is not finished.
    pub fn expert_action(&mut self) -> Option<KeyframeAction> {
        self.history.push(Op::Expert);
        self.task_impl
            .expert_action(&self.scene, self.acting, self.episode_step)
    }

    /// The current state as a [`Snapshot`] (the episode's inputs so far; see `snapshot.rs`).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            task: self.task,
            options: self.options,
            seed: self.seed,
            acting: self.acting,
            image_size: (
                self.observer.cameras.width as u32,
                self.observer.cameras.height as u32,
            ),
            crop_centre: self.observer.crop_centre(),
            ops: self.history.clone(),
        }
    }

    /// Puts this simulator in the state `snapshot` was taken in, bit for bit: a reset and a
    /// replay of the snapshot's calls. The snapshot must be of this task and options.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<()> {
        if snapshot.task != self.task || snapshot.options != self.options {
            return Err(SimError::InvalidArgument(format!(
                "the state is of task {} ({:?}); this simulator runs {} ({:?})",
                snapshot.task.name(),
                snapshot.options,
                self.task.name(),
                self.options
            )));
        }
        let (w, h) = snapshot.image_size;
        crate::camera::Intrinsics::from_fov(w as usize, h as usize, 60.0)?;
        self.observer.cameras.width = w as usize;
        self.observer.cameras.height = h as usize;
        self.reset(snapshot.seed, Some(snapshot.acting))?;
        for op in &snapshot.ops {
            match op {
                Op::Step(a) => {
                    self.step(a);
                }
                Op::Physics(n) => self.step_physics(*n as usize),
                Op::Expert => {
                    self.expert_action();
                }
            }
        }
        self.observer.set_crop_centre(snapshot.crop_centre);
        // The recorder's buffers are not part of the state.
        self.scene.frames.clear();
        Ok(())
    }

    /// A new simulator in the state of `snapshot`.
    pub fn from_snapshot(snapshot: &Snapshot) -> Result<Self> {
        let mut sim = Self::with_options(snapshot.task, snapshot.options)?;
        sim.restore(snapshot)?;
        Ok(sim)
    }

    /// Name of the task-relevant object (the voxel crop's centre).
    pub fn task_object(&self) -> &str {
        self.task_impl.task_object()
    }

    /// This episode's variation as the task drew it (colour, scale, placement).
    pub fn variation(&self) -> &str {
        &self.scene.variation
    }

    /// Executes one keyframe action: each arm in turn (left, then right)
    /// moves to its target and then opens or closes its gripper.
    pub fn step(&mut self, action: &KeyframeAction) -> StepReport {
        self.history.push(Op::Step(action.clone()));
        self.observer.invalidate();
        let start_steps = self.scene.steps;
        self.scene.keyframe_index = self.episode_step as i32;
        self.episode_step += 1;
        let invalid = Side::BOTH.iter().find_map(|&s| {
            action.arms[s.index()]
                .outside_workspace()
                .map(|r| format!("{} arm: {r}", s.name()))
        });
        let mut outcomes = [MoveOutcome::AlreadyThere, MoveOutcome::AlreadyThere];
        if invalid.is_none() {
            for side in Side::BOTH {
                let a = &action.arms[side.index()];
                let out = motion::move_to(
                    &mut self.scene,
                    side,
                    &a.pose(),
                    a.ignore_collisions,
                    &self.motion,
                    &mut self.rng,
                );
                if out.is_success() || matches!(out, MoveOutcome::NotReached { .. }) {
                    self.scene.arm_mut(side).commanded_tcp = Some(a.pose());
                    motion::actuate_gripper(&mut self.scene, side, a.gripper_open, &self.motion);
                }
                outcomes[side.index()] = out;
            }
        }
        let arms = Side::BOTH.map(|side| {
            let target = action.arms[side.index()].pose();
            let tcp = self.scene.arm(side).tcp_world(&self.scene.world);
            ArmReport {
                outcome: outcomes[side.index()].clone(),
                position_error: (tcp.translation.vector - target.translation.vector).norm(),
                rotation_error: tcp.rotation.angle_to(&target.rotation),
            }
        });
        StepReport {
            arms,
            invalid_action: invalid,
            physics_steps: self.scene.steps - start_steps,
        }
    }

    /// Records a control frame every `n` physics steps from now on (0 stops).
    /// The setting survives resets; frames are collected until `take_frames`.
    pub fn set_record_every(&mut self, n: usize) {
        self.scene.record_every = n;
    }

    /// Renders the cameras (at the observer's image size) whenever the
    /// recorded frame with one of these ordinals (0 = the first recorded
    /// frame after reset) is recorded. Set after `reset`; `take_captures`
    /// collects the images.
    pub fn set_capture_frames(&mut self, ordinals: Vec<usize>) -> Result<()> {
        crate::camera::Intrinsics::from_fov(
            self.observer.cameras.width,
            self.observer.cameras.height,
            60.0,
        )?;
        self.scene.frame_observer =
            Some(Box::new(FrameCapture::new(ordinals, self.observer.cameras)));
        Ok(())
    }

    /// The images captured since the last call, with their frame ordinals; a render
    /// error during the capture is returned here.
    pub fn take_captures(&mut self) -> Result<Vec<(usize, Vec<crate::camera::CameraImage>)>> {
        match self
            .scene
            .frame_observer
            .as_mut()
            .and_then(|o| o.as_any_mut().downcast_mut::<FrameCapture>())
        {
            Some(capture) => capture.take(),
            None => Ok(Vec::new()),
        }
    }

    /// The frames recorded since the last call (or reset).
    pub fn take_frames(&mut self) -> Vec<crate::scene::Frame> {
        std::mem::take(&mut self.scene.frames)
    }

    /// Advances the physics by `n` steps with the current motor targets.
    pub fn step_physics(&mut self, n: usize) {
        match self.history.last_mut() {
            Some(Op::Physics(m)) => *m += n as u64,
            _ => self.history.push(Op::Physics(n as u64)),
        }
        self.observer.invalidate();
        for _ in 0..n {
            self.scene.step();
        }
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn acting_arm(&self) -> Side {
        self.acting
    }

    pub fn episode_step(&self) -> usize {
        self.episode_step
    }

    pub fn truncated(&self) -> bool {
        self.episode_step >= MAX_EPISODE_STEPS
    }

    pub fn instruction(&self) -> String {
        self.task.instruction(self.acting)
    }

    /// Whether the task is solved, by the reference's check.
    pub fn success(&self) -> bool {
        self.task_impl.success(&self.scene, self.acting)
    }

    /// Whether the task is solved by the stricter check (`docs/tasks.md`).
    pub fn success_strict(&self) -> bool {
        self.task_impl.success_strict(&self.scene, self.acting)
    }

    /// The scene options this simulator was built with.
    pub fn options(&self) -> TaskOptions {
        self.options
    }

    /// Worst slip (m) of an object in the hand of `side` since reset.
    pub fn max_slip(&self, side: Side) -> f64 {
        self.scene.max_slip(side)
    }

    pub fn joint_positions(&self, side: Side) -> JointVector {
        self.scene.arm(side).q(&self.scene.world)
    }

    pub fn joint_velocities(&self, side: Side) -> JointVector {
        self.scene.arm(side).qd(&self.scene.world)
    }

    pub fn finger_positions(&self, side: Side) -> [f64; 2] {
        self.scene.arm(side).fingers(&self.scene.world)
    }

    pub fn gripper_open(&self, side: Side) -> bool {
        self.scene.arm(side).gripper_open
    }

    /// TCP pose in the world frame: x y z qx qy qz qw.
    pub fn tcp_pose(&self, side: Side) -> [f64; 7] {
        pose7(&self.scene.arm(side).tcp_world(&self.scene.world))
    }

    /// Base pose in the world frame: x y z qx qy qz qw.
    pub fn base_pose(&self, side: Side) -> [f64; 7] {
        pose7(&self.scene.arm(side).base)
    }

    pub fn held_object(&self, side: Side) -> Option<String> {
        self.scene.held_object(side).map(str::to_string)
    }

    /// Every body's pose and velocity, as raw f32 bits widened to f64: the
    /// fingerprint used by determinism checks.
    pub fn state_vector(&self) -> Vec<f64> {
        let mut out = Vec::new();
        for (_, b) in self.scene.world.bodies.iter() {
            let p = b.position();
            let (v, w) = (b.linvel(), b.angvel());
            out.extend(
                [
                    p.translation.x,
                    p.translation.y,
                    p.translation.z,
                    p.rotation.x,
                    p.rotation.y,
                    p.rotation.z,
                    p.rotation.w,
                    v.x,
                    v.y,
                    v.z,
                    w.x,
                    w.y,
                    w.z,
                ]
                .map(f64::from),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn home_action(sim: &Sim) -> Vec<f64> {
        let mut v = Vec::new();
        for side in Side::BOTH {
            v.extend(sim.tcp_pose(side));
            v.extend([1.0, 0.0]);
        }
        v
    }

    #[test]
    fn bad_actions_are_named_errors() {
        let sim = Sim::new(TaskKind::OpenJar).unwrap();
        let good = home_action(&sim);
        assert!(KeyframeAction::from_slice(&good).is_ok());
        let e = KeyframeAction::from_slice(&good[..17])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected 18 values") && e.contains("got 17"),
            "{e}"
        );
        let mut nan = good.clone();
        nan[12] = f64::NAN;
        let e = KeyframeAction::from_slice(&nan).unwrap_err().to_string();
        assert!(e.contains("right qx is NaN (index 12)"), "{e}");
        let mut inf = good.clone();
        inf[0] = f64::INFINITY;
        assert!(KeyframeAction::from_slice(&inf)
            .unwrap_err()
            .to_string()
            .contains("left x is inf"));
        let mut zero = good.clone();
        zero[3..7].copy_from_slice(&[0.0; 4]);
        let e = KeyframeAction::from_slice(&zero).unwrap_err().to_string();
        assert!(e.contains("left quaternion has norm"), "{e}");
    }

    #[test]
    fn near_unit_quaternions_are_normalised() {
        let sim = Sim::new(TaskKind::OpenJar).unwrap();
        let mut a = home_action(&sim);
        for v in &mut a[3..7] {
            *v *= 1.05;
        }
        let act = KeyframeAction::from_slice(&a).unwrap();
        let n: f64 = act.arms[0].quaternion.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn out_of_workspace_targets_are_reported_and_nothing_moves() {
        let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
        let mut a = home_action(&sim);
        a[0] = 3.0;
        let before = sim.state_vector();
        let r = sim.step(&KeyframeAction::from_slice(&a).unwrap());
        assert!(r
            .invalid_action
            .as_deref()
            .unwrap()
            .contains("outside the workspace"));
        assert!(r.failure().is_some());
        assert_eq!(before, sim.state_vector());
        // The simulator stays usable.
        let r = sim.step(&KeyframeAction::from_slice(&home_action(&sim)).unwrap());
        assert!(r.failure().is_none());
    }

    #[test]
    fn unreachable_pose_is_an_outcome() {
        let mut sim = Sim::new(TaskKind::OpenDrawer).unwrap();
        let mut a = home_action(&sim);
        // Inside the workspace box but far beyond the left arm's reach.
        a[0..3].copy_from_slice(&[1.0, -0.75, 0.05]);
        let r = sim.step(&KeyframeAction::from_slice(&a).unwrap());
        assert_eq!(
            r.arms[0].outcome.name(),
            "unreachable",
            "{:?}",
            r.arms[0].outcome
        );
        assert!(r.failure().unwrap().contains("left arm unreachable"));
    }

    #[test]
    fn acting_arm_alternates_with_the_seed() {
        let mut sim = Sim::new(TaskKind::HandOverItem).unwrap();
        sim.reset(4, None).unwrap();
        assert_eq!(sim.acting_arm(), Side::Left);
        sim.reset(5, None).unwrap();
        assert_eq!(sim.acting_arm(), Side::Right);
        sim.reset(5, Some(Side::Left)).unwrap();
        assert_eq!(sim.acting_arm(), Side::Left);
        assert!(sim.instruction().contains("hand it over to the left hand"));
    }
}
