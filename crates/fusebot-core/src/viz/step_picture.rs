//! One picture per decision, in the manner of the paper's Figs. 2–4: the colour frame with the
//! chosen mask and grasp, the instance masks, the occupancy distribution projected vertically
//! onto the image, and every mask's score.

use super::canvas::Canvas;
use super::colormap::viridis;
use crate::image::RgbImage;
use crate::observation::Observation;
use crate::occupancy::Distribution;
use crate::policy::{Decision, Perception};

const INK: [u8; 3] = [20, 20, 20];
const WHITE: [u8; 3] = [255, 255, 255];
const PAD: usize = 10;
const TITLE_H: usize = 22;

fn label_colour(l: u16) -> [u8; 3] {
    let h = (l as u32).wrapping_mul(2_654_435_761);
    [
        60 + (h & 0x7F) as u8,
        60 + ((h >> 8) & 0x7F) as u8,
        60 + ((h >> 16) & 0x7F) as u8,
    ]
}

/// The column mass of `dist` under each pixel's depth point (0 where depth is missing or the
/// point is outside the grid).
fn projected_mass(obs: &Observation, dist: &Distribution) -> Vec<f32> {
    let grid = dist.grid();
    let spec = *grid.spec();
    let [nx, ny, nz] = spec.shape();
    let p = grid.as_slice();
    let (w, h) = (obs.depth.width(), obs.depth.height());
    let mut out = vec![0f32; w * h];
    for v in 0..h {
        for u in 0..w {
            let Some(q) = obs.point_world(u, v) else {
                continue;
            };
            let fx = ((q.x - spec.min()[0]) / spec.resolution()).floor();
            let fy = ((q.y - spec.min()[1]) / spec.resolution()).floor();
            if fx < 0.0 || fy < 0.0 || fx >= nx as f64 || fy >= ny as f64 {
                continue;
            }
            let base = (fx as usize * ny + fy as usize) * nz;
            out[v * w + u] = p[base..base + nz].iter().sum();
        }
    }
    out
}

/// Draws one step: four panels at half the frame's resolution (colour + grasp, masks,
/// distribution projection, mask scores) under `title`.
pub fn step_picture(
    obs: &Observation,
    perception: &Perception,
    dist: Option<&Distribution>,
    decision: &Decision,
    title: &str,
) -> RgbImage {
    let (w, h) = (obs.depth.width(), obs.depth.height());
    let (pw, ph) = (w.div_ceil(2), h.div_ceil(2));
    let width = 3 * PAD + 2 * pw;
    let height = TITLE_H + 2 * (TITLE_H + ph) + 2 * PAD;
    let mut c = Canvas::new(width, height, WHITE);
    c.text(PAD, 4, title, 2, INK);
    let labels = perception.masks.labels();
    let chosen = decision.grasp().and_then(|g| g.label);
    let mass = dist.map(|d| projected_mass(obs, d));
    let peak = mass
        .as_ref()
        .map_or(0.0, |m| m.iter().cloned().fold(0.0, f32::max));
    let scores: Vec<(u16, f64)> = decision
        .masks
        .iter()
        .filter_map(|r| r.score.map(|s| (r.label, s)))
        .collect();
    let top_score = scores.iter().map(|s| s.1).fold(0.0, f64::max);
    let panels: [(&str, usize, usize); 4] = [
        ("COLOUR AND GRASP", PAD, 2 * TITLE_H),
        ("MASKS", 2 * PAD + pw, 2 * TITLE_H),
        ("DISTRIBUTION", PAD, 3 * TITLE_H + ph + PAD),
        ("MASK SCORES", 2 * PAD + pw, 3 * TITLE_H + ph + PAD),
    ];
    for (k, (name, x0, y0)) in panels.into_iter().enumerate() {
        c.text(x0, y0 - TITLE_H + 6, name, 1, INK);
        for y in 0..ph {
            for x in 0..pw {
                let (u, v) = ((2 * x).min(w - 1), (2 * y).min(h - 1));
                let i = v * w + u;
                let l = labels[i];
                let rgb = match k {
                    0 => {
                        let base = obs.color.as_ref().map_or([0, 0, 0], |im| im.at(u, v));
                        let edge = l > 0
                            && Some(l) == chosen
                            && [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                                .iter()
                                .any(|(du, dv)| {
                                    let (uu, vv) = (u as i64 + 2 * du, v as i64 + 2 * dv);
                                    uu < 0
                                        || vv < 0
                                        || uu >= w as i64
                                        || vv >= h as i64
                                        || labels[vv as usize * w + uu as usize] != l
                                });
                        if edge { WHITE } else { base }
                    }
                    1 if perception.detection.mask[i] => [230, 30, 30],
                    1 if l == 0 => [40, 40, 40],
                    1 => {
                        let c = label_colour(l);
                        if Some(l) == chosen {
                            c
                        } else {
                            c.map(|x| x / 2)
                        }
                    }
                    2 => match &mass {
                        Some(m) if peak > 0.0 => viridis(m[i] / peak),
                        _ => [40, 40, 40],
                    },
                    _ => match scores.iter().find(|s| s.0 == l) {
                        Some(&(_, s)) if l > 0 && top_score > 0.0 => {
                            viridis((s / top_score) as f32)
                        }
                        _ if l > 0 => [70, 70, 70],
                        _ => [40, 40, 40],
                    },
                };
                c.put(x0 + x, y0 + y, rgb);
            }
        }
        c.outline(
            x0.saturating_sub(1),
            y0.saturating_sub(1),
            pw + 2,
            ph + 2,
            INK,
        );
    }
    // The grasp: the closing axis across the opening, with the jaws as short bars.
    if let Some(g) = decision.grasp() {
        let (gx, gy) = (
            PAD as f64 + g.pixel.u as f64 / 2.0,
            2.0 * TITLE_H as f64 + g.pixel.v as f64 / 2.0,
        );
        let (s, co) = (g.pixel.angle as f64).sin_cos();
        let (du, dv) = (co, -s);
        let d = obs.depth.at(g.pixel.u, g.pixel.v) as f64;
        let half_px = 0.5 * g.grasp.opening_m * obs.intrinsics.fx / d.max(1e-3) / 2.0;
        let mut dot = |x: f64, y: f64, rgb| {
            if x >= 0.0 && y >= 0.0 {
                c.fill(x as usize, y as usize, 2, 2, rgb);
            }
        };
        let n = (2.0 * half_px).ceil().max(1.0) as i64;
        for t in -n..=n {
            let t = t as f64 / 2.0;
            dot(gx + t * du, gy + t * dv, [255, 60, 60]);
        }
        for side in [-1.0, 1.0] {
            for t in -6..=6 {
                let t = t as f64 / 2.0;
                dot(
                    gx + side * half_px * du - t * dv,
                    gy + side * half_px * dv + t * du,
                    [255, 220, 0],
                );
            }
        }
    }
    c.into_image()
}
