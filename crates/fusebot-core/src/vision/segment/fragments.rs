//! Step 7 of the depth segmenter (off by default): instances whose non-side pixels meet across
//! joined edges along at least `fragment_border_m` are fragments of one surface, cut apart by a
//! hole and the band around it where normals cannot be measured, and merge
//! ([`merge_fragments`]).

use crate::geometry::Intrinsics;

/// The pixels that are not item sides: facing up (tilted less than the wall angle, `cos_wall`
/// its cosine) or without a measurable normal (`normals` NaN).
pub(super) fn not_side(normals: &[[f32; 3]], cos_wall: f32) -> Vec<bool> {
    normals
        .iter()
        .map(|n| n[0].is_nan() || n[2] >= cos_wall)
        .collect()
}

/// Step 7 of the segmenter: labels whose pixels meet across joined edges (no depth jump, no
/// crease) between pixels that are not item sides (facing up, or without a measurable normal)
/// along at least `min_border_m` metres of border (each such edge counts `depth / f` metres)
/// are one surface cut apart (by a sensor hole and the band around it where normals cannot be
/// measured) and merge. Labels are renumbered 1..N in order of first appearance; returns N.
#[allow(clippy::too_many_arguments)]
pub(super) fn merge_fragments(
    labels: &mut [u16],
    count: usize,
    (w, h): (usize, usize),
    (right, down): (&[bool], &[bool]),
    not_side: &[bool],
    depth: &[f32],
    k: &Intrinsics,
    min_border_m: f64,
) -> usize {
    if min_border_m.is_nan() || min_border_m <= 0.0 || count < 2 {
        return count;
    }
    let f = 0.5 * (k.fx + k.fy);
    let mut border: std::collections::BTreeMap<(u16, u16), f64> = Default::default();
    for i in 0..w * h {
        let a = labels[i];
        if a == 0 || !not_side[i] {
            continue;
        }
        let across = [
            (right[i] && i % w + 1 < w).then_some(i + 1),
            (down[i] && i + w < w * h).then_some(i + w),
        ];
        for j in across.into_iter().flatten() {
            let b = labels[j];
            if b == 0 || b == a || !not_side[j] {
                continue;
            }
            *border.entry((a.min(b), a.max(b))).or_default() += depth[i] as f64 / f;
        }
    }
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
        if len >= min_border_m {
            let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
                merged = true;
            }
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

    #[test]
    fn merge_fragments_needs_a_joined_border_of_upward_pixels_long_enough() {
        // Labels 1 | 2 | 3 side by side in 30 × 20 px at 0.6 m (≈ 1 mm per pixel): 1 and 2
        // meet along 20 px ≈ 19.5 mm; 2 and 3 meet only where `not_side` allows.
        let (w, h) = (30, 20);
        let k = Intrinsics {
            width: w,
            height: h,
            ..Intrinsics::d415_default()
        };
        let labels: Vec<u16> = (0..w * h).map(|i| 1 + (i % w / 10) as u16).collect();
        let depth = vec![0.6f32; w * h];
        let joined = vec![true; w * h];
        let run = |not_side: &[bool], right: &[bool], border_m: f64| {
            let mut l = labels.clone();
            let n = merge_fragments(
                &mut l,
                3,
                (w, h),
                (right, &joined),
                not_side,
                &depth,
                &k,
                border_m,
            );
            (n, l)
        };
        let up = vec![true; w * h];
        // Everything joined and facing up: one surface.
        let (n, l) = run(&up, &joined, 0.0066);
        assert_eq!(n, 1);
        assert!(l.iter().all(|&x| x == 1));
        // Off, or a border requirement longer than the 19.5 mm they share: nothing merges.
        assert_eq!(run(&up, &joined, 0.0).0, 3);
        assert_eq!(run(&up, &joined, 0.03).0, 3);
        // Column 20 (label 3's first) an item side in all but 3 rows: 2 and 3 share ~3 mm.
        let mut side = up.clone();
        for v in 3..h {
            side[v * w + 20] = false;
        }
        let (n, l) = run(&side, &joined, 0.0066);
        assert_eq!(n, 2);
        assert_eq!((l[0], l[10], l[20]), (1, 1, 2));
        // The edges between columns 19 and 20 cut (a jump or a crease): 2 and 3 stay apart.
        let mut right = joined.clone();
        for v in 0..h {
            right[v * w + 19] = false;
        }
        assert_eq!(run(&up, &right, 0.0066).0, 2);
    }
}
