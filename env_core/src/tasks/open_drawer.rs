//! open_drawer: the stabilizing arm holds the cabinet by the grip on its top,
//! the acting arm grasps the bottom drawer's handle and pulls it open.
//!
//! The cabinet (shared with put_item_in_drawer) is a dynamic carcass resting on
//! the table with friction, with three drawers on prismatic joints (limits
//! [0, travel], friction from a zero-velocity motor of bounded force). In this
//! task the drawers run stiffly: their friction exceeds the carcass's sliding
//! friction on the table, so pulling a drawer of an unheld cabinet drags the
//! whole cabinet instead of opening the drawer.

use std::f64::consts::{FRAC_PI_8, PI};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use rapier3d::prelude::{PrismaticJointBuilder, RigidBodyHandle};

use super::common::{
    approaches, at, horizontal_pinch, sample_offset, sample_position, sample_scale, shifted, tcp,
    top_down_at, Material, Part, Script, Waypoint, DRAWER_NOISE,
};
use super::{Task, TaskKind};
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene};
use crate::sim::KeyframeAction;

/// Carcass outer size at scale 1 (m): width (cabinet y), depth (cabinet x).
pub const CABINET_WIDTH: f64 = 0.26;
pub const CABINET_DEPTH: f64 = 0.22;
/// Panel thickness and drawer bay height (m); three bays stacked.
const PANEL: f64 = 0.012;
const BAY: f64 = 0.085;
/// The carcass stands on a plinth (a frame of panels) this tall (m): a level
/// hand needs its TCP 6 cm above the table (its wrist is a 4.5 cm cylinder
/// around the hand axis), and the bottom handle must be reachable with noise.
const PLINTH: f64 = 0.03;
/// Carcass height without the grip: plinth, bottom, two shelves, top panel,
/// three bays.
pub const CABINET_HEIGHT: f64 = PLINTH + 4.0 * PANEL + 3.0 * BAY;
/// Gap between a drawer and its bay (m).
const CLEARANCE: f64 = 0.003;
/// Drawer front thickness, wall thickness and wall height (m).
const DRAWER_FRONT: f64 = 0.012;
const DRAWER_WALL: f64 = 0.008;
const DRAWER_WALL_HEIGHT: f64 = 0.06;
/// Handle: a vertical bar `HANDLE_OFFSET` in front of the drawer face, on two
/// stubs, so that a hand pointing into the drawer with level fingers (only 5 cm
/// tall, unlike the 20 cm finger span) closes on it even on the bottom drawer.
const HANDLE_OFFSET: f64 = 0.035;
const HANDLE_HALF: [f64; 3] = [0.006, 0.006, 0.035];
/// Grip on the top panel for the stabilizing hand: a bar along the cabinet's
/// depth, pinched across its 2 cm width, its centre `GRIP_X` in front of the
/// top's centre (nearer the robots: a top-down hand reaches less far).
const GRIP_HALF: [f64; 3] = [0.05, 0.01, 0.015];
const GRIP_X: f64 = 0.05;
/// Drawer travel (m): the prismatic joint's upper limit.
pub const DRAWER_TRAVEL: f64 = 0.16;
/// Light wood: the carcass weighs about 2.3 kg, each drawer about 0.37 kg.
const WOOD: Material = Material { density: 400.0, friction: 0.5 };
const CABINET_COLOR: [f32; 3] = [0.55, 0.42, 0.3];
const DRAWER_COLOR: [f32; 3] = [0.72, 0.6, 0.45];
/// Drawer friction of this task (N), above the cabinet's sliding friction on
/// the table (Rapier averages the coefficients: 0.65 x 3.4 kg x 9.81 = 22 N).
pub const STIFF_DRAWER_FRICTION: f64 = 30.0;
/// Success: the bottom drawer opened more than this (m).
pub const OPENED: f64 = 0.07;

/// Cabinet placement (world x, y of the footprint centre, m) and the yaw
/// range magnitude (the front turns towards the acting arm). This task's
/// cabinet stands near enough for a top-down hand to reach its top.
const CABINET_X: [f64; 2] = [0.5, 0.58];
const CABINET_Y: [f64; 2] = [-0.12, 0.12];
const MAX_YAW: f64 = FRAC_PI_8;

