//! A scan frame's external instance masks, `frames/NNN.masks.png`: an 8- or 16-bit greyscale
//! label image (0 = background, 1..N = instances: the WISDOM dataset's layout) the size of the
//! frame's depth image, read into [`InstanceMasks`] ([`read_external_masks`]).

use crate::io::ScanError;
use crate::io::png_image::read_labels_png_checked;
use crate::vision::{InstanceMasks, VisionError};
use std::path::Path;

/// Reads an external label image (8- or 16-bit greyscale PNG, 0 = background, 1..N =
/// instances) and checks that it is `width × height` pixels.
pub fn read_external_masks(
    path: &Path,
    width: usize,
    height: usize,
) -> Result<InstanceMasks, VisionError> {
    // Checked from the PNG header, before a pixel is decoded.
    let size = |w: usize, h: usize| {
        if (w, h) == (width, height) {
            Ok(())
        } else {
            Err(ScanError::field(
                path,
                "width × height",
                format!("{w}×{h}"),
                format!("instance masks must be {width}×{height} pixels, the depth image's size"),
            ))
        }
    };
    let (w, h, labels) = read_labels_png_checked(path, "instance masks", Some(&size))?;
    InstanceMasks::from_labels(w, h, labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_of_the_wrong_size_are_refused_from_the_header() {
        let dir = std::env::temp_dir().join(format!("fusebot-masks-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A label image of the wrong size names the file and both sizes.
        let small = dir.join("small.masks.png");
        crate::io::png_image::write_gray8(&small, 4, 3, &[0; 12]).unwrap();
        let err = read_external_masks(&small, 640, 480)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("small.masks.png") && err.contains("4×3") && err.contains("640×480"),
            "{err}"
        );
        // Checked from the header: this one declares 8000×6000 and holds no pixels.
        let bomb = dir.join("bomb.masks.png");
        std::fs::write(
            &bomb,
            crate::io::png_image::tests::header_only_png(
                8000,
                6000,
                png::BitDepth::Sixteen,
                png::ColorType::Grayscale,
            ),
        )
        .unwrap();
        let err = read_external_masks(&bomb, 640, 480)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("bomb.masks.png") && err.contains("8000×6000"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
