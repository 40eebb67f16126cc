//! How the target's pile is built for [`Burial::Paper`](crate::scenario::Burial::Paper): the
//! way mechanical-search experiments are set up by hand. The target rests in its pile; items
//! are laid over it one at a time (the first along its long side, laid with care, each later
//! one over the part still exposed from above) until nothing of it shows from above; the pile's
//! other items are dropped around it (a first ring against its sides, the rest beyond), not
//! onto it. If a scan view still sees the target ([`SEEN_TARGET_PX`] of its pixels), the scene
//! is re-drawn: the covers hide it from above and the pile around hides its sides, and no
//! item is leant over it from the side. At most [`MAX_PAPER_COVERS`] covers; the scene is
//! re-drawn when they are not enough. Items reserved for covers but not needed go around the
//! pile's edge.
//!
//! World frame, metres (z up, the table top at z = 0).

use crate::physics::{Physics, STATIC_USER_DATA};
use crate::render::{RenderItem, TablePlane};
use crate::scenario::{MAX_PAPER_COVERS, SEEN_TARGET_PX, ScenarioSpec};
use crate::shapes::{ItemShape, LocalMesh};
use crate::sim::{Draw, SimObject, bounding_radius, drop_item, resting_rotation};
use fusebot_core::Intrinsics;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::glamx::{Quat, Vec3};
use std::f32::consts::PI;

/// What the pile builder needs to look at the scene from the scan views.
pub(crate) struct Viewer<'a> {
    pub spec: &'a ScenarioSpec,
    pub intrinsics: &'a Intrinsics,
    pub walls: &'a [(LocalMesh, rapier3d::glamx::Pose3)],
}

impl Viewer<'_> {
    /// The first scan view that sees the target ([`SEEN_TARGET_PX`] of its pixels or more), and
    /// how many it sees (ground truth, scene building only). Views after the first that sees it
    /// are not rendered.
    fn sees_target(&self, physics: &Physics, objects: &[SimObject]) -> Option<(usize, usize)> {
        let items: Vec<RenderItem<'_>> = crate::sim::render_items_of(objects, physics, self.walls);
        let table = TablePlane {
            half_extent_m: self.spec.table.half_extent_m.map(|h| h as f32),
        };
        crate::robot::ScanPlan::square(&self.spec.scan)
            .camera_poses
            .iter()
            .map(|pose| {
                crate::sim::target_pixels_among(
                    &items,
                    &objects[0],
                    physics,
                    &table,
                    self.intrinsics,
                    pose,
                )
            })
            .enumerate()
            .find(|&(_, n)| n >= SEEN_TARGET_PX)
    }
}

/// How far beyond the target's reach the first ring's drop points lie, as a range of the
/// item's bounding radius: at least its radius, so that no part of it starts over the target.
const RING_CLEARANCE: (f32, f32) = (1.0, 1.4);

/// Items of the first ring around the target, evenly spaced in direction so that they shield
/// its sides from every scan view.
const RING: usize = 6;

/// The drop point of item `i` around the target (world xy): the first [`RING`] evenly spaced
/// in direction (from a random start), the rest in random directions; at the target's reach
/// in that direction plus 1.0–1.4 of the item's bounding radius for the ring, so that it
/// stands beside the target and its covers instead of leaning on them (a ring that leaned on
/// them, at 0.35–0.8 of the radius, left items of the pile over the covers for the robot to
/// remove first: docs/results.md, calibration variants 9–12). The rest of the pile also
/// spreads outwards over a disc of radius `spread` (uniform by area), as a heap of many items
/// does, instead of stacking in one ring on the covers.
fn around_xy(
    target: &Footprint,
    margin: f32,
    item_radius: f32,
    spread: f32,
    i: usize,
    start: f32,
    rng: &mut ChaCha8Rng,
) -> [f32; 2] {
    let a = if i < RING {
        start + 2.0 * PI * i as f32 / RING as f32 + rng.random_range(-0.2..0.2)
    } else {
        rng.random_range(0.0..2.0 * PI)
    };
    let dir = [a.cos(), a.sin()];
    // The first ring stands against the target's sides; the rest of the pile lies beyond it.
    let (near, far) = if i < RING { RING_CLEARANCE } else { (0.7, 1.3) };
    let mut d = target.reach(dir) + margin + item_radius * rng.random_range(near..far);
    if i >= RING {
        d += spread * rng.random::<f32>().sqrt();
    }
    [target.centre[0] + d * dir[0], target.centre[1] + d * dir[1]]
}

