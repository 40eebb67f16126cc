//! "Is the target in sight?": HSV colour thresholds on the RGB image (the target is red).
//!
//! Colours are converted to HSV on OpenCV's 8-bit scale (hue 0–180 in units of 2°,
//! saturation and value 0–255, each rounded to an integer as `cv2.cvtColor` does), then kept
//! when the hue falls in one of the configured inclusive ranges (default 0–10 or 170–180,
//! the red of X-Ray) with saturation ≥ 120 and value ≥ 70.

use super::error::VisionError;
use super::segment::InstanceMasks;
use super::target_size::SightTest;
use crate::image::RgbImage;
use crate::observation::Observation;

/// The target's colour thresholds, OpenCV 8-bit HSV scale.
///
/// The `[perception.target_color]` table of a run configuration ([`crate::config`]); every key
/// is optional.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetColor {
    /// Inclusive hue ranges `[low, high]`, 0–180 (units of 2°). Default
    /// `[[0, 10], [170, 180]]` (red).
    pub hue_ranges: Vec<[f32; 2]>,
    /// Minimum saturation, 0–255. Default 120.
    pub min_saturation: f32,
    /// Minimum value (brightness), 0–255. Default 70.
    pub min_value: f32,
    /// The target is "in sight" when at least this many pixels match, pixels. Default
    /// [`DEFAULT_MIN_AREA_PX`].
    #[serde(rename = "min_area_px")]
    pub min_area: usize,
}

/// The default of [`TargetColor::min_area`]: the fewest matching pixels, in one image, that put
/// the target in sight. The simulator calls a target hidden from a view that shows fewer.
pub const DEFAULT_MIN_AREA_PX: usize = 50;

impl Default for TargetColor {
    fn default() -> Self {
        Self {
            hue_ranges: vec![[0.0, 10.0], [170.0, 180.0]],
            min_saturation: 120.0,
            min_value: 70.0,
            min_area: DEFAULT_MIN_AREA_PX,
        }
    }
}

/// The label of the mask holding most target-coloured pixels, ties to the lower label, from
/// the counts of [`TargetDetection::pixels_per_instance`] (element `i` is label `i + 1`);
/// `None` when no mask holds any.
pub fn mask_with_most_target_pixels(counts: &[usize]) -> Option<u16> {
    counts
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .fold(None::<(usize, usize)>, |b, (i, &n)| match b {
            Some((_, bn)) if bn >= n => b,
            _ => Some((i, n)),
        })
        .map(|(i, _)| i as u16 + 1)
}

/// The pixels of the target's colour in one image.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetDetection {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Row-major: `true` where the pixel has the target's colour.
    pub mask: Vec<bool>,
    /// The number of `true` pixels.
    pub pixel_count: usize,
    /// Whether `pixel_count ≥ min_area`.
    pub in_sight: bool,
    /// Which test decided `in_sight` (the colour test alone, or with the size check of
    /// [`super::target_size`]).
    pub test: SightTest,
}

impl TargetDetection {
    /// No target pixels in a `width` × `height` image (pixels): what a frame reports with
    /// target detection off, e.g. a depth-only frame without a colour image. The target is
    /// never in sight.
    pub fn off(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            mask: vec![false; width * height],
            pixel_count: 0,
            in_sight: false,
            test: SightTest::Off,
        }
    }

    /// How many target-coloured pixels fall in each instance mask (element `i` is label
    /// `i + 1`): where the target is, once it is in sight. Fails when the sizes differ.
    pub fn pixels_per_instance(&self, masks: &InstanceMasks) -> Result<Vec<usize>, VisionError> {
        if (masks.width(), masks.height()) != (self.width, self.height) {
            return Err(VisionError::size(
                "instance masks",
                (self.width, self.height),
                (masks.width(), masks.height()),
            ));
        }
        let mut counts = vec![0; masks.count()];
        for (&l, &m) in masks.labels().iter().zip(&self.mask) {
            if m && l > 0 {
                counts[l as usize - 1] += 1;
            }
        }
        Ok(counts)
    }
}

/// An 8-bit RGB colour as OpenCV's 8-bit HSV: hue 0–180 (units of 2°), saturation and value
/// 0–255, all rounded to integers.
pub fn hsv_opencv(rgb: [u8; 3]) -> [f32; 3] {
    let [r, g, b] = rgb.map(|c| c as f32);
    let v = r.max(g).max(b);
    let min = r.min(g).min(b);
    let diff = v - min;
    let s = if v > 0.0 { 255.0 * diff / v } else { 0.0 };
    let h_deg = if diff == 0.0 {
        0.0
    } else if v == r {
        60.0 * (g - b) / diff
    } else if v == g {
        120.0 + 60.0 * (b - r) / diff
    } else {
        240.0 + 60.0 * (r - g) / diff
    };
    let h_deg = if h_deg < 0.0 { h_deg + 360.0 } else { h_deg };
    [(h_deg / 2.0).round(), s.round(), v]
}

