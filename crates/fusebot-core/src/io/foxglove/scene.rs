//! What the robot believes, as Foxglove scene entities in the world frame
//! ([`super::WORLD_FRAME`]: z up, the table top at z = 0, metres): the visibility map and the
//! occupancy distribution as voxel cubes, the tag estimates with their covariance ellipsoids,
//! the chosen grasp as a gripper, and the workspace box.
//!
//! Every voxel cube is centred on its voxel's centre (`min + (i + 0.5) · resolution`) with
//! sides of one voxel edge. To keep a recording small only some voxels are drawn (see
//! [`visibility_entity`] and [`occupancy_entity`]); each entity's metadata says how many were
//! drawn of how many.

use super::messages::{
    Color, CubePrimitive, LINE_LIST, LinePrimitive, Pose, Quaternion, SceneEntity, SpherePrimitive,
    TextPrimitive, Time, Vector3,
};
use crate::catalog::Epc;
use crate::grid::GridSpec;
use crate::map::{VisibilityMap, VoxelClass};
use crate::occupancy::Distribution;
use crate::policy::PlannedGrasp;
use crate::rf::TagEstimate;
use crate::search::Lifted;
use crate::viz::viridis;
use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3 as NVector3};

/// Colour of an observed-surface voxel.
pub const SURFACE_COLOR: Color = Color {
    r: 0.55,
    g: 0.6,
    b: 0.7,
    a: 0.9,
};

/// Colour of a never-observed voxel at or above the table (`C = 1`).
pub const UNOBSERVED_COLOR: Color = Color {
    r: 1.0,
    g: 0.55,
    b: 0.1,
    a: 0.3,
};

/// A tag's ellipsoid spans this many standard deviations each side of the estimate.
pub const ELLIPSOID_SIGMAS: f64 = 2.0;
/// The smallest drawn ellipsoid diameter, metres (a near-certain axis stays visible).
pub const MIN_ELLIPSOID_DIAMETER_M: f64 = 0.005;
/// The largest drawn ellipsoid diameter, metres (a hopeless axis does not hide the scene).
pub const MAX_ELLIPSOID_DIAMETER_M: f64 = 2.0;

/// A cube of voxel `flat` of `spec` in `color`.
fn voxel_cube(spec: &GridSpec, flat: usize, color: Color) -> CubePrimitive {
    let c = spec.centre(spec.unflat(flat));
    let r = spec.resolution();
    CubePrimitive {
        pose: Pose::at([c.x, c.y, c.z]),
        size: Vector3::new([r; 3]),
        color,
    }
}

/// Every `stride`-th item of `items`, with the smallest stride that keeps at most `max`.
fn thin<T: Copy>(items: &[T], max: usize) -> (Vec<T>, usize) {
    let stride = items.len().div_ceil(max.max(1)).max(1);
    (items.iter().step_by(stride).copied().collect(), stride)
}

