//! open_drawer: the stabilizing arm closes its gripper in the air and rests it
//! on the cabinet top; the acting arm closes its fingers on the bottom drawer's
//! handle bar and pulls the drawer open.
//!
//! The cabinet (shared with put_item_in_drawer) is the reference's: a carcass
//! on four legs, three drawers on prismatic joints (limits [0, travel],
//! friction from a zero-velocity motor of bounded force), horizontal bar
//! handles. Nothing of it is graspable (as in the reference): the fingers hold
//! a handle by their 70 N squeeze and friction, and a hand rests on the top.

use std::f64::consts::{FRAC_PI_8, PI};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use rapier3d::prelude::{
    Group, InteractionGroups, InteractionTestMode, PrismaticJointBuilder, RigidBodyHandle,
};

use super::common::{
    approaches, at, first_feasible, noise_phase, sample_noise, sample_scale, shifted, top_down_at,
    vertical_pinch, Material, Part, Script, Waypoint, DRAWER_NOISE_XY, DRAWER_NOISE_Z,
};
use super::{Task, TaskKind};
use crate::action::KeyframeAction;
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene};

/// Carcass outer size at scale 1 (m): width (cabinet y), depth (cabinet x),
/// height (without the legs). The reference: 0.375 x 0.375 x 0.377 on 9.3 cm
/// legs, top at 0.466.
pub const CABINET_WIDTH: f64 = 0.375;
pub const CABINET_DEPTH: f64 = 0.375;
pub const CARCASS_HEIGHT: f64 = 0.373;
pub const LEG_HEIGHT: f64 = 0.093;
/// Height of the cabinet top above the floor (m, scale 1).
pub const CABINET_HEIGHT: f64 = LEG_HEIGHT + CARCASS_HEIGHT;
/// Square legs at the corners (m).
const LEG_SIDE: f64 = 0.03;
/// Panel thickness (m); three drawer bays stacked between four panels.
const PANEL: f64 = 0.005;
const BAY: f64 = (CARCASS_HEIGHT - 4.0 * PANEL) / 3.0;
/// Gaps between a drawer and its bay (m): sides, top and bottom, back.
const SIDE_CLEARANCE: f64 = 0.0045;
const HEIGHT_CLEARANCE: f64 = 0.001;
const BACK_CLEARANCE: f64 = 0.003;
/// Drawer front thickness, wall and floor thickness (m). The walls are as
/// tall as the front (the reference's 11.8 cm).
const DRAWER_FRONT: f64 = 0.012;
const DRAWER_WALL: f64 = 0.006;
/// Handle: a horizontal bar along the drawer's width, its axis
/// `HANDLE_PROUD` in front of the face and `HANDLE_RAISE` above the front's
/// centre (the bottom one 0.163 m above the floor), on two end stubs.
pub const HANDLE_RADIUS: f64 = 0.0075;
pub const HANDLE_HALF_LENGTH: f64 = 0.0375;
pub const HANDLE_PROUD: f64 = 0.016;
pub const HANDLE_RAISE: f64 = 0.006;
const STUB: f64 = 0.008;
/// Collision groups of the drawers: members of their own group, which they filter out.
const DRAWER_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_2,
    Group::ALL.difference(Group::GROUP_2),
    InteractionTestMode::And,
);

/// Drawer travel (m): the prismatic joint's upper limit.
pub const DRAWER_TRAVEL: f64 = 0.30;
/// The carcass weighs the reference's 5.3 kg (its density follows from the
/// panels' volume); drawers are light wood (about 1 kg each).
pub const CARCASS_MASS: f64 = 5.3;
const DRAWER_DENSITY: f64 = 500.0;
const WOOD_FRICTION: f64 = 0.5;
const CABINET_COLOR: [f32; 3] = [0.55, 0.42, 0.3];
const DRAWER_COLOR: [f32; 3] = [0.72, 0.6, 0.45];
const HANDLE_COLOR: [f32; 3] = [0.3, 0.3, 0.32];
/// Drawer friction of this task (N), above the cabinet's sliding friction on
/// the table (Rapier averages the coefficients: 0.65 x 8.2 kg x 9.81 = 52 N),
/// so that pulling a drawer of an unheld cabinet drags the cabinet, and well
/// below what a hand pressing on the top adds to it (a 50 N press: 0.65 x
/// 50 N more on the table and 0.75 x 50 N under the fingertips).
pub const STIFF_DRAWER_FRICTION: f64 = 60.0;
/// Success: the bottom drawer opened more than this (m).
pub const OPENED: f64 = 0.07;
/// The hold volume on the top: a fingertip between these heights above the
/// top panel (m), over its footprint.
pub const HOLD_VOLUME_Z: [f64; 2] = [-0.01, 0.02];