/// Expert distances (m): approach, and how far it pulls the drawer.
const APPROACH: f64 = 0.1;
const PULL: f64 = 0.12;
/// The handle approaches the expert considers: `APPROACH_TURNS` yaws from
/// straight into the drawer to `MAX_APPROACH_TURN` (rad) towards the arm.
const APPROACH_TURNS: usize = 3;
const MAX_APPROACH_TURN: f64 = 0.8;

/// The three drawers, bottom first (their bay index).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drawer {
    Bottom,
    Middle,
    Top,
}

impl Drawer {
    pub const ALL: [Drawer; 3] = [Drawer::Bottom, Drawer::Middle, Drawer::Top];

    pub fn name(self) -> &'static str {
        match self {
            Drawer::Bottom => "drawer_bottom",
            Drawer::Middle => "drawer_middle",
            Drawer::Top => "drawer_top",
        }
    }

    /// What a hand grasping and pulling the drawer touches: its body.
    fn touches(self) -> &'static [&'static str] {
        match self {
            Drawer::Bottom => &["drawer_bottom"],
            Drawer::Middle => &["drawer_middle"],
            Drawer::Top => &["drawer_top"],
        }
    }

    fn bay(self) -> usize {
        self as usize
    }
}

/// A cabinet in the scene. Cabinet frame: origin at the footprint centre on
/// the table, x out of the front (the drawers' opening direction), z up.
/// Drawer frames: origin at the centre of the drawer's face when closed.
pub struct Cabinet {
    pub body: RigidBodyHandle,
    /// Indexed by `Drawer::bay`.
    pub drawers: [RigidBodyHandle; 3],
    pub scale: f64,
}

impl Cabinet {
    /// Samples a placement with its footprint centre at x in `x`, nearer the
    /// arm `near`, the front turned towards the acting arm ([0, pi/8] for the
    /// right arm, [-pi/8, 0] for the left). Returns (x, y, yaw); yaw 0 faces
    /// the robots.
    pub fn sample_placement(
        rng: &mut ChaCha8Rng,
        x: [f64; 2],
        near: Side,
        acting: Side,
    ) -> Result<(f64, f64, f64)> {
        let [x, y] = sample_position(rng, near, x, CABINET_Y, 0.01, |_, _| true)?;
        let yaw = rng.random_range(0.0..MAX_YAW) * if acting == Side::Right { 1.0 } else { -1.0 };
        Ok((x, y, yaw))
    }

