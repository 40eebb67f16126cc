//! A small synthetic scan: boxes on a table under a square camera scan, rendered analytically.
//!
//! This is a deterministic fixture for the demo, the docs and the tests, not a simulator: boxes
//! do not touch physics, they are placed where the code says. Depth is exact (no noise); the
//! target box is red. The layout: two piles, the target buried in the first, three tagged boxes.

use crate::catalog::{BoxDims, Catalog, CatalogItem, Epc};
use crate::geometry::{CameraPose, Intrinsics, PointWorld};
use crate::grid::GridSpec;
use crate::image::{DepthImage, RgbImage};
use crate::io::scan_config::{DEFAULT_DEPTH_SCALE, DEFAULT_MAX_RANGE};
use crate::io::{ScanConfig, TargetSpec};
use crate::observation::Observation;
use crate::rf::RfidRead;
use crate::rf::model::ReaderModel;
use nalgebra::{Point3, Vector3};
use rand::SeedableRng;

/// A box resting in the scene, rotated about the world z axis.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneBox {
    /// Centre, world frame, metres.
    pub centre: PointWorld,
    /// Half extents along the box's own axes, metres.
    pub half: [f64; 3],
    /// Rotation about world z, radians.
    pub yaw: f64,
    /// Colour in the RGB image.
    pub color: [u8; 3],
    /// The box's tag: EPC and tag position on its surface (world frame).
    pub tag: Option<(Epc, PointWorld)>,
}

impl SceneBox {
    /// An axis-aligned box spanning `[min, max]` (world frame, metres).
    pub fn from_corners(min: [f64; 3], max: [f64; 3], color: [u8; 3]) -> Self {
        let centre = Point3::new(
            (min[0] + max[0]) / 2.0,
            (min[1] + max[1]) / 2.0,
            (min[2] + max[2]) / 2.0,
        );
        let half = [
            (max[0] - min[0]) / 2.0,
            (max[1] - min[1]) / 2.0,
            (max[2] - min[2]) / 2.0,
        ];
        Self {
            centre,
            half,
            yaw: 0.0,
            color,
            tag: None,
        }
    }

    /// An axis-aligned box resting on the table: centre `(x, y)` and sides `size` (x, y, z),
    /// metres.
    pub fn on_table(x: f64, y: f64, size: [f64; 3], color: [u8; 3]) -> Self {
        Self::from_corners(
            [x - size[0] / 2.0, y - size[1] / 2.0, 0.0],
            [x + size[0] / 2.0, y + size[1] / 2.0, size[2]],
            color,
        )
    }

    /// The box's sides, metres.
    pub fn dims(&self) -> BoxDims {
        BoxDims::new([2.0 * self.half[0], 2.0 * self.half[1], 2.0 * self.half[2]])
            .expect("positive sides")
    }

    /// Ray parameter of the first intersection with `origin + t·dir` (t > 0), if any.
    fn hit(&self, origin: &PointWorld, dir: &Vector3<f64>) -> Option<f64> {
        let (s, c) = self.yaw.sin_cos();
        // Into box coordinates: rotate by −yaw about z.
        let rel = origin - self.centre;
        let o = [c * rel.x + s * rel.y, -s * rel.x + c * rel.y, rel.z];
        let d = [c * dir.x + s * dir.y, -s * dir.x + c * dir.y, dir.z];
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for a in 0..3 {
            if d[a].abs() < 1e-15 {
                if o[a].abs() > self.half[a] {
                    return None;
                }
            } else {
                let (mut lo, mut hi) =
                    ((-self.half[a] - o[a]) / d[a], (self.half[a] - o[a]) / d[a]);
                if lo > hi {
                    std::mem::swap(&mut lo, &mut hi);
                }
                t0 = t0.max(lo);
                t1 = t1.min(hi);
            }
        }
        (t0 <= t1 && t0 > 0.0).then_some(t0)
    }
}

/// A scene of boxes on the table plane z = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxScene {
    /// The boxes.
    pub boxes: Vec<SceneBox>,
    /// Which box is the target.
    pub target: Option<usize>,
}