/// Cabinet placement (world x, y of the footprint centre, m) and the yaw
/// range magnitude (the front turns towards the acting arm).
pub const CABINET_X: [f64; 2] = [0.58, 0.66];
pub const CABINET_Y: [f64; 2] = [-0.06, 0.06];
pub const MAX_YAW: f64 = FRAC_PI_8;

/// Expert distances (m): approach, how far it pulls the bottom drawer, and
/// how high above the top the stabilizing TCP is commanded to rest. The
/// fingertips reach 9 mm beyond the TCP, so they are commanded 7 mm into the
/// top and the stiff arm presses with about 50 N (measured); the reference
/// rests its TCP ~7 mm above. With 35 N (4 mm) the cabinet still slid up to
/// 2 cm under the hand during the pull, with 15 N (7 mm) it slid freely.
const APPROACH: f64 = 0.1;
const PULL: f64 = 0.12;
pub const REST_TCP_ABOVE_TOP: f64 = 0.002;
/// The handle approaches the expert considers: `APPROACH_TURNS` yaws from
/// straight into the drawer to `MAX_APPROACH_TURN` (rad) towards the arm.
const APPROACH_TURNS: usize = 3;
const MAX_APPROACH_TURN: f64 = 0.6;
/// Where on the top the stabilizing hand may rest (cabinet frame x, y, m at
/// scale 1: its front half, where a hand reaches down), and from how high
/// above it comes down (m).
const REST_X: [f64; 2] = [0.12, 0.04];
const REST_Y: [f64; 4] = [-0.12, -0.04, 0.04, 0.12];
const REST_APPROACH: f64 = 0.06;
/// The canonical rest of each stabilizing side (indexed by `Side::index`):
/// cabinet-frame x, y (m at scale 1) and the hand's quarter turn from the
/// cabinet's yaw, as the reference's one waypoint on the top. Each is the
/// spot, on its arm's side of the top, that the planner found feasible for
/// every sampled placement (80 episodes, seeds 1000-1039, both arms); the
/// other spots are fallbacks, nearest first.
pub const REST_CANONICAL: [(f64, f64, usize); 2] = [(0.04, -0.12, 1), (0.12, 0.04, 0)];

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
    /// The carcass's pose when built.
    pub start: Isometry3<f64>,
}

impl Cabinet {
    /// Samples a placement: the footprint centre uniform in `x` x `y`, the front turned by up to pi/8 towards `towards` (yaw in
    /// [0, pi/8] for the right arm, [-pi/8, 0] for the left). Returns (x, y, yaw);
    /// yaw 0 faces the robots.
    pub fn sample_placement(
        rng: &mut ChaCha8Rng,
        x: [f64; 2],
        y: [f64; 2],
        towards: Side,
    ) -> (f64, f64, f64) {
        let cx = rng.random_range(x[0]..x[1]);
        let cy = rng.random_range(y[0]..y[1]);
        let yaw = rng.random_range(0.0..MAX_YAW) * if towards == Side::Right { 1.0 } else { -1.0 };
        (cx, cy, yaw)
    }