    /// Adds the carcass and its three drawers; `drawer_friction` (N) resists
    /// each drawer's motion.
    pub fn build(scene: &mut Scene, x: f64, y: f64, yaw: f64, scale: f64, drawer_friction: f64) -> Self {
        let s = scale;
        let (w, d, h, t) = (CABINET_WIDTH * s, CABINET_DEPTH * s, CABINET_HEIGHT * s, PANEL * s);
        let mut parts = vec![
            Part::slab([-d / 2.0, -w / 2.0, h - t], [d / 2.0, w / 2.0, h]),
            Part::slab([-d / 2.0, -w / 2.0, 0.0], [-d / 2.0 + t, w / 2.0, h]),
            Part::slab([-d / 2.0, -w / 2.0, 0.0], [d / 2.0, -w / 2.0 + t, h]),
            Part::slab([-d / 2.0, w / 2.0 - t, 0.0], [d / 2.0, w / 2.0, h]),
            Part::cuboid([GRIP_X * s, 0.0, h + GRIP_HALF[2] * s], GRIP_HALF.map(|v| v * s)),
        ];
        for k in 0..3 {
            // Bottom panel and the two shelves below the upper bays.
            let z = PLINTH * s + k as f64 * (BAY * s + t);
            parts.push(Part::slab([-d / 2.0, -w / 2.0, z], [d / 2.0, w / 2.0, z + t]));
        }
        let p = PLINTH * s;
        parts.push(Part::slab([d / 2.0 - t, -w / 2.0 + t, 0.0], [d / 2.0, w / 2.0 - t, p]));
        parts.push(Part::slab([-d / 2.0, -w / 2.0 + t, 0.0], [-d / 2.0 + t, w / 2.0 - t, p]));
        let pose = Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * (PI + yaw));
        let body = scene.add_compound("cabinet", &pose, &parts, WOOD, CABINET_COLOR, true);
        let drawer_parts = drawer_parts(s);
        let drawers = Drawer::ALL.map(|drawer| {
            let front = Vector3::new(d / 2.0, 0.0, bay_centre(drawer, s));
            let drawer_pose = pose * Isometry3::translation(front.x, front.y, front.z);
            let part =
                scene.add_compound(drawer.name(), &drawer_pose, &drawer_parts, WOOD, DRAWER_COLOR, true);
            let joint = PrismaticJointBuilder::new(Vector::X)
                .local_anchor1(Vector::new(front.x as f32, front.y as f32, front.z as f32))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, (DRAWER_TRAVEL * s) as f32])
                .motor_velocity(0.0, 1e4)
                .motor_max_force(drawer_friction as f32)
                .contacts_enabled(false);
            scene.world.impulse_joints.insert(body, part, joint, true);
            part
        });
        Self { body, drawers, scale }
    }

    pub fn pose(&self, scene: &Scene) -> Isometry3<f64> {
        scene.body_pose(self.body)
    }

    /// How far `drawer` is pulled out of its bay (m).
    pub fn opening(&self, scene: &Scene, drawer: Drawer) -> f64 {
        let rel = self.pose(scene).inverse() * scene.body_pose(self.drawers[drawer.bay()]);
        rel.translation.x - CABINET_DEPTH * self.scale / 2.0
    }

    /// World pose of `drawer`'s handle bar centre, oriented as the drawer.
    pub fn handle(&self, scene: &Scene, drawer: Drawer) -> Isometry3<f64> {
        scene.body_pose(self.drawers[drawer.bay()])
            * Isometry3::translation(HANDLE_OFFSET * self.scale, 0.0, 0.0)
    }

    /// World pose of the top grip's centre, oriented as the cabinet.
    pub fn grip(&self, scene: &Scene) -> Isometry3<f64> {
        let z = (CABINET_HEIGHT + GRIP_HALF[2]) * self.scale;
        self.pose(scene) * Isometry3::translation(GRIP_X * self.scale, 0.0, z)
    }

    /// Whether `p` (world) lies inside `drawer`'s box, between its walls and
    /// below their top edge.
    pub fn in_drawer(&self, scene: &Scene, drawer: Drawer, p: &Point3<f64>) -> bool {
        let s = self.scale;
        let local = scene.body_pose(self.drawers[drawer.bay()]).inverse_transform_point(p);
        let (x0, x1) = (-DRAWER_FRONT * s - drawer_depth(s) + DRAWER_WALL * s, -DRAWER_FRONT * s);
        let half_width = drawer_width(s) / 2.0 - DRAWER_WALL * s;
        let floor = drawer_floor(s);
        local.x > x0
            && local.x < x1
            && local.y.abs() < half_width
            && local.z > floor
            && local.z < floor + DRAWER_WALL_HEIGHT * s
    }

    /// World point `height` above the middle of the part of `drawer`'s floor
    /// that is out of the carcass.
    pub fn exposed_floor_point(&self, scene: &Scene, drawer: Drawer, height: f64) -> Point3<f64> {
        let s = self.scale;
        let x = -(DRAWER_FRONT * s + self.opening(scene, drawer)) / 2.0;
        scene.body_pose(self.drawers[drawer.bay()]) * Point3::new(x, 0.0, drawer_floor(s) + height)
    }

    /// Whether the TCP of `side` is over the cabinet's top panel, holding it.
    pub fn held_on_top(&self, scene: &Scene, side: Side) -> bool {
        let s = self.scale;
        let p = self.pose(scene).inverse_transform_point(&Point3::from(tcp(scene, side).translation.vector));
        scene.held_object(side) == Some("cabinet")
            && p.z > CABINET_HEIGHT * s
            && p.x.abs() < CABINET_DEPTH * s / 2.0
            && p.y.abs() < CABINET_WIDTH * s / 2.0
    }

    /// The expert's candidate plans for `side` to grasp `drawer`'s handle and
    /// pull it `pull` further out: start-state noise, pre-grasp, grasp, pull.
    /// The hand is level and closes across the vertical bar; it may point
    /// straight into the drawer or turn up to `MAX_APPROACH_TURN` towards
    /// the arm's base (a hand pointing straight away from the robots near the
    /// table puts the wrist on top of the base), either wrist.
    pub fn handle_plans(
        &self,
        scene: &Scene,
        side: Side,
        drawer: Drawer,
        noise: Vector3<f64>,
        pull: f64,
    ) -> Vec<Vec<Waypoint>> {
        let handle = self.handle(scene, drawer);
        let out = handle.rotation * Vector3::x();
        let from_base = handle.translation.vector - base_pose(side).translation.vector;
        let towards_base = (-out).cross(&from_base).z.signum();
        let mut plans = Vec::new();
        for k in 0..APPROACH_TURNS {
            let turn = towards_base * MAX_APPROACH_TURN * k as f64 / (APPROACH_TURNS - 1) as f64;
            let approach_yaw = (-out.y).atan2(-out.x) + turn;
            let back = -Vector3::new(approach_yaw.cos(), approach_yaw.sin(), 0.0) * APPROACH;
            for up in [true, false] {
                let grasp = at(handle.translation.vector, horizontal_pinch(approach_yaw, up));
                let touches = drawer.touches();
                let rest = vec![
                    Waypoint::contact(side, grasp, false, touches),
                    Waypoint::contact(side, shifted(&grasp, out * pull), false, touches),
                ];
                plans.extend(approaches(side, &shifted(&grasp, back), noise, rest));
            }
        }
        plans
    }

    /// The expert's candidate plans for `side` to take the top grip from
    /// above, fingers across it (either of the two yaws): start-state noise,
    /// pre-grasp, grasp.
    pub fn grip_plans(&self, scene: &Scene, side: Side, noise: Vector3<f64>) -> Vec<Vec<Waypoint>> {
        let grip = self.grip(scene);
        let along = grip.rotation * Vector3::x();
        let yaw = along.y.atan2(along.x);
        [yaw, yaw + PI]
            .iter()
            .flat_map(|&yaw| {
                let grasp = top_down_at(grip.translation.vector, yaw);
                approaches(
                    side,
                    &shifted(&grasp, Vector3::z() * APPROACH),
                    noise,
                    vec![Waypoint::contact(side, grasp, false, &["cabinet"])],
                )
            })
            .collect()
    }
}

