//! The lunar lander as a rapier2d model of Gymnasium's Box2D `LunarLander`.
//!
//! Constants, shapes, densities, the legs' revolute joints (spring motor and
//! angle limits) and the engine impulses follow
//! `gymnasium/envs/box2d/lunar_lander.py` (gymnasium 1.4). Units are metres
//! (Box2D's pixels / SCALE), seconds and radians. Obstacles are not rapier
//! bodies: touching one ends the episode, so [`crate::env`] detects it
//! geometrically with the helpers at the bottom of this file.

use std::cell::RefCell;

use rapier2d::math::{Rotation, Vector};
use rapier2d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::scene::State;

/// Simulation rate (steps per second), as Gymnasium.
pub const FPS: f64 = 50.0;
/// Pixels per metre in Gymnasium's definitions.
pub const SCALE: f64 = 30.0;
/// Gymnasium's main-engine impulse scale.
pub const MAIN_ENGINE_POWER: f64 = 13.0;
/// Gymnasium's side-engine impulse scale.
pub const SIDE_ENGINE_POWER: f64 = 0.6;
/// Gymnasium's bound of the random force applied at reset (N).
pub const INITIAL_RANDOM: f64 = 1000.0;
/// Hull polygon in pixels (Gymnasium's `LANDER_POLY`).
pub const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
/// Horizontal offset of the leg anchor (px).
pub const LEG_AWAY: f64 = 20.0;
/// Vertical offset of the leg anchor (px).
pub const LEG_DOWN: f64 = 18.0;
/// Leg box half-width (px).
pub const LEG_W: f64 = 2.0;
/// Leg box half-height (px).
pub const LEG_H: f64 = 8.0;
/// Maximum torque of the leg spring motor (N m).
pub const LEG_SPRING_TORQUE: f64 = 40.0;
/// Side engine height above the hull origin (px).
pub const SIDE_ENGINE_HEIGHT: f64 = 14.0;
/// Side engine lateral offset (px).
pub const SIDE_ENGINE_AWAY: f64 = 12.0;
/// Main engine offset below the hull origin (px).
pub const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
/// Leg angle relative to the hull (magnitude) the leg motors hold the legs
/// at. Gymnasium's joint limit is 0.9 - 0.5 = 0.4, but Box2D measures joint
/// angles from the bodies' angles at creation (the legs are created at
/// +-0.05 rad), so the limit is a relative angle of 0.35.
pub const LEG_REST_ANGLE: f64 = 0.35;
/// Box2D's reference angle of the leg joints (leg creation angle, magnitude).
pub const LEG_REFERENCE_ANGLE: f64 = 0.05;
/// Hull density (kg/m^2).
pub const HULL_DENSITY: f64 = 5.0;
/// Leg density (kg/m^2).
pub const LEG_DENSITY: f64 = 1.0;
/// Hull friction.
pub const HULL_FRICTION: f64 = 0.1;
/// Leg friction (Box2D's default fixture friction).
pub const LEG_FRICTION: f64 = 0.2;
/// Ground friction.
pub const GROUND_FRICTION: f64 = 0.1;

/// Physics parameters (Gymnasium's constructor arguments and rapier tuning).
/// Unknown keys are refused; ranges are checked by `EnvConfig::validate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Gravity (m/s^2, negative is down).
    pub gravity: f64,
    /// Main engine impulse scale.
    pub main_engine_power: f64,
    /// Side engine impulse scale.
    pub side_engine_power: f64,
    /// Bound of the uniform random force applied during the first step (N).
    pub initial_random: f64,
    /// Random engine dispersion as Gymnasium (uniform +-1 px per step).
    pub dispersion: bool,
    /// Gymnasium's wind (off by default).
    pub enable_wind: bool,
    /// Maximum wind force (N).
    pub wind_power: f64,
    /// Maximum turbulence torque (N m).
    pub turbulence_power: f64,
    /// Rapier substeps per step. 1 integrates exactly like Box2D's
    /// semi-implicit Euler (more substeps drift from Box2D's trajectories).
    pub substeps: usize,
    /// Rapier PGS iterations per substep (joint and contact accuracy).
    pub pgs_iterations: usize,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            gravity: -10.0,
            main_engine_power: MAIN_ENGINE_POWER,
            side_engine_power: SIDE_ENGINE_POWER,
            initial_random: INITIAL_RANDOM,
            dispersion: true,
            enable_wind: false,
            wind_power: 15.0,
            turbulence_power: 1.5,
            substeps: 1,
            pgs_iterations: 4,
        }
    }
}