    /// Adds the carcass and its three drawers; `drawer_friction` (N) resists
    /// each drawer's motion.
    pub fn build(
        scene: &mut Scene,
        x: f64,
        y: f64,
        yaw: f64,
        scale: f64,
        drawer_friction: f64,
    ) -> Self {
        let parts = carcass_parts(scale);
        let volume: f64 = parts.iter().map(Part::volume).sum();
        let wood = Material {
            density: CARCASS_MASS / volume,
            friction: WOOD_FRICTION,
        };
        let pose = Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * (PI + yaw));
        let body = scene.add_compound("cabinet", &pose, &parts, wood, CABINET_COLOR, false);
        let drawer_parts = drawer_parts(scale);
        let handle_parts = drawer_parts.len() - 3;
        let drawer_wood = Material {
            density: DRAWER_DENSITY,
            friction: WOOD_FRICTION,
        };
        let drawers = Drawer::ALL.map(|drawer| {
            let front = Vector3::new(CABINET_DEPTH * scale / 2.0, 0.0, bay_centre(drawer, scale));
            let drawer_pose = pose * Isometry3::translation(front.x, front.y, front.z);
            let part = scene.add_compound(
                drawer.name(),
                &drawer_pose,
                &drawer_parts,
                drawer_wood,
                DRAWER_COLOR,
                false,
            );
            let colliders = scene
                .object_of_body(part)
                .map(|o| o.colliders.clone())
                .unwrap_or_default();
            for c in colliders.iter().skip(handle_parts) {
                scene.set_color(*c, HANDLE_COLOR);
            }
            // Neighbouring drawers share a bay wall's plane: left to collide, their walls
            // press on each other (30 contact pairs, ~115 solver contacts, a third of a
            // step's time), and friction drags a drawer's neighbours along when it slides.
            // In the reference the carcass's rails keep them apart; here the drawers
            // simply ignore each other, and still meet the arms, the items and the table.
            for c in &colliders {
                if let Some(collider) = scene.world.colliders.get_mut(*c) {
                    collider.set_collision_groups(DRAWER_GROUPS);
                }
            }
            let joint = PrismaticJointBuilder::new(Vector::X)
                .local_anchor1(Vector::new(front.x as f32, front.y as f32, front.z as f32))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, (DRAWER_TRAVEL * scale) as f32])
                .motor_velocity(0.0, 1e4)
                .motor_max_force(drawer_friction as f32)
                .contacts_enabled(false);
            scene.world.impulse_joints.insert(body, part, joint, true);
            part
        });
        Self {
            body,
            drawers,
            scale,
            start: pose,
        }
    }

    pub fn pose(&self, scene: &Scene) -> Isometry3<f64> {
        scene.body_pose(self.body)
    }

    /// How far the carcass has moved on the table since it was built (m).
    pub fn displacement(&self, scene: &Scene) -> f64 {
        (self.pose(scene).translation.vector - self.start.translation.vector)
            .xy()
            .norm()
    }

    /// How far `drawer` is pulled out of its bay (m).
    pub fn opening(&self, scene: &Scene, drawer: Drawer) -> f64 {
        let rel = self.pose(scene).inverse() * scene.body_pose(self.drawers[drawer.bay()]);
        rel.translation.x - CABINET_DEPTH * self.scale / 2.0
    }

    /// World pose of `drawer`'s handle bar centre, oriented as the drawer.
    pub fn handle(&self, scene: &Scene, drawer: Drawer) -> Isometry3<f64> {
        let s = self.scale;
        scene.body_pose(self.drawers[drawer.bay()])
            * Isometry3::translation(HANDLE_PROUD * s, 0.0, HANDLE_RAISE * s)
    }

    /// Height of the top panel's upper face in the cabinet frame (m).
    pub fn top(&self) -> f64 {
        CABINET_HEIGHT * self.scale
    }

    /// Whether `p` (world) lies inside `drawer`'s box, between its walls and
    /// below their top edge.
    pub fn in_drawer(&self, scene: &Scene, drawer: Drawer, p: &Point3<f64>) -> bool {
        let s = self.scale;
        let local = scene
            .body_pose(self.drawers[drawer.bay()])
            .inverse_transform_point(p);
        let (x0, x1) = (-drawer_depth(s) + DRAWER_WALL * s, -DRAWER_FRONT * s);
        let half_width = drawer_width(s) / 2.0 - DRAWER_WALL * s;
        let floor = drawer_floor(s);
        local.x > x0
            && local.x < x1
            && local.y.abs() < half_width
            && local.z > floor
            && local.z < front_height(s) / 2.0
    }

    /// Height of a drawer's walls above its floor (m).
    pub fn wall_height(&self) -> f64 {
        front_height(self.scale) - DRAWER_WALL * self.scale
    }

    /// World point `height` above the middle of the part of `drawer`'s floor
    /// that is out of the carcass.
    pub fn exposed_floor_point(&self, scene: &Scene, drawer: Drawer, height: f64) -> Point3<f64> {
        let s = self.scale;
        let x = -(DRAWER_FRONT * s + self.opening(scene, drawer)) / 2.0;
        scene.body_pose(self.drawers[drawer.bay()]) * Point3::new(x, 0.0, drawer_floor(s) + height)
    }

    /// The reference's hold: some fingertip of `side` inside the hold volume
    /// on the top (over the top panel, `HOLD_VOLUME_Z` around its surface).
    pub fn held_on_top(&self, scene: &Scene, side: Side) -> bool {
        let s = self.scale;
        let frame = self.pose(scene);
        scene.arm(side).fingertips(&scene.world).iter().any(|tip| {
            let p = frame.inverse_transform_point(tip);
            let dz = p.z - self.top();
            p.x.abs() < CABINET_DEPTH * s / 2.0
                && p.y.abs() < CABINET_WIDTH * s / 2.0
                && dz > HOLD_VOLUME_Z[0]
                && dz < HOLD_VOLUME_Z[1]
        })
    }

    /// The expert's candidate plans for `side` to close its fingers on
    /// `drawer`'s handle bar and pull it `pull` further out: pre-grasp,
    /// grasp, pull. The hand is level with its fingers closing vertically
    /// across the bar; it may point straight into the drawer or turn up to
    /// `MAX_APPROACH_TURN` towards the arm's base (a hand pointing straight
    /// away from the robots near the table puts the wrist on top of the
    /// base), either way up.
    pub fn handle_plans(
        &self,
        scene: &Scene,
        side: Side,
        drawer: Drawer,
        pull: f64,
    ) -> Vec<Vec<Waypoint>> {
        self.handle_plans_for(scene, side, drawer, pull, &[true, false])
    }

    /// `handle_plans` one way up only (`up`: the hand's y axis up), as the
    /// reference's grasp waypoint, fixed on the handle. The two ways up are
    /// one grasp with the fingers swapped and the wrist turned half a turn;
    /// an expert choosing between them by joint motion gives a label whose
    /// roll flips 180 degrees from one placement to the next.
    pub fn handle_plans_one_way_up(
        &self,
        scene: &Scene,
        side: Side,
        drawer: Drawer,
        pull: f64,
        up: bool,
    ) -> Vec<Vec<Waypoint>> {
        self.handle_plans_for(scene, side, drawer, pull, &[up])
    }

    fn handle_plans_for(
        &self,
        scene: &Scene,
        side: Side,
        drawer: Drawer,
        pull: f64,
        ways_up: &[bool],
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
            for &up in ways_up {
                let grasp = at(handle.translation.vector, vertical_pinch(approach_yaw, up));
                let touches = drawer.touches();
                let rest = vec![
                    Waypoint::contact(side, grasp, false, touches),
                    Waypoint::contact(side, shifted(&grasp, out * pull), false, touches),
                ];
                plans.extend(approaches(side, &shifted(&grasp, back), rest));
            }
        }
        plans
    }

    /// The expert's candidate plans for `side` to rest its closed gripper on
    /// the top: pre-pose above a rest point (the gripper closes there, in the
    /// air), then down until the TCP is `REST_TCP_ABOVE_TOP` above the top.
    /// In order of preference: `REST_CANONICAL` first, then the other spots
    /// nearest it, its hand turn before the other.
    pub fn rest_plans(&self, scene: &Scene, side: Side) -> Vec<Vec<Waypoint>> {
        let frame = self.pose(scene);
        let s = self.scale;
        let along = frame.rotation * Vector3::x();
        let yaw = along.y.atan2(along.x);
        let (cx, cy, ck) = REST_CANONICAL[side.index()];
        let mut spots: Vec<(f64, f64, usize)> = REST_X
            .iter()
            .flat_map(|&x| REST_Y.map(|y| (x, y)))
            .flat_map(|(x, y)| [ck, 1 - ck].map(|k| (x, y, k)))
            .collect();
        // A stable sort: equally near spots keep the canonical turn first.
        spots.sort_by(|a, b| {
            let d = |(x, y, _): &(f64, f64, usize)| (x - cx).hypot(y - cy);
            d(a).total_cmp(&d(b))
        });
        spots
            .into_iter()
            .map(|(x, y, k)| {
                let p = frame * Point3::new(x * s, y * s, self.top() + REST_TCP_ABOVE_TOP);
                let rest = top_down_at(p.coords, yaw + k as f64 * PI / 2.0);
                let pre = shifted(&rest, Vector3::z() * REST_APPROACH);
                vec![
                    Waypoint::free(side, pre, false),
                    Waypoint::contact(side, rest, false, &["cabinet"]),
                ]
            })
            .collect()
    }
}

