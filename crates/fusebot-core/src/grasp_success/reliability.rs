//! The reliability diagram of grasp-success predictions: observed lift frequency against mean
//! predicted probability per bin, with the diagonal of perfect calibration, drawn with the
//! crate's own canvas ([`crate::viz::Canvas`]).

use super::metrics::Calibration;
use crate::image::RgbImage;
use crate::viz::Canvas;

/// Width and height of a [`reliability_diagram`], pixels.
pub const RELIABILITY_SIZE: (usize, usize) = (540, 580);

const WHITE: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [20, 20, 20];
const GRID: [u8; 3] = [225, 225, 225];
const DIAGONAL: [u8; 3] = [150, 150, 150];
/// The colours of the first and second series.
const COLOURS: [[u8; 3]; 2] = [[31, 119, 180], [230, 120, 20]];
const LEFT: usize = 60;
const TOP: usize = 84;
const SIZE: usize = 440;
/// Tallest count bar, pixels.
const BAR_H: usize = 60;

/// One predictor's calibration, as drawn.
#[derive(Debug, Clone, Copy)]
pub struct ReliabilitySeries<'a> {
    /// The predictor's name (e.g. `model`, `map quality`).
    pub label: &'a str,
    /// Its reliability bins and ECE.
    pub calibration: &'a Calibration,
    /// Its AUC, when both outcomes occurred.
    pub auc: Option<f64>,
}

fn x_of(p: f64) -> i64 {
    LEFT as i64 + (p.clamp(0.0, 1.0) * SIZE as f64).round() as i64
}

fn y_of(p: f64) -> i64 {
    (TOP + SIZE) as i64 - (p.clamp(0.0, 1.0) * SIZE as f64).round() as i64
}

