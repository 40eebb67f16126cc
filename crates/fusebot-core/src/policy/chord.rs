//! The chords of a mask under the jaws' band: for a closing axis through a candidate centre,
//! the extent along the axis of the mask's points that lie within the pads' half-width of the
//! axis's line (world x–y, metres). A mask grasp asks for 5 centres × 36 axes of them.
//!
//! The points are bucketed once into square cells; a chord reads only the cells its band can
//! reach (a cell whose centre is within the half-width plus the cell's half-diagonal of the
//! line) and tests their points exactly as a scan of every point would, so the extent is the
//! same. It reads the two cells farthest along the axis first, then skips every cell whose
//! points all lie between the extent found so far (they cannot move its ends).

/// A mask's points (world x–y, metres), bucketed for chord queries.
#[derive(Debug)]
pub(crate) struct ChordPoints {
    /// The points, grouped by cell.
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Per non-empty cell: its centre and its points' range in `xs`/`ys`.
    cells: Vec<([f64; 2], std::ops::Range<usize>)>,
    /// A bound on how far a cell's point lies from the cell's centre, metres.
    reach: f64,
    /// Scratch for [`ChordPoints::extent`]: the cells a band reaches, with their centres'
    /// offsets along the axis.
    in_band: std::cell::RefCell<Vec<(usize, f64)>>,
}

/// At most this many cells along a side (larger masks get larger cells).
const MAX_CELLS_PER_SIDE: f64 = 96.0;

impl ChordPoints {
    /// Buckets the points `(xs[i], ys[i])` for chords of half-width `half_width` (metres):
    /// cells of half that side, or larger when the points spread wide.
    pub(crate) fn new(xs: &[f64], ys: &[f64], half_width: f64) -> Self {
        let lo_hi = |v: &[f64]| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                    (lo.min(x), hi.max(x))
                })
        };
        let ((x0, x1), (y0, y1)) = (lo_hi(xs), lo_hi(ys));
        let span = (x1 - x0).max(y1 - y0);
        let cell = (0.5 * half_width).max(span / MAX_CELLS_PER_SIDE);
        if xs.is_empty() || !span.is_finite() || cell.is_nan() || cell <= 0.0 {
            // One cell that every chord reads.
            return Self {
                xs: xs.to_vec(),
                ys: ys.to_vec(),
                cells: vec![([0.0, 0.0], 0..xs.len())],
                reach: f64::INFINITY,
                in_band: Default::default(),
            };
        }
        let nx = ((x1 - x0) / cell) as usize + 1;
        let ny = ((y1 - y0) / cell) as usize + 1;
        let cell_of = |x: f64, y: f64| {
            let cx = (((x - x0) / cell) as usize).min(nx - 1);
            let cy = (((y - y0) / cell) as usize).min(ny - 1);
            cy * nx + cx
        };
        // Counting sort of the points by cell.
        let mut starts = vec![0usize; nx * ny + 1];
        for (&x, &y) in xs.iter().zip(ys) {
            starts[cell_of(x, y) + 1] += 1;
        }
        for c in 0..nx * ny {
            starts[c + 1] += starts[c];
        }
        let mut next = starts.clone();
        let (mut sx, mut sy) = (vec![0.0; xs.len()], vec![0.0; ys.len()]);
        for (&x, &y) in xs.iter().zip(ys) {
            let c = cell_of(x, y);
            sx[next[c]] = x;
            sy[next[c]] = y;
            next[c] += 1;
        }
        let cells = (0..nx * ny)
            .filter(|&c| starts[c + 1] > starts[c])
            .map(|c| {
                let (cx, cy) = ((c % nx) as f64, (c / nx) as f64);
                (
                    [x0 + (cx + 0.5) * cell, y0 + (cy + 0.5) * cell],
                    starts[c]..starts[c + 1],
                )
            })
            .collect();
        Self {
            xs: sx,
            ys: sy,
            cells,
            // The half-diagonal, with room for the rounding of the cell index and centre.
            reach: cell * std::f64::consts::FRAC_1_SQRT_2 * (1.0 + 1e-6) + 1e-9,
            in_band: Default::default(),
        }
    }

    /// The extent `(lo, hi)` along the unit axis `a` of the points lying within `half_width`
    /// of the axis's line through `centre`, as offsets from `centre`; `(∞, −∞)` when none
    /// does. The same values as [`chord_extent`] over all the points.
    pub(crate) fn extent(&self, centre: [f64; 2], a: [f64; 2], half_width: f64) -> (f64, f64) {
        let ([ox, oy], [ax, ay]) = (centre, a);
        let band = half_width + self.reach;
        let mut in_band = self.in_band.borrow_mut();
        in_band.clear();
        for (c, ([qx, qy], _)) in self.cells.iter().enumerate() {
            if (-(qx - ox) * ay + (qy - oy) * ax).abs() <= band {
                in_band.push((c, (qx - ox) * ax + (qy - oy) * ay));
            }
        }
        let cell = |c: usize| {
            let range = self.cells[c].1.clone();
            chord_extent(
                &self.xs[range.clone()],
                &self.ys[range],
                centre,
                a,
                half_width,
            )
        };
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        // The cells farthest along the axis either way first: they usually hold the ends.
        let first = in_band.iter().min_by(|x, y| x.1.total_cmp(&y.1));
        let last = in_band.iter().max_by(|x, y| x.1.total_cmp(&y.1));
        let ends = [first.map(|e| e.0), last.map(|e| e.0)];
        for c in ends.into_iter().flatten() {
            let (l, h) = cell(c);
            lo = lo.min(l);
            hi = hi.max(h);
        }
        for &(c, along) in in_band.iter() {
            // Every point of the cell lies within `reach` of its centre, so inside [lo, hi]:
            // it cannot move either end (nor can the end cells, read again).
            if (along - self.reach >= lo && along + self.reach <= hi) || ends.contains(&Some(c)) {
                continue;
            }
            let (l, h) = cell(c);
            lo = lo.min(l);
            hi = hi.max(h);
        }
        (lo, hi)
    }
}