fn bay_centre(drawer: Drawer, s: f64) -> f64 {
    (LEG_HEIGHT + PANEL + drawer.bay() as f64 * (BAY + PANEL) + BAY / 2.0) * s
}

/// Outer width of a drawer (m, scaled): the reference's 0.356.
fn drawer_width(s: f64) -> f64 {
    (CABINET_WIDTH - 2.0 * PANEL - 2.0 * SIDE_CLEARANCE) * s
}

/// Depth of a drawer, front included (m, scaled): the reference's 0.367.
fn drawer_depth(s: f64) -> f64 {
    (CABINET_DEPTH - PANEL - BACK_CLEARANCE) * s
}

/// Height of a drawer's front and walls (m, scaled).
fn front_height(s: f64) -> f64 {
    (BAY - 2.0 * HEIGHT_CLEARANCE) * s
}

/// Height of a drawer's floor (its top face) in the drawer frame (m, scaled).
fn drawer_floor(s: f64) -> f64 {
    -front_height(s) / 2.0 + DRAWER_WALL * s
}

/// The carcass: top, bottom, two shelves, two sides, back and four legs, in
/// the cabinet frame.
fn carcass_parts(s: f64) -> Vec<Part> {
    let (w, d, t, l) = (
        CABINET_WIDTH * s,
        CABINET_DEPTH * s,
        PANEL * s,
        LEG_HEIGHT * s,
    );
    let top = CABINET_HEIGHT * s;
    let mut parts = vec![
        Part::slab([-d / 2.0, -w / 2.0, top - t], [d / 2.0, w / 2.0, top]),
        Part::slab([-d / 2.0, -w / 2.0, l], [-d / 2.0 + t, w / 2.0, top - t]),
        Part::slab(
            [-d / 2.0 + t, -w / 2.0, l],
            [d / 2.0, -w / 2.0 + t, top - t],
        ),
        Part::slab([-d / 2.0 + t, w / 2.0 - t, l], [d / 2.0, w / 2.0, top - t]),
    ];
    for k in 0..3 {
        // Bottom panel and the two shelves below the upper bays.
        let z = l + k as f64 * (BAY + PANEL) * s;
        parts.push(Part::slab(
            [-d / 2.0 + t, -w / 2.0 + t, z],
            [d / 2.0, w / 2.0 - t, z + t],
        ));
    }
    let leg = LEG_SIDE * s;
    for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let c = [sx * (d - leg) / 2.0, sy * (w - leg) / 2.0];
        parts.push(Part::slab(
            [c[0] - leg / 2.0, c[1] - leg / 2.0, 0.0],
            [c[0] + leg / 2.0, c[1] + leg / 2.0, l],
        ));
    }
    parts
}