/// Centroid of a simple polygon (shoelace formula).
pub fn polygon_centroid(pts: &[[f64; 2]]) -> [f64; 2] {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..pts.len() {
        let p = pts[i];
        let q = pts[(i + 1) % pts.len()];
        let cr = p[0] * q[1] - q[0] * p[1];
        a += cr;
        cx += (p[0] + q[0]) * cr;
        cy += (p[1] + q[1]) * cr;
    }
    [cx / (3.0 * a), cy / (3.0 * a)]
}

/// Area of a simple polygon (absolute value).
pub fn polygon_area(pts: &[[f64; 2]]) -> f64 {
    let mut a = 0.0;
    for i in 0..pts.len() {
        let p = pts[i];
        let q = pts[(i + 1) % pts.len()];
        a += p[0] * q[1] - q[0] * p[1];
    }
    (a * 0.5).abs()
}

/// The hull polygon in body coordinates (metres, relative to the hull origin).
pub fn hull_local() -> [[f64; 2]; 6] {
    LANDER_POLY.map(|(x, y)| [x / SCALE, y / SCALE])
}

fn rot(a: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn v(x: f64, y: f64) -> Vector {
    Vector::new(x as f32, y as f32)
}

/// Collision groups: the ground is group 1, lander parts group 2; lander
/// parts collide with the ground only (as Gymnasium's category/mask bits).
fn ground_groups() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And)
}
fn lander_groups() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And)
}

/// Friction against the ground equal to Box2D's geometric mean
/// `sqrt(f_body * f_ground)`: the ground has friction 1 and the lander's
/// colliders use the Multiply rule, which takes precedence.
fn box2d_friction(own: f64) -> f32 {
    (own * GROUND_FRICTION).sqrt() as f32
}

/// The rapier world holding the ground, the hull and its two legs.
pub struct Lander {
    world: PhysicsWorld,
    hull: RigidBodyHandle,
    /// The multibody (hull root + two legs); it holds the true velocities.
    multibody: MultibodyIndex,
    /// Legs ordered [left (-x), right (+x)] when upright.
    legs: [RigidBodyHandle; 2],
    ground_y: f64,
    /// Hull centre of mass in body coordinates.
    com_local: [f64; 2],
    main_power: f64,
    side_power: f64,
}

impl Lander {
    /// Builds the world with the hull's centre of mass at `state` (position,
    /// angle, velocities) and the legs resting against their joint limits,
    /// moving rigidly with the hull.
    pub fn new(cfg: &PhysicsConfig, ground_y: f64, state: &State) -> Lander {
        let mut world = PhysicsWorld::new();
        world.gravity = v(0.0, cfg.gravity);
        let ip = &mut world.integration_parameters;
        ip.dt = (1.0 / FPS) as f32;
        ip.num_solver_iterations = cfg.substeps.max(1);
        ip.num_internal_pgs_iterations = cfg.pgs_iterations.max(1);

        // Ground: a wide fixed box whose top face is y = ground_y.
        world.insert(
            RigidBodyBuilder::fixed().translation(v(0.0, ground_y - 5.0)),
            ColliderBuilder::cuboid(1.0e4, 5.0)
                .friction(1.0)
                .restitution(0.0)
                .collision_groups(ground_groups()),
        );

        let poly = hull_local();
        let com_local = polygon_centroid(&poly);
        let [x, y, th, vx, vy, om] = *state;
        let c = rot(th, com_local);
        let origin = [x - c[0], y - c[1]];
        let pts: Vec<Vector> = poly.iter().map(|p| v(p[0], p[1])).collect();
        // The hull body's origin is its centre of mass (the collider is
        // shifted by -com_local): rapier's multibody root rotates about the
        // body origin, and Box2D rotates bodies about their centre of mass.
        let hull_collider = ColliderBuilder::convex_hull(&pts)
            .expect("the hull polygon is convex")
            .translation(v(-com_local[0], -com_local[1]))
            .density(HULL_DENSITY as f32)
            .friction(box2d_friction(HULL_FRICTION))
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .restitution(0.0)
            .collision_groups(lander_groups());
        let (hull, _) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(v(x, y))
                .rotation(th as f32)
                .linvel(v(vx, vy))
                .angvel(om as f32)
                .can_sleep(false),
            hull_collider,
        );

