//! What the robot sees in its latest frame, computed once per step and shared by every policy:
//! instance masks (depth segmentation), per-pixel grasp maps (GG-CNN or the analytic model),
//! the best grasp inside each mask, and the target-colour detection.

use crate::observation::Observation;
use crate::vision::grasp::{Grasp, GraspEstimator, GraspMaps, GraspModel};
use crate::vision::{
    DepthSegmenter, InstanceMasks, Segmenter, TargetColor, TargetDetection, VisionError,
    VisionSettings, detect_target,
};

/// The perception of one frame. Vectors indexed by mask are label − 1.
#[derive(Debug, Clone)]
pub struct Perception {
    /// Instance masks (label image, 0 = table or background).
    pub masks: InstanceMasks,
    /// Grasp maps over the whole frame.
    pub grasps: GraspMaps,
    /// The grasp of each mask, `None` for masks without a depth reading: its geometry is the
    /// mask's ([`mask_grasp`]: centred on the mask, closing across its narrow side), its quality
    /// the best grasp quality inside the mask (`g_i` of eq. 2), or 0 when no closing axis lets
    /// both jaws descend clear of the surroundings with the item between them (a grasp that
    /// collides is not a grasp), or when another item lies on this one
    /// ([`covered_fractions`] at least [`MAX_COVERED_FRACTION`]: it would not come free).
    pub best: Vec<Option<Grasp>>,
    /// Target-coloured pixels.
    pub detection: TargetDetection,
    /// Target-coloured pixels inside each mask.
    pub target_pixels: Vec<usize>,
}

impl Perception {
    /// Computes everything from masks and maps that were made elsewhere (e.g. a robot's own
    /// segmentation network). Fails when their sizes disagree with the frame's.
    pub fn from_parts(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        target_color: &TargetColor,
    ) -> Result<Self, VisionError> {
        // Fails first when the masks and the maps differ in size.
        let quality = grasps.best_per_instance(&masks)?;
        let under = covered_fractions(obs, &masks);
        let best = (1..=masks.count() as u16)
            .map(|l| {
                let q = quality[l as usize - 1]?;
                let (g, clear) = mask_grasp(obs, &masks, l, q.quality)?;
                let free = under[l as usize] < MAX_COVERED_FRACTION;
                Some(if clear && free {
                    g
                } else {
                    Grasp { quality: 0.0, ..g }
                })
            })
            .collect();
        let detection = detect_target(obs, target_color)?;
        let target_pixels = detection.pixels_per_instance(&masks)?;
        Ok(Self {
            masks,
            grasps,
            best,
            detection,
            target_pixels,
        })
    }

    /// The best grasp quality inside mask `label` (0 when it has none).
    pub fn grasp_quality(&self, label: u16) -> f64 {
        self.best_grasp(label).map_or(0.0, |g| g.quality as f64)
    }

    /// The best grasp inside mask `label`.
    pub fn best_grasp(&self, label: u16) -> Option<Grasp> {
        (label as usize)
            .checked_sub(1)
            .and_then(|i| self.best.get(i).copied().flatten())
    }
}

/// A mask whose edge runs under a higher neighbour over at least this fraction of its length is
/// taken to lie under that neighbour.
pub const MAX_COVERED_FRACTION: f64 = 0.15;
/// A neighbour counts as lying on a mask where it is this much higher right across the mask's
/// edge, metres.
pub const COVER_STEP_M: f64 = 0.01;

/// For each label (index = label; 0 unused), the fraction of the mask's edge pixels that touch,
/// within two pixels, a pixel of another mask at least [`COVER_STEP_M`] higher (world z): how much
/// of the item's outline runs under something else.
pub fn covered_fractions(obs: &Observation, masks: &InstanceMasks) -> Vec<f64> {
    let (w, h) = (masks.width(), masks.height());
    let labels = masks.labels();
    let z: Vec<f64> = (0..w * h)
        .map(|i| obs.point_world(i % w, i / w).map_or(f64::NAN, |p| p.z))
        .collect();
    let n = masks.count() + 1;
    let (mut edge, mut covered) = (vec![0usize; n], vec![0usize; n]);
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let l = labels[i];
            if l == 0 || z[i].is_nan() {
                continue;
            }
            let mut on_edge = false;
            let mut under = false;
            for (du, dv) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                for step in 1..=2i64 {
                    let (x, y) = (u as i64 + du * step, v as i64 + dv * step);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        break;
                    }
                    let j = y as usize * w + x as usize;
                    if labels[j] == l {
                        continue;
                    }
                    on_edge = true;
                    if labels[j] != 0 && z[j] > z[i] + COVER_STEP_M {
                        under = true;
                    }
                    break;
                }
            }
            if on_edge {
                edge[l as usize] += 1;
                if under {
                    covered[l as usize] += 1;
                }
            }
        }
    }
    edge.iter()
        .zip(&covered)
        .map(|(&e, &c)| if e == 0 { 0.0 } else { c as f64 / e as f64 })
        .collect()
}