fn bay_centre(drawer: Drawer, s: f64) -> f64 {
    (PLINTH + PANEL) * s + drawer.bay() as f64 * (BAY + PANEL) * s + BAY * s / 2.0
}

/// Outer width of a drawer (m, scaled).
fn drawer_width(s: f64) -> f64 {
    (CABINET_WIDTH - 2.0 * PANEL - 2.0 * CLEARANCE) * s
}

/// Depth of a drawer's box behind its front (m, scaled): it clears the back panel.
fn drawer_depth(s: f64) -> f64 {
    (CABINET_DEPTH - PANEL - DRAWER_FRONT - 2.0 * CLEARANCE) * s
}

/// Height of a drawer's floor (its top face) in the drawer frame (m, scaled).
fn drawer_floor(s: f64) -> f64 {
    (-BAY / 2.0 + CLEARANCE + DRAWER_WALL) * s
}

/// Front, floor, sides, back and handle of a drawer, in the drawer frame.
fn drawer_parts(s: f64) -> Vec<Part> {
    let (fw, fh) = (drawer_width(s), (BAY - 2.0 * CLEARANCE) * s);
    let (tf, tw, dd, hd) = (DRAWER_FRONT * s, DRAWER_WALL * s, drawer_depth(s), DRAWER_WALL_HEIGHT * s);
    let bottom = -fh / 2.0;
    let back = -tf - dd;
    let top = drawer_floor(s) + hd;
    let [hx, hy, hz] = HANDLE_HALF.map(|v| v * s);
    let ho = HANDLE_OFFSET * s;
    vec![
        Part::slab([-tf, -fw / 2.0, -fh / 2.0], [0.0, fw / 2.0, fh / 2.0]),
        Part::slab([back, -fw / 2.0, bottom], [-tf, fw / 2.0, drawer_floor(s)]),
        Part::slab([back, -fw / 2.0, bottom], [-tf, -fw / 2.0 + tw, top]),
        Part::slab([back, fw / 2.0 - tw, bottom], [-tf, fw / 2.0, top]),
        Part::slab([back, -fw / 2.0, bottom], [back + tw, fw / 2.0, top]),
        Part::cuboid([ho, 0.0, 0.0], [hx, hy, hz]),
        // Stubs joining the bar's ends to the front.
        Part::slab([0.0, -hy, hz - 2.0 * hx], [ho - hx, hy, hz]),
        Part::slab([0.0, -hy, -hz], [ho - hx, hy, -hz + 2.0 * hx]),
    ]
}