impl BoxScene {
    /// Renders exact depth (camera-frame z, metres) and colour from `pose`; the table plane
    /// z = 0 is grey and extends forever.
    pub fn render(&self, intrinsics: &Intrinsics, pose: &CameraPose) -> Observation {
        let (w, h) = (intrinsics.width, intrinsics.height);
        let mut depth = DepthImage::empty(w, h);
        let mut color = RgbImage::black(w, h);
        let origin = pose.centre_world();
        let rot = pose.isometry().rotation;
        for v in 0..h {
            for u in 0..w {
                let ray_cam = intrinsics.deproject(u as f64, v as f64, 1.0).coords;
                let dir = rot * ray_cam;
                let mut best = f64::INFINITY;
                let mut rgb = [0, 0, 0];
                if dir.z < 0.0 {
                    best = -origin.z / dir.z;
                    rgb = [128, 128, 128];
                }
                for b in &self.boxes {
                    if let Some(t) = b.hit(&origin, &dir)
                        && t < best
                    {
                        best = t;
                        rgb = b.color;
                    }
                }
                // dir has unit camera z, so the ray parameter is the depth along the optical axis.
                if best.is_finite() {
                    depth.set(u, v, best as f32);
                    color.set(u, v, rgb);
                }
            }
        }
        Observation {
            depth,
            color: Some(color),
            intrinsics: intrinsics.clone(),
            pose: *pose,
        }
    }
}

/// Renders `boxes` on the table (see [`BoxScene::render`]).
pub fn render_boxes(intrinsics: &Intrinsics, pose: &CameraPose, boxes: &[SceneBox]) -> Observation {
    BoxScene {
        boxes: boxes.to_vec(),
        target: None,
    }
    .render(intrinsics, pose)
}

/// The benchmarks' frame: twelve boxes of assorted sizes and heights in a 4 × 3 grid around
/// the origin (13 cm by 12 cm apart, red), and two touching boxes of different heights (green
/// and blue) beyond them, all resting on the table.
pub fn assorted_boxes() -> Vec<SceneBox> {
    let mut boxes: Vec<SceneBox> = (0..12)
        .map(|i| {
            let (x, y) = (-0.2 + 0.13 * (i % 4) as f64, -0.12 + 0.12 * (i / 4) as f64);
            let size = [
                0.04 + 0.01 * (i % 3) as f64,
                0.05 + 0.015 * (i % 4) as f64,
                0.02 + 0.015 * (i % 5) as f64,
            ];
            SceneBox::on_table(x, y, size, [200, 30, 30])
        })
        .collect();
    boxes.push(SceneBox::on_table(
        0.02,
        0.2,
        [0.06, 0.06, 0.05],
        [30, 200, 30],
    ));
    boxes.push(SceneBox::on_table(
        0.08,
        0.2,
        [0.06, 0.06, 0.08],
        [30, 30, 200],
    ));
    boxes
}

/// A camera at `centre_world` (metres) looking straight down, as [`CameraPose::looking_down`].
pub fn camera_above(centre_world: [f64; 3]) -> CameraPose {
    CameraPose::looking_down(Vector3::from(centre_world))
}

/// The example scan: scene, frames, catalog, RFID reads, and the scan description.
#[derive(Debug, Clone)]
pub struct ExampleScan {
    /// The scene (known only to the generator).
    pub scene: BoxScene,
    /// `scan.toml`.
    pub config: ScanConfig,
    /// The frames of the square scan.
    pub observations: Vec<Observation>,
    /// The tagged boxes.
    pub catalog: Catalog,
    /// Range reads of every tag from the antenna positions (the camera centres).
    pub reads: Vec<RfidRead>,
}

/// The camera centres of a square scan: a `k × k` raster over `[x0, x1] × [y0, y1]` at height
/// `z` (metres), row by row in boustrophedon order.
pub fn square_scan(x: [f64; 2], y: [f64; 2], z: f64, k: usize) -> Vec<PointWorld> {
    let k = k.max(1);
    let lerp = |r: [f64; 2], i: usize| {
        if k == 1 {
            (r[0] + r[1]) / 2.0
        } else {
            r[0] + (r[1] - r[0]) * i as f64 / (k - 1) as f64
        }
    };
    let mut out = Vec::with_capacity(k * k);
    for j in 0..k {
        for i in 0..k {
            let i = if j % 2 == 0 { i } else { k - 1 - i };
            out.push(Point3::new(lerp(x, i), lerp(y, j), z));
        }
    }
    out
}

/// Builds the example scan with a 320×240 camera. `seed` drives the RFID noise only; the scene
/// is fixed.
pub fn example_scan(seed: u64) -> ExampleScan {
    example_scan_with(
        seed,
        &Intrinsics::pinhole(320, 240, 307.5, 307.5, 159.5, 119.5),
    )
}