impl TargetColor {
    /// Whether one RGB colour passes the thresholds.
    pub fn matches(&self, rgb: [u8; 3]) -> bool {
        let [h, s, v] = hsv_opencv(rgb);
        s >= self.min_saturation
            && v >= self.min_value
            && self.hue_ranges.iter().any(|[lo, hi]| h >= *lo && h <= *hi)
    }

    /// The target pixels of a colour image.
    pub fn detect_in(&self, image: &RgbImage) -> TargetDetection {
        let mask: Vec<bool> = image
            .as_bytes()
            .chunks_exact(3)
            .map(|c| self.matches([c[0], c[1], c[2]]))
            .collect();
        let pixel_count = mask.iter().filter(|&&m| m).count();
        TargetDetection {
            width: image.width(),
            height: image.height(),
            mask,
            pixel_count,
            in_sight: pixel_count >= self.min_area,
            test: SightTest::Colour,
        }
    }
}

/// The target pixels of a frame's colour image. Fails when the frame has no colour image or
/// when its size differs from the intrinsics' (a colour image must be registered to depth).
pub fn detect_target(
    obs: &Observation,
    color: &TargetColor,
) -> Result<TargetDetection, VisionError> {
    let image = obs
        .color
        .as_ref()
        .ok_or_else(|| VisionError::NoColor("target detection".into()))?;
    let k = &obs.intrinsics;
    let found = (image.width(), image.height());
    if found != (k.width, k.height) || found != (obs.depth.width(), obs.depth.height()) {
        return Err(VisionError::size(
            "colour image (must be registered to the depth image)",
            (obs.depth.width(), obs.depth.height()),
            found,
        ));
    }
    Ok(color.detect_in(image))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{CameraPose, Intrinsics};
    use crate::image::DepthImage;
    use nalgebra::Vector3;

    #[test]
    fn hsv_matches_opencv_on_known_colours() {
        assert_eq!(hsv_opencv([255, 0, 0]), [0.0, 255.0, 255.0]);
        assert_eq!(hsv_opencv([0, 255, 0]), [60.0, 255.0, 255.0]);
        assert_eq!(hsv_opencv([0, 0, 255]), [120.0, 255.0, 255.0]);
        assert_eq!(hsv_opencv([128, 128, 128]), [0.0, 0.0, 128.0]);
        // Magenta-red: hue 340° → 170.
        assert_eq!(hsv_opencv([255, 0, 85]), [170.0, 255.0, 255.0]);
    }

    #[test]
    fn red_passes_and_other_colours_do_not() {
        let c = TargetColor::default();
        assert!(c.matches([200, 30, 30]));
        assert!(c.matches([220, 20, 60])); // crimson, hue ≈ 174
        assert!(!c.matches([230, 120, 30])); // orange, hue ≈ 14
        assert!(!c.matches([200, 150, 150])); // pink: saturation too low
        assert!(!c.matches([60, 5, 5])); // too dark
        assert!(!c.matches([30, 200, 30]));
    }

    fn frame(w: usize, h: usize, color: RgbImage) -> Observation {
        Observation {
            depth: DepthImage::new(w, h, vec![0.5; w * h]).unwrap(),
            color: Some(color),
            intrinsics: Intrinsics::pinhole(w, h, 100.0, 100.0, w as f64 / 2.0, h as f64 / 2.0),
            pose: CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.5)),
        }
    }

    #[test]
    fn target_is_in_sight_above_the_minimum_area() {
        let mut img = RgbImage::black(20, 10);
        for u in 0..7 {
            for v in 0..7 {
                img.set(u, v, [210, 25, 25]);
            }
        }
        let obs = frame(20, 10, img);
        let d = detect_target(&obs, &TargetColor::default()).unwrap();
        assert_eq!(d.pixel_count, 49);
        assert!(!d.in_sight);
        let small = TargetColor {
            min_area: 40,
            ..TargetColor::default()
        };
        let d = detect_target(&obs, &small).unwrap();
        assert!(d.in_sight && d.mask[0] && !d.mask[7]);
    }

    #[test]
    fn target_pixels_are_counted_per_instance() {
        let mut img = RgbImage::black(4, 2);
        img.set(0, 0, [210, 25, 25]);
        img.set(3, 1, [210, 25, 25]);
        img.set(2, 1, [210, 25, 25]);
        let d = TargetColor::default().detect_in(&img);
        let masks = InstanceMasks::from_labels(4, 2, vec![1, 1, 0, 0, 0, 0, 2, 2]).unwrap();
        assert_eq!(d.pixels_per_instance(&masks).unwrap(), vec![1, 2]);
        assert!(d.pixels_per_instance(&InstanceMasks::empty(2, 2)).is_err());
    }

    #[test]
    fn a_colour_image_of_the_wrong_size_is_a_clear_error() {
        let obs = frame(20, 10, RgbImage::black(10, 10));
        let err = detect_target(&obs, &TargetColor::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("10×10") && err.contains("20×10") && err.contains("colour"),
            "{err}"
        );
        let mut none = frame(20, 10, RgbImage::black(20, 10));
        none.color = None;
        let err = detect_target(&none, &TargetColor::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("no colour image"), "{err}");
    }
}