/// The target's outline seen from above: its vertices in world x–y around their centroid.
struct Footprint {
    centre: [f32; 2],
    offsets: Vec<[f32; 2]>,
}

impl Footprint {
    fn of(physics: &Physics, o: &SimObject) -> Self {
        let pts = o.mesh.vertices_in(&physics.pose(o.body));
        let n = pts.len().max(1) as f32;
        let c = pts.iter().fold([0.0, 0.0], |a, p| [a[0] + p.x, a[1] + p.y]);
        let centre = [c[0] / n, c[1] / n];
        Self {
            centre,
            offsets: pts
                .iter()
                .map(|p| [p.x - centre[0], p.y - centre[1]])
                .collect(),
        }
    }

    /// The yaw of the outline's long axis (the principal axis of its vertices), radians.
    fn long_axis_yaw(&self) -> f32 {
        let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
        for &[dx, dy] in &self.offsets {
            sxx += dx * dx;
            sxy += dx * dy;
            syy += dy * dy;
        }
        0.5 * (2.0 * sxy).atan2(sxx - syy)
    }

    /// How far the outline reaches from its centre along the unit direction `dir`, metres.
    fn reach(&self, dir: [f32; 2]) -> f32 {
        self.offsets
            .iter()
            .map(|o| o[0] * dir[0] + o[1] * dir[1])
            .fold(0.0, f32::max)
    }
}

