//! The four VoxAct-B tasks. This module names them and owns their fixed
//! parameters (instruction templates, voxel-crop half-widths); the scene
//! builders, experts and success checks live in one submodule per task
//! (`docs/tasks.md` describes each), with shared helpers in `common`.

use rand_chacha::ChaCha8Rng;

pub mod common;
pub mod hand_over_item;
pub mod open_drawer;
pub mod open_jar;
pub mod put_item_in_drawer;

use crate::action::KeyframeAction;
use crate::arm::Side;
use crate::error::{Result, SimError};
use crate::scene::Scene;

/// The behaviour of one task: what it puts in the scene, when it is solved,
/// and how its scripted expert acts. One implementation per task module.
pub trait Task: Send + Sync {
    fn kind(&self) -> TaskKind;

    /// Adds the task's objects to a freshly built scene (both arms at home),
    /// sampling the episode's variation from `rng`.
    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()>;

    /// Whether the episode's goal holds in the current state, by the
    /// reference benchmark's own check.
    fn success(&self, scene: &Scene, acting: Side) -> bool;

    /// A stricter check beside the reference's (`docs/tasks.md` says what
    /// each adds): what the instruction asks for beyond what the reference
    /// measures. Implies `success`.
    fn success_strict(&self, scene: &Scene, acting: Side) -> bool;

    /// Name of the task-relevant object (centre of the voxel crop).
    fn task_object(&self) -> &str;

    /// The scripted expert's next keyframe, `None` once its plan is done.
    fn expert_action(&mut self, scene: &Scene, acting: Side, step: usize)
        -> Option<KeyframeAction>;
}

/// Options of a task's scene that are not part of the reference benchmark.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TaskOptions {
    /// open_jar only: the lid is screwed on (a revolute joint with friction)
    /// until turned 90 degrees anti-clockwise. The reference has no thread,
    /// so this is off by default.
    pub jar_thread: bool,
}

impl TaskOptions {
    /// Checks the options against the task they are for.
    pub fn validate(&self, kind: TaskKind) -> Result<()> {
        if self.jar_thread && kind != TaskKind::OpenJar {
            return Err(SimError::InvalidArgument(format!(
                "jar_thread applies to open_jar only, not to {}",
                kind.name()
            )));
        }
        Ok(())
    }
}

/// The implementation of `kind`.
pub fn make(kind: TaskKind, options: TaskOptions) -> Box<dyn Task> {
    match kind {
        TaskKind::OpenJar => Box::new(open_jar::OpenJar::new(options)),
        TaskKind::OpenDrawer => Box::new(open_drawer::OpenDrawer::default()),
        TaskKind::PutItemInDrawer => Box::new(put_item_in_drawer::PutItemInDrawer::default()),
        TaskKind::HandOverItem => Box::new(hand_over_item::HandOverItem::default()),
    }
}

/// One of the four benchmark tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskKind {
    OpenJar,
    OpenDrawer,
    PutItemInDrawer,
    HandOverItem,
}

impl TaskKind {
    pub const ALL: [TaskKind; 4] = [
        TaskKind::OpenJar,
        TaskKind::OpenDrawer,
        TaskKind::PutItemInDrawer,
        TaskKind::HandOverItem,
    ];

    /// Snake-case name used on the command line and in datasets.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::OpenJar => "open_jar",
            TaskKind::OpenDrawer => "open_drawer",
            TaskKind::PutItemInDrawer => "put_item_in_drawer",
            TaskKind::HandOverItem => "hand_over_item",
        }
    }

    /// The gymnasium id registered for the task.
    pub fn env_id(self) -> &'static str {
        match self {
            TaskKind::OpenJar => "BimanualOpenJar-v0",
            TaskKind::OpenDrawer => "BimanualOpenDrawer-v0",
            TaskKind::PutItemInDrawer => "BimanualPutItemInDrawer-v0",
            TaskKind::HandOverItem => "BimanualHandOverItem-v0",
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|t| t.name() == name || t.env_id() == name)
            .ok_or_else(|| SimError::UnknownTask {
                name: name.to_string(),
                valid: Self::ALL.map(|t| t.name()).join(", "),
            })
    }

    /// Half-width (m) of VoxAct-B's voxel crop around the task object.
    pub fn crop_half_width(self) -> f64 {
        match self {
            TaskKind::OpenJar => 0.3,
            _ => 0.4,
        }
    }

    /// Whether the task's mirror image (world y -> -y, the two arms swapped) is another task:
    /// open_jar's lid unscrews anti-clockwise, and its mirror image turns clockwise. The others'
    /// scenes and success tests are symmetric about the xz plane, so a mirrored demo of them is a
    /// demo of the same task with the hands' roles swapped (the policies' mirror augmentation).
    pub fn chiral(self) -> bool {
        matches!(self, TaskKind::OpenJar)
    }

    /// The episode's language instruction, naming both hands.
    pub fn instruction(self, acting: Side) -> String {
        let stab = acting.other().name();
        let act = acting.name();
        match self {
            TaskKind::OpenJar => format!(
                "grasp the jar with {stab} hand and grasp the lid of the jar with {act} hand to unscrew it in an anti_clockwise direction until it is removed from the jar"
            ),
            TaskKind::OpenDrawer => format!("hold the drawer with {stab} hand and open the bottom drawer with {act} hand"),
            TaskKind::PutItemInDrawer => {
                format!("open the top drawer with {stab} hand and put the item in the top drawer with {act} hand")
            }
            TaskKind::HandOverItem => format!("grasp the block with {stab} hand and hand it over to the {act} hand"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_valid_ones() {
        for t in TaskKind::ALL {
            assert_eq!(TaskKind::parse(t.name()).unwrap(), t);
            assert_eq!(TaskKind::parse(t.env_id()).unwrap(), t);
        }
        let e = TaskKind::parse("open_door").unwrap_err().to_string();
        assert!(
            e.contains("open_door") && e.contains("hand_over_item"),
            "{e}"
        );
    }

    #[test]
    fn only_open_jar_is_chiral() {
        let chiral: Vec<&str> = TaskKind::ALL
            .into_iter()
            .filter(|t| t.chiral())
            .map(|t| t.name())
            .collect();
        assert_eq!(chiral, ["open_jar"]);
    }

    #[test]
    fn instructions_swap_hands() {
        let l = TaskKind::OpenDrawer.instruction(Side::Right);
        assert_eq!(
            l,
            "hold the drawer with left hand and open the bottom drawer with right hand"
        );
        let r = TaskKind::OpenDrawer.instruction(Side::Left);
        assert_eq!(
            r,
            "hold the drawer with right hand and open the bottom drawer with left hand"
        );
    }
}