/// Front, floor, sides, back, then the handle bar and its two stubs (the
/// last three parts), in the drawer frame.
fn drawer_parts(s: f64) -> Vec<Part> {
    let (fw, fh) = (drawer_width(s), front_height(s));
    let (tf, tw, dd) = (DRAWER_FRONT * s, DRAWER_WALL * s, drawer_depth(s));
    let bottom = -fh / 2.0;
    let back = -dd;
    let top = fh / 2.0;
    let (r, hl, proud, raise, stub) = (
        HANDLE_RADIUS * s,
        HANDLE_HALF_LENGTH * s,
        HANDLE_PROUD * s,
        HANDLE_RAISE * s,
        STUB * s,
    );
    vec![
        Part::slab([-tf, -fw / 2.0, bottom], [0.0, fw / 2.0, top]),
        Part::slab([back, -fw / 2.0, bottom], [-tf, fw / 2.0, drawer_floor(s)]),
        Part::slab(
            [back, -fw / 2.0, drawer_floor(s)],
            [-tf, -fw / 2.0 + tw, top],
        ),
        Part::slab([back, fw / 2.0 - tw, drawer_floor(s)], [-tf, fw / 2.0, top]),
        Part::slab(
            [back, -fw / 2.0 + tw, drawer_floor(s)],
            [back + tw, fw / 2.0 - tw, top],
        ),
        Part::bar_y([proud, 0.0, raise], r, hl),
        Part::slab(
            [0.0, hl - stub, raise - stub / 2.0],
            [proud, hl, raise + stub / 2.0],
        ),
        Part::slab(
            [0.0, -hl, raise - stub / 2.0],
            [proud, -hl + stub, raise + stub / 2.0],
        ),
    ]
}

