//! A max pyramid over an image: level 0 holds one value per pixel, each level above holds the
//! largest value of the 2 × 2 tiles below it. Finding the pixels of a rectangle whose value
//! reaches a threshold then skips every tile that cannot hold one.

/// One level: `width × height` tiles of `2^level` pixels a side, row-major.
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    max: Vec<f32>,
}

/// The pyramid. Values are finite or `-∞`.
#[derive(Debug, Clone)]
pub(crate) struct RangePyramid {
    levels: Vec<Level>,
}

/// A pixel rectangle, bounds included.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelRect {
    pub(crate) u0: usize,
    pub(crate) u1: usize,
    pub(crate) v0: usize,
    pub(crate) v1: usize,
}

impl RangePyramid {
    /// Builds the pyramid of a `width × height` image given row-major.
    pub(crate) fn new(width: usize, height: usize, values: Vec<f32>) -> Self {
        assert_eq!(values.len(), width * height, "one value per pixel");
        let mut levels = vec![Level {
            width,
            height,
            max: values,
        }];
        while let Some(below) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h) = (below.width.div_ceil(2), below.height.div_ceil(2));
            let bw = below.width;
            let mut max = vec![f32::NEG_INFINITY; w * h];
            for (y, up) in max.chunks_exact_mut(w).enumerate() {
                // The two rows below (one at the bottom edge of an odd height).
                let r0 = &below.max[2 * y * bw..(2 * y + 1) * bw];
                let r1 = if 2 * y + 1 < below.height {
                    &below.max[(2 * y + 1) * bw..(2 * y + 2) * bw]
                } else {
                    r0
                };
                let pairs = bw / 2;
                for (x, m) in up[..pairs].iter_mut().enumerate() {
                    *m = r0[2 * x]
                        .max(r0[2 * x + 1])
                        .max(r1[2 * x].max(r1[2 * x + 1]));
                }
                if bw % 2 == 1 {
                    up[pairs] = r0[bw - 1].max(r1[bw - 1]);
                }
            }
            levels.push(Level {
                width: w,
                height: h,
                max,
            });
        }
        Self { levels }
    }

    /// Visits the pixels of `rect` whose value is at least `threshold`, skipping tiles whose
    /// maximum is below it, until `visit` returns `true`; returns whether it did.
    pub(crate) fn any(
        &self,
        rect: PixelRect,
        threshold: f32,
        mut visit: impl FnMut(usize, usize) -> bool,
    ) -> bool {
        // The lowest level at which the rectangle spans at most 2 × 2 tiles.
        let mut top = 0;
        while top + 1 < self.levels.len()
            && ((rect.u1 >> top) - (rect.u0 >> top) > 1 || (rect.v1 >> top) - (rect.v0 >> top) > 1)
        {
            top += 1;
        }
        for ty in rect.v0 >> top..=rect.v1 >> top {
            for tx in rect.u0 >> top..=rect.u1 >> top {
                if self.descend(top, tx, ty, &rect, threshold, &mut visit) {
                    return true;
                }
            }
        }
        false
    }

    fn descend(
        &self,
        level: usize,
        tx: usize,
        ty: usize,
        rect: &PixelRect,
        threshold: f32,
        visit: &mut impl FnMut(usize, usize) -> bool,
    ) -> bool {
        let l = &self.levels[level];
        if l.max[ty * l.width + tx] < threshold {
            return false;
        }
        if level == 0 {
            return visit(tx, ty);
        }
        let below = level - 1;
        let (bw, bh) = (self.levels[below].width, self.levels[below].height);
        let ys = (2 * ty).max(rect.v0 >> below)..=(2 * ty + 1).min(bh - 1).min(rect.v1 >> below);
        for y in ys {
            let xs =
                (2 * tx).max(rect.u0 >> below)..=(2 * tx + 1).min(bw - 1).min(rect.u1 >> below);
            for x in xs {
                if self.descend(below, x, y, rect, threshold, visit) {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of a 13 × 7 image from a small LCG, some `-∞`.
    fn image() -> (usize, usize, Vec<f32>) {
        let (w, h) = (13, 7);
        let mut s = 7u64;
        let v = (0..w * h)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
                let x = (s >> 40) as f32 / (1u64 << 24) as f32;
                if x < 0.2 { f32::NEG_INFINITY } else { x }
            })
            .collect();
        (w, h, v)
    }

    #[test]
    fn finds_exactly_the_pixels_at_or_above_the_threshold() {
        let (w, h, v) = image();
        let p = RangePyramid::new(w, h, v.clone());
        for (u0, u1, v0, v1) in [(0, 12, 0, 6), (3, 3, 2, 2), (1, 9, 4, 6), (12, 12, 0, 6)] {
            let rect = PixelRect { u0, u1, v0, v1 };
            for thr in [0.0f32, 0.5, 0.9, 2.0] {
                let mut got = Vec::new();
                p.any(rect, thr, |x, y| {
                    got.push((x, y));
                    false
                });
                got.sort_unstable();
                let mut want = Vec::new();
                for y in v0..=v1 {
                    for x in u0..=u1 {
                        if v[y * w + x] >= thr {
                            want.push((x, y));
                        }
                    }
                }
                want.sort_unstable();
                assert_eq!(got, want, "rect {rect:?}, threshold {thr}");
            }
        }
    }

    #[test]
    fn stops_at_the_first_accepted_pixel() {
        let (w, h, v) = image();
        let p = RangePyramid::new(w, h, v);
        let mut calls = 0;
        let rect = PixelRect {
            u0: 0,
            u1: 12,
            v0: 0,
            v1: 6,
        };
        assert!(p.any(rect, 0.0, |_, _| {
            calls += 1;
            true
        }));
        assert_eq!(calls, 1);
        assert!(!p.any(rect, 2.0, |_, _| true));
    }
}