        let mut legs = [hull; 2];
        // Gymnasium's i = +1 leg sits at -x (left), i = -1 at +x (right).
        for (slot, i) in [(0usize, 1.0f64), (1, -1.0)] {
            let anchor_leg = [i * LEG_AWAY / SCALE, LEG_DOWN / SCALE];
            let rest = -i * LEG_REST_ANGLE;
            let phi = th + rest;
            let a = rot(phi, anchor_leg);
            let pos = [origin[0] - a[0], origin[1] - a[1]];
            // Rigid motion with the hull: v + omega x r (r from the hull COM).
            let r = [pos[0] - x, pos[1] - y];
            let lv = [vx - om * r[1], vy + om * r[0]];
            let (leg, _) = world.insert(
                RigidBodyBuilder::dynamic()
                    .translation(v(pos[0], pos[1]))
                    .rotation(phi as f32)
                    .linvel(v(lv[0], lv[1]))
                    .angvel(om as f32)
                    .can_sleep(false),
                ColliderBuilder::cuboid((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32)
                    .density(LEG_DENSITY as f32)
                    .friction(box2d_friction(LEG_FRICTION))
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .restitution(0.0)
                    .collision_groups(lander_groups()),
            );
            // Gymnasium's limits, as relative body angles (see LEG_REST_ANGLE).
            let (lo, hi) = if i < 0.0 {
                (0.9 - 0.5, 0.9)
            } else {
                (-0.9, -0.9 + 0.5)
            };
            let (lo, hi) = (lo + i * LEG_REFERENCE_ANGLE, hi + i * LEG_REFERENCE_ANGLE);
            // Reduced-coordinate (multibody) joint: rapier's impulse-joint
            // motor does not hold against ground contact, the multibody
            // motor does. Its coordinate starts at 0, so the leg frame is
            // rotated by the rest angle and the limits shifted to match
            // (relative body angle = rapier's joint angle + rest angle).
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(v(-com_local[0], -com_local[1]))
                .local_anchor2(v(anchor_leg[0], anchor_leg[1]))
                .contacts_enabled(false)
                .limits([(lo - rest) as f32, (hi - rest) as f32])
                // A stiff velocity motor capped at Box2D's max torque.
                .motor_model(MotorModel::ForceBased)
                .motor_velocity((0.3 * i) as f32, 1.0e4)
                .motor_max_force(LEG_SPRING_TORQUE as f32);
            let mut joint: GenericJoint = joint.build().into();
            joint.local_frame2.rotation = Rotation::new(-rest as f32);
            world
                .insert_multibody_joint(hull, leg, joint)
                .expect("a hull-leg joint forms no cycle");
            legs[slot] = leg;
        }
        let multibody = world
            .multibody_joints
            .rigid_body_link(hull)
            .expect("the hull is the multibody root")
            .multibody;
        // Initial velocities live in the multibody's generalized velocity
        // (root: COM linear + angular; the two joint rates stay 0).
        let mb = world
            .multibody_joints
            .get_multibody_mut(multibody)
            .expect("multibody exists");
        // rapier2d (0.36) seeds the free root joint from the body's pose but
        // not its angle coordinate, and each integration rebuilds the
        // rotation from that coordinate: without this the hull would start
        // upright whatever `th`. The legs' coordinates stay 0 (at rest).
        let mut disp = vec![0.0f32; mb.ndofs()];
        disp[2] = th as f32;
        mb.apply_displacements(&disp);
        let mut g = mb.generalized_velocity_mut();
        g.fill(0.0);
        g[0] = vx as f32;
        g[1] = vy as f32;
        g[2] = om as f32;
        Lander {
            world,
            hull,
            multibody,
            legs,
            ground_y,
            com_local,
            main_power: cfg.main_engine_power,
            side_power: cfg.side_engine_power,
        }
    }

    /// Hull state `[x, y, theta, vx, vy, omega]` of its centre of mass.
    pub fn state(&self) -> State {
        let b = &self.world.bodies[self.hull];
        let c = b.translation();
        // The rigid body's velocity is refreshed from the multibody only at
        // the start of the next step; the root's generalized velocity is
        // the hull's (COM linear, angular) velocity now.
        let g = self
            .world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("multibody exists")
            .generalized_velocity();
        [
            c.x as f64,
            c.y as f64,
            b.rotation().angle() as f64,
            g[0] as f64,
            g[1] as f64,
            g[2] as f64,
        ]
    }