#[derive(Default)]
pub struct OpenDrawer {
    cabinet: Option<Cabinet>,
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl OpenDrawer {
    /// The expert's phases: the stabilizing arm takes the top grip, then the
    /// acting arm grasps the bottom handle and pulls.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        let cabinet = self.cabinet.as_ref()?;
        let stab = acting.other();
        match k {
            0 => Some(cabinet.grip_plans(scene, stab, self.noise[stab.index()])),
            1 => Some(cabinet.handle_plans(
                scene,
                acting,
                Drawer::Bottom,
                self.noise[acting.index()],
                PULL * cabinet.scale,
            )),
            _ => None,
        }
    }
}

impl Task for OpenDrawer {
    fn kind(&self) -> TaskKind {
        TaskKind::OpenDrawer
    }

    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()> {
        let scale = sample_scale(rng);
        let (x, y, yaw) = Cabinet::sample_placement(rng, CABINET_X, acting, acting)?;
        self.noise = [sample_offset(rng, DRAWER_NOISE), sample_offset(rng, DRAWER_NOISE)];
        self.cabinet = Some(Cabinet::build(scene, x, y, yaw, scale, STIFF_DRAWER_FRICTION));
        Ok(())
    }

    fn success(&self, scene: &Scene, acting: Side) -> bool {
        let Some(c) = &self.cabinet else { return false };
        c.opening(scene, Drawer::Bottom) > OPENED && c.held_on_top(scene, acting.other())
    }

    fn task_object(&self) -> &str {
        "cabinet"
    }

    fn expert_action(&mut self, scene: &Scene, acting: Side, step: usize) -> Option<KeyframeAction> {
        let mut script = std::mem::take(&mut self.script);
        let action = script.action(scene, step, |k, scene| self.phase(k, scene, acting));
        self.script = script;
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::HOME_Q;

    /// Rapier averages the two friction coefficients of a contact by default.
    const TABLE_FRICTION: f64 = 0.8;

    #[test]
    fn stiff_drawers_outpull_the_cabinets_sliding_friction_and_smooth_ones_do_not() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.55, 0.0, 0.0, 1.0, STIFF_DRAWER_FRICTION);
        let mass: f64 = std::iter::once(cabinet.body)
            .chain(cabinet.drawers)
            .map(|b| scene.world.bodies[b].mass() as f64)
            .sum();
        let sliding = (WOOD.friction + TABLE_FRICTION) / 2.0 * mass * 9.81;
        println!("cabinet {mass:.2} kg, sliding friction {sliding:.1} N");
        assert!(sliding < 0.8 * STIFF_DRAWER_FRICTION, "{sliding} N");
        assert!(sliding > 3.0 * crate::tasks::put_item_in_drawer::SMOOTH_DRAWER_FRICTION, "{sliding} N");
    }

    #[test]
    fn drawers_open_within_their_travel_and_hold_items() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.55, 0.0, 0.3, 0.95, 0.0);
        for _ in 0..120 {
            scene.step();
        }
        for d in Drawer::ALL {
            assert!(cabinet.opening(&scene, d).abs() < 1e-3, "{d:?} starts closed");
        }
        // Pushed hard outwards, a frictionless drawer stops at its travel.
        let top = cabinet.drawers[Drawer::Top.bay()];
        let out = cabinet.handle(&scene, Drawer::Top).rotation * Vector3::x();
        for _ in 0..240 {
            scene.world.bodies[top].add_force(crate::convert::to_vector(&(out * 20.0)), true);
            scene.step();
        }
        let opening = cabinet.opening(&scene, Drawer::Top);
        assert!((opening - DRAWER_TRAVEL * 0.95).abs() < 0.005, "opening {opening}");
        let inside = cabinet.exposed_floor_point(&scene, Drawer::Top, 0.02);
        assert!(cabinet.in_drawer(&scene, Drawer::Top, &inside));
        let above = inside + Vector3::z() * 0.1;
        assert!(!cabinet.in_drawer(&scene, Drawer::Top, &above));
        assert!(!cabinet.in_drawer(&scene, Drawer::Middle, &inside));
    }
}