/// Closing-axis candidates tried by [`mask_grasp`], evenly over 180°.
pub const GRASP_AXES: usize = 36;
/// A jaw is blocked where the surface beside the item rises above the item's top minus this,
/// metres (the jaws close this far below the top).
pub const JAW_DEPTH_M: f64 = 0.025;
/// Half the width of a jaw pad across the closing axis, metres (Robotiq 2F-85: 22 mm pads).
pub const JAW_HALF_WIDTH_M: f64 = 0.011;

/// A top-down parallel-jaw grasp from a mask's shape and the depth around it. Candidate centres
/// are the centroid of the mask's depth points (world x–y) and four points along its major
/// axis; for each and each of [`GRASP_AXES`] closing axes, the jaws (fully open) are centred on
/// the mask's chord under the jaw pads, and the depth image is checked where each jaw descends:
/// the surface there must be lower than the mask's top minus [`JAW_DEPTH_M`], and the chord
/// must fit the gripper. Feasible grasps win, then the centre nearest the centroid, then the
/// narrowest chord. The grasp's pixel is the mask pixel nearest the centre, its width (pixels) the
/// extent; `quality` is carried as given. Also returns whether the chosen axis is clear and
/// fits the gripper. `None` when the mask has no valid depth pixel.
///
/// Why not GG-CNN's own pixel and angle: on simulated piles the Cornell-trained network's best
/// pixel sits near mask edges and its angle often runs along an item's long side, so the jaws
/// land on the item; GG-CNN's quality still rates each mask (eq. 2).
pub fn mask_grasp(
    obs: &Observation,
    masks: &InstanceMasks,
    label: u16,
    quality: f32,
) -> Option<(Grasp, bool)> {
    use crate::vision::grasp::MAX_OPENING_M;
    let (w, h) = (masks.width(), masks.height());
    let labels = masks.labels();
    let k = &obs.intrinsics;
    let world = |u: usize, v: usize| obs.point_world(u, v);
    let mut pts: Vec<(usize, crate::geometry::PointWorld)> = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if labels[i] == label
                && let Some(p) = world(u, v)
            {
                pts.push((i, p));
            }
        }
    }
    if pts.is_empty() {
        return None;
    }
    let n = pts.len() as f64;
    let (cx, cy) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (_, p)| (a + p.x, b + p.y));
    let (cx, cy) = (cx / n, cy / n);
    let top = pts
        .iter()
        .map(|(_, p)| p.z)
        .fold(f64::NEG_INFINITY, f64::max);
    // The surface height (world z) under a world x–y point, from the depth image: the highest
    // valid reading within a pixel of its projection at the item's top height.
    let surface = |x: f64, y: f64| -> Option<f64> {
        let (pu, pv) = k.project(&obs.pose.world_to_camera(&nalgebra::Point3::new(x, y, top)))?;
        let (pu, pv) = (pu.round() as i64, pv.round() as i64);
        let mut best: Option<f64> = None;
        for dv in -1..=1 {
            for du in -1..=1 {
                let (u, v) = (pu + du, pv + dv);
                if u < 0 || v < 0 || u >= w as i64 || v >= h as i64 {
                    continue;
                }
                if let Some(p) = world(u as usize, v as usize) {
                    best = Some(best.map_or(p.z, |b: f64| b.max(p.z)));
                }
            }
        }
        best
    };
    // Candidate centres: the centroid and points along the mask's major axis, so that a mask
    // holding two items (or an item partly hidden) can still be taken by one part.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (_, p) in &pts {
        let (dx, dy) = (p.x - cx, p.y - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let major = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (mx, my) = (major.cos(), major.sin());
    let (mlo, mhi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, p)| {
            let s = (p.x - cx) * mx + (p.y - cy) * my;
            (lo.min(s), hi.max(s))
        });
    let mut centres = vec![(0.0, [cx, cy])];
    for f in [-2.0 / 3.0, -1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0] {
        let off = if f < 0.0 { -f * mlo } else { f * mhi };
        centres.push((off.abs(), [cx + off * mx, cy + off * my]));
    }
    // (blocked or too wide, distance from the centroid, width): smaller is better.
    type Rank = (bool, f64, f64);
    let mut best: Option<(Rank, f64, [f64; 2], f64)> = None;
    for &(offset, [ox, oy]) in &centres {
        for a in 0..GRASP_AXES {
            let phi = a as f64 * std::f64::consts::PI / GRASP_AXES as f64;
            let (ax, ay) = (phi.cos(), phi.sin());
            // The chord under the jaws' band through the candidate centre.
            let (lo, hi) =
                pts.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, p)| {
                        let (dx, dy) = (p.x - ox, p.y - oy);
                        if (-dx * ay + dy * ax).abs() > JAW_HALF_WIDTH_M {
                            return (lo, hi);
                        }
                        let s = dx * ax + dy * ay;
                        (lo.min(s), hi.max(s))
                    });
            if lo > hi {
                continue;
            }
            let width = hi - lo;
            let mid = 0.5 * (lo + hi);
            let centre = [ox + mid * ax, oy + mid * ay];
            let too_wide = width > MAX_OPENING_M - 0.005;
            let reach = 0.5 * MAX_OPENING_M + 0.006;
            let blocked = [-1.0, 1.0].iter().any(|side| {
                [-JAW_HALF_WIDTH_M, 0.0, JAW_HALF_WIDTH_M].iter().any(|t| {
                    let x = centre[0] + side * reach * ax - t * ay;
                    let y = centre[1] + side * reach * ay + t * ax;
                    surface(x, y).is_some_and(|z| z > top - JAW_DEPTH_M)
                })
            });
            let key = (blocked || too_wide, offset, width);
            if best.is_none_or(|(b, ..)| key.partial_cmp(&b) == Some(std::cmp::Ordering::Less)) {
                best = Some((key, phi, centre, width));
            }
        }
    }
    let ((infeasible, _, _), phi, centre, width) = best?;
    let (centre_index, _) = *pts
        .iter()
        .min_by(|a, b| {
            let da = (a.1.x - centre[0]).powi(2) + (a.1.y - centre[1]).powi(2);
            let db = (b.1.x - centre[0]).powi(2) + (b.1.y - centre[1]).powi(2);
            da.total_cmp(&db)
        })
        .expect("non-empty");
    let (u, v) = (centre_index % w, centre_index / w);
    let d = obs.depth.at(u, v) as f64;
    let c_world = obs
        .pose
        .camera_to_world(&k.deproject(u as f64, v as f64, d));
    let along = nalgebra::Point3::new(
        c_world.x + 0.01 * phi.cos(),
        c_world.y + 0.01 * phi.sin(),
        c_world.z,
    );
    let (pu, pv) = k.project(&obs.pose.world_to_camera(&along))?;
    // The grasp maps' convention: the axis is (cos θ, −sin θ) in (u, v); θ in (−π/2, π/2].
    let angle = (-(pv - v as f64)).atan2(pu - u as f64);
    let angle = if angle > std::f64::consts::FRAC_PI_2 {
        angle - std::f64::consts::PI
    } else if angle <= -std::f64::consts::FRAC_PI_2 {
        angle + std::f64::consts::PI
    } else {
        angle
    };
    Some((
        Grasp {
            u,
            v,
            quality,
            angle: angle as f32,
            width: (width * k.fx / d) as f32,
        },
        !infeasible,
    ))
}

/// The perception pipeline: a depth segmenter, a grasp estimator and the target's colour.
#[derive(Debug)]
pub struct Perceiver {
    segmenter: DepthSegmenter,
    estimator: GraspEstimator,
    target_color: TargetColor,
}

impl Perceiver {
    /// A pipeline from perception settings and a grasp estimator.
    pub fn new(settings: VisionSettings, estimator: GraspEstimator) -> Self {
        Self {
            segmenter: DepthSegmenter::new(settings.segment),
            estimator,
            target_color: settings.target,
        }
    }

    /// The grasp model in use.
    pub fn grasp_model(&self) -> GraspModel {
        self.estimator.model()
    }

    /// Perceives one frame (it needs a colour image for the target detection).
    pub fn perceive(&self, obs: &Observation) -> Result<Perception, VisionError> {
        let masks = self.segmenter.segment(obs)?;
        let grasps = self.estimator.grasp_maps(obs)?;
        Perception::from_parts(obs, masks, grasps, &self.target_color)
    }
}
