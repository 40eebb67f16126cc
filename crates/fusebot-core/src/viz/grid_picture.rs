//! Two-panel pictures of a grid: a top-down projection (x right, y up) and a vertical x–z slice
//! (x right, z up), with a colour bar or a legend.

use super::canvas::Canvas;
use super::colormap::viridis;
use crate::grid::{Grid, GridSpec, VoxelIndex};
use crate::image::RgbImage;

const MARGIN: usize = 16;
const TITLE_H: usize = 30;
const LABEL_H: usize = 22;
const BAR_W: usize = 18;
const WHITE: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [20, 20, 20];

/// Pixels per voxel so that the top-down panel is about 360 pixels across.
fn voxel_px(spec: &GridSpec) -> usize {
    let [nx, ny, nz] = spec.shape();
    (360 / nx.max(ny).max(nz / 2).max(1)).clamp(1, 24)
}

fn fmt(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 0.01 && x.abs() < 1000.0 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

struct Layout {
    s: usize,
    top: (usize, usize),
    side: (usize, usize),
    width: usize,
    height: usize,
}

fn layout(spec: &GridSpec, extra_right: usize) -> Layout {
    let [nx, ny, nz] = spec.shape();
    let s = voxel_px(spec);
    let top = (MARGIN, MARGIN + TITLE_H);
    let side = (top.0 + nx * s + 2 * MARGIN, top.1);
    let width = side.0 + nx * s + 2 * MARGIN + extra_right;
    let height = top.1 + (ny * s).max(nz * s) + LABEL_H + MARGIN;
    Layout {
        s,
        top,
        side,
        width,
        height,
    }
}

/// Draws a panel of `cols × rows` cells, row 0 at the bottom.
fn panel(
    c: &mut Canvas,
    at: (usize, usize),
    s: usize,
    cols: usize,
    rows: usize,
    mut color: impl FnMut(usize, usize) -> [u8; 3],
) {
    for col in 0..cols {
        for row in 0..rows {
            c.fill(
                at.0 + col * s,
                at.1 + (rows - 1 - row) * s,
                s,
                s,
                color(col, row),
            );
        }
    }
    c.outline(
        at.0.saturating_sub(1),
        at.1.saturating_sub(1),
        cols * s + 2,
        rows * s + 2,
        INK,
    );
}

/// A picture of a float grid (a distribution or an uncertainty map): the top-down maximum over
/// z, and the x–z slice through the grid's maximum (or through `slice_y`, a y index), coloured
/// with viridis between 0 and the maximum, with a colour bar.
pub fn value_picture(grid: &Grid<f32>, title: &str, slice_y: Option<usize>) -> RgbImage {
    let spec = *grid.spec();
    let [nx, ny, nz] = spec.shape();
    let data = grid.as_slice();
    let vmax = data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0f32, f32::max);
    let vmin = data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0f32, f32::min);
    let span = (vmax - vmin).max(f32::MIN_POSITIVE);
    let norm = |v: f32| (v - vmin) / span;
    let argmax = data
        .iter()
        .enumerate()
        .fold(
            (0, f32::NEG_INFINITY),
            |b, (i, &v)| if v > b.1 { (i, v) } else { b },
        )
        .0;
    let y_slice = slice_y.unwrap_or(spec.unflat(argmax).iy).min(ny - 1);
    let l = layout(&spec, BAR_W + 90);
    let mut c = Canvas::new(l.width, l.height, WHITE);
    c.text(MARGIN, MARGIN, title, 3, INK);
    panel(&mut c, l.top, l.s, nx, ny, |x, y| {
        let m = (0..nz)
            .map(|z| {
                data[spec.flat(VoxelIndex {
                    ix: x,
                    iy: y,
                    iz: z,
                })]
            })
            .fold(f32::NEG_INFINITY, f32::max);
        viridis(norm(m))
    });
    panel(&mut c, l.side, l.s, nx, nz, |x, z| {
        viridis(norm(
            data[spec.flat(VoxelIndex {
                ix: x,
                iy: y_slice,
                iz: z,
            })],
        ))
    });
    let label_y = l.top.1 + (ny * l.s).max(nz * l.s) + 8;
    c.text(l.top.0, label_y, "TOP-DOWN: MAX OVER Z", 2, INK);
    let y_m = spec.min()[1] + (y_slice as f64 + 0.5) * spec.resolution();
    c.text(l.side.0, label_y, &format!("SLICE Y = {y_m:.3} M"), 2, INK);
    // Colour bar.
    let bar_x = l.side.0 + nx * l.s + 2 * MARGIN;
    let bar_h = (ny * l.s).max(nz * l.s).max(100);
    for i in 0..bar_h {
        let t = 1.0 - i as f32 / (bar_h - 1).max(1) as f32;
        c.fill(bar_x, l.top.1 + i, BAR_W, 1, viridis(t));
    }
    c.outline(bar_x - 1, l.top.1 - 1, BAR_W + 2, bar_h + 2, INK);
    c.text(bar_x + BAR_W + 6, l.top.1, &fmt(vmax as f64), 2, INK);
    c.text(
        bar_x + BAR_W + 6,
        l.top.1 + bar_h / 2 - 5,
        &fmt(((vmax + vmin) / 2.0) as f64),
        2,
        INK,
    );
    c.text(
        bar_x + BAR_W + 6,
        l.top.1 + bar_h - 10,
        &fmt(vmin as f64),
        2,
        INK,
    );
    c.into_image()
}

