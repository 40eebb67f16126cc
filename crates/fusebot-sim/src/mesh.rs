//! The user's own meshes (binary or ASCII STL, OBJ), used as convex hulls.
//!
//! Files may be in metres or millimetres (a mesh longer than 1 unit is read as millimetres);
//! each is centred on its bounding box and scaled, if needed, so its longest side lies in
//! 3–20 cm. Only the hull's vertices are kept: dynamic trimesh colliders never fall asleep in
//! rapier (DESIGN.md §8).

use crate::error::SimError;
use crate::scenario::{MAX_ITEM_SIDE_M, MIN_ITEM_SIDE_M};
use crate::shapes::ItemShape;
use rand::Rng;
use rapier3d::prelude::Vector;
use std::path::Path;

/// Convex hulls loaded from a folder, in file-name order.
#[derive(Debug, Clone, Default)]
pub struct MeshLibrary {
    items: Vec<(String, Vec<[f64; 3]>)>,
}

impl MeshLibrary {
    /// Loads every `.stl` and `.obj` file of `dir` (not recursive), sorted by name.
    pub fn load_dir(dir: &Path) -> Result<Self, SimError> {
        let io = |e: std::io::Error| SimError::Mesh {
            path: dir.to_owned(),
            reason: e.to_string(),
        };
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                matches!(
                    p.extension()
                        .and_then(|e| e.to_str())
                        .map(str::to_ascii_lowercase)
                        .as_deref(),
                    Some("stl" | "obj")
                )
            })
            .collect();
        paths.sort();
        let mut items = Vec::new();
        for p in paths {
            let pts = load_points(&p)?;
            let name = p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("mesh")
                .to_owned();
            items.push((name, normalise(&p, pts)?));
        }
        if items.is_empty() {
            return Err(SimError::Mesh {
                path: dir.to_owned(),
                reason: "no .stl or .obj file in the folder".into(),
            });
        }
        Ok(Self { items })
    }

    /// How many meshes.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// A uniformly drawn mesh as a convex item.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> ItemShape {
        let (name, pts) = &self.items[rng.random_range(0..self.items.len())];
        ItemShape::Convex {
            points_m: pts.clone(),
            source: Some(name.clone()),
        }
    }
}

fn bad(path: &Path, reason: impl Into<String>) -> SimError {
    SimError::Mesh {
        path: path.to_owned(),
        reason: reason.into(),
    }
}

/// The vertices of a mesh file, in file units.
pub fn load_points(path: &Path) -> Result<Vec<[f64; 3]>, SimError> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, e.to_string()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let pts = if ext.as_deref() == Some("obj") {
        parse_obj(path, &String::from_utf8_lossy(&bytes))?
    } else if bytes.len() >= 84
        && 84 + 50 * u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize
            == bytes.len()
    {
        parse_binary_stl(&bytes)
    } else {
        parse_ascii_stl(path, &String::from_utf8_lossy(&bytes))?
    };
    if pts.len() < 4 {
        return Err(bad(path, format!("only {} vertices", pts.len())));
    }
    Ok(pts)
}

fn parse_binary_stl(bytes: &[u8]) -> Vec<[f64; 3]> {
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let mut pts = Vec::with_capacity(3 * n);
    for t in 0..n {
        let base = 84 + 50 * t + 12;
        for k in 0..3 {
            let o = base + 12 * k;
            pts.push([f(o) as f64, f(o + 4) as f64, f(o + 8) as f64]);
        }
    }
    pts
}

fn parse_triple(path: &Path, words: &[&str], line: usize) -> Result<[f64; 3], SimError> {
    let mut p = [0.0; 3];
    for (k, x) in p.iter_mut().enumerate() {
        *x = words
            .get(k)
            .and_then(|w| w.parse::<f64>().ok())
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(path, format!("line {line}: expected three numbers")))?;
    }
    Ok(p)
}

fn parse_ascii_stl(path: &Path, text: &str) -> Result<Vec<[f64; 3]>, SimError> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"vertex") {
            pts.push(parse_triple(path, &words[1..], i + 1)?);
        }
    }
    Ok(pts)
}

fn parse_obj(path: &Path, text: &str) -> Result<Vec<[f64; 3]>, SimError> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"v") {
            pts.push(parse_triple(path, &words[1..], i + 1)?);
        }
    }
    Ok(pts)
}

/// Centres, scales into 3–20 cm and reduces to hull vertices.
fn normalise(path: &Path, pts: Vec<[f64; 3]>) -> Result<Vec<[f64; 3]>, SimError> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &pts {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    if !(longest > 0.0) {
        return Err(bad(path, "the mesh has no extent"));
    }
    let mut scale = if longest > 1.0 { 0.001 } else { 1.0 };
    let l = longest * scale;
    if l > MAX_ITEM_SIDE_M {
        scale *= MAX_ITEM_SIDE_M / l;
    } else if l < MIN_ITEM_SIDE_M {
        scale *= MIN_ITEM_SIDE_M / l;
    }
    let scaled: Vec<Vector> = pts
        .iter()
        .map(|p| {
            Vector::new(
                ((p[0] - centre[0]) * scale) as f32,
                ((p[1] - centre[1]) * scale) as f32,
                ((p[2] - centre[2]) * scale) as f32,
            )
        })
        .collect();
    let (hull, tris) = rapier3d::parry::transformation::convex_hull(&scaled);
    if tris.len() < 4 {
        return Err(bad(
            path,
            "the mesh is flat (its convex hull has no volume)",
        ));
    }
    Ok(hull.iter().map(|v| crate::convert::to_array(*v)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_stl_and_obj_in_millimetres_are_scaled() {
        let dir = std::env::temp_dir().join(format!("fusebot-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut obj = String::new();
        for x in [0.0, 100.0] {
            for y in [0.0, 50.0] {
                for z in [0.0, 30.0] {
                    obj.push_str(&format!("v {x} {y} {z}\n"));
                }
            }
        }
        std::fs::write(dir.join("b.obj"), obj).unwrap();
        std::fs::write(
            dir.join("a.stl"),
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.05 0 0\nvertex 0 0.05 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0.05\nvertex 0.05 0 0\nvertex 0 0.05 0\nendloop\nendfacet\nendsolid t\n",
        )
        .unwrap();
        let lib = MeshLibrary::load_dir(&dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(lib.len(), 2);
        let sides = ItemShape::Convex {
            points_m: lib.items[1].1.clone(),
            source: None,
        }
        .bbox_sides_m();
        assert!(
            (sides[0] - 0.1).abs() < 1e-6 && (sides[2] - 0.03).abs() < 1e-6,
            "{sides:?}"
        );
    }
}
