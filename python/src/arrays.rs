//! numpy arrays to the library's images, cameras and poses, and back. Inputs are read through
//! read-only views: a C-contiguous array is copied once, as one block, into the library's
//! image type (which owns its pixels); any other layout (Fortran order, strided slices) is
//! read element by element in logical order. Outputs hand the library's buffers to numpy
//! without a copy.

use crate::errors::{bad, fusebot_error};
use fusebot_core::io::fields::Doc;
use fusebot_core::io::pose::pose_from_doc;
use fusebot_core::{CameraPose, DepthImage, Intrinsics, Observation, RgbImage};
use numpy::ndarray::{Array, Dimension, IxDyn};
use numpy::{
    Element, IntoPyArray, PyArray, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use std::path::Path;

/// The elements of `a` in C (row-major) order: one copy of the block when `a` is
/// C-contiguous, else a walk in logical order.
pub fn c_order<T: Element + Copy, D: Dimension>(a: &numpy::PyReadonlyArray<'_, T, D>) -> Vec<T> {
    // `as_slice` also accepts Fortran-contiguous memory, which is not C order.
    match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => s.to_vec(),
        _ => a.as_array().iter().copied().collect(),
    }
}

/// A depth image from `depth` (float32, `(h, w)`, metres; 0 or NaN = no reading).
pub fn depth_image(depth: &PyReadonlyArray2<'_, f32>) -> PyResult<DepthImage> {
    let [h, w] = [depth.shape()[0], depth.shape()[1]];
    DepthImage::new(w, h, c_order(depth))
        .ok_or_else(|| bad(format!("depth: shape ({h}, {w}) is not an image")))
}

/// A colour image from `color` (uint8, `(h, w, 3)`, RGB).
pub fn rgb_image(color: &PyReadonlyArray3<'_, u8>) -> PyResult<RgbImage> {
    let s = color.shape();
    if s[2] != 3 {
        return Err(bad(format!(
            "color: shape ({}, {}, {}): expected (h, w, 3) RGB",
            s[0], s[1], s[2]
        )));
    }
    RgbImage::new(s[1], s[0], c_order(color)).ok_or_else(|| {
        bad(format!(
            "color: shape ({}, {}, 3) is not an image",
            s[0], s[1]
        ))
    })
}

/// Pinhole intrinsics from `k` (float64 `(3, 3)`, pixels) for a `width` × `height` image.
pub fn intrinsics(
    k: &PyReadonlyArray2<'_, f64>,
    width: usize,
    height: usize,
) -> PyResult<Intrinsics> {
    if k.shape() != [3, 3] {
        return Err(bad(format!("K: shape {:?}: expected (3, 3)", k.shape())));
    }
    let m = k.as_array();
    let (fx, fy, ppx, ppy) = (m[[0, 0]], m[[1, 1]], m[[0, 2]], m[[1, 2]]);
    let expected = [[fx, 0.0, ppx], [0.0, fy, ppy], [0.0, 0.0, 1.0]];
    for (i, row) in expected.iter().enumerate() {
        for (j, want) in row.iter().enumerate() {
            if m[[i, j]] != *want || !m[[i, j]].is_finite() {
                return Err(bad(format!(
                    "K: field `K[{i}][{j}]` = {}: expected a pinhole matrix \
                     [[fx, 0, ppx], [0, fy, ppy], [0, 0, 1]] with finite entries",
                    m[[i, j]]
                )));
            }
        }
    }
    if !(fx > 0.0 && fy > 0.0) {
        return Err(bad(format!(
            "K: fx = {fx}, fy = {fy}: focal lengths must be positive (pixels)"
        )));
    }
    Ok(Intrinsics::pinhole(width, height, fx, fy, ppx, ppy))
}

/// `K` of `intrinsics` (float64 `(3, 3)`, pixels).
pub fn k_matrix(k: &Intrinsics) -> [[f64; 3]; 3] {
    [[k.fx, 0.0, k.ppx], [0.0, k.fy, k.ppy], [0.0, 0.0, 1.0]]
}

/// `T_world_camera` from a float64 `(4, 4)` homogeneous matrix, checked as a pose file's
/// `matrix` is (finite entries, a rotation block, last row `[0, 0, 0, 1]`).
pub fn pose(t: &PyReadonlyArray2<'_, f64>) -> PyResult<CameraPose> {
    if t.shape() != [4, 4] {
        return Err(bad(format!(
            "T_world_camera: shape {:?}: expected (4, 4)",
            t.shape()
        )));
    }
    let flat: Vec<serde_json::Value> = t.as_array().iter().map(|&x| x.into()).collect();
    let doc = serde_json::json!({ "matrix": flat });
    pose_from_doc(Doc::new(Path::new("T_world_camera"), &doc)).map_err(fusebot_error)
}

/// `T_world_camera` of `pose` as a row-major 4 × 4 matrix.
pub fn pose_matrix(pose: &CameraPose) -> [[f64; 4]; 4] {
    let m = pose.isometry().to_homogeneous();
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// An observation from numpy arrays.
pub fn observation(
    depth: &PyReadonlyArray2<'_, f32>,
    k: &PyReadonlyArray2<'_, f64>,
    t_world_camera: &PyReadonlyArray2<'_, f64>,
    color: Option<&PyReadonlyArray3<'_, u8>>,
) -> PyResult<Observation> {
    let depth = depth_image(depth)?;
    let intrinsics = intrinsics(k, depth.width(), depth.height())?;
    let color = color.map(rgb_image).transpose()?;
    if let Some(c) = &color
        && (c.width(), c.height()) != (depth.width(), depth.height())
    {
        return Err(bad(format!(
            "color: {}×{} pixels, depth {}×{}: they must be the same size",
            c.width(),
            c.height(),
            depth.width(),
            depth.height()
        )));
    }
    Ok(Observation {
        depth,
        color,
        intrinsics,
        pose: pose(t_world_camera)?,
    })
}

/// `data` (C order) as a numpy array of `shape`, without a copy.
pub fn to_numpy<'py, T: Element>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<T>,
) -> Bound<'py, PyArray<T, IxDyn>> {
    Array::from_shape_vec(IxDyn(shape), data)
        .expect("the library's buffers match their shapes")
        .into_pyarray(py)
}