/// The twelve edges of the box `[min, max]` (metres) as a line list.
pub fn box_outline(min: [f64; 3], max: [f64; 3], color: Color) -> LinePrimitive {
    let corner = |i: usize| {
        Vector3::new([
            if i & 1 == 0 { min[0] } else { max[0] },
            if i & 2 == 0 { min[1] } else { max[1] },
            if i & 4 == 0 { min[2] } else { max[2] },
        ])
    };
    let mut points = Vec::with_capacity(24);
    for a in 0..8usize {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                points.push(corner(a));
                points.push(corner(a | bit));
            }
        }
    }
    LinePrimitive {
        kind: LINE_LIST,
        pose: Pose::at([0.0; 3]),
        thickness: 0.002,
        scale_invariant: false,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The visibility map (entity `visibility`): a cube for each observed-surface voxel
/// ([`SURFACE_COLOR`]) and each never-observed voxel at or above the table
/// ([`UNOBSERVED_COLOR`]: where something may hide); observed-free voxels are not drawn. When
/// there are more than `max_cubes` such voxels, every k-th of them (in C order) is drawn, with
/// the smallest k that keeps at most `max_cubes`. The workspace box is outlined.
pub fn visibility_entity(map: &VisibilityMap, t: Time, max_cubes: usize) -> SceneEntity {
    let spec = map.spec();
    let nz = spec.shape()[2];
    let mut drawn: Vec<(usize, bool)> = Vec::new();
    let (mut surface, mut unobserved) = (0usize, 0usize);
    for i in 0..spec.len() {
        match map.class_at(i) {
            VoxelClass::Surface => {
                surface += 1;
                drawn.push((i, true));
            }
            VoxelClass::Unobserved if !spec.layer_below_table(i % nz) => {
                unobserved += 1;
                drawn.push((i, false));
            }
            _ => {}
        }
    }
    let (kept, stride) = thin(&drawn, max_cubes);
    let mut e = SceneEntity::new(t, "visibility")
        .with_meta("surface_voxels", surface)
        .with_meta("unobserved_voxels", unobserved)
        .with_meta("cubes", kept.len())
        .with_meta("every_kth_voxel", stride)
        .with_meta("resolution_m", spec.resolution());
    e.cubes = kept
        .iter()
        .map(|&(i, is_surface)| {
            let color = if is_surface {
                SURFACE_COLOR
            } else {
                UNOBSERVED_COLOR
            };
            voxel_cube(spec, i, color)
        })
        .collect();
    e.lines.push(box_outline(
        spec.min(),
        spec.max(),
        Color {
            r: 1.0,
            g: 1.0,
            b: 1.0,
            a: 0.6,
        },
    ));
    e
}

/// The occupancy distribution `P` (entity `occupancy`): a cube for each voxel with
/// `P ≥ min_fraction · max P` (and `P > 0`), coloured by viridis of `P / max P` and more opaque
/// the more probable (alpha `0.15 + 0.75 · P / max P`). When more than `max_cubes` voxels pass,
/// the `max_cubes` most probable are drawn. The metadata gives the threshold, the peak and
/// the probability mass drawn.
pub fn occupancy_entity(
    dist: &Distribution,
    t: Time,
    min_fraction: f32,
    max_cubes: usize,
) -> SceneEntity {
    let grid = dist.grid();
    let spec = grid.spec();
    let (_, peak) = dist.argmax();
    let threshold = min_fraction * peak;
    let mut above: Vec<(usize, f32)> = grid
        .as_slice()
        .iter()
        .enumerate()
        .filter(|&(_, &p)| p > 0.0 && p >= threshold)
        .map(|(i, &p)| (i, p))
        .collect();
    let passing = above.len();
    if above.len() > max_cubes {
        above.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        above.truncate(max_cubes);
    }
    let mass: f64 = above.iter().map(|&(_, p)| f64::from(p)).sum();
    let mut e = SceneEntity::new(t, "occupancy")
        .with_meta("min_fraction_of_peak", min_fraction)
        .with_meta("peak_probability", peak)
        .with_meta("voxels_above_threshold", passing)
        .with_meta("cubes", above.len())
        .with_meta("probability_drawn", format!("{mass:.4}"))
        .with_meta("resolution_m", spec.resolution());
    e.cubes = above
        .iter()
        .map(|&(i, p)| {
            let x = if peak > 0.0 { p / peak } else { 0.0 };
            voxel_cube(spec, i, Color::rgb8(viridis(x), 0.15 + 0.75 * f64::from(x)))
        })
        .collect();
    e
}

/// The axes and diameters (metres) of the ellipsoid `ELLIPSOID_SIGMAS` standard deviations
/// around an estimate with position covariance `cov` (m², world frame): the orientation whose
/// x, y, z are the covariance's eigenvectors, and the diameters along them, clamped to
/// [`MIN_ELLIPSOID_DIAMETER_M`, `MAX_ELLIPSOID_DIAMETER_M`]. `None` for a covariance with a
/// non-finite entry.
pub fn covariance_ellipsoid(cov: &Matrix3<f64>) -> Option<(UnitQuaternion<f64>, [f64; 3])> {
    if cov.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let sym = (cov + cov.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let mut axes = eig.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.set_column(2, &(-axes.column(2)));
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
    let d = |l: f64| {
        (2.0 * ELLIPSOID_SIGMAS * l.max(0.0).sqrt())
            .clamp(MIN_ELLIPSOID_DIAMETER_M, MAX_ELLIPSOID_DIAMETER_M)
    };
    let l = eig.eigenvalues;
    Some((rotation, [d(l[0]), d(l[1]), d(l[2])]))
}

/// One entity per localized tag (`tag/EPC`): a 1.5 cm sphere at the estimate, its covariance
/// ellipsoid ([`covariance_ellipsoid`], translucent) when the localizer gave one, and its EPC
/// as a label. The target's own tag (`target_epc`) is green, the others magenta.
pub fn tag_entities(tags: &[TagEstimate], target_epc: Option<&Epc>, t: Time) -> Vec<SceneEntity> {
    tags.iter()
        .map(|tag| {
            let p = tag.position;
            let is_target = target_epc == Some(&tag.epc);
            let rgb = if is_target {
                [40, 200, 80]
            } else {
                [220, 40, 200]
            };
            let mut e = SceneEntity::new(t, format!("tag/{}", tag.epc.0))
                .with_meta("epc", &tag.epc.0)
                .with_meta("target", is_target)
                .with_meta("ellipsoid_sigmas", ELLIPSOID_SIGMAS);
            e.spheres.push(SpherePrimitive {
                pose: Pose::at([p.x, p.y, p.z]),
                size: Vector3::new([0.015; 3]),
                color: Color::rgb8(rgb, 1.0),
            });
            match tag.covariance.as_ref().and_then(covariance_ellipsoid) {
                Some((rotation, d)) => {
                    e.spheres.push(SpherePrimitive {
                        pose: Pose {
                            position: Vector3::new([p.x, p.y, p.z]),
                            orientation: Quaternion::of(&rotation),
                        },
                        size: Vector3::new(d),
                        color: Color::rgb8(rgb, 0.25),
                    });
                    e = e.with_meta(
                        "diameters_m",
                        format!("{:.4} {:.4} {:.4}", d[0], d[1], d[2]),
                    );
                }
                None => e = e.with_meta("diameters_m", "no covariance"),
            }
            e.texts.push(label([p.x, p.y, p.z + 0.03], &tag.epc.0, rgb));
            e
        })
        .collect()
}

/// A billboard label 2 cm high at `at` (metres).
fn label(at: [f64; 3], text: &str, rgb: [u8; 3]) -> TextPrimitive {
    TextPrimitive {
        pose: Pose::at(at),
        billboard: true,
        font_size: 0.02,
        scale_invariant: false,
        color: Color::rgb8(rgb, 1.0),
        text: text.to_owned(),
    }
}

/// What became of a drawn grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspOutcome {
    /// Planned, not executed (`fusebot plan`): blue.
    Planned,
    /// Executed; what came up: the target green, a distractor orange, nothing red.
    Executed(Lifted),
}

impl GraspOutcome {
    fn rgb(self) -> [u8; 3] {
        match self {
            Self::Planned => [50, 130, 255],
            Self::Executed(Lifted::Target) => [40, 200, 80],
            Self::Executed(Lifted::Distractor) => [255, 150, 30],
            Self::Executed(Lifted::Nothing) => [230, 40, 40],
        }
    }

    /// `planned`, or what was lifted (`target`, `distractor`, `nothing`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Planned => "planned",
            Self::Executed(l) => l.name(),
        }
    }
}