    /// Total mass of hull and legs (kg), as rapier computed it.
    pub fn total_mass(&self) -> f64 {
        self.hull_mass()
            + self
                .legs
                .iter()
                .map(|h| self.world.bodies[*h].mass() as f64)
                .sum::<f64>()
    }

    /// Mass of the hull alone (kg).
    pub fn hull_mass(&self) -> f64 {
        self.world.bodies[self.hull].mass() as f64
    }

    /// Hull origin (Box2D's `body.position`) and angle.
    pub fn hull_origin(&self) -> ([f64; 2], f64) {
        let b = &self.world.bodies[self.hull];
        let t = b.translation();
        let a = b.rotation().angle() as f64;
        let c = rot(a, self.com_local);
        ([t.x as f64 - c[0], t.y as f64 - c[1]], a)
    }

    /// Leg body positions (box centres) and angles, [left, right].
    pub fn leg_poses(&self) -> [([f64; 2], f64); 2] {
        self.legs.map(|h| {
            let b = &self.world.bodies[h];
            let t = b.translation();
            ([t.x as f64, t.y as f64], b.rotation().angle() as f64)
        })
    }

    /// Hull centre of mass in body coordinates (m).
    pub fn com_local(&self) -> [f64; 2] {
        self.com_local
    }

    /// Hull polygon vertices in world coordinates.
    pub fn hull_world(&self) -> [[f64; 2]; 6] {
        let (o, a) = self.hull_origin();
        hull_local().map(|p| {
            let r = rot(a, p);
            [o[0] + r[0], o[1] + r[1]]
        })
    }

    /// Leg box corners in world coordinates, [left, right].
    pub fn legs_world(&self) -> [[[f64; 2]; 4]; 2] {
        let (hw, hh) = (LEG_W / SCALE, LEG_H / SCALE);
        self.leg_poses().map(|(c, a)| {
            [[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]].map(|p| {
                let r = rot(a, p);
                [c[0] + r[0], c[1] + r[1]]
            })
        })
    }

    /// Whether each leg touches the ground, [left, right].
    pub fn leg_contacts(&self) -> [bool; 2] {
        self.legs_world().map(|corners| {
            corners
                .iter()
                .any(|p| p[1] <= self.ground_y + TOUCH_TOLERANCE)
        })
    }

    /// Whether the hull touches the ground.
    pub fn hull_touches_ground(&self) -> bool {
        self.hull_world()
            .iter()
            .any(|p| p[1] <= self.ground_y + TOUCH_TOLERANCE)
    }

