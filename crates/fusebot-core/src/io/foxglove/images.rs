//! A frame as Foxglove messages: the depth, colour and mask images in the camera's optical
//! frame ([`super::CAMERA_FRAME`], OpenCV axes: x right, y down, z forward), the camera's
//! calibration, and the frame's depth points in the world frame ([`super::WORLD_FRAME`], z up,
//! metres).

use super::messages::{
    CameraCalibration, FLOAT32, PackedElementField, PointCloud, Pose, RawImage, Time, UINT8,
};
use super::{CAMERA_FRAME, WORLD_FRAME};
use crate::geometry::Intrinsics;
use crate::image::DepthImage;
use crate::observation::Observation;
use crate::vision::InstanceMasks;

/// The depth image as `16UC1` millimetres (little-endian), 0 where there is no reading, as a
/// RealSense driver publishes it; depths beyond 65.535 m saturate.
pub fn depth_image(obs: &Observation, t: Time) -> RawImage {
    let d = &obs.depth;
    let mut data = Vec::with_capacity(d.as_slice().len() * 2);
    for &z in d.as_slice() {
        let mm = if DepthImage::is_valid(z) {
            (f64::from(z) * 1000.0).round().min(f64::from(u16::MAX)) as u16
        } else {
            0
        };
        data.extend_from_slice(&mm.to_le_bytes());
    }
    camera_image(t, d.width(), d.height(), "16UC1", 2, data)
}

/// A row-major image of `width × height` pixels of `bytes_per_pixel` bytes in the camera's
/// frame.
fn camera_image(
    t: Time,
    width: usize,
    height: usize,
    encoding: &str,
    bytes_per_pixel: usize,
    data: Vec<u8>,
) -> RawImage {
    RawImage {
        timestamp: t,
        frame_id: CAMERA_FRAME.to_owned(),
        width: width as u32,
        height: height as u32,
        encoding: encoding.to_owned(),
        step: (width * bytes_per_pixel) as u32,
        data,
    }
}

/// The colour image as `rgb8`; `None` for a depth-only frame.
pub fn color_image(obs: &Observation, t: Time) -> Option<RawImage> {
    let c = obs.color.as_ref()?;
    Some(camera_image(
        t,
        c.width(),
        c.height(),
        "rgb8",
        3,
        c.as_bytes().to_vec(),
    ))
}

/// The colour of mask `label` in the mask image: black for 0 (no mask), else a hue that
/// differs from its neighbours' (golden-ratio steps around the colour wheel).
pub fn label_color(label: u16) -> [u8; 3] {
    if label == 0 {
        return [0, 0, 0];
    }
    let hue = (f64::from(label) * 0.618_033_988_749_895).fract() * 6.0;
    let x = 1.0 - (hue % 2.0 - 1.0).abs();
    let (r, g, b) = match hue as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let c = |v: f64| (55.0 + 200.0 * v).round() as u8;
    [c(r), c(g), c(b)]
}

/// The instance masks as an `rgb8` image, each label in its [`label_color`].
pub fn mask_image(masks: &InstanceMasks, t: Time) -> RawImage {
    let mut data = Vec::with_capacity(masks.labels().len() * 3);
    for &l in masks.labels() {
        data.extend_from_slice(&label_color(l));
    }
    camera_image(t, masks.width(), masks.height(), "rgb8", 3, data)
}

/// The pinhole the library uses for the images (`plumb_bob` with zero distortion: the
/// library applies none; see [`Intrinsics`]), so that Foxglove can place them in 3D.
pub fn calibration(k: &Intrinsics, t: Time) -> CameraCalibration {
    CameraCalibration {
        timestamp: t,
        frame_id: CAMERA_FRAME.to_owned(),
        width: k.width as u32,
        height: k.height as u32,
        distortion_model: "plumb_bob".to_owned(),
        D: vec![0.0; 5],
        K: k.camera_matrix(),
        R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P: k.projection_matrix(),
    }
}

/// The smallest pixel stride `s` such that a `width × height` image sampled at every `s`-th
/// column of every `s`-th row gives at most `max_points` pixels (at least 1).
pub fn point_stride(width: usize, height: usize, max_points: usize) -> usize {
    let max = max_points.max(1);
    (1..)
        .find(|&s| width.div_ceil(s) * height.div_ceil(s) <= max)
        .expect("a stride as large as the image gives one pixel")
}

/// Bytes per point: `x, y, z` as float32 (world frame, metres) then `red, green, blue, alpha`
/// as bytes.
pub const POINT_STRIDE_BYTES: u32 = 16;