/// World xy points over the target's footprint (a 7 × 7 lattice over its horizontal bounding
/// box) where a vertical ray meets the target first: where it is still exposed from above.
fn exposed_points(physics: &Physics, target: &SimObject) -> Vec<[f32; 2]> {
    let pose = physics.pose(target.body);
    let pts = target.mesh.vertices_in(&pose);
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in &pts {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let mut out = Vec::new();
    for i in 0..7 {
        for j in 0..7 {
            let x = lo[0] + (hi[0] - lo[0]) * (i as f32 + 0.5) / 7.0;
            let y = lo[1] + (hi[1] - lo[1]) * (j as f32 + 0.5) / 7.0;
            if let Some((u, _)) =
                physics.cast_ray(Vec3::new(x, y, 3.0), Vec3::new(0.0, 0.0, -1.0), 4.0)
                && u != STATIC_USER_DATA
                && u == 0
            {
                out.push([x, y]);
            }
        }
    }
    out
}

/// The yaw that turns an item at `rotation` so that its longer horizontal side runs along
/// world +x (radians).
fn long_side_yaw(shape: &ItemShape, rotation: Quat) -> f32 {
    let mesh = shape.local_mesh();
    let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
    for v in &mesh.vertices {
        let p = rotation * Vec3::from_array(*v);
        sxx += p.x * p.x;
        sxy += p.x * p.y;
        syy += p.y * p.y;
    }
    -0.5 * (2.0 * sxy).atan2(sxx - syy)
}

/// The widest a cover may be across its narrow horizontal side, lying on its largest face,
/// metres: the default gripper's opening (a Robotiq 2F-85) less a centimetre, so that the robot
/// can take it off (a person setting up a scene for a parallel-jaw gripper covers the target with
/// items it can grasp). A scene does not depend on the run's gripper.
pub(crate) const COVER_MAX_WIDTH_M: f64 = fusebot_core::gripper::ROBOTIQ_2F85_MAX_OPENING_M - 0.01;

/// How many random distractors a cover is chosen from.
const COVER_CANDIDATES: usize = 16;

/// How much longer than the target's two longer sides a cover's two longer sides are wanted,
/// metres: half of it overhangs each edge. An overhang `m` above a side of the target hides
/// that side from a scan view whose line of sight falls `s` per unit run up to `m · s` below the
/// cover (the scan looks down at 2–4 per unit run), so a cover a little larger than the target
/// hides its sides as well as its top.
const COVER_OVERHANG_M: f64 = 0.01;

/// How far the person laying a cover misses the aimed place, metres (each of x and y): laid by
/// hand, with care.
const COVER_XY_JITTER_M: f32 = 0.005;

/// How far the first cover's yaw misses the target's long axis, radians (at 0.2 rad, the ends
/// of a 15 cm cover moved 1.5 cm off the target's, and a second or third cover was needed:
/// docs/results.md, calibration variants 23–24).
const FIRST_COVER_YAW_JITTER_RAD: f32 = 0.05;

/// A cover: of [`COVER_CANDIDATES`] random distractors, one the gripper can take lying on its largest face
/// (its middle side at most [`COVER_MAX_WIDTH_M`]) when any of them is, and among those the one
/// whose largest face best spans `over` (the target's two longer sides, metres) with
/// [`COVER_OVERHANG_M`] to spare: the largest shortfall of its two longer sides under those is
/// smallest. It is laid on that face.
fn cover_shape(
    over: [f64; 2],
    rng: &mut ChaCha8Rng,
    draw: &mut dyn FnMut(&mut ChaCha8Rng) -> ItemShape,
) -> ItemShape {
    let sides = |s: &ItemShape| {
        let mut d = s.bbox_sides_m();
        d.sort_by(|a, b| b.total_cmp(a));
        d
    };
    let shortfall =
        |d: [f64; 3]| (over[0] + COVER_OVERHANG_M - d[0]).max(over[1] + COVER_OVERHANG_M - d[1]);
    // Larger is better: graspable first, then the smaller shortfall.
    let rank = |s: &ItemShape| {
        let d = sides(s);
        (d[1] <= COVER_MAX_WIDTH_M, -shortfall(d))
    };
    let mut best = draw(rng);
    for _ in 1..COVER_CANDIDATES {
        let s = draw(rng);
        if rank(&s).partial_cmp(&rank(&best)) == Some(std::cmp::Ordering::Greater) {
            best = s;
        }
    }
    best
}

/// Builds the target's pile (pile 0) around and over the target (`objects[0]`, already
/// settled): `n` items, of which up to [`MAX_PAPER_COVERS`] may be laid over it when the
/// scenario wants it hidden. `draw` gives the next random distractor shape. Returns the physics
/// steps taken and the covers laid; rejects the draw when the covers and the pile around do
/// not hide the target from every scan view.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_target_pile(
    physics: &mut Physics,
    objects: &mut Vec<SimObject>,
    viewer: &Viewer<'_>,
    n: usize,
    rng: &mut ChaCha8Rng,
    draw: &mut dyn FnMut(&mut ChaCha8Rng) -> ItemShape,
) -> Result<(usize, usize), Draw> {
    let spec = viewer.spec;
    let outline = Footprint::of(physics, &objects[0]);
    let (centre, target_yaw) = (outline.centre, outline.long_axis_yaw());
    let reserve = if spec.fully_occluded {
        MAX_PAPER_COVERS.min(n)
    } else {
        0
    };
    let mut steps = 0;
    let over = {
        let mut d = objects[0].shape.bbox_sides_m();
        d.sort_by(|a, b| b.total_cmp(a));
        [d[0], d[1]]
    };
    let start = rng.random_range(0.0..2.0 * PI);
    let spread = spec.table.pile_radius_m as f32;
    let mut used = 0;
    // Covers laid over the target until nothing of it is exposed from above (as a person sets
    // the scene up: the target, what hides it, then the rest of the pile around).
    while used < reserve {
        let exposed = exposed_points(physics, &objects[0]);
        if used > 0 && exposed.is_empty() {
            break;
        }
        let shape = cover_shape(over, rng, draw);
        let aim = if used == 0 || exposed.is_empty() {
            centre
        } else {
            let n = exposed.len() as f32;
            let s = exposed
                .iter()
                .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
            [s[0] / n, s[1] / n]
        };
        // Lying on its largest face, its long side along the target's for the first cover
        // (it hides most), at a random yaw for the later ones.
        let rest = resting_rotation(&shape);
        let yaw = if used == 0 {
            target_yaw
                + long_side_yaw(&shape, rest)
                + rng.random_range(-FIRST_COVER_YAW_JITTER_RAD..FIRST_COVER_YAW_JITTER_RAD)
        } else {
            rng.random_range(0.0..2.0 * PI)
        };
        let jitter = COVER_XY_JITTER_M;
        let xy = [
            aim[0] + rng.random_range(-jitter..jitter),
            aim[1] + rng.random_range(-jitter..jitter),
        ];
        drop_item(
            physics,
            objects,
            spec,
            shape,
            xy,
            Quat::from_rotation_z(yaw) * rest,
            0,
            rng,
        )?;
        steps += spec.physics.steps_between_drops;
        let bodies: Vec<_> = objects.iter().map(|o| o.body).collect();
        steps += physics
            .settle(&bodies, spec.physics.max_settle_steps, "settling a cover")
            .map_err(|e| Draw::Reject(e.to_string()))?;
        used += 1;
    }
    // The pile around the target: the first ring against its sides, the rest beyond.
    for i in 0..n - reserve {
        let shape = draw(rng);
        let r = bounding_radius(&shape.local_mesh());
        let xy = around_xy(&outline, 0.0, r, spread, i, start, rng);
        let rotation = crate::sim::random_rotation(rng);
        drop_item(physics, objects, spec, shape, xy, rotation, 0, rng)?;
        steps += spec.physics.steps_between_drops;
    }
    let bodies: Vec<_> = objects.iter().map(|o| o.body).collect();
    steps += physics
        .settle(
            &bodies,
            spec.physics.max_settle_steps,
            "settling around the target",
        )
        .map_err(|e| Draw::Reject(e.to_string()))?;
    // The covers hide it from above and the pile around from the sides; a scan view that still
    // sees it re-draws the scene (nothing is leant over it from the side).
    if reserve > 0
        && let Some((view, seen)) = viewer.sees_target(physics, objects)
    {
        return Err(Draw::Reject(format!(
            "{used} covers and the pile around the target leave it visible from scan view {view} \
             ({seen} of its pixels)"
        )));
    }
    // Reserved items not needed as covers go around the pile's edge.
    for _ in used..reserve {
        let shape = draw(rng);
        let r = bounding_radius(&shape.local_mesh());
        let xy = around_xy(&outline, 0.5 * r + 0.03, r, spread, RING, 0.0, rng);
        let rotation = crate::sim::random_rotation(rng);
        drop_item(physics, objects, spec, shape, xy, rotation, 0, rng)?;
        steps += spec.physics.steps_between_drops;
    }
    Ok((steps, used))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_first_ring_starts_clear_of_the_target_and_the_rest_lies_beyond_it() {
        // A 10 cm × 4 cm outline centred at (0.1, −0.2).
        let target = Footprint {
            centre: [0.1, -0.2],
            offsets: vec![[0.05, 0.02], [-0.05, 0.02], [-0.05, -0.02], [0.05, -0.02]],
        };
        assert!(
            RING_CLEARANCE.0 >= 1.0,
            "the ring must start clear of the target"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = 0.04;
        for trial in 0..200 {
            let i = trial % (RING + 3);
            let [x, y] = around_xy(&target, 0.0, r, 0.07, i, 0.3, &mut rng);
            let (dx, dy) = (x - target.centre[0], y - target.centre[1]);
            let d = dx.hypot(dy);
            let reach = target.reach([dx / d, dy / d]);
            let clearance = (d - reach) / r;
            let (lo, hi) = if i < RING {
                RING_CLEARANCE
            } else {
                (0.7, 1.3 + 0.07 / r)
            };
            assert!(
                clearance >= lo - 1e-4 && clearance <= hi + 1e-4,
                "item {i}: {clearance} radii beyond the target's reach, outside [{lo}, {hi}]"
            );
        }
    }
}
