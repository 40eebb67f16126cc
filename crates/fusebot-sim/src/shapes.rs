//! Item shapes: their colliders, their surface triangles (for rendering and tag placement) and
//! how they are drawn at random.
//!
//! Every shape is described in its body's local frame, centred on the origin, in metres:
//! cylinders and capsules have their axis along local y (rapier's convention).

use crate::mesh::MeshLibrary;
use crate::scenario::{MAX_ITEM_SIDE_M, MIN_ITEM_SIDE_M, ShapeKind};
use rand::Rng;
use rapier3d::parry::shape::{Ball, Capsule, Cuboid, Cylinder};
use rapier3d::prelude::{ColliderBuilder, Vector};
use serde::Serialize;

/// The geometry of one item, in its body's local frame (metres).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ItemShape {
    /// A box with these half extents.
    Box {
        /// Half extents along local x, y, z, metres.
        half_m: [f64; 3],
    },
    /// A flat box (its smallest half extent is 1–2 cm).
    FlatBox {
        /// Half extents along local x, y, z, metres.
        half_m: [f64; 3],
    },
    /// A cylinder along local y.
    Cylinder {
        /// Radius, metres.
        radius_m: f64,
        /// Half of the height, metres.
        half_height_m: f64,
    },
    /// A capsule along local y: a segment of length `2 · half_length_m` swept by a ball.
    Capsule {
        /// Radius, metres.
        radius_m: f64,
        /// Half of the segment's length, metres.
        half_length_m: f64,
    },
    /// A ball.
    Ball {
        /// Radius, metres.
        radius_m: f64,
    },
    /// The convex hull of these points.
    Convex {
        /// Hull vertices in the local frame, metres.
        points_m: Vec<[f64; 3]>,
        /// The mesh file it came from, for the user's own meshes.
        source: Option<String>,
    },
}