/// Colours of the visibility classes 0 (unobserved), 1 (free), 2 (surface).
pub const CLASS_COLORS: [[u8; 3]; 3] = [[220, 60, 40], [235, 235, 235], [60, 60, 70]];

/// A picture of a visibility map: top-down, the fraction of each column above the table that is
/// unobserved (viridis, with a colour bar); beside it the x–z slice through `slice_y` (default:
/// the middle) in class colours, with a legend.
pub fn class_picture(grid: &Grid<u8>, title: &str, slice_y: Option<usize>) -> RgbImage {
    let spec = *grid.spec();
    let [nx, ny, nz] = spec.shape();
    let data = grid.as_slice();
    let above: Vec<usize> = (0..nz).filter(|&z| !spec.layer_below_table(z)).collect();
    let y_slice = slice_y.unwrap_or(ny / 2).min(ny - 1);
    let l = layout(&spec, BAR_W + 130);
    let mut c = Canvas::new(l.width, l.height, WHITE);
    c.text(MARGIN, MARGIN, title, 3, INK);
    panel(&mut c, l.top, l.s, nx, ny, |x, y| {
        let unobserved = above
            .iter()
            .filter(|&&z| {
                data[spec.flat(VoxelIndex {
                    ix: x,
                    iy: y,
                    iz: z,
                })] == 0
            })
            .count();
        viridis(unobserved as f32 / above.len().max(1) as f32)
    });
    panel(&mut c, l.side, l.s, nx, nz, |x, z| {
        let k = data[spec.flat(VoxelIndex {
            ix: x,
            iy: y_slice,
            iz: z,
        })] as usize;
        CLASS_COLORS.get(k).copied().unwrap_or([0, 0, 0])
    });
    let label_y = l.top.1 + (ny * l.s).max(nz * l.s) + 8;
    c.text(l.top.0, label_y, "TOP-DOWN: UNOBSERVED FRACTION", 2, INK);
    let y_m = spec.min()[1] + (y_slice as f64 + 0.5) * spec.resolution();
    c.text(l.side.0, label_y, &format!("SLICE Y = {y_m:.3} M"), 2, INK);
    let bar_x = l.side.0 + nx * l.s + 2 * MARGIN;
    let bar_h = 120;
    for i in 0..bar_h {
        c.fill(
            bar_x,
            l.top.1 + i,
            BAR_W,
            1,
            viridis(1.0 - i as f32 / (bar_h - 1) as f32),
        );
    }
    c.outline(bar_x - 1, l.top.1 - 1, BAR_W + 2, bar_h + 2, INK);
    c.text(bar_x + BAR_W + 6, l.top.1, "1", 2, INK);
    c.text(bar_x + BAR_W + 6, l.top.1 + bar_h - 10, "0", 2, INK);
    for (k, name) in ["UNOBSERVED", "FREE", "SURFACE"].iter().enumerate() {
        let y = l.top.1 + bar_h + 20 + k * 18;
        c.fill(bar_x, y, 12, 12, CLASS_COLORS[k]);
        c.outline(bar_x, y, 12, 12, INK);
        c.text(bar_x + 18, y + 1, name, 2, INK);
    }
    c.into_image()
}
