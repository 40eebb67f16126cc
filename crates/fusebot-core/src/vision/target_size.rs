//! "Is that red thing the target?": the size check after the colour test. Target-coloured
//! pixels are grouped into 8-connected blobs; a blob is kept only when it lies in the
//! workspace box and its metric size is one the target's box can show from the camera:
//!
//! - its projected area (each pixel with a depth reading `d` covers `d² / (f_x f_y)` square
//!   metres facing the camera) at most [`SIZE_TOLERANCE`] × `sqrt(A₁² + A₂² + A₃²)` plus
//!   [`AREA_MARGIN_M2`], where `A_i` are the box's face areas: the largest area a box shows
//!   along any direction (`Σ A_i |n_i · v|` is at most that, by Cauchy–Schwarz);
//! - its length (a lower bound of its diameter: the farthest point from the blob's centroid,
//!   then the farthest point from that one) at most [`SIZE_TOLERANCE`] × the box's diagonal
//!   plus [`LENGTH_MARGIN_M`].
//!
//! A partly hidden target passes (it only gets smaller); an item larger than the target in
//! the target's colour, or red beyond the workspace (a robot's base, another table), does not.
//! Pixels without a depth reading cannot be placed: they stay with their blob and add no area.

use super::detect::TargetDetection;
use crate::catalog::BoxDims;
use crate::grid::GridSpec;
use crate::observation::Observation;

/// Slack on the box's largest projected area and on its diagonal, for depth noise and
/// perspective (a factor).
pub const SIZE_TOLERANCE: f64 = 1.25;
/// Added to the largest projected area, square metres (1 cm²).
pub const AREA_MARGIN_M2: f64 = 1e-4;
/// Added to the box's diagonal, metres.
pub const LENGTH_MARGIN_M: f64 = 0.01;
/// How far outside the workspace box a target pixel's point may lie and still count, metres.
pub const WORKSPACE_MARGIN_M: f64 = 0.01;

/// Which test decided whether the target is in sight.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum SightTest {
    /// Target detection is off (a frame without a colour image): never in sight.
    Off,
    /// The colour test alone (no size check was asked for).
    #[default]
    Colour,
    /// The colour test, then the size check of this module.
    ColourAndSize(SizeReport),
}

/// What the size check kept and dropped, for logs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SizeReport {
    /// Target-coloured pixels whose point lies outside the workspace box.
    pub outside_workspace: usize,
    /// Blobs dropped as larger than the target can look.
    pub too_large: Vec<BlobSize>,
    /// Blobs kept.
    pub kept_blobs: usize,
}

/// One blob's metric size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlobSize {
    /// Pixels in the blob.
    pub pixels: usize,
    /// Projected area, square metres.
    pub area_m2: f64,
    /// Length (lower bound of the diameter), metres.
    pub length_m: f64,
}

/// The limits the size check applies to one blob, from the target's box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeLimits {
    /// The largest projected area a blob may have, square metres.
    pub max_area_m2: f64,
    /// The largest length a blob may have, metres.
    pub max_length_m: f64,
}

impl SizeLimits {
    /// The limits for a target of box `dims` (see the module documentation).
    pub fn of(dims: &BoxDims) -> Self {
        let [a, b, c] = dims.sides();
        let faces = ((a * b).powi(2) + (b * c).powi(2) + (a * c).powi(2)).sqrt();
        let diagonal = (a * a + b * b + c * c).sqrt();
        Self {
            max_area_m2: SIZE_TOLERANCE * faces + AREA_MARGIN_M2,
            max_length_m: SIZE_TOLERANCE * diagonal + LENGTH_MARGIN_M,
        }
    }

    fn admits(&self, blob: &BlobSize) -> bool {
        blob.area_m2 <= self.max_area_m2 && blob.length_m <= self.max_length_m
    }
}

