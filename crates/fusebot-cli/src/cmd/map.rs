//! `fusebot map SCAN --out vis.npy` and `fusebot render-map GRID.npy --out picture.png`.

use super::scan_map::map_scan;
use crate::exit::BadInput;
use fusebot_core::io::Outputs;
use fusebot_core::io::grid_file::{read_sidecar, sidecar_path, stage_grid};
use fusebot_core::io::npy::{self, NpyData};
use fusebot_core::io::png_image::stage_rgb_png;
use fusebot_core::map::VisibilityMap;
use fusebot_core::viz::{class_picture, value_picture};
use fusebot_core::{Grid, GridSpec};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `fusebot map`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory.
    pub scan: PathBuf,
    /// Output `.npy` (uint8, shape (nx, ny, nz)); a JSON sidecar with the same stem is written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a PNG picture of the map here.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// Runs `fusebot map`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let m = map_scan(&a.scan, VisibilityMap::BYTES_PER_VOXEL)?;
    let classes = m.map.classes();
    let [unobserved, free, surface] = m.map.class_counts();
    // Nothing is in place until every output is written; none overwrites a file of the scan.
    let mut out = Outputs::protecting(m.scan.files());
    let side = stage_grid(
        &mut out,
        &a.out,
        "the map (--out)",
        &classes,
        json!({"kind": "visibility", "classes": {"0": "unobserved", "1": "free", "2": "surface"}, "frames": m.scan.frames.len()}),
    )?;
    if let Some(p) = &a.png {
        let picture = class_picture(&classes, "VISIBILITY MAP", None);
        stage_rgb_png(&mut out, p, "the picture (--png)", &picture)?;
    }
    out.commit()?;
    let s = classes.spec().shape();
    println!(
        "map: {} frames, {} rays, grid {}x{}x{} at {} m: {unobserved} unobserved, {free} free, {surface} surface voxels; integration {:.1} ms",
        m.scan.frames.len(),
        m.rays,
        s[0],
        s[1],
        s[2],
        classes.spec().resolution(),
        m.integrate_s * 1e3
    );
    println!("wrote {} and {}", a.out.display(), side.display());
    Ok(())
}

/// Arguments of `fusebot render-map`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// A grid written by `fusebot map` (uint8) or `fusebot distribution` (float32), with its JSON
    /// sidecar; or a scan directory, whose map and distribution are computed and both drawn.
    pub grid: PathBuf,
    /// Output PNG; for a scan directory, an output directory receiving `vis.png` and `p.png`.
    #[arg(long)]
    pub out: PathBuf,
    /// World y (metres) of the vertical slice; default: through the maximum (distributions) or the middle (maps).
    #[arg(long)]
    pub slice_y: Option<f64>,
}

/// Runs `fusebot render-map`.
pub fn render(a: RenderArgs) -> anyhow::Result<()> {
    if a.grid.is_dir() {
        return render_scan(&a);
    }
    let spec: GridSpec = read_sidecar(&sidecar_path(&a.grid))?;
    let arr = npy::read(&a.grid)?;
    if arr.shape != spec.shape() {
        return Err(BadInput(format!(
            "{}: shape {:?} disagrees with its sidecar's {:?}",
            a.grid.display(),
            arr.shape,
            spec.shape()
        ))
        .into());
    }
    let slice = match a.slice_y {
        Some(y) => {
            let iy = ((y - spec.min()[1]) / spec.resolution()).floor();
            if !(iy >= 0.0 && iy < spec.shape()[1] as f64) {
                return Err(BadInput(format!(
                    "--slice-y {y} is outside the grid's y range {:.3}..{:.3}",
                    spec.min()[1],
                    spec.max()[1]
                ))
                .into());
            }
            Some(iy as usize)
        }
        None => None,
    };
    let title = a
        .grid
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("grid")
        .to_uppercase();
    let picture = match arr.data {
        NpyData::U8(v) => class_picture(
            &Grid::from_vec(spec, v).expect("shape checked"),
            &title,
            slice,
        ),
        NpyData::F32(v) => value_picture(
            &Grid::from_vec(spec, v).expect("shape checked"),
            &title,
            slice,
        ),
        NpyData::F64(v) => value_picture(
            &Grid::from_vec(spec, v.into_iter().map(|x| x as f32).collect())
                .expect("shape checked"),
            &title,
            slice,
        ),
        _ => {
            return Err(BadInput(format!(
                "{}: expected a uint8 map or a float distribution",
                a.grid.display()
            ))
            .into());
        }
    };
    let mut out = Outputs::protecting([&a.grid, &sidecar_path(&a.grid)]);
    stage_rgb_png(&mut out, &a.out, "the picture (--out)", &picture)?;
    out.commit()?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// `render-map SCAN --out DIR`: the scan's map and distribution, drawn into `DIR`.
fn render_scan(a: &RenderArgs) -> anyhow::Result<()> {
    let m = map_scan(&a.grid, fusebot_core::occupancy::BYTES_PER_VOXEL)?;
    let mut out = Outputs::protecting(m.scan.files());
    let vis = a.out.join("vis.png");
    let picture = class_picture(&m.map.classes(), "VISIBILITY MAP", None);
    stage_rgb_png(&mut out, &vis, "the map's picture", &picture)?;
    if let Some(target) = &m.scan.config.target {
        let (tags, _) = super::scan_map::scan_tags(&m.scan, false, &Default::default())?;
        let (d, _) = fusebot_core::occupancy::compute_distribution(
            &m.map.uncertainty(),
            &tags,
            &m.scan.read_catalog()?,
            target,
        )
        .map_err(|e| BadInput(format!("{}: {e}", a.grid.display())))?;
        let p = a.out.join("p.png");
        let picture = value_picture(d.grid(), "OCCUPANCY DISTRIBUTION", None);
        stage_rgb_png(&mut out, &p, "the distribution's picture", &picture)?;
    }
    for p in out.commit()? {
        println!("wrote {}", p.display());
    }
    Ok(())
}