/// Finger box of the drawn gripper: across the closing axis, along it and vertical, metres.
const FINGER_M: [f64; 3] = [0.012, 0.022, 0.05];
/// Height of the drawn palm, metres.
const PALM_M: f64 = 0.015;
/// Height of the drawn wrist above the palm, metres.
const WRIST_M: f64 = 0.15;

/// The grasp as a parallel-jaw gripper (entity `grasp`), approaching straight down: two
/// fingers opened to `opening_m` about the grasp centre along the closing axis, their tips at
/// the grasp centre's height, a palm joining them, the wrist as a line upwards, a 1 cm sphere
/// at the grasp centre and a label. Coloured by `outcome`.
pub fn gripper_entity(g: &PlannedGrasp, outcome: GraspOutcome, t: Time) -> SceneEntity {
    let yaw = UnitQuaternion::from_axis_angle(&NVector3::z_axis(), g.grasp.yaw_rad);
    let centre = g.grasp.centre_world.coords;
    let at = |local: [f64; 3]| {
        let w = centre + yaw * NVector3::new(local[0], local[1], local[2]);
        [w.x, w.y, w.z]
    };
    let orientation = Quaternion::of(&yaw);
    let rgb = outcome.rgb();
    let color = Color::rgb8(rgb, 0.85);
    let cube = |local: [f64; 3], size: [f64; 3]| CubePrimitive {
        pose: Pose {
            position: Vector3::new(at(local)),
            orientation,
        },
        size: Vector3::new(size),
        color,
    };
    let half = g.grasp.opening_m / 2.0 + FINGER_M[0] / 2.0;
    let top = FINGER_M[2];
    let mut e = SceneEntity::new(t, "grasp")
        .with_meta("outcome", outcome.name())
        .with_meta("mask", g.label.map_or("none".to_owned(), |l| l.to_string()))
        .with_meta("quality", g.pixel.quality)
        .with_meta("yaw_rad", g.grasp.yaw_rad)
        .with_meta("opening_m", g.grasp.opening_m);
    e.cubes = vec![
        cube([-half, 0.0, top / 2.0], FINGER_M),
        cube([half, 0.0, top / 2.0], FINGER_M),
        cube(
            [0.0, 0.0, top + PALM_M / 2.0],
            [g.grasp.opening_m + 2.0 * FINGER_M[0], FINGER_M[1], PALM_M],
        ),
    ];
    e.spheres.push(SpherePrimitive {
        pose: Pose::at(at([0.0; 3])),
        size: Vector3::new([0.01; 3]),
        color: Color::rgb8(rgb, 1.0),
    });
    e.lines.push(LinePrimitive {
        kind: LINE_LIST,
        pose: Pose::at([0.0; 3]),
        thickness: 0.006,
        scale_invariant: false,
        points: vec![
            Vector3::new(at([0.0, 0.0, top + PALM_M])),
            Vector3::new(at([0.0, 0.0, top + PALM_M + WRIST_M])),
        ],
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    let text = match g.label {
        Some(l) => format!("grasp mask {l}: {}", outcome.name()),
        None => format!("grasp: {}", outcome.name()),
    };
    e.texts.push(label(
        at([0.0, 0.0, top + PALM_M + WRIST_M + 0.02]),
        &text,
        rgb,
    ));
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::vision::Grasp;
    use nalgebra::Point3;

    fn spec() -> GridSpec {
        GridSpec::from_bounds([0.0, 0.0, -0.05], [0.2, 0.1, 0.1], 0.05).unwrap()
    }

    #[test]
    fn an_unobserved_map_draws_every_voxel_above_the_table_at_its_centre() {
        let map = VisibilityMap::new(spec());
        let e = visibility_entity(&map, Time::from_ns(0), 1000);
        // 4 × 2 × 3 voxels, of which the bottom layer (z centre −0.025) is below the table.
        assert_eq!(e.cubes.len(), 4 * 2 * 2);
        assert!(e.cubes.iter().all(|c| c.color == UNOBSERVED_COLOR));
        let first = &e.cubes[0];
        let p = first.pose.position;
        assert!(
            [p.x - 0.025, p.y - 0.025, p.z - 0.025]
                .iter()
                .all(|d| d.abs() < 1e-12)
        );
        assert_eq!(first.size, Vector3::new([0.05; 3]));
        assert_eq!(e.lines[0].points.len(), 24);
        let thinned = visibility_entity(&map, Time::from_ns(0), 5);
        assert!(thinned.cubes.len() <= 5 && !thinned.cubes.is_empty());
        assert!(
            thinned
                .metadata
                .iter()
                .any(|kv| kv.key == "every_kth_voxel" && kv.value == "4")
        );
    }

    #[test]
    fn occupancy_draws_voxels_above_the_fraction_of_the_peak_brightest_most_opaque() {
        let s = GridSpec::from_bounds([0.0, 0.0, 0.0], [0.2, 0.1, 0.1], 0.05).unwrap();
        let mut w = vec![0.0f32; s.len()];
        w[0] = 10.0;
        w[1] = 5.0;
        w[2] = 0.4; // 4 % of the peak: below a 5 % threshold
        w[3] = 0.6;
        let d = Distribution::from_weights(Grid::from_vec(s, w).unwrap()).unwrap();
        let e = occupancy_entity(&d, Time::from_ns(0), 0.05, 100);
        assert_eq!(e.cubes.len(), 3);
        let peak = e
            .cubes
            .iter()
            .find(|c| c.pose.position == Vector3::new([0.025, 0.025, 0.025]))
            .unwrap();
        assert!(e.cubes.iter().all(|c| c.color.a <= peak.color.a));
        assert!((peak.color.a - 0.9).abs() < 1e-6);
        let top = occupancy_entity(&d, Time::from_ns(0), 0.0, 2);
        assert_eq!(top.cubes.len(), 2, "the two most probable");
        assert!(top.cubes.iter().all(|c| c.pose.position.y == 0.025));
        let top_meta = |k: &str| {
            top.metadata
                .iter()
                .find(|kv| kv.key == k)
                .map(|kv| kv.value.clone())
        };
        assert_eq!(top_meta("voxels_above_threshold").unwrap(), "4");
    }

    #[test]
    fn an_ellipsoid_spans_two_sigmas_along_the_covariance_axes() {
        // σ = 1 cm along x, 4 cm along y, 2 cm along z, rotated 90° about z.
        let r = Rotation3::from_axis_angle(&NVector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let local = Matrix3::from_diagonal(&NVector3::new(1e-4, 16e-4, 4e-4));
        let cov = r.matrix() * local * r.matrix().transpose();
        let (rot, d) = covariance_ellipsoid(&cov).unwrap();
        // Each drawn axis has the diameter of the covariance along that axis.
        for (i, dia) in d.iter().enumerate() {
            let axis = rot * NVector3::ith(i, 1.0);
            let sigma = (axis.transpose() * cov * axis)[0].sqrt();
            assert!((dia - 4.0 * sigma).abs() < 1e-9, "{i}: {dia} vs {sigma}");
        }
        let mut sorted = d;
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 0.04).abs() < 1e-9 && (sorted[2] - 0.16).abs() < 1e-9);
        let degenerate = Matrix3::from_diagonal(&NVector3::new(0.0, -1e-6, 100.0));
        let (_, d) = covariance_ellipsoid(&degenerate).unwrap();
        assert!(d.contains(&MIN_ELLIPSOID_DIAMETER_M) && d.contains(&MAX_ELLIPSOID_DIAMETER_M));
        let mut nan = Matrix3::identity();
        nan[(0, 1)] = f64::NAN;
        assert!(covariance_ellipsoid(&nan).is_none());
    }

    #[test]
    fn tags_are_marked_with_their_ellipsoid_and_the_target_tag_is_green() {
        let tags = vec![
            TagEstimate {
                epc: Epc("A".into()),
                position: Point3::new(0.1, 0.0, 0.05),
                covariance: Some(Matrix3::identity() * 1e-4),
            },
            TagEstimate {
                epc: Epc("B".into()),
                position: Point3::new(0.0, 0.1, 0.05),
                covariance: None,
            },
        ];
        let es = tag_entities(&tags, Some(&Epc("B".into())), Time::from_ns(0));
        assert_eq!(es.len(), 2);
        assert_eq!(es[0].id, "tag/A");
        assert_eq!(es[0].spheres.len(), 2);
        assert!((es[0].spheres[1].size.x - 0.04).abs() < 1e-12);
        assert_eq!(es[1].spheres.len(), 1, "no covariance, no ellipsoid");
        assert_eq!(es[1].spheres[0].color, Color::rgb8([40, 200, 80], 1.0));
        assert_eq!(es[1].texts[0].text, "B");
    }

    #[test]
    fn the_gripper_opens_along_the_closing_axis_with_its_tips_at_the_grasp() {
        let g = PlannedGrasp {
            label: Some(3),
            pixel: Grasp {
                u: 1,
                v: 2,
                quality: 0.8,
                angle: 0.0,
                width: 10.0,
            },
            grasp: crate::TopDownGrasp::new(
                Point3::new(0.1, 0.2, 0.05),
                std::f64::consts::FRAC_PI_2,
                0.08,
                0.03,
            ),
        };
        let e = gripper_entity(&g, GraspOutcome::Executed(Lifted::Target), Time::from_ns(0));
        let [a, b, palm] = [&e.cubes[0], &e.cubes[1], &e.cubes[2]];
        // Yaw 90°: the fingers sit either side of the centre along world y.
        let half = 0.04 + FINGER_M[0] / 2.0;
        assert!((a.pose.position.x - 0.1).abs() < 1e-12);
        assert!((a.pose.position.y - (0.2 - half)).abs() < 1e-12);
        assert!((b.pose.position.y - (0.2 + half)).abs() < 1e-12);
        assert!((a.pose.position.z - a.size.z / 2.0 - 0.05).abs() < 1e-12);
        assert!(palm.pose.position.z > a.pose.position.z);
        assert_eq!(a.color, Color::rgb8([40, 200, 80], 0.85));
        assert_eq!(e.texts[0].text, "grasp mask 3: target");
        let planned = gripper_entity(&g, GraspOutcome::Planned, Time::from_ns(0));
        assert_eq!(planned.texts[0].text, "grasp mask 3: planned");
    }
}