/// Surface triangles of a shape in its local frame (metres, f32 for the rasterizer).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalMesh {
    /// Vertices, local frame.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl ItemShape {
    /// The kind's name as in the scenario spec (`"box"`, `"cylinder"`, …).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Self::Box { .. } => "box",
            Self::FlatBox { .. } => "flat_box",
            Self::Cylinder { .. } => "cylinder",
            Self::Capsule { .. } => "capsule",
            Self::Ball { .. } => "ball",
            Self::Convex { .. } => "convex",
        }
    }

    /// Sides of the local axis-aligned bounding box, metres (what a catalog lists).
    pub fn bbox_sides_m(&self) -> [f64; 3] {
        match self {
            Self::Box { half_m } | Self::FlatBox { half_m } => half_m.map(|h| 2.0 * h),
            Self::Cylinder {
                radius_m,
                half_height_m,
            } => [2.0 * radius_m, 2.0 * half_height_m, 2.0 * radius_m],
            Self::Capsule {
                radius_m,
                half_length_m,
            } => [
                2.0 * radius_m,
                2.0 * (half_length_m + radius_m),
                2.0 * radius_m,
            ],
            Self::Ball { radius_m } => [2.0 * radius_m; 3],
            Self::Convex { points_m, .. } => {
                let mut lo = [f64::INFINITY; 3];
                let mut hi = [f64::NEG_INFINITY; 3];
                for p in points_m {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                [0, 1, 2].map(|k| hi[k] - lo[k])
            }
        }
    }

    /// The rapier collider (shape only; material is set by the caller). `None` for a
    /// degenerate hull.
    pub fn collider(&self) -> Option<ColliderBuilder> {
        let f = |x: f64| x as f32;
        Some(match self {
            Self::Box { half_m } | Self::FlatBox { half_m } => {
                ColliderBuilder::cuboid(f(half_m[0]), f(half_m[1]), f(half_m[2]))
            }
            Self::Cylinder {
                radius_m,
                half_height_m,
            } => ColliderBuilder::cylinder(f(*half_height_m), f(*radius_m)),
            Self::Capsule {
                radius_m,
                half_length_m,
            } => ColliderBuilder::capsule_y(f(*half_length_m), f(*radius_m)),
            Self::Ball { radius_m } => ColliderBuilder::ball(f(*radius_m)),
            Self::Convex { points_m, .. } => {
                let pts: Vec<Vector> = points_m
                    .iter()
                    .map(|p| Vector::new(f(p[0]), f(p[1]), f(p[2])))
                    .collect();
                ColliderBuilder::convex_hull(&pts)?
            }
        })
    }

    /// The surface triangles in the local frame (curved shapes tessellated).
    pub fn local_mesh(&self) -> LocalMesh {
        let f = |x: f64| x as f32;
        let (v, t) = match self {
            Self::Box { half_m } | Self::FlatBox { half_m } => {
                Cuboid::new(Vector::new(f(half_m[0]), f(half_m[1]), f(half_m[2]))).to_trimesh()
            }
            Self::Cylinder {
                radius_m,
                half_height_m,
            } => Cylinder::new(f(*half_height_m), f(*radius_m)).to_trimesh(24),
            Self::Capsule {
                radius_m,
                half_length_m,
            } => Capsule::new_y(f(*half_length_m), f(*radius_m)).to_trimesh(20, 8),
            Self::Ball { radius_m } => Ball::new(f(*radius_m)).to_trimesh(20, 10),
            Self::Convex { points_m, .. } => {
                let pts: Vec<Vector> = points_m
                    .iter()
                    .map(|p| Vector::new(f(p[0]), f(p[1]), f(p[2])))
                    .collect();
                rapier3d::parry::transformation::convex_hull(&pts)
            }
        };
        LocalMesh {
            vertices: v.iter().map(|p| [p.x, p.y, p.z]).collect(),
            triangles: t,
        }
    }

    /// A shape of `kind` whose bounding box has the given sides (metres; see
    /// [`crate::scenario::TargetShapeSpec::dims_m`] for how each kind reads them).
    pub fn with_dims<R: Rng + ?Sized>(kind: ShapeKind, dims: [f64; 3], rng: &mut R) -> Self {
        let half = dims.map(|d| d / 2.0);
        match kind {
            ShapeKind::Box | ShapeKind::Random => Self::Box { half_m: half },
            ShapeKind::FlatBox => Self::FlatBox { half_m: half },
            ShapeKind::Cylinder => Self::Cylinder {
                radius_m: half[0].min(half[1]),
                half_height_m: half[2],
            },
            ShapeKind::Capsule => {
                let r = half[0].min(half[1]);
                Self::Capsule {
                    radius_m: r,
                    half_length_m: (half[2] - r).max(0.002),
                }
            }
            ShapeKind::Ball => Self::Ball { radius_m: half[0] },
            ShapeKind::Convex => {
                // Random points on the box's faces, scaled to touch every face.
                let mut pts: Vec<[f64; 3]> = (0..14)
                    .map(|_| {
                        let mut p = [0.0; 3];
                        for k in 0..3 {
                            p[k] = rng.random_range(-1.0..=1.0) * half[k];
                        }
                        let axis = rng.random_range(0..3);
                        p[axis] = if rng.random::<bool>() {
                            half[axis]
                        } else {
                            -half[axis]
                        };
                        p
                    })
                    .collect();
                // Make sure every face is reached so the box sides are exact.
                for k in 0..3 {
                    for s in [-1.0, 1.0] {
                        let mut p = [0.0; 3];
                        p[k] = s * half[k];
                        pts.push(p);
                    }
                }
                Self::Convex {
                    points_m: pts,
                    source: None,
                }
            }
        }
    }

    /// A random item of `kind` with sides within 3–20 cm.
    pub fn random<R: Rng + ?Sized>(kind: ShapeKind, rng: &mut R) -> Self {
        Self::random_with_middle(kind, 0.08, rng)
    }

    /// A random target of `kind`: as [`ItemShape::random`], but its middle side stays at most
    /// 70 mm, 15 mm under the gripper's opening, so that the target resting on its largest face
    /// can be taken across it (the paper's targets are items its gripper can pick).
    pub fn random_target<R: Rng + ?Sized>(kind: ShapeKind, rng: &mut R) -> Self {
        Self::random_with_middle(kind, 0.07, rng)
    }

    fn random_with_middle<R: Rng + ?Sized>(kind: ShapeKind, middle: f64, rng: &mut R) -> Self {
        let kind = match kind {
            ShapeKind::Random => [
                ShapeKind::Box,
                ShapeKind::FlatBox,
                ShapeKind::Cylinder,
                ShapeKind::Capsule,
                ShapeKind::Ball,
                ShapeKind::Convex,
            ][rng.random_range(0..6)],
            k => k,
        };
        // Sides as (long, middle, short): the middle side stays below the 85 mm opening so an
        // item resting on its largest face can be taken across it, as in a warehouse bin.
        let mut side = |lo: f64, hi: f64| rng.random_range(lo..=hi);
        let dims = match kind {
            ShapeKind::Box => [side(0.06, 0.20), side(0.04, middle), side(0.03, 0.07)],
            ShapeKind::FlatBox => [side(0.10, 0.20), side(0.05, middle), side(0.02, 0.04)],
            ShapeKind::Cylinder => {
                let d = side(0.04, middle);
                [d, d, side(0.06, 0.18)]
            }
            ShapeKind::Capsule => {
                let d = side(0.03, 0.06);
                [d, d, side(d + 0.03, 0.16)]
            }
            ShapeKind::Ball => [side(0.05, middle); 3],
            ShapeKind::Convex | ShapeKind::Random => {
                [side(0.05, 0.14), side(0.04, middle), side(0.03, 0.07)]
            }
        };
        let dims = dims.map(|d| d.clamp(MIN_ITEM_SIDE_M, MAX_ITEM_SIDE_M));
        Self::with_dims(kind, dims, rng)
    }

    /// A distractor: from the mesh library with probability `mesh_fraction` when one is given,
    /// else a random primitive.
    pub fn random_distractor<R: Rng + ?Sized>(
        rng: &mut R,
        meshes: Option<&MeshLibrary>,
        mesh_fraction: f64,
    ) -> Self {
        if let Some(lib) = meshes
            && !lib.is_empty()
            && rng.random::<f64>() < mesh_fraction
        {
            return lib.draw(rng);
        }
        Self::random(ShapeKind::Random, rng)
    }
}

