//! The rapier world behind the simulator, in the project's world frame: z up, gravity −z, the
//! table top at z = 0. Nothing of rapier's y-up default leaves this module.
//!
//! Physics runs on one thread and bodies are visited in insertion order, so the same sequence
//! of calls gives the same scene bit for bit.

use crate::error::SimError;
use crate::scenario::ScenarioSpec;
use rapier3d::prelude::*;

/// Standard gravity, m/s², along world −z.
pub const GRAVITY_M_S2: f32 = 9.81;
/// Thickness of the table slab under z = 0, metres.
const TABLE_THICKNESS_M: f32 = 0.05;
/// Collider `user_data` of the table and tray walls.
pub const STATIC_USER_DATA: u128 = u128::MAX;
/// Bodies below this height have fallen off the table, metres.
pub const FALLEN_Z_M: f32 = -0.05;

/// The tray's walls of a scenario (none without `table.tray_height_m`): centre and half
/// extents of each box, world frame, metres. 1 cm thick, just outside the table top.
pub fn tray_walls(spec: &ScenarioSpec) -> Vec<(Vector, Vector)> {
    let Some(h) = spec.table.tray_height_m else {
        return Vec::new();
    };
    let [hx, hy] = spec.table.half_extent_m.map(|h| h as f32);
    let h = h as f32;
    let t = 0.01;
    vec![
        (
            Vector::new(hx + t, 0.0, h / 2.0),
            Vector::new(t, hy + 2.0 * t, h / 2.0),
        ),
        (
            Vector::new(-hx - t, 0.0, h / 2.0),
            Vector::new(t, hy + 2.0 * t, h / 2.0),
        ),
        (
            Vector::new(0.0, hy + t, h / 2.0),
            Vector::new(hx, t, h / 2.0),
        ),
        (
            Vector::new(0.0, -hy - t, h / 2.0),
            Vector::new(hx, t, h / 2.0),
        ),
    ]
}

/// Linear and angular damping (1/s) of a body; `damped` for shapes that roll.
fn damping(damped: bool, placing: bool) -> (f32, f32) {
    match (placing, damped) {
        (true, _) => (3.0, 8.0),
        (false, true) => (0.8, 3.0),
        (false, false) => (0.3, 1.0),
    }
}

/// The physics world.
pub struct Physics {
    world: PhysicsWorld,
    /// New bodies get the heavy damping of scene building.
    pub placing: bool,
    friction: f32,
    density: f32,
}

impl std::fmt::Debug for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Physics")
            .field("bodies", &self.world.bodies.len())
            .finish()
    }
}

/// A copy of the world as it stands: bodies, colliders, joints, islands, broad and narrow
/// phase (with their contact caches); the pipelines are workspaces and start afresh. A copy
/// steps exactly as the original would (`tests/sim.rs`,
/// `a_copied_scene_runs_the_same_episode`).
impl Clone for Physics {
    fn clone(&self) -> Self {
        let w = &self.world;
        let mut world = PhysicsWorld::new();
        world.gravity = w.gravity;
        world.integration_parameters = w.integration_parameters;
        world.islands = w.islands.clone();
        world.broad_phase = w.broad_phase.clone();
        world.narrow_phase = w.narrow_phase.clone();
        world.bodies = w.bodies.clone();
        world.colliders = w.colliders.clone();
        world.impulse_joints = w.impulse_joints.clone();
        world.multibody_joints = w.multibody_joints.clone();
        world.soft_bodies = w.soft_bodies.clone();
        world.ccd_solver = w.ccd_solver.clone();
        Self {
            world,
            placing: self.placing,
            friction: self.friction,
            density: self.density,
        }
    }
}

/// Where a dropped body starts: world-frame position (metres) and rotation.
#[derive(Debug, Clone, Copy)]
pub struct Spawn {
    /// Position of the body's origin, world frame, metres.
    pub position: Vector,
    /// Rotation body → world.
    pub rotation: Rotation,
}

