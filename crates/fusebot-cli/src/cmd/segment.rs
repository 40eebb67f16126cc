//! `fusebot segment`: the instance masks of one frame as a 16-bit label PNG.

use crate::exit::BadInput;
use fusebot_core::io::png_image::gray16_png_bytes;
use fusebot_core::io::{FrameFiles, Outputs, Scan};
use fusebot_core::plan::PlanError;
use fusebot_core::vision::{
    DepthSegmenter, MaskSource, Segmenter, VisionError, VisionSettings, segment_frame,
};
use std::path::PathBuf;

/// Arguments of `fusebot segment`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory.
    pub scan: PathBuf,
    /// The frame number NNN (frames/NNN.depth.png).
    #[arg(long)]
    pub frame: u32,
    /// The label image to write: 16-bit PNG, 0 = background, 1..N = instances.
    #[arg(long)]
    pub out: PathBuf,
    /// Segment from depth even when the frame has an external frames/NNN.masks.png.
    #[arg(long)]
    pub ignore_masks: bool,
}

/// A perception error as an input problem (exit 2): file errors keep their [`ScanError`]
/// (fusebot_core::io::ScanError), everything else (sizes, missing colour, model files) becomes
/// [`BadInput`].
pub(crate) fn input_error(e: VisionError) -> anyhow::Error {
    match e {
        VisionError::Scan(s) => anyhow::Error::new(s),
        other => anyhow::Error::new(BadInput(other.to_string())),
    }
}

/// The frame `index` of `scan`, or a bad-input error listing the frames it has.
pub(crate) fn find_frame(scan: &Scan, index: u32) -> anyhow::Result<&FrameFiles> {
    fusebot_core::plan::find_frame(scan, index).map_err(plan_error)
}

/// A planning error as an input problem (exit 2): file errors keep their [`ScanError`]
/// (fusebot_core::io::ScanError), perception errors go through [`input_error`], the rest
/// becomes [`BadInput`].
pub(crate) fn plan_error(e: PlanError) -> anyhow::Error {
    match e {
        PlanError::Scan(s) => anyhow::Error::new(s),
        PlanError::Vision(v) => input_error(v),
        PlanError::Tags(t) => super::scan_map::tags_error(t),
        other => anyhow::Error::new(BadInput(other.to_string())),
    }
}

/// Runs `fusebot segment`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let scan = Scan::open(&a.scan)?;
    let frame = find_frame(&scan, a.frame)?;
    // Depth segmentation and external masks need no colour: the colour PNG is not opened.
    let obs = scan.checked_depth_observation(frame)?;
    let settings = VisionSettings::from_scan(&scan)?;
    let segmenter = DepthSegmenter::new(settings.segment).with_workspace(scan.config.workspace);
    let (masks, source) = if a.ignore_masks {
        (
            segmenter.segment(&obs).map_err(input_error)?,
            MaskSource::Segmenter,
        )
    } else {
        segment_frame(frame, &obs, &segmenter).map_err(input_error)?
    };
    let labels = gray16_png_bytes(&a.out, masks.width(), masks.height(), masks.labels())?;
    let mut out = Outputs::protecting(scan.files());
    out.put(&a.out, "the label image (--out)", &labels)?;
    out.commit()?;
    let from = match &source {
        MaskSource::External(p) => format!("external masks {}", p.display()),
        MaskSource::Segmenter => "depth segmentation".to_owned(),
    };
    println!(
        "frame {:03}: {} instances from {from}; areas (pixels) {:?}; wrote {}",
        frame.index,
        masks.count(),
        masks.areas(),
        a.out.display()
    );
    Ok(())
}