    /// Applies the engines for the next step exactly as Gymnasium's continuous
    /// `step`: `action` already clipped to [-1, 1], `dispersion` in metres
    /// (Gymnasium's `uniform(-1, 1) / SCALE`, two draws). Returns the applied
    /// command `[main power in {0} U [0.5, 1], side power with sign]`.
    pub fn fire_engines(&mut self, action: [f64; 2], dispersion: [f64; 2]) -> [f64; 2] {
        let (pos, angle) = self.hull_origin();
        let tip = (angle.sin(), angle.cos());
        let side = (-tip.1, tip.0);
        let (d0, d1) = (dispersion[0], dispersion[1]);
        // The one action -> engine rule; zero power means the engine is off.
        let engine = crate::sac::action_to_engine(&action);
        let (main_power, side_power) = (self.main_power, self.side_power);
        let body = &mut self.world.bodies[self.hull];
        if engine[0] > 0.0 {
            let m_power = engine[0];
            let ox = tip.0 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) + side.0 * d1;
            let oy = -tip.1 * (MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d0) - side.1 * d1;
            let p = main_power * m_power;
            // Box2D's impulse J as a one-step force J * FPS: with one
            // semi-implicit Euler step both change v by J / m before x moves.
            body.add_force_at_point(
                v(-ox * p * FPS, -oy * p * FPS),
                v(pos[0] + ox, pos[1] + oy),
                true,
            );
        }
        if engine[1] != 0.0 {
            let direction = engine[1].signum();
            let s_power = engine[1].abs();
            let lat = 3.0 * d1 + direction * SIDE_ENGINE_AWAY / SCALE;
            let ox = tip.0 * d0 + side.0 * lat;
            let oy = -tip.1 * d0 - side.1 * lat;
            // Gymnasium's impulse point (including its orientation-dependent
            // "-tip[0] * 17 / SCALE" quirk).
            let px = pos[0] + ox - tip.0 * 17.0 / SCALE;
            let py = pos[1] + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE;
            let p = side_power * s_power;
            body.add_force_at_point(v(-ox * p * FPS, -oy * p * FPS), v(px, py), true);
        }
        engine
    }

    /// Adds a force (N) at the hull's centre of mass and a torque (N m) for
    /// the next step only.
    pub fn add_force(&mut self, force: [f64; 2], torque: f64) {
        let b = &mut self.world.bodies[self.hull];
        b.add_force(v(force[0], force[1]), true);
        b.add_torque(torque as f32, true);
    }

    /// Advances the world by 1/FPS seconds and clears one-step forces.
    pub fn step(&mut self) {
        // The pipeline holds only per-step scratch (solver constraints,
        // event buffers), so one per thread serves every world it steps:
        // in a batch of N worlds that scratch then stays in cache instead of
        // being N cold copies (`crate::batch` docs). Each world's own
        // `physics_pipeline` stays unused.
        thread_local! {
            static PIPELINE: RefCell<PhysicsPipeline> = RefCell::new(PhysicsPipeline::new());
        }
        PIPELINE.with_borrow_mut(|pipeline| {
            let w = &mut self.world;
            pipeline.step(
                w.gravity,
                &w.integration_parameters,
                &mut w.islands,
                &mut w.broad_phase,
                &mut w.narrow_phase,
                &mut w.bodies,
                &mut w.colliders,
                &mut w.impulse_joints,
                &mut w.multibody_joints,
                &mut w.soft_bodies,
                &mut w.ccd_solver,
                &(),
                &(),
            );
        });
        let b = &mut self.world.bodies[self.hull];
        b.reset_forces(false);
        b.reset_torques(false);
    }
}

/// Distance (m) within which a part counts as touching the ground: Box2D's
/// polygon skin (2 x linear slop) plus rapier's allowed penetration.
pub const TOUCH_TOLERANCE: f64 = 0.01;

/// Signed distance from point `p` to a convex polygon (negative inside).
pub fn point_polygon_distance(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let mut twice_area = 0.0;
    for i in 0..n {
        let (u, w) = (poly[i], poly[(i + 1) % n]);
        twice_area += u[0] * w[1] - w[0] * u[1];
    }
    let orient = twice_area.signum();
    let mut best = f64::INFINITY;
    let mut inside = true;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let w = [p[0] - a[0], p[1] - a[1]];
        let len2 = e[0] * e[0] + e[1] * e[1];
        let t = ((w[0] * e[0] + w[1] * e[1]) / len2).clamp(0.0, 1.0);
        let d = [w[0] - t * e[0], w[1] - t * e[1]];
        best = best.min((d[0] * d[0] + d[1] * d[1]).sqrt());
        if orient * (e[0] * w[1] - e[1] * w[0]) < 0.0 {
            inside = false;
        }
    }
    if inside {
        -best
    } else {
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_geometry_and_mass_match_box2d() {
        let poly = hull_local();
        // 867 px^2 (a 34x10 rectangle plus a 34/28 x 17 trapezoid).
        assert!((polygon_area(&poly) - 867.0 / 900.0).abs() < 1e-12);
        let l = Lander::new(
            &PhysicsConfig::default(),
            0.0,
            &[0.0, 10.0, 0.0, 0.0, 0.0, 0.0],
        );
        let hull = HULL_DENSITY * 867.0 / 900.0;
        let leg = LEG_DENSITY * (2.0 * LEG_W / SCALE) * (2.0 * LEG_H / SCALE);
        assert!((l.hull_mass() - hull).abs() < 1e-4, "{}", l.hull_mass());
        assert!((l.total_mass() - hull - 2.0 * leg).abs() < 1e-4);
        let s = l.state();
        assert!((s[0]).abs() < 1e-5 && (s[1] - 10.0).abs() < 1e-5);
        // Left leg at -x, right leg at +x.
        let legs = l.leg_poses();
        assert!(legs[0].0[0] < -0.5 && legs[1].0[0] > 0.5);
    }

    #[test]
    fn polygon_distance_signs() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!((point_polygon_distance([0.5, 0.5], &sq) + 0.5).abs() < 1e-12);
        assert!((point_polygon_distance([2.0, 0.5], &sq) - 1.0).abs() < 1e-12);
    }
}
