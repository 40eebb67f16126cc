//! How the target's pile is built for [`Burial::Paper`](crate::scenario::Burial::Paper): the
//! way mechanical-search experiments are set up by hand. The target rests in its pile; items
//! are laid over it one at a time (the first along its long side, each later one over the part
//! still exposed from above) until nothing of it shows from above; the pile's other items are
//! dropped around it (a first ring against its sides, the rest beyond), not onto it; if a scan
//! view still sees a target pixel, the covers left are laid against the side that view sees.
//! At most [`MAX_PAPER_COVERS`] covers in all; the scene is re-drawn when they are not enough.
//! Items reserved for covers but not needed go around the pile's edge.
//!
//! World frame, metres (z up, the table top at z = 0).

use crate::physics::{Physics, STATIC_USER_DATA};
use crate::render::{RenderItem, TablePlane};
use crate::scenario::{MAX_PAPER_COVERS, ScenarioSpec};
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
    /// Target pixels seen from each scan view (ground truth, scene building only), with the
    /// view's camera centre (world x, y).
    fn target_pixels(&self, physics: &Physics, objects: &[SimObject]) -> Vec<(usize, [f32; 2])> {
        let items: Vec<RenderItem<'_>> = crate::sim::render_items_of(objects, physics, self.walls);
        let table = TablePlane {
            half_extent_m: self.spec.table.half_extent_m.map(|h| h as f32),
        };
        crate::robot::ScanPlan::square(&self.spec.scan)
            .camera_poses
            .iter()
            .map(|pose| {
                let c = pose.centre_world();
                (
                    crate::sim::target_pixels_among(
                        &items,
                        &objects[0],
                        physics,
                        &table,
                        self.intrinsics,
                        pose,
                    ),
                    [c.x as f32, c.y as f32],
                )
            })
            .collect()
    }

    /// Whether any scan view sees a target pixel.
    fn sees_target(&self, physics: &Physics, objects: &[SimObject]) -> bool {
        self.target_pixels(physics, objects)
            .iter()
            .any(|(n, _)| *n > 0)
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
const COVER_CANDIDATES: usize = 8;

/// A cover: of [`COVER_CANDIDATES`] random distractors, one the gripper can take lying on its largest face
/// (its middle side at most [`COVER_MAX_WIDTH_M`]) when any of them is, and among those the one
/// whose largest face best spans `over` (the target's two longer sides, metres): the largest
/// shortfall of its two longer sides under those is smallest. It is laid on that face.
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
    let shortfall = |d: [f64; 3]| (over[0] - d[0]).max(over[1] - d[1]);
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
/// steps taken and the covers laid; rejects the draw when the covers cannot hide the target.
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
            target_yaw + long_side_yaw(&shape, rest) + rng.random_range(-0.2..0.2)
        } else {
            rng.random_range(0.0..2.0 * PI)
        };
        let jitter = 0.01;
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
    // Seen from a side by some scan view: the covers left go against that side, one at a time.
    while used < reserve {
        let views = viewer.target_pixels(physics, objects);
        let Some(&(_, cam)) = views.iter().filter(|(n, _)| *n > 0).max_by_key(|(n, _)| *n) else {
            break;
        };
        let shape = cover_shape(over, rng, draw);
        let (dx, dy) = (cam[0] - centre[0], cam[1] - centre[1]);
        let d = dx.hypot(dy).max(1e-3);
        let dir = [dx / d, dy / d];
        let r = bounding_radius(&shape.local_mesh());
        let off = outline.reach(dir) + 0.4 * r;
        let xy = [centre[0] + off * dir[0], centre[1] + off * dir[1]];
        let rotation = crate::sim::random_rotation(rng);
        drop_item(physics, objects, spec, shape, xy, rotation, 0, rng)?;
        steps += spec.physics.steps_between_drops;
        let bodies: Vec<_> = objects.iter().map(|o| o.body).collect();
        steps += physics
            .settle(&bodies, spec.physics.max_settle_steps, "settling a cover")
            .map_err(|e| Draw::Reject(e.to_string()))?;
        used += 1;
    }
    if reserve > 0 && viewer.sees_target(physics, objects) {
        return Err(Draw::Reject(format!(
            "{used} covers laid over the target still leave it visible from a scan view"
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