/// The extent `(lo, hi)` along the unit axis `a` of the points `(xs[i], ys[i])` (world x–y,
/// metres) lying within `half_width` of the axis's line through `centre`, as offsets from
/// `centre`; `(∞, −∞)` when none does. Points outside the band count as ±∞, so the loop has no
/// branch, and four lanes keep their own extent (the minimum and maximum of a set do not
/// depend on the order they are taken in).
pub(crate) fn chord_extent(
    xs: &[f64],
    ys: &[f64],
    centre: [f64; 2],
    a: [f64; 2],
    half_width: f64,
) -> (f64, f64) {
    const LANES: usize = 4;
    let ([ox, oy], [ax, ay]) = (centre, a);
    let mut lo = [f64::INFINITY; LANES];
    let mut hi = [f64::NEG_INFINITY; LANES];
    let mut take = |lane: usize, x: f64, y: f64| {
        let (dx, dy) = (x - ox, y - oy);
        let inside = (-dx * ay + dy * ax).abs() <= half_width;
        let s = dx * ax + dy * ay;
        lo[lane] = lo[lane].min(if inside { s } else { f64::INFINITY });
        hi[lane] = hi[lane].max(if inside { s } else { f64::NEG_INFINITY });
    };
    let (xc, yc) = (xs.chunks_exact(LANES), ys.chunks_exact(LANES));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (x, y) in xc.zip(yc) {
        for lane in 0..LANES {
            take(lane, x[lane], y[lane]);
        }
    }
    for (lane, (&x, &y)) in xr.iter().zip(yr).enumerate() {
        take(lane, x, y);
    }
    let lo = lo.into_iter().fold(f64::INFINITY, f64::min);
    let hi = hi.into_iter().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn bucketed_chords_are_the_chords_over_every_point() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..40 {
            // Masks from 1 cm to 40 cm across, some of them rings and strips.
            let n = rng.random_range(1..4000);
            let size: f64 = rng.random_range(0.01..0.4);
            let (cx, cy) = (rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
            let (mut xs, mut ys) = (Vec::new(), Vec::new());
            for _ in 0..n {
                let (x, y): (f64, f64) =
                    (rng.random_range(-size..size), rng.random_range(-size..size));
                if case % 3 == 1 && x.hypot(y) < 0.6 * size {
                    continue;
                }
                let y = if case % 3 == 2 { 0.1 * y } else { y };
                xs.push(cx + x);
                ys.push(cy + y);
            }
            let half_width = rng.random_range(0.002..0.03);
            let chords = ChordPoints::new(&xs, &ys, half_width);
            for _ in 0..200 {
                let centre = [
                    cx + rng.random_range(-size..size),
                    cy + rng.random_range(-size..size),
                ];
                let phi = rng.random_range(0.0..std::f64::consts::PI);
                let a = [phi.cos(), phi.sin()];
                let got = chords.extent(centre, a, half_width);
                let want = chord_extent(&xs, &ys, centre, a, half_width);
                assert_eq!(
                    (got.0.to_bits(), got.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits()),
                    "case {case}: {got:?} against {want:?}"
                );
            }
        }
        // No points, one point.
        let none = ChordPoints::new(&[], &[], 0.01);
        assert_eq!(
            none.extent([0.0, 0.0], [1.0, 0.0], 0.01),
            (f64::INFINITY, f64::NEG_INFINITY)
        );
        let one = ChordPoints::new(&[0.2], &[0.1], 0.01);
        let (c, a) = ([0.1, 0.1], [1.0, 0.0]);
        assert_eq!(
            one.extent(c, a, 0.01),
            chord_extent(&[0.2], &[0.1], c, a, 0.01)
        );
        assert_eq!(
            one.extent([0.1, 0.2], a, 0.01),
            (f64::INFINITY, f64::NEG_INFINITY)
        );
    }
}