#[derive(Default)]
pub struct OpenDrawer {
    cabinet: Option<Cabinet>,
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl OpenDrawer {
    /// The expert: both noise moves; the stabilizing arm closes its gripper
    /// above the top and rests it there; then the acting arm closes its
    /// fingers on the bottom handle and pulls. The rest is the first feasible
    /// one in its order of preference, so that one cabinet pose gives one rest
    /// (see `first_feasible`); the handle approach is the cheapest, which
    /// solves more episodes than any fixed order tried (`docs/tasks.md`).
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        if let Some(p) = noise_phase(k, scene, acting, &self.noise) {
            return Some(p);
        }
        let cabinet = self.cabinet.as_ref()?;
        match k {
            2 => Some(vec![first_feasible(
                scene,
                cabinet.rest_plans(scene, acting.other()),
            )]),
            3 => Some(cabinet.handle_plans(scene, acting, Drawer::Bottom, PULL * cabinet.scale)),
            _ => None,
        }
    }
}

/// Maximum the cabinet may slide (m) for the strict check.
pub const MAX_CABINET_SLIDE: f64 = 0.02;

impl Task for OpenDrawer {
    fn kind(&self) -> TaskKind {
        TaskKind::OpenDrawer
    }

    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()> {
        let scale = sample_scale(rng);
        let (x, y, yaw) = Cabinet::sample_placement(rng, CABINET_X, CABINET_Y, acting);
        scene.variation = format!(
            "cabinet scale {scale:.3}, at ({x:.3}, {y:.3}), yaw {:.1} deg",
            yaw.to_degrees()
        );
        self.noise = Side::BOTH.map(|_| sample_noise(rng, DRAWER_NOISE_XY, DRAWER_NOISE_Z));
        self.cabinet = Some(Cabinet::build(
            scene,
            x,
            y,
            yaw,
            scale,
            STIFF_DRAWER_FRICTION,
        ));
        Ok(())
    }

    /// The reference's check: the bottom drawer open more than `OPENED` and
    /// a stabilizing fingertip in the hold volume on the top.
    fn success(&self, scene: &Scene, acting: Side) -> bool {
        let Some(c) = &self.cabinet else { return false };
        c.opening(scene, Drawer::Bottom) > OPENED && c.held_on_top(scene, acting.other())
    }

    /// The reference's check, and the stabilizing hand really holds the
    /// cabinet down: its fingers touch the carcass, which has slid less than
    /// `MAX_CABINET_SLIDE` on the table.
    fn success_strict(&self, scene: &Scene, acting: Side) -> bool {
        let Some(c) = &self.cabinet else { return false };
        self.success(scene, acting)
            && scene.finger_touches(acting.other(), c.body)
            && c.displacement(scene) < MAX_CABINET_SLIDE
    }

    fn task_object(&self) -> &str {
        "cabinet"
    }