/// A line from `from` to `to` (Bresenham), `width` pixels thick; when `dashed`, every other
/// run of 6 pixels is left out.
fn line(
    c: &mut Canvas,
    from: (i64, i64),
    to: (i64, i64),
    width: usize,
    dashed: bool,
    rgb: [u8; 3],
) {
    let (mut x, mut y) = from;
    let (dx, dy) = ((to.0 - x).abs(), -(to.1 - y).abs());
    let (sx, sy) = (if x < to.0 { 1 } else { -1 }, if y < to.1 { 1 } else { -1 });
    let mut err = dx + dy;
    let mut k = 0usize;
    loop {
        if !(dashed && (k / 6) % 2 == 1) && x >= 0 && y >= 0 {
            let h = width / 2;
            c.fill(
                (x as usize).saturating_sub(h),
                (y as usize).saturating_sub(h),
                width,
                width,
                rgb,
            );
        }
        k += 1;
        if (x, y) == to {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

fn summary(s: &ReliabilitySeries) -> String {
    let auc = s.auc.map_or("-".to_string(), |a| format!("{a:.3}"));
    format!("{}: ECE {:.3}  AUC {auc}", s.label, s.calibration.ece)
}

/// Draws the reliability diagram of `series` (one or two predictors; a third and later are
/// ignored), [`RELIABILITY_SIZE`] pixels: a title with each series' ECE and AUC, the diagonal
/// of perfect calibration (dashed), each non-empty bin as a square at (mean prediction,
/// observed frequency) joined in bin order and labelled with its count, and each bin's count
/// as a bar along the bottom (scaled to the largest bin).
pub fn reliability_diagram(series: &[ReliabilitySeries]) -> RgbImage {
    let (w, h) = RELIABILITY_SIZE;
    let mut c = Canvas::new(w, h, WHITE);
    let series = &series[..series.len().min(2)];
    c.text(LEFT, 8, "RELIABILITY OF GRASP SUCCESS", 2, INK);
    for (i, s) in series.iter().enumerate() {
        let y = 28 + 18 * i;
        c.fill(LEFT, y, 10, 10, COLOURS[i]);
        c.text(LEFT + 16, y, &summary(s), 2, COLOURS[i]);
    }
    c.text(8, TOP - 18, "OBSERVED LIFT FREQUENCY", 2, INK);

    // Grid, ticks and axes.
    for t in 0..=5 {
        let v = t as f64 / 5.0;
        let (x, y) = (x_of(v) as usize, y_of(v) as usize);
        c.fill(x, TOP, 1, SIZE, GRID);
        c.fill(LEFT, y, SIZE, 1, GRID);
        let label = format!("{v:.1}");
        c.text(
            x - Canvas::text_width(&label, 2) / 2,
            TOP + SIZE + 8,
            &label,
            2,
            INK,
        );
        c.text(
            LEFT - Canvas::text_width(&label, 2) - 8,
            y - 5,
            &label,
            2,
            INK,
        );
    }
    c.outline(LEFT, TOP, SIZE + 1, SIZE + 1, INK);
    let xlabel = "MEAN PREDICTED PROBABILITY";
    c.text(
        LEFT + SIZE / 2 - Canvas::text_width(xlabel, 2) / 2,
        TOP + SIZE + 28,
        xlabel,
        2,
        INK,
    );
    line(
        &mut c,
        (x_of(0.0), y_of(0.0)),
        (x_of(1.0), y_of(1.0)),
        1,
        true,
        DIAGONAL,
    );

    // Count bars, side by side within each bin.
    let max_count = series
        .iter()
        .flat_map(|s| s.calibration.bins.iter().map(|b| b.count))
        .max()
        .unwrap_or(0)
        .max(1);
    for (i, s) in series.iter().enumerate() {
        for b in &s.calibration.bins {
            let (x0, x1) = (x_of(b.lower), x_of(b.upper));
            let bw = ((x1 - x0) as usize).saturating_sub(4) / series.len();
            let bh = (b.count * BAR_H).div_ceil(max_count);
            let x = x0 as usize + 2 + i * bw;
            let tint = COLOURS[i].map(|v| (v as u16 + 2 * 255).div_ceil(3) as u8);
            c.fill(x, TOP + SIZE - bh, bw, bh, tint);
        }
    }

    // Points joined in bin order, with counts.
    for (i, s) in series.iter().enumerate() {
        let points: Vec<(i64, i64, usize)> = s
            .calibration
            .bins
            .iter()
            .filter_map(|b| {
                Some((
                    x_of(b.mean_prediction?),
                    y_of(b.observed_frequency?),
                    b.count,
                ))
            })
            .collect();
        for pair in points.windows(2) {
            line(
                &mut c,
                (pair[0].0, pair[0].1),
                (pair[1].0, pair[1].1),
                2,
                false,
                COLOURS[i],
            );
        }
        for &(x, y, n) in &points {
            c.fill(
                (x - 4).max(0) as usize,
                (y - 4).max(0) as usize,
                9,
                9,
                COLOURS[i],
            );
            let label = n.to_string();
            // Counts of the first series above the point, of the second below.
            let ty = if i == 0 { y - 14 } else { y + 8 };
            c.text((x + 6) as usize, ty.max(0) as usize, &label, 1, COLOURS[i]);
        }
    }
    c.into_image()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp_success::metrics::calibration;

    #[test]
    fn the_diagram_has_its_size_and_draws_each_series_in_its_colour() {
        let p = [0.05, 0.15, 0.55, 0.6, 0.95, 0.9];
        let y = [false, false, true, false, true, true];
        let cal = calibration(&p, &y, 10);
        let other = calibration(&[0.5; 6], &y, 10);
        let img = reliability_diagram(&[
            ReliabilitySeries {
                label: "model",
                calibration: &cal,
                auc: Some(0.9),
            },
            ReliabilitySeries {
                label: "map quality",
                calibration: &other,
                auc: None,
            },
        ]);
        assert_eq!((img.width(), img.height()), RELIABILITY_SIZE);
        let count = |rgb: [u8; 3]| {
            (0..img.height())
                .flat_map(|v| (0..img.width()).map(move |u| (u, v)))
                .filter(|&(u, v)| img.at(u, v) == rgb)
                .count()
        };
        assert!(count(COLOURS[0]) > 100);
        assert!(count(COLOURS[1]) > 50);
        // The top-right bin's point: mean 0.925, all lifted.
        let (x, y) = (x_of(0.925) as usize, y_of(1.0) as usize);
        assert_eq!(img.at(x, y), COLOURS[0]);
    }
}