/// The frame's valid depth pixels as world-frame points (metres), sampled at every
/// [`point_stride`]-th pixel so that there are at most `max_points`, coloured by the colour
/// image (grey without one).
pub fn point_cloud(obs: &Observation, max_points: usize, t: Time) -> PointCloud {
    let (w, h) = (obs.depth.width(), obs.depth.height());
    let s = point_stride(w, h, max_points);
    let mut data = Vec::new();
    for v in (0..h).step_by(s) {
        for u in (0..w).step_by(s) {
            let Some(p) = obs.point_world(u, v) else {
                continue;
            };
            for c in [p.x, p.y, p.z] {
                data.extend_from_slice(&(c as f32).to_le_bytes());
            }
            let rgb = obs.color.as_ref().map_or([160, 160, 160], |c| c.at(u, v));
            data.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
        }
    }
    let field = |name: &str, offset: u32, kind: u8| PackedElementField {
        name: name.to_owned(),
        offset,
        kind,
    };
    PointCloud {
        timestamp: t,
        frame_id: WORLD_FRAME.to_owned(),
        pose: Pose::at([0.0; 3]),
        point_stride: POINT_STRIDE_BYTES,
        fields: vec![
            field("x", 0, FLOAT32),
            field("y", 4, FLOAT32),
            field("z", 8, FLOAT32),
            field("red", 12, UINT8),
            field("green", 13, UINT8),
            field("blue", 14, UINT8),
            field("alpha", 15, UINT8),
        ],
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::CameraPose;
    use crate::image::RgbImage;
    use nalgebra::Vector3;

    fn frame() -> Observation {
        let k = Intrinsics::pinhole(4, 3, 2.0, 2.0, 1.5, 1.0);
        let mut depth = DepthImage::empty(4, 3);
        depth.set(0, 0, 0.5);
        depth.set(3, 2, 0.0012);
        depth.set(2, 1, f32::NAN);
        let mut color = RgbImage::black(4, 3);
        color.set(0, 0, [10, 20, 30]);
        Observation {
            depth,
            color: Some(color),
            intrinsics: k,
            pose: CameraPose::looking_down(Vector3::new(0.0, 0.0, 1.0)),
        }
    }

    #[test]
    fn depth_is_little_endian_millimetres_with_zero_for_no_reading() {
        let img = depth_image(&frame(), Time::from_ns(5));
        assert_eq!((img.width, img.height, img.step), (4, 3, 8));
        assert_eq!(img.encoding, "16UC1");
        assert_eq!(img.data.len(), 24);
        let at = |u: usize, v: usize| {
            let i = (v * 4 + u) * 2;
            u16::from_le_bytes([img.data[i], img.data[i + 1]])
        };
        assert_eq!(at(0, 0), 500);
        assert_eq!(at(3, 2), 1);
        assert_eq!(at(2, 1), 0, "NaN is no reading");
        assert_eq!(at(1, 1), 0);
    }

    #[test]
    fn colour_and_masks_are_rgb8_in_the_camera_frame() {
        let obs = frame();
        let c = color_image(&obs, Time::from_ns(0)).unwrap();
        assert_eq!(
            (c.encoding.as_str(), c.step, c.data.len()),
            ("rgb8", 12, 36)
        );
        assert_eq!(&c.data[..3], &[10, 20, 30]);
        assert_eq!(c.frame_id, "camera");
        let masks =
            InstanceMasks::from_labels(4, 3, vec![0, 1, 1, 2, 0, 0, 0, 0, 3, 3, 3, 3]).unwrap();
        let m = mask_image(&masks, Time::from_ns(0));
        assert_eq!(&m.data[..3], &[0, 0, 0]);
        assert_eq!(&m.data[3..6], &label_color(1));
        assert_ne!(label_color(1), label_color(2));
        assert_ne!(label_color(2), label_color(3));
        let depth_only = Observation { color: None, ..obs };
        assert!(color_image(&depth_only, Time::from_ns(0)).is_none());
    }

    #[test]
    fn the_calibration_is_the_pinhole_of_the_intrinsics() {
        let k = Intrinsics::d415_default();
        let c = calibration(&k, Time::from_ns(0));
        assert_eq!(c.K, [615.0, 0.0, 319.5, 0.0, 615.0, 239.5, 0.0, 0.0, 1.0]);
        assert_eq!(c.P[2], 319.5);
        assert_eq!(c.P[6], 239.5);
        assert_eq!((c.width, c.height), (640, 480));
    }

    #[test]
    fn the_stride_keeps_the_cloud_under_its_limit() {
        assert_eq!(point_stride(640, 480, 20_000), 4);
        assert_eq!(point_stride(640, 480, 1_000_000), 1);
        assert_eq!(point_stride(640, 480, 0), 640);
        for max in [1, 7, 100, 5000] {
            let s = point_stride(640, 480, max);
            assert!(640usize.div_ceil(s) * 480usize.div_ceil(s) <= max);
        }
    }

    #[test]
    fn points_are_the_valid_pixels_in_the_world() {
        let obs = frame();
        let cloud = point_cloud(&obs, 100, Time::from_ns(0));
        assert_eq!(cloud.frame_id, "world");
        assert_eq!(cloud.data.len(), 2 * POINT_STRIDE_BYTES as usize);
        let f = |i: usize| f32::from_le_bytes(cloud.data[i..i + 4].try_into().unwrap());
        let p = obs.point_world(0, 0).unwrap();
        assert!((f(0) as f64 - p.x).abs() < 1e-6);
        assert!((f(4) as f64 - p.y).abs() < 1e-6);
        assert!(
            (f(8) as f64 - 0.5).abs() < 1e-6,
            "0.5 m below a camera at 1 m"
        );
        assert_eq!(&cloud.data[12..16], &[10, 20, 30, 255]);
        let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "red", "green", "blue", "alpha"]);
    }
}
