//! Instance masks as a label image ([`InstanceMasks`]: 0 = background, 1..=N = instances) and
//! the pixel rectangles that bound them ([`PixelRect`]). Images are row-major `(v, u)`.

use super::params::pixel_area_m2;
use crate::image::DepthImage;
use crate::vision::VisionError;

/// Instance masks of one frame as a label image, row-major `(v, u)`: 0 = background,
/// 1..=count = instances.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstanceMasks {
    width: usize,
    height: usize,
    labels: Vec<u16>,
    count: usize,
    /// The bounding rectangle of each instance (element `i` is label `i + 1`).
    bounds: Vec<PixelRect>,
}

/// A rectangle of pixels: columns `u0..u1`, rows `v0..v1` (ends excluded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub u0: usize,
    /// First row.
    pub v0: usize,
    /// One past the last column.
    pub u1: usize,
    /// One past the last row.
    pub v1: usize,
}

impl PixelRect {
    /// The row-major indices (`v · width + u`) of the rectangle's pixels in an image `width`
    /// pixels wide, in row-major order.
    pub fn indices(self, width: usize) -> impl Iterator<Item = usize> {
        (self.v0..self.v1).flat_map(move |v| (self.u0..self.u1).map(move |u| v * width + u))
    }
}

/// The bounding rectangle of each label 1..=count of a row-major label image.
fn label_bounds(labels: &[u16], width: usize, count: usize) -> Vec<PixelRect> {
    let mut b = vec![
        PixelRect {
            u0: usize::MAX,
            v0: usize::MAX,
            u1: 0,
            v1: 0,
        };
        count
    ];
    for (i, &l) in labels.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (u, v) = (i % width, i / width);
        let r = &mut b[l as usize - 1];
        r.u0 = r.u0.min(u);
        r.v0 = r.v0.min(v);
        r.u1 = r.u1.max(u + 1);
        r.v1 = r.v1.max(v + 1);
    }
    b
}

impl InstanceMasks {
    /// Wraps a label image. Labels are renumbered 1..=N in increasing order of their original
    /// values, so gaps in the numbering disappear. Fails when `labels.len() != width · height`.
    pub fn from_labels(width: usize, height: usize, labels: Vec<u16>) -> Result<Self, VisionError> {
        if labels.len() != width * height {
            return Err(VisionError::size(
                "label image",
                (width, height),
                (labels.len(), 1),
            ));
        }
        let mut present = vec![false; u16::MAX as usize + 1];
        for &l in &labels {
            present[l as usize] = true;
        }
        let mut map = vec![0u16; u16::MAX as usize + 1];
        let mut count = 0usize;
        for (l, &p) in present.iter().enumerate().skip(1) {
            if p {
                count += 1;
                map[l] = count as u16;
            }
        }
        let labels: Vec<u16> = labels.into_iter().map(|l| map[l as usize]).collect();
        let bounds = label_bounds(&labels, width, count);
        Ok(Self {
            width,
            height,
            labels,
            count,
            bounds,
        })
    }

    /// A label image already numbered 1..=`count` (the segmenter's), with the rectangles of
    /// its labels.
    pub(super) fn numbered(width: usize, height: usize, labels: Vec<u16>, count: usize) -> Self {
        let bounds = label_bounds(&labels, width, count);
        Self {
            width,
            height,
            labels,
            count,
            bounds,
        }
    }

    /// No instances.
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            labels: vec![0; width * height],
            count: 0,
            bounds: Vec::new(),
        }
    }

    /// The smallest rectangle holding every pixel of instance `label` (1-based); `None` for
    /// label 0 or a label above the count.
    pub fn bounds(&self, label: u16) -> Option<PixelRect> {
        let i = (label as usize).checked_sub(1)?;
        self.bounds.get(i).copied()
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The number of instances N.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The row-major label image.
    pub fn labels(&self) -> &[u16] {
        &self.labels
    }

    /// The label at column `u`, row `v` (0 = background). Panics outside the image.
    pub fn label_at(&self, u: usize, v: usize) -> u16 {
        self.labels[v * self.width + u]
    }

    /// The pixel count of each instance; element `i` is label `i + 1`. See
    /// [`InstanceMasks::areas_m2`] for areas that do not depend on the resolution.
    pub fn areas(&self) -> Vec<usize> {
        let mut a = vec![0; self.count];
        for &l in &self.labels {
            if l > 0 {
                a[l as usize - 1] += 1;
            }
        }
        a
    }

    /// The metric area of each instance (element `i` is label `i + 1`), square metres: the sum
    /// of its pixels' footprints `(depth / fx) · (depth / fy)` on a surface facing the camera,
    /// over pixels with a depth reading. `depth` and `intrinsics` are the frame's.
    pub fn areas_m2(
        &self,
        depth: &DepthImage,
        intrinsics: &crate::geometry::Intrinsics,
    ) -> Vec<f64> {
        let mut a = vec![0.0; self.count];
        for (&l, &d) in self.labels.iter().zip(depth.as_slice()) {
            if l > 0 && DepthImage::is_valid(d) {
                a[l as usize - 1] += pixel_area_m2(d, intrinsics);
            }
        }
        a
    }

    /// The row-major pixel indices (`v · width + u`) of instance `label` (1-based).
    pub fn pixels(&self, label: u16) -> Vec<usize> {
        let Some(rect) = self.bounds(label) else {
            return Vec::new();
        };
        rect.indices(self.width)
            .filter(|&i| self.labels[i] == label)
            .collect()
    }

    /// The boolean mask of instance `label` (1-based), row-major.
    pub fn mask(&self, label: u16) -> Vec<bool> {
        self.labels
            .iter()
            .map(|&l| label > 0 && l == label)
            .collect()
    }
}