/// Builds the example scan seen through `intrinsics`.
pub fn example_scan_with(seed: u64, intrinsics: &Intrinsics) -> ExampleScan {
    // The layout is shifted off the voxel lattice (by millimetres): faces lying exactly on voxel
    // faces make any two mappers' rounding disagree about which voxel a point falls in.
    let shift = |x: f64, y: f64, z: f64| {
        [
            x + 0.0031,
            y + 0.0019,
            if z > 0.0 { z + 0.0013 } else { 0.0 },
        ]
    };
    let shifted = |x: f64, y: f64, z: f64| Point3::from(shift(x, y, z));
    let at = |lo: [f64; 3], hi: [f64; 3], color: [u8; 3]| {
        SceneBox::from_corners(
            shift(lo[0], lo[1], lo[2]),
            shift(hi[0], hi[1], hi[2]),
            color,
        )
    };
    let grey = |g: u8| [g, g.saturating_sub(10), g.saturating_sub(25)];
    let mut boxes = vec![
        // Pile 1 around (-0.15, 0): the red target lies at the bottom, covered by two boxes.
        at([-0.22, -0.05, 0.0], [-0.10, 0.03, 0.05], [200, 20, 20]),
        at([-0.26, -0.09, 0.05], [-0.06, 0.07, 0.09], grey(170)),
        at([-0.20, -0.04, 0.09], [-0.12, 0.04, 0.15], grey(140)),
        at([-0.30, 0.08, 0.0], [-0.18, 0.18, 0.08], grey(190)),
        at([-0.05, -0.12, 0.0], [0.02, 0.00, 0.07], grey(120)),
        // Pile 2 around (0.2, 0.05): tagged boxes.
        at([0.12, -0.04, 0.0], [0.30, 0.10, 0.06], grey(150)),
        at([0.15, -0.02, 0.06], [0.27, 0.08, 0.12], grey(110)),
        at([0.10, 0.12, 0.0], [0.22, 0.20, 0.10], grey(180)),
    ];
    boxes[3].tag = Some((Epc("E200001".into()), shifted(-0.24, 0.08, 0.04)));
    boxes[5].tag = Some((Epc("E200002".into()), shifted(0.21, -0.04, 0.03)));
    boxes[6].tag = Some((Epc("E200003".into()), shifted(0.21, 0.03, 0.12)));
    let scene = BoxScene {
        boxes,
        target: Some(0),
    };
    let target = scene.boxes[0].dims();
    let workspace =
        GridSpec::from_bounds([-0.4, -0.3, 0.0], [0.4, 0.3, 0.3], 0.025).expect("valid workspace");
    let config = ScanConfig {
        workspace,
        depth_scale: DEFAULT_DEPTH_SCALE,
        max_range: DEFAULT_MAX_RANGE,
        target: Some(TargetSpec {
            dims: target,
            epc: None,
        }),
        raw: serde_json::Value::Null,
    };
    let centres = square_scan([-0.2, 0.2], [-0.15, 0.15], 0.5537, 3);
    let observations = centres
        .iter()
        .map(|c| scene.render(intrinsics, &CameraPose::looking_down(c.coords)))
        .collect();
    let mut catalog = Catalog::new();
    let model = ReaderModel::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let antennas = square_scan([-0.2, 0.2], [-0.15, 0.15], 0.5537, 7);
    let mut reads = Vec::new();
    for b in &scene.boxes {
        if let Some((epc, pos)) = &b.tag {
            catalog.insert(CatalogItem {
                epc: epc.clone(),
                dims: b.dims(),
                name: None,
            });
            reads.extend(model.range_reads(epc, pos, &antennas, 0.2, &mut rng));
        }
    }
    ExampleScan {
        scene,
        config,
        observations,
        catalog,
        reads,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_below_the_camera_is_at_the_expected_depth() {
        let scene = BoxScene {
            boxes: vec![SceneBox::from_corners(
                [-0.1, -0.1, 0.0],
                [0.1, 0.1, 0.2],
                [1, 2, 3],
            )],
            target: None,
        };
        let k = Intrinsics::pinhole(64, 48, 60.0, 60.0, 31.5, 23.5);
        let obs = scene.render(&k, &CameraPose::looking_down(Vector3::new(0.0, 0.0, 1.0)));
        assert!((obs.depth.at(31, 23) - 0.8).abs() < 1e-6);
        assert!((obs.depth.at(0, 0) - 1.0).abs() < 1e-6);
        assert_eq!(obs.color.as_ref().unwrap().at(31, 23), [1, 2, 3]);
    }
}
