//! Step 7 of the depth segmenter: instances that meet across joined edges along at least
//! `fragment_border_m` and whose upward-facing pixels lie on one plane are fragments of one
//! surface and merge ([`merge_fragments`]). Such fragments come from what cuts a top apart
//! without ending it: an item lying across it (the two parts meet only along the item's own
//! side below), a sensor hole and the band around it where normals cannot be measured. A
//! touching neighbour meets a mask along a joined border too, but its top lies on another plane.

use super::SegmentParams;
use crate::geometry::Intrinsics;
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;

/// The plane fitted to one mask's upward-facing points (world frame, metres).
#[derive(Debug, Clone, Copy)]
struct TopPlane {
    /// Centroid of the points.
    centroid: Vector3<f64>,
    /// Unit normal (the direction of least spread; its sign is arbitrary).
    normal: Vector3<f64>,
    /// RMS distance of the points from the plane, metres.
    rms: f64,
}

impl TopPlane {
    /// The least-squares plane of points whose count, sum and sum of outer products are given
    /// (at least three points), or `None` with fewer.
    fn fit(n: usize, sum: &Vector3<f64>, outer: &Matrix3<f64>) -> Option<Self> {
        if n < 3 {
            return None;
        }
        let nf = n as f64;
        let centroid = sum / nf;
        let cov = outer / nf - centroid * centroid.transpose();
        let eig = cov.symmetric_eigen();
        let (k, least) = eig
            .eigenvalues
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        Some(Self {
            centroid,
            normal: eig.eigenvectors.column(k).normalize(),
            rms: least.max(0.0).sqrt(),
        })
    }

    /// Distance of `p` from this plane, metres.
    fn distance(&self, p: &Vector3<f64>) -> f64 {
        (p - self.centroid).dot(&self.normal).abs()
    }

    /// Whether `self` and `other` are one surface: both flat within `flatness` (RMS, metres),
    /// their normals within `cos_angle` (cosine) of each other, each centroid within `offset`
    /// metres of the other's plane.
    fn same_surface(&self, other: &Self, cos_angle: f64, offset: f64, flatness: f64) -> bool {
        self.rms <= flatness
            && other.rms <= flatness
            && self.normal.dot(&other.normal).abs() >= cos_angle
            && self.distance(&other.centroid) <= offset
            && other.distance(&self.centroid) <= offset
    }
}

/// The planes of labels `1..=count` (index 0 unused), each fitted to the label's pixels with
/// `upward[i]` and a world point (`points`, metres, NaN without a reading).
fn top_planes(
    labels: &[u16],
    count: usize,
    upward: &[bool],
    points: &[[f32; 3]],
) -> Vec<Option<TopPlane>> {
    let mut sums = vec![(0usize, Vector3::zeros(), Matrix3::zeros()); count + 1];
    for (i, &l) in labels.iter().enumerate() {
        if l == 0 || !upward[i] || points[i][0].is_nan() {
            continue;
        }
        let p = Vector3::from(points[i].map(f64::from));
        let s = &mut sums[l as usize];
        s.0 += 1;
        s.1 += p;
        s.2 += p * p.transpose();
    }
    sums.iter()
        .map(|(n, sum, outer)| TopPlane::fit(*n, sum, outer))
        .collect()
}

