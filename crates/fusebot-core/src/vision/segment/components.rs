//! Steps 5 and 6 of the depth segmenter: the instances are the 4-connected components of the
//! upward-facing foreground over joined edges ([`seeds`], [`instances`]), components smaller
//! than `min_area_m2` merging into the neighbour they share the longest border with or dropped
//! ([`merge_small`]); the other foreground pixels (item sides, rims) then take the label of the
//! nearest instance they connect to ([`label_sides`]).

use super::edges::Edges;
use super::pixel_area_m2;
use crate::geometry::Intrinsics;
use std::collections::HashMap;

/// Step 5's seeds: the foreground pixels facing up, tilted less than the wall angle
/// (`cos_wall` its cosine) from horizontal. Steep surfaces (item sides) and pixels without a
/// reliable normal (within `normal_step_m` of an edge) neither seed nor join components: two
/// items whose sides are flush would otherwise merge through them. They join a component
/// afterwards ([`label_sides`]).
pub(super) fn seeds(fg: &[bool], normals: &[[f32; 3]], cos_wall: f32) -> Vec<bool> {
    (0..fg.len())
        .map(|i| fg[i] && normals[i][2] >= cos_wall)
        .collect()
}

/// Step 5: the label image of the instances (1..N in order of first appearance, row-major; 0
/// elsewhere) and N. The components of `seed` over `edges`' joined edges, each of area (m²,
/// pixel footprints at `depth`, metres, with intrinsics `k`) at least `min_area_m2` after
/// [`merge_small`].
pub(super) fn instances(
    seed: &[bool],
    edges: &Edges,
    depth: &[f32],
    k: &Intrinsics,
    min_area_m2: f64,
    (w, h): (usize, usize),
) -> (Vec<u16>, usize) {
    let seed_right: Vec<bool> = (0..w * h)
        .map(|i| edges.right[i] && seed[i] && seed[i + 1])
        .collect();
    let seed_down: Vec<bool> = (0..w * h)
        .map(|i| edges.down[i] && seed[i] && seed[i + w])
        .collect();
    let mut comp = vec![u32::MAX; w * h];
    let mut areas: Vec<f64> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !seed[start] || comp[start] != u32::MAX {
            continue;
        }
        let id = areas.len() as u32;
        comp[start] = id;
        stack.push(start);
        let mut area = 0.0;
        while let Some(i) = stack.pop() {
            area += pixel_area_m2(depth[i], k);
            for (j, joined) in neighbours(i, w, h, &seed_right, &seed_down) {
                if joined && comp[j] == u32::MAX {
                    comp[j] = id;
                    stack.push(j);
                }
            }
        }
        areas.push(area);
    }
    let owner = merge_small(&comp, seed, &areas, w, h, min_area_m2);
    // Labels 1..N in order of first appearance (row-major); 0 for dropped components.
    let mut label_of_root = vec![0u16; areas.len()];
    let mut count = 0usize;
    let mut labels = vec![0u16; w * h];
    for (i, &c) in comp.iter().enumerate() {
        if c == u32::MAX {
            continue;
        }
        let Some(root) = owner[c as usize] else {
            continue;
        };
        let l = &mut label_of_root[root as usize];
        if *l == 0 {
            let Ok(next) = u16::try_from(count + 1) else {
                continue;
            };
            count += 1;
            *l = next;
        }
        labels[i] = *l;
    }
    (labels, count)
}

/// Step 6: foreground pixels that are not seeds (item sides, rims) take the label of the
/// nearest labelled pixel, first across joined edges only, then across any foreground
/// neighbour (a side cut off by jumps on both edges).
pub(super) fn label_sides(
    labels: &mut [u16],
    fg: &[bool],
    seed: &[bool],
    edges: &Edges,
    (w, h): (usize, usize),
) {
    for respect_cuts in [true, false] {
        let mut queue: std::collections::VecDeque<usize> =
            (0..w * h).filter(|&i| labels[i] > 0).collect();
        while let Some(i) = queue.pop_front() {
            for (j, joined) in neighbours(i, w, h, &edges.right, &edges.down) {
                let open = if respect_cuts { joined } else { fg[j] };
                if open && labels[j] == 0 && fg[j] && !seed[j] {
                    labels[j] = labels[i];
                    queue.push_back(j);
                }
            }
        }
    }
}

/// The 4-neighbours of pixel `i` in a `w × h` image with whether the edge to each is joined
/// (`right[i]`: `i` and `i + 1`; `down[i]`: `i` and `i + w`).
fn neighbours(
    i: usize,
    w: usize,
    h: usize,
    right: &[bool],
    down: &[bool],
) -> impl Iterator<Item = (usize, bool)> {
    let (u, v) = (i % w, i / w);
    [
        (u + 1 < w).then(|| (i + 1, right[i])),
        (u > 0).then(|| (i - 1, right[i - 1])),
        (v + 1 < h).then(|| (i + w, down[i])),
        (v > 0).then(|| (i - w, down[i - w])),
    ]
    .into_iter()
    .flatten()
}

/// Merges components below `min_area` (m²) into the neighbouring component with which they
/// share the longest border (smallest first), or drops them when they touch none. Returns,
/// for each component, the component it ends up in, or `None` when dropped.
fn merge_small(
    comp: &[u32],
    fg: &[bool],
    areas: &[f64],
    w: usize,
    h: usize,
    min_area: f64,
) -> Vec<Option<u32>> {
    let n = areas.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut area = areas.to_vec();
    let mut border: Vec<HashMap<u32, usize>> = vec![HashMap::new(); n];
    let small = |c: u32| areas[c as usize] < min_area;
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if !fg[i] {
                continue;
            }
            for j in [(u + 1 < w).then(|| i + 1), (v + 1 < h).then(|| i + w)]
                .into_iter()
                .flatten()
            {
                let (a, b) = (comp[i], comp[j]);
                if fg[j] && a != b && (small(a) || small(b)) {
                    *border[a as usize].entry(b).or_default() += 1;
                    *border[b as usize].entry(a).or_default() += 1;
                }
            }
        }
    }
    fn find(parent: &mut [u32], mut c: u32) -> u32 {
        while parent[c as usize] != c {
            let g = parent[parent[c as usize] as usize];
            parent[c as usize] = g;
            c = g;
        }
        c
    }
    let mut dropped = vec![false; n];
    let mut order: Vec<u32> = (0..n as u32).filter(|&c| small(c)).collect();
    order.sort_by(|&a, &b| {
        areas[a as usize]
            .total_cmp(&areas[b as usize])
            .then(a.cmp(&b))
    });
    for c in order {
        let root = find(&mut parent, c);
        if area[root as usize] >= min_area {
            continue;
        }
        let mut totals: HashMap<u32, usize> = HashMap::new();
        for (&other, &len) in &border[c as usize] {
            let r = find(&mut parent, other);
            if r != root && !dropped[r as usize] {
                *totals.entry(r).or_default() += len;
            }
        }
        // Longest border wins; the lower id breaks ties, for determinism.
        match totals
            .into_iter()
            .max_by_key(|&(r, len)| (len, std::cmp::Reverse(r)))
        {
            Some((target, _)) => {
                parent[root as usize] = target;
                area[target as usize] += area[root as usize];
            }
            None => dropped[root as usize] = true,
        }
    }
    (0..n as u32)
        .map(|c| {
            let r = find(&mut parent, c);
            (!dropped[r as usize] && area[r as usize] >= min_area).then_some(r)
        })
        .collect()
}