impl Physics {
    /// A table of the scenario's size (and its tray and dressing pieces, if any), nothing else.
    pub fn new(spec: &ScenarioSpec) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY_M_S2);
        world.integration_parameters.dt = spec.physics.dt_s as f32;
        let friction = spec.physics.friction as f32;
        let [hx, hy] = spec.table.half_extent_m.map(|h| h as f32);
        let table = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(
            0.0,
            0.0,
            -TABLE_THICKNESS_M,
        )));
        world.insert_collider(
            ColliderBuilder::cuboid(hx, hy, TABLE_THICKNESS_M)
                .friction(friction)
                .user_data(STATIC_USER_DATA),
            Some(table),
        );
        {
            for (c, half) in tray_walls(spec) {
                let b = world.insert_body(RigidBodyBuilder::fixed().translation(c));
                world.insert_collider(
                    ColliderBuilder::cuboid(half.x, half.y, half.z)
                        .friction(friction)
                        .user_data(STATIC_USER_DATA),
                    Some(b),
                );
            }
        }
        for piece in spec.dressing.pieces(spec) {
            let b = world.insert_body(RigidBodyBuilder::fixed().pose(piece.pose_world));
            let collider = piece
                .shape
                .collider()
                .expect("dressing pieces are boxes and cylinders");
            world.insert_collider(
                collider.friction(friction).user_data(STATIC_USER_DATA),
                Some(b),
            );
        }
        Self {
            world,
            placing: false,
            friction,
            density: spec.physics.density as f32,
        }
    }

    /// Inserts a dynamic body with `collider`; `user_data` identifies the object. Balls get
    /// rolling damping so they come to rest.
    pub fn add_body(
        &mut self,
        collider: ColliderBuilder,
        spawn: Spawn,
        user_data: u128,
        damped: bool,
    ) -> (RigidBodyHandle, ColliderHandle) {
        let (lin, ang) = damping(damped, self.placing);
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(spawn.position, spawn.rotation))
            .linear_damping(lin)
            .angular_damping(ang)
            .ccd_enabled(true)
            .user_data(user_data);
        let bh = self.world.insert_body(body);
        let ch = self.world.insert_collider(
            collider
                .friction(self.friction)
                .restitution(0.05)
                .density(self.density)
                .user_data(user_data),
            Some(bh),
        );
        (bh, ch)
    }

    /// Sets the damping of `bodies`: `placing` is heavy damping while a scene is being built
    /// (items are laid down rather than tossed, so piles heap up), otherwise the normal damping
    /// of [`Physics::add_body`] (`damped` for rolling shapes).
    pub fn set_damping(&mut self, bodies: &[(RigidBodyHandle, bool)], placing: bool) {
        for (h, damped) in bodies {
            if let Some(b) = self.world.bodies.get_mut(*h) {
                let (lin, ang) = damping(*damped, placing);
                b.set_linear_damping(lin);
                b.set_angular_damping(ang);
            }
        }
    }

    /// Removes a body and its collider.
    pub fn remove(&mut self, body: RigidBodyHandle) {
        self.world.remove_body_with_colliders(body, true);
        self.world.wake_up_all(true);
    }

    /// One time step.
    pub fn step(&mut self) {
        self.world.step();
    }

    /// How many of `bodies` are awake.
    pub fn awake(&self, bodies: &[RigidBodyHandle]) -> usize {
        bodies
            .iter()
            .filter(|h| self.world.bodies.get(**h).is_some_and(|b| !b.is_sleeping()))
            .count()
    }

    /// Steps until every one of `bodies` sleeps (or has fallen below [`FALLEN_Z_M`], which
    /// the caller then removes). Returns the steps taken, or [`SimError::NotSettled`] after
    /// `max_steps`.
    pub fn settle(
        &mut self,
        bodies: &[RigidBodyHandle],
        max_steps: usize,
        stage: &'static str,
    ) -> Result<usize, SimError> {
        for step in 0..max_steps {
            let moving = bodies
                .iter()
                .filter(|h| {
                    self.world
                        .bodies
                        .get(**h)
                        .is_some_and(|b| !b.is_sleeping() && b.translation().z > FALLEN_Z_M)
                })
                .count();
            if moving == 0 {
                return Ok(step);
            }
            if step == (max_steps / 4).min(300) {
                // Rolling resistance, which rapier does not model: bodies still rocking or
                // rolling after 5 s (or a quarter of the cap) are damped hard.
                for h in bodies {
                    if let Some(b) = self.world.bodies.get_mut(*h)
                        && !b.is_sleeping()
                    {
                        b.set_linear_damping(4.0);
                        b.set_angular_damping(8.0);
                    }
                }
            }
            self.world.step();
        }
        Err(SimError::NotSettled {
            stage,
            steps: max_steps,
            moving: self.awake(bodies),
        })
    }

    /// Moves a body by `shift` (world frame, metres) and turns it by `yaw` radians about world
    /// z, then wakes everything so the pile re-settles around it.
    pub fn nudge(&mut self, body: RigidBodyHandle, shift: Vector, yaw: f32) {
        if let Some(b) = self.world.bodies.get_mut(body) {
            let mut p = *b.position();
            p.translation += shift;
            p.rotation = Rotation::from_rotation_z(yaw) * p.rotation;
            b.set_position(p, true);
        }
        self.world.wake_up_all(true);
    }

    /// The body's pose `T_world_body`.
    pub fn pose(&self, body: RigidBodyHandle) -> Pose {
        *self.world.bodies[body].position()
    }

    /// The body's centre of mass in the world frame, metres.
    pub fn center_of_mass(&self, body: RigidBodyHandle) -> Vector {
        self.world.bodies[body].center_of_mass()
    }

    /// The body's mass, kg.
    pub fn mass(&self, body: RigidBodyHandle) -> f32 {
        self.world.bodies[body].mass()
    }

    /// The `user_data` of the first collider hit by the ray from `origin` along `dir`
    /// (unit, world frame) within `max_toi` metres, with the hit distance.
    pub fn cast_ray(&self, origin: Vector, dir: Vector, max_toi: f32) -> Option<(u128, f32)> {
        let ray = Ray::new(origin, dir);
        self.world
            .cast_ray(&ray, max_toi, true, QueryFilter::default())
            .map(|(ch, toi)| (self.world.colliders[ch].user_data, toi))
    }

    /// The `user_data` of every collider in active contact with `collider`, in the narrow
    /// phase's order.
    pub fn touching(&self, collider: ColliderHandle) -> Vec<u128> {
        let mut out: Vec<u128> = self
            .world
            .contact_pairs_with(collider)
            .filter(|p| p.has_any_active_contact())
            .map(|p| {
                let other = if p.collider1 == collider {
                    p.collider2
                } else {
                    p.collider1
                };
                self.world.colliders[other].user_data
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}
