//! `fusebot ggcnn`: the raw GG-CNN network on one normalized 300×300 array, for checking
//! against other runtimes.

use super::models::require_weights;
use super::segment::input_error;
use crate::exit::BadInput;
use fusebot_core::io::{Outputs, npy};
use fusebot_core::vision::ggcnn::{GgCnn, WINDOW};
use std::path::PathBuf;

/// Arguments of `fusebot ggcnn`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A float32 .npy of shape (300, 300) or (1, 1, 300, 300): depth in metres minus its mean,
    /// clipped to ±1.
    #[arg(long)]
    pub input: PathBuf,
    /// Where to write pos.npy, cos.npy, sin.npy and width.npy (float32, 300×300).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// The models directory or the weights file (default: $FUSEBOT_MODELS, then the per-user
    /// models directory of `fusebot models fetch`, then shared/models beside the current
    /// directory or the fusebot binary).
    #[arg(long)]
    pub models: Option<PathBuf>,
}

/// Runs `fusebot ggcnn`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let weights = require_weights(a.models.as_deref().map(|m| (m, "--models")))?;
    let net = GgCnn::load(&weights).map_err(input_error)?;
    let array = npy::read(&a.input)?;
    let shape_ok =
        matches!(array.shape.as_slice(), [h, w] | [1, 1, h, w] if *h == WINDOW && *w == WINDOW);
    if !shape_ok {
        return Err(BadInput(format!(
            "{}: shape {:?}, expected (300, 300) or (1, 1, 300, 300)",
            a.input.display(),
            array.shape
        ))
        .into());
    }
    let input = array
        .to_f32()
        .ok_or_else(|| BadInput(format!("{}: expected a float32 array", a.input.display())))?;
    let raw = net.forward(&input).map_err(input_error)?;
    let mut out = Outputs::protecting([&a.input, &weights]);
    for (name, values) in [
        ("pos", &raw.pos),
        ("cos", &raw.cos),
        ("sin", &raw.sin),
        ("width", &raw.width),
    ] {
        let path = a.out_dir.join(format!("{name}.npy"));
        out.put(
            &path,
            "a network output",
            &npy::encode(&[WINDOW, WINDOW], values),
        )?;
    }
    out.commit()?;
    println!(
        "GG-CNN ({}) → {}/{{pos,cos,sin,width}}.npy",
        weights.display(),
        a.out_dir.display()
    );
    Ok(())
}
