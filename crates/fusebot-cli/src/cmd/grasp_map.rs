//! `fusebot grasp-map`: per-pixel grasp quality, angle and opening of one frame, and the best
//! grasp on an object: inside the frame's masks (within the workspace), never on background.

use super::models::{Weights, find_weights};
use super::segment::{find_frame, input_error};
use fusebot_core::io::npy;
use fusebot_core::io::png_image::stage_rgb_png;
use fusebot_core::io::{Outputs, Scan};
use fusebot_core::vision::grasp::{AnalyticParams, Grasp, GraspEstimator, GraspMaps};
use fusebot_core::vision::{DepthSegmenter, InstanceMasks, VisionSettings, segment_frame};
use fusebot_core::{DepthImage, RgbImage};
use std::path::PathBuf;

/// Arguments of `fusebot grasp-map`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory.
    pub scan: PathBuf,
    /// The frame number NNN.
    #[arg(long)]
    pub frame: u32,
    /// Where to write quality.npy, angle.npy, width.npy (float32, height × width) and
    /// overlay.png.
    #[arg(long)]
    pub out_dir: PathBuf,
    /// The models directory or the GG-CNN weights file (default: $FUSEBOT_MODELS, then the
    /// per-user models directory of `fusebot models fetch`, then shared/models beside the
    /// current directory or the fusebot binary; the analytic model
    /// runs, and says so, when none holds weights).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Use the analytic model even when GG-CNN weights are available.
    #[arg(long)]
    pub analytic: bool,
}

/// Runs `fusebot grasp-map`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let scan = Scan::open(&a.scan)?;
    let frame = find_frame(&scan, a.frame)?;
    let obs = scan.checked_observation(frame)?;
    let analytic = || GraspEstimator::Analytic(AnalyticParams::default());
    let mut out = Outputs::protecting(scan.files());
    let estimator = if a.analytic {
        eprintln!("grasp model: analytic (asked for with --analytic)");
        analytic()
    } else {
        match find_weights(a.models.as_deref().map(|m| (m, "--models")))? {
            Weights::Found(file) => {
                eprintln!("grasp model: ggcnn (weights {})", file.display());
                out.protect(&file);
                GraspEstimator::ggcnn(&file).map_err(input_error)?
            }
            Weights::NotFound(looked) => {
                eprintln!("grasp model: analytic (no GG-CNN weights found: {looked})");
                analytic()
            }
        }
    };
    let maps = estimator.grasp_maps(&obs).map_err(input_error)?;
    let settings = VisionSettings::from_scan(&scan)?;
    let segmenter = DepthSegmenter::new(settings.segment).with_workspace(scan.config.workspace);
    let (masks, _) = segment_frame(frame, &obs, &segmenter).map_err(input_error)?;
    let best = best_on_masks(&maps, &masks);
    let shape = [maps.image_height, maps.image_width];
    for (name, values) in [
        ("quality", &maps.quality),
        ("angle", &maps.angle),
        ("width", &maps.width),
    ] {
        let path = a.out_dir.join(format!("{name}.npy"));
        out.put(&path, "a grasp map", &npy::encode(&shape, values))?;
    }
    let picture = overlay(&obs.depth, &maps, best);
    stage_rgb_png(
        &mut out,
        &a.out_dir.join("overlay.png"),
        "the overlay",
        &picture,
    )?;
    out.commit()?;
    match best {
        Some(g) => println!(
            "frame {:03} ({}): best grasp at (u {}, v {}) quality {:.3}, angle {:.3} rad, width {:.1} px; wrote {}",
            frame.index,
            maps.model,
            g.u,
            g.v,
            g.quality,
            g.angle,
            g.width,
            a.out_dir.display()
        ),
        None => println!(
            "frame {:03} ({}): no grasp: {}; wrote {}",
            frame.index,
            maps.model,
            if masks.count() == 0 {
                "no mask inside the workspace".to_owned()
            } else {
                format!("quality 0 on all {} masks", masks.count())
            },
            a.out_dir.display()
        ),
    }
    Ok(())
}

/// The frame's best grasp on an object: the highest positive quality on a mask pixel.
fn best_on_masks(maps: &GraspMaps, masks: &InstanceMasks) -> Option<Grasp> {
    let labels = masks.labels();
    maps.best_where(|i| labels[i] > 0 && maps.quality[i] > 0.0)
}

/// Depth as grey (near = bright) with quality blended in red, and the best grasp drawn as a
/// green segment along its closing axis, as long as its opening.
fn overlay(depth: &DepthImage, maps: &GraspMaps, best: Option<Grasp>) -> RgbImage {
    let (w, h) = (maps.image_width, maps.image_height);
    let valid: Vec<f32> = depth
        .as_slice()
        .iter()
        .copied()
        .filter(|&d| DepthImage::is_valid(d))
        .collect();
    let lo = valid.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = valid.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = (hi - lo).max(1e-6);
    let mut img = RgbImage::black(w, h);
    for v in 0..h {
        for u in 0..w {
            let d = depth.at(u, v);
            let grey = if DepthImage::is_valid(d) {
                40.0 + 180.0 * (hi - d) / span
            } else {
                0.0
            };
            let q = maps.quality[v * w + u].clamp(0.0, 1.0);
            let mix = |c: f32| (grey * (1.0 - q) + c * q).round() as u8;
            img.set(u, v, [mix(255.0), mix(0.0), mix(0.0)]);
        }
    }
    if let Some(g) = best {
        let (du, dv) = (g.angle.cos(), -g.angle.sin());
        let half = (g.width / 2.0).max(3.0);
        let steps = (2.0 * half).ceil() as i32;
        for s in -steps..=steps {
            let t = s as f32 / 2.0;
            let (x, y) = (g.u as f32 + t * du, g.v as f32 + t * dv);
            if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                img.set(x as usize, y as usize, [0, 255, 0]);
            }
        }
    }
    img
}