    fn expert_action(
        &mut self,
        scene: &Scene,
        acting: Side,
        step: usize,
    ) -> Option<KeyframeAction> {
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
    fn rest_candidates_start_at_the_canonical_spot_and_go_nearest_first() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.6, 0.0, 0.2, 1.0, STIFF_DRAWER_FRICTION);
        let frame = cabinet.pose(&scene);
        for side in Side::BOTH {
            let plans = cabinet.rest_plans(&scene, side);
            assert_eq!(plans.len(), REST_X.len() * REST_Y.len() * 2);
            let (cx, cy, _) = REST_CANONICAL[side.index()];
            let d: Vec<f64> = plans
                .iter()
                .map(|p| {
                    let t = (frame.inverse() * p[1].pose).translation.vector;
                    (t.x - cx).hypot(t.y - cy)
                })
                .collect();
            assert!(d[0] < 1e-9, "{side:?}: first rest {} m off", d[0]);
            assert!(d.windows(2).all(|w| w[0] <= w[1] + 1e-12), "{d:?}");
        }
    }

    #[test]
    fn the_cabinet_has_the_reference_size_and_mass() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.6, 0.0, 0.0, 1.0, STIFF_DRAWER_FRICTION);
        let carcass = scene.world.bodies[cabinet.body].mass() as f64;
        assert!((carcass - CARCASS_MASS).abs() < 1e-3, "{carcass} kg");
        assert!((CABINET_HEIGHT - 0.466).abs() < 1e-9);
        let handle = cabinet.handle(&scene, Drawer::Bottom).translation.z;
        assert!(
            (handle - 0.163).abs() < 0.002,
            "bottom handle at {handle} m"
        );
        assert!(
            (drawer_width(1.0) - 0.356).abs() < 1e-3 && (drawer_depth(1.0) - 0.367).abs() < 1e-3
        );
        assert!(
            (front_height(1.0) - 0.118).abs() < 0.003,
            "{}",
            front_height(1.0)
        );
    }

    #[test]
    fn stiff_drawers_outpull_the_cabinets_sliding_friction_and_smooth_ones_do_not() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.6, 0.0, 0.0, 1.0, STIFF_DRAWER_FRICTION);
        let mass: f64 = std::iter::once(cabinet.body)
            .chain(cabinet.drawers)
            .map(|b| scene.world.bodies[b].mass() as f64)
            .sum();
        let sliding = (WOOD_FRICTION + TABLE_FRICTION) / 2.0 * mass * 9.81;
        println!("cabinet {mass:.2} kg, sliding friction {sliding:.1} N");
        assert!(sliding < 0.9 * STIFF_DRAWER_FRICTION, "{sliding} N");
        assert!(
            sliding > 3.0 * crate::tasks::put_item_in_drawer::SMOOTH_DRAWER_FRICTION,
            "{sliding} N"
        );
    }

    #[test]
    fn drawers_open_within_their_travel_and_hold_items() {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let cabinet = Cabinet::build(&mut scene, 0.6, 0.0, 0.3, 0.95, 0.0);
        for _ in 0..120 {
            scene.step();
        }
        for d in Drawer::ALL {
            assert!(
                cabinet.opening(&scene, d).abs() < 1e-3,
                "{d:?} starts closed"
            );
        }
        // Pulled outwards with 10 N (user forces persist: reset each step), a
        // frictionless drawer stops at its travel.
        let top = cabinet.drawers[Drawer::Top.bay()];
        let out = cabinet.handle(&scene, Drawer::Top).rotation * Vector3::x();
        for _ in 0..480 {
            let b = &mut scene.world.bodies[top];
            b.reset_forces(true);
            b.add_force(crate::convert::to_vector(&(out * 10.0)), true);
            scene.step();
        }
        let opening = cabinet.opening(&scene, Drawer::Top);
        assert!(
            (opening - DRAWER_TRAVEL * 0.95).abs() < 0.005,
            "opening {opening}"
        );
        let inside = cabinet.exposed_floor_point(&scene, Drawer::Top, 0.02);
        assert!(cabinet.in_drawer(&scene, Drawer::Top, &inside));
        let above = inside + Vector3::z() * 0.15;
        assert!(!cabinet.in_drawer(&scene, Drawer::Top, &above));
        assert!(!cabinet.in_drawer(&scene, Drawer::Middle, &inside));
    }
}
