//! State snapshots of a `Sim` (the `sim` module) as bytes, restored bit for bit.
//!
//! The simulation is deterministic for its inputs (same seed and calls, same state to the
//! bit, on the same machine), so a snapshot stores the inputs of the episode so far rather than
//! Rapier's internal buffers: the task and its options, the reset's seed and acting arm, the
//! camera image size, the episode's voxel crop, and every call that changed the state since the
//! reset (keyframe steps, physics steps, expert queries, which advance the expert's script).
//! Restoring resets and replays them, which reproduces everything the physics, the planners'
//! RNG and the expert hold, including contact impulses and held grasps. It costs what the
//! episode cost so far (a keyframe episode: under a second), and the bytes stay small.
//!
//! Not part of the state: the frame recorder's buffered frames and camera captures (a
//! recording starts after a reset), and the motion tunables (`Sim::motion`, fixed here).

use crate::action::{ArmAction, KeyframeAction};
use crate::arm::Side;
use crate::error::{Result, SimError};
use crate::tasks::{TaskKind, TaskOptions};

const MAGIC: &[u8; 8] = b"BIMSIM\x00\x01";

/// One state-changing call since the reset.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    Step(KeyframeAction),
    Physics(u64),
    Expert,
}

/// Everything a restore needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    pub task: TaskKind,
    pub options: TaskOptions,
    pub seed: u64,
    pub acting: Side,
    pub image_size: (u32, u32),
    pub crop_centre: Option<[f32; 3]>,
    pub ops: Vec<Op>,
}

impl Snapshot {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        let name = self.task.name().as_bytes();
        out.push(name.len() as u8);
        out.extend_from_slice(name);
        out.push(self.options.jar_thread as u8);
        out.extend(self.seed.to_le_bytes());
        out.push(self.acting.index() as u8);
        out.extend(self.image_size.0.to_le_bytes());
        out.extend(self.image_size.1.to_le_bytes());
        match self.crop_centre {
            Some(c) => {
                out.push(1);
                c.iter().for_each(|v| out.extend(v.to_le_bytes()));
            }
            None => out.push(0),
        }
        out.extend((self.ops.len() as u64).to_le_bytes());
        for op in &self.ops {
            match op {
                Op::Step(a) => {
                    out.push(0);
                    for arm in &a.arms {
                        arm.position
                            .iter()
                            .for_each(|v| out.extend(v.to_le_bytes()));
                        arm.quaternion
                            .iter()
                            .for_each(|v| out.extend(v.to_le_bytes()));
                        out.push(arm.gripper_open as u8);
                        out.push(arm.ignore_collisions as u8);
                    }
                }
                Op::Physics(n) => {
                    out.push(1);
                    out.extend(n.to_le_bytes());
                }
                Op::Expert => out.push(2),
            }
        }
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(MAGIC.len())? != MAGIC {
            return Err(bad("it does not start with this version's magic bytes"));
        }
        let n = r.u8()? as usize;
        let name =
            std::str::from_utf8(r.take(n)?).map_err(|_| bad("the task name is not UTF-8"))?;
        let task = TaskKind::parse(name)?;
        let options = TaskOptions {
            jar_thread: r.flag()?,
        };
        let seed = r.u64()?;
        let acting = match r.u8()? {
            0 => Side::Left,
            1 => Side::Right,
            v => return Err(bad(&format!("acting arm {v}"))),
        };
        let image_size = (r.u32()?, r.u32()?);
        let crop_centre = if r.flag()? {
            Some([r.f32()?, r.f32()?, r.f32()?])
        } else {
            None
        };
        let count = r.u64()?;
        let mut ops = Vec::new();
        for _ in 0..count {
            ops.push(match r.u8()? {
                0 => {
                    let mut arm = || -> Result<ArmAction> {
                        Ok(ArmAction {
                            position: [r.f64()?, r.f64()?, r.f64()?],
                            quaternion: [r.f64()?, r.f64()?, r.f64()?, r.f64()?],
                            gripper_open: r.flag()?,
                            ignore_collisions: r.flag()?,
                        })
                    };
                    let left = arm()?;
                    let right = arm()?;
                    Op::Step(KeyframeAction {
                        arms: [left, right],
                    })
                }
                1 => Op::Physics(r.u64()?),
                2 => Op::Expert,
                t => return Err(bad(&format!("unknown operation tag {t}"))),
            });
        }
        if r.at != bytes.len() {
            return Err(bad("there are bytes after the last operation"));
        }
        Ok(Self {
            task,
            options,
            seed,
            acting,
            image_size,
            crop_centre,
            ops,
        })
    }
}

fn bad(why: &str) -> SimError {
    SimError::InvalidArgument(format!("not a simulator state from this version: {why}"))
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| bad("it ends early"))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    fn flag(&mut self) -> Result<bool> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(bad(&format!("a flag byte is {v}"))),
        }
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
}