impl SightTest {
    /// A short description for logs and decision files, e.g. `"colour and size: 1 blob kept,
    /// 1 too large for the target (4100 px, 0.0520 m², 0.310 m)"`.
    pub fn describe(&self) -> String {
        match self {
            Self::Off => "off".to_owned(),
            Self::Colour => "colour".to_owned(),
            Self::ColourAndSize(r) => {
                let plural = if r.kept_blobs == 1 { "" } else { "s" };
                let mut s = format!("colour and size: {} blob{plural} kept", r.kept_blobs);
                if r.outside_workspace > 0 {
                    s += &format!(
                        ", {} pixels outside the workspace dropped",
                        r.outside_workspace
                    );
                }
                if !r.too_large.is_empty() {
                    let blobs: Vec<String> = r
                        .too_large
                        .iter()
                        .map(|b| {
                            format!("{} px, {:.4} m², {:.3} m", b.pixels, b.area_m2, b.length_m)
                        })
                        .collect();
                    s += &format!(
                        ", {} too large for the target ({})",
                        r.too_large.len(),
                        blobs.join("; ")
                    );
                }
                s
            }
        }
    }
}

/// Keeps in `detection` only the target-coloured pixels of blobs that pass the size check for
/// a target of box `dims` (and lie in `workspace` when given), then recounts and decides
/// `in_sight` again by the pixel threshold `min_area`. `obs` must be the frame the detection
/// was made on (same size).
pub fn check_target_size(
    detection: &mut TargetDetection,
    obs: &Observation,
    dims: &BoxDims,
    workspace: Option<&GridSpec>,
    min_area: usize,
) {
    let (w, h) = (detection.width, detection.height);
    if (obs.depth.width(), obs.depth.height()) != (w, h) {
        return;
    }
    let limits = SizeLimits::of(dims);
    let mut report = SizeReport::default();
    let k = &obs.intrinsics;
    let inside = |p: &crate::geometry::PointWorld| {
        workspace.is_none_or(|g| {
            let (lo, hi) = (g.min(), g.max());
            (0..3).all(|i| p[i] >= lo[i] - WORKSPACE_MARGIN_M && p[i] <= hi[i] + WORKSPACE_MARGIN_M)
        })
    };
    // Pixels outside the workspace are not the target's.
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if detection.mask[i]
                && let Some(p) = obs.point_world(u, v)
                && !inside(&p)
            {
                detection.mask[i] = false;
                report.outside_workspace += 1;
            }
        }
    }
    let mut seen = vec![false; w * h];
    let mut stack = Vec::new();
    let mut blob = Vec::new();
    for start in 0..w * h {
        if !detection.mask[start] || seen[start] {
            continue;
        }
        // One 8-connected blob.
        blob.clear();
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            blob.push(i);
            let (u, v) = ((i % w) as i64, (i / w) as i64);
            for dv in -1..=1 {
                for du in -1..=1 {
                    let (nu, nv) = (u + du, v + dv);
                    if nu < 0 || nv < 0 || nu >= w as i64 || nv >= h as i64 {
                        continue;
                    }
                    let j = nv as usize * w + nu as usize;
                    if detection.mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        let size = blob_size(&blob, obs, w, k.fx * k.fy);
        if limits.admits(&size) {
            report.kept_blobs += 1;
        } else {
            for &i in &blob {
                detection.mask[i] = false;
            }
            report.too_large.push(size);
        }
    }
    detection.pixel_count = detection.mask.iter().filter(|&&m| m).count();
    detection.in_sight = detection.pixel_count >= min_area;
    detection.test = SightTest::ColourAndSize(report);
}

/// The metric size of the blob of pixel indices `blob` (row-major, image width `w`).
fn blob_size(blob: &[usize], obs: &Observation, w: usize, fx_fy: f64) -> BlobSize {
    let mut area = 0.0;
    let mut points = Vec::with_capacity(blob.len());
    for &i in blob {
        let (u, v) = (i % w, i / w);
        let d = obs.depth.at(u, v) as f64;
        if let Some(p) = obs.point_world(u, v) {
            area += d * d / fx_fy;
            points.push(p);
        }
    }
    let length = if points.is_empty() {
        0.0
    } else {
        let n = points.len() as f64;
        let c = points
            .iter()
            .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
            / n;
        let farthest = |from: &nalgebra::Vector3<f64>| {
            points
                .iter()
                .map(|p| p.coords)
                .max_by(|a, b| (a - from).norm().total_cmp(&(b - from).norm()))
                .unwrap_or(*from)
        };
        let p1 = farthest(&c);
        let p2 = farthest(&p1);
        (p2 - p1).norm()
    };
    BlobSize {
        pixels: blob.len(),
        area_m2: area,
        length_m: length,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{CameraPose, Intrinsics};
    use crate::image::{DepthImage, RgbImage};
    use crate::vision::TargetColor;
    use nalgebra::Vector3;

    /// A 100 × 100 frame 0.5 m above the table (f = 500 px: a pixel is 1 mm there) with red
    /// squares of the given sides (pixels) at the given top-left corners.
    fn frame(squares: &[(usize, usize, usize)]) -> Observation {
        let (w, h) = (100, 100);
        let mut color = RgbImage::black(w, h);
        for &(u0, v0, s) in squares {
            for v in v0..v0 + s {
                for u in u0..u0 + s {
                    color.set(u, v, [220, 20, 20]);
                }
            }
        }
        Observation {
            depth: DepthImage::new(w, h, vec![0.5; w * h]).unwrap(),
            color: Some(color),
            intrinsics: Intrinsics::pinhole(w, h, 500.0, 500.0, 50.0, 50.0),
            pose: CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.5)),
        }
    }

    fn detect(obs: &Observation) -> TargetDetection {
        TargetColor::default().detect_in(obs.color.as_ref().unwrap())
    }

    #[test]
    fn a_blob_the_size_of_the_target_is_kept_and_a_larger_one_dropped() {
        // 20 mm and 60 mm red squares; the target is a 30 × 30 × 10 mm box.
        let obs = frame(&[(5, 5, 20), (35, 35, 60)]);
        let dims = BoxDims::new([0.03, 0.03, 0.01]).unwrap();
        let mut d = detect(&obs);
        assert_eq!(d.pixel_count, 400 + 3600);
        check_target_size(&mut d, &obs, &dims, None, 50);
        assert_eq!(d.pixel_count, 400);
        assert!(d.in_sight);
        let SightTest::ColourAndSize(r) = &d.test else {
            panic!("{:?}", d.test)
        };
        assert_eq!((r.kept_blobs, r.too_large.len()), (1, 1));
        let big = r.too_large[0];
        assert_eq!(big.pixels, 3600);
        assert!((big.area_m2 - 0.0036).abs() < 1e-6, "{big:?}");
        assert!(
            d.test.describe().contains("1 too large"),
            "{}",
            d.test.describe()
        );
        // A target as large as the big square keeps both.
        let mut d = detect(&obs);
        check_target_size(
            &mut d,
            &obs,
            &BoxDims::new([0.06, 0.06, 0.02]).unwrap(),
            None,
            50,
        );
        assert_eq!(d.pixel_count, 4000);
    }

    #[test]
    fn a_long_thin_blob_fails_on_length_alone() {
        // 2 × 90 mm of red: 1.8 cm², within the area of a 30 × 30 × 10 mm box, but longer
        // than its diagonal.
        let mut obs = frame(&[]);
        let color = obs.color.as_mut().unwrap();
        for u in 5..95 {
            for v in 10..12 {
                color.set(u, v, [220, 20, 20]);
            }
        }
        let limits = SizeLimits::of(&BoxDims::new([0.03, 0.03, 0.01]).unwrap());
        assert!(0.00018 < limits.max_area_m2);
        let mut d = detect(&obs);
        check_target_size(
            &mut d,
            &obs,
            &BoxDims::new([0.03, 0.03, 0.01]).unwrap(),
            None,
            50,
        );
        assert_eq!(d.pixel_count, 0);
        assert!(!d.in_sight);
    }

    #[test]
    fn red_outside_the_workspace_is_not_the_target() {
        let obs = frame(&[(5, 5, 20)]);
        let dims = BoxDims::new([0.03, 0.03, 0.01]).unwrap();
        // The square lies within 5 cm of the camera's axis on the table: a workspace 5 m away
        // drops it, one around the axis keeps it.
        let far = GridSpec::from_bounds([5.0, 5.0, 0.0], [6.0, 6.0, 0.5], 0.05).unwrap();
        let mut d = detect(&obs);
        check_target_size(&mut d, &obs, &dims, Some(&far), 50);
        assert_eq!(d.pixel_count, 0);
        assert!(
            d.test
                .describe()
                .contains("400 pixels outside the workspace")
        );
        let near = GridSpec::from_bounds([-0.5, -0.5, -0.1], [0.5, 0.5, 0.5], 0.05).unwrap();
        let mut d = detect(&obs);
        check_target_size(&mut d, &obs, &dims, Some(&near), 50);
        assert_eq!(d.pixel_count, 400);
    }
}