/// Step 7 of the segmenter (see the module docs): merges labels that meet across joined edges
/// (`right`, `down`: no depth jump, no crease) along at least `p.fragment_border_m` metres of
/// border (each such edge counts `depth / f` metres, `depth` the image in metres) and whose
/// upward-facing pixels (`upward`) fit one plane (`p.fragment_angle`, `p.fragment_offset_m`,
/// `p.fragment_flatness_m`; `points` the world points, metres). Labels are renumbered 1..N in
/// order of first appearance; returns N.
#[allow(clippy::too_many_arguments)]
pub(super) fn merge_fragments(
    labels: &mut [u16],
    count: usize,
    (w, h): (usize, usize),
    (right, down): (&[bool], &[bool]),
    upward: &[bool],
    points: &[[f32; 3]],
    depth: &[f32],
    k: &Intrinsics,
    p: &SegmentParams,
) -> usize {
    let min_border_m = p.fragment_border_m;
    if min_border_m.is_nan() || min_border_m <= 0.0 || count < 2 {
        return count;
    }
    let f = 0.5 * (k.fx + k.fy);
    let mut border: BTreeMap<(u16, u16), f64> = BTreeMap::new();
    for i in 0..w * h {
        let a = labels[i];
        if a == 0 {
            continue;
        }
        let across = [
            (right[i] && i % w + 1 < w).then_some(i + 1),
            (down[i] && i + w < w * h).then_some(i + w),
        ];
        for j in across.into_iter().flatten() {
            let b = labels[j];
            if b == 0 || b == a {
                continue;
            }
            *border.entry((a.min(b), a.max(b))).or_default() += depth[i] as f64 / f;
        }
    }
    let planes = top_planes(labels, count, upward, points);
    let cos_angle = p.fragment_angle.cos();
    let mut parent: Vec<u16> = (0..=count as u16).collect();
    fn root(parent: &mut [u16], mut x: u16) -> u16 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut merged = false;
    for (&(a, b), &len) in &border {
        if len < min_border_m {
            continue;
        }
        let (Some(pa), Some(pb)) = (&planes[a as usize], &planes[b as usize]) else {
            continue;
        };
        if !pa.same_surface(pb, cos_angle, p.fragment_offset_m, p.fragment_flatness_m) {
            continue;
        }
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb) as usize] = ra.min(rb);
            merged = true;
        }
    }
    if !merged {
        return count;
    }
    let mut new_of_root = vec![0u16; count + 1];
    let mut n = 0u16;
    for l in labels.iter_mut().filter(|l| **l > 0) {
        let r = root(&mut parent, *l) as usize;
        if new_of_root[r] == 0 {
            n += 1;
            new_of_root[r] = n;
        }
        *l = new_of_root[r];
    }
    n as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Labels 1 | 2 | 3 side by side, 10 columns each, in a 30 × 20 px image at 0.6 m
    /// (≈ 1 mm per pixel), every edge joined and every pixel facing up; `z(u, v)` gives each
    /// pixel's height (x = u mm, y = v mm). Returns the number of masks after step 7 and the
    /// labels, with `border_m` the border requirement and `right` the joined edges to the right.
    fn run(z: &dyn Fn(usize, usize) -> f32, right: &[bool], border_m: f64) -> (usize, Vec<u16>) {
        let (w, h) = (30, 20);
        let k = Intrinsics {
            width: w,
            height: h,
            ..Intrinsics::d415_default()
        };
        let mut labels: Vec<u16> = (0..w * h).map(|i| 1 + (i % w / 10) as u16).collect();
        let points: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let (u, v) = (i % w, i / w);
                [u as f32 * 1e-3, v as f32 * 1e-3, z(u, v)]
            })
            .collect();
        let depth = vec![0.6f32; w * h];
        let joined = vec![true; w * h];
        let up = vec![true; w * h];
        let p = SegmentParams {
            fragment_border_m: border_m,
            ..SegmentParams::default()
        };
        let n = merge_fragments(
            &mut labels,
            3,
            (w, h),
            (right, &joined),
            &up,
            &points,
            &depth,
            &k,
            &p,
        );
        (n, labels)
    }

    #[test]
    fn fragments_merge_when_they_meet_long_enough_on_one_plane() {
        let joined = vec![true; 30 * 20];
        let flat = |_: usize, _: usize| 0.05f32;
        // One plane, 19.5 mm of border between neighbours: one surface.
        let (n, l) = run(&flat, &joined, 0.0066);
        assert_eq!(n, 1);
        assert!(l.iter().all(|&x| x == 1));
        // Off, or a border requirement longer than the one they share: nothing merges.
        assert_eq!(run(&flat, &joined, 0.0).0, 3);
        assert_eq!(run(&flat, &joined, 0.03).0, 3);
        // A tilted plane is one surface too (2 cm rise over the 3 cm).
        let tilted = |u: usize, _: usize| 0.05 + 0.02 * u as f32 / 30.0;
        assert_eq!(run(&tilted, &joined, 0.0066).0, 1);
        // The edges between columns 19 and 20 cut (a jump or a crease): 3 stays apart.
        let mut cut = joined.clone();
        for v in 0..20 {
            cut[v * 30 + 19] = false;
        }
        let (n, l) = run(&flat, &cut, 0.0066);
        assert_eq!(n, 2);
        assert_eq!((l[0], l[10], l[20]), (1, 1, 2));
    }

    #[test]
    fn a_neighbour_on_another_plane_stays_apart() {
        let joined = vec![true; 30 * 20];
        let mask_3 = |u: usize| u >= 20;
        // Label 3's top 1 cm higher than 1 and 2 (parallel: a stacked item, a thicker one).
        let higher = |u: usize, _: usize| if mask_3(u) { 0.06 } else { 0.05 };
        let (n, l) = run(&higher, &joined, 0.0066);
        assert_eq!(n, 2);
        assert_eq!((l[0], l[10], l[20]), (1, 1, 2));
        // Label 3 tilted 30° about the shared border: another item leaning against it.
        let leaning = |u: usize, _: usize| {
            if mask_3(u) {
                0.05 + (u as f32 - 19.5) * 1e-3 * 30f32.to_radians().tan()
            } else {
                0.05
            }
        };
        assert_eq!(run(&leaning, &joined, 0.0066).0, 2);
        // Label 3 curved (a 1 cm bump across it): not flat, never merged.
        let curved = |u: usize, v: usize| {
            if mask_3(u) {
                0.05 + 0.01 * (v as f32 * std::f32::consts::PI / 19.0).sin()
            } else {
                0.05
            }
        };
        assert_eq!(run(&curved, &joined, 0.0066).0, 2);
    }
}