impl LocalMesh {
    /// The vertices moved by `pose` (e.g. `T_world_body` gives world-frame vertices), metres.
    pub fn vertices_in(&self, pose: &rapier3d::glamx::Pose3) -> Vec<rapier3d::glamx::Vec3> {
        self.vertices
            .iter()
            .map(|v| pose.transform_point(rapier3d::glamx::Vec3::from_array(*v)))
            .collect()
    }

    /// A uniformly random point on the surface, local frame (metres).
    pub fn random_surface_point<R: Rng + ?Sized>(&self, rng: &mut R) -> [f64; 3] {
        let v = |i: u32| {
            let p = self.vertices[i as usize];
            [p[0] as f64, p[1] as f64, p[2] as f64]
        };
        let areas: Vec<f64> = self
            .triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let n = [
                    u[1] * w[2] - u[2] * w[1],
                    u[2] * w[0] - u[0] * w[2],
                    u[0] * w[1] - u[1] * w[0],
                ];
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .collect();
        let total: f64 = areas.iter().sum();
        let mut pick = rng.random::<f64>() * total;
        let mut idx = areas.len() - 1;
        for (i, a) in areas.iter().enumerate() {
            if pick < *a {
                idx = i;
                break;
            }
            pick -= a;
        }
        let t = self.triangles[idx];
        let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
        let (mut r1, mut r2) = (rng.random::<f64>(), rng.random::<f64>());
        if r1 + r2 > 1.0 {
            (r1, r2) = (1.0 - r1, 1.0 - r2);
        }
        [0, 1, 2].map(|k| a[k] + r1 * (b[k] - a[k]) + r2 * (c[k] - a[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_items_stay_within_3_to_20_cm() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..300 {
            let s = ItemShape::random(ShapeKind::Random, &mut rng);
            for d in s.bbox_sides_m() {
                assert!((0.0299..=0.2001).contains(&d), "{s:?} {d}");
            }
            assert!(s.collider().is_some());
            assert!(!s.local_mesh().triangles.is_empty());
        }
    }

    #[test]
    fn cylinder_dims_read_as_diameter_and_height() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let s = ItemShape::with_dims(ShapeKind::Cylinder, [0.06, 0.06, 0.15], &mut rng);
        let b = s.bbox_sides_m();
        assert!((b[0] - 0.06).abs() < 1e-12 && (b[1] - 0.15).abs() < 1e-12);
        let mesh = s.local_mesh();
        let ymax = mesh.vertices.iter().map(|v| v[1]).fold(f32::MIN, f32::max);
        assert!((ymax - 0.075).abs() < 1e-6);
    }
}
