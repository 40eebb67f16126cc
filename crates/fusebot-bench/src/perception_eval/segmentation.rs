//! Segmentation against ground truth: predicted masks and the simulator's instance image of
//! one frame, matched one-to-one by IoU, with a breakdown of what went wrong.

use super::{IOU_THRESHOLD, SUBSTANTIAL};
use fusebot_core::vision::InstanceMasks;
use std::collections::{BTreeMap, HashMap};

/// Segmentation counts of one frame, or pooled over frames ([`SegCounts::add`]).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct SegCounts {
    /// Ground-truth items with enough visible pixels to be evaluated.
    pub evaluated: usize,
    /// Visible ground-truth items with too few pixels (ignored).
    pub ignored_items: usize,
    /// Predicted masks.
    pub predicted: usize,
    /// Matches: true positives.
    pub tp: usize,
    /// Predicted masks left unmatched, except those on ignored items: false positives.
    pub fp: usize,
    /// Unmatched predicted masks with IoU ≥ [`IOU_THRESHOLD`] with an ignored item (not
    /// counted).
    pub ignored_predictions: usize,
    /// The sum of the matches' IoUs.
    pub iou_sum: f64,
    /// False positives by what they cover (items holding ≥ [`SUBSTANTIAL`] of the mask):
    /// [one item (a fragment of a split item, or too little of it), several items (a merge),
    /// no item (table or background)].
    pub fp_kind: [usize; 3],
    /// Per shape kind: [evaluated, matched, merged, split, missed, partial]. An unmatched item
    /// is *merged* when one mask holds ≥ half of it and that mask spans ≥ 2 items; else *split*
    /// when ≥ 2 masks each hold ≥ [`SUBSTANTIAL`] of it; else *missed* when masks cover less
    /// than half of it; else *partial* (one mask holds most of it, but with IoU < 0.5).
    /// Last: false-positive masks lying on a single item of that shape (fragments).
    pub by_shape: BTreeMap<&'static str, [usize; 7]>,
}

impl SegCounts {
    /// Adds `o`'s counts to these (pooling over scenes).
    pub fn add(&mut self, o: &SegCounts) {
        self.evaluated += o.evaluated;
        self.ignored_items += o.ignored_items;
        self.predicted += o.predicted;
        self.tp += o.tp;
        self.fp += o.fp;
        self.ignored_predictions += o.ignored_predictions;
        self.iou_sum += o.iou_sum;
        for (a, b) in self.fp_kind.iter_mut().zip(&o.fp_kind) {
            *a += b;
        }
        for (k, v) in &o.by_shape {
            let e = self.by_shape.entry(k).or_default();
            for (a, b) in e.iter_mut().zip(v) {
                *a += b;
            }
        }
    }
    /// TP / (TP + FP), 0 without predictions.
    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }
    /// TP / evaluated items, 0 without items.
    pub fn recall(&self) -> f64 {
        ratio(self.tp, self.evaluated)
    }
    /// The mean IoU of the matches, 0 without matches.
    pub fn mean_iou(&self) -> f64 {
        if self.tp == 0 {
            0.0
        } else {
            self.iou_sum / self.tp as f64
        }
    }
}

/// `a / b`, or 0 when `b` is 0.
pub fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Compares predicted masks with the ground-truth instance image of the same frame (row-major
/// `(v, u)`, 0 = table or background, else the item's truth id). Items with at least
/// `min_gt_pixels` visible pixels are evaluated, smaller ones ignored; masks and evaluated
/// items are matched one-to-one, greedily by decreasing IoU (ties: lower item id, then lower
/// label), among pairs with IoU ≥ [`IOU_THRESHOLD`]. `shape_of(id)` names an item's shape
/// kind, for the failure breakdown.
pub fn evaluate_segmentation(
    masks: &InstanceMasks,
    gt: &[u16],
    shape_of: &dyn Fn(u16) -> &'static str,
    min_gt_pixels: usize,
) -> SegCounts {
    let mut gt_area: BTreeMap<u16, usize> = BTreeMap::new();
    let mut pred_area: BTreeMap<u16, usize> = BTreeMap::new();
    let mut inter: HashMap<(u16, u16), usize> = HashMap::new();
    for (&p, &g) in masks.labels().iter().zip(gt) {
        if g != 0 {
            *gt_area.entry(g).or_default() += 1;
        }
        if p != 0 {
            *pred_area.entry(p).or_default() += 1;
            if g != 0 {
                *inter.entry((p, g)).or_default() += 1;
            }
        }
    }
    let iou = |p: u16, g: u16| -> f64 {
        let i = inter.get(&(p, g)).copied().unwrap_or(0);
        let u = pred_area[&p] + gt_area[&g] - i;
        ratio(i, u)
    };
    let evaluated: Vec<u16> = gt_area
        .iter()
        .filter(|(_, a)| **a >= min_gt_pixels)
        .map(|(g, _)| *g)
        .collect();
    // Candidate pairs with IoU ≥ threshold, best first (ties: lower item id, lower label).
    let mut pairs: Vec<(f64, u16, u16)> = inter
        .keys()
        .filter(|(_, g)| gt_area[g] >= min_gt_pixels)
        .map(|&(p, g)| (iou(p, g), g, p))
        .filter(|(x, _, _)| *x >= IOU_THRESHOLD)
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut gt_match: BTreeMap<u16, u16> = BTreeMap::new();
    let mut pred_matched: BTreeMap<u16, bool> = BTreeMap::new();
    let mut c = SegCounts {
        evaluated: evaluated.len(),
        ignored_items: gt_area.len() - evaluated.len(),
        predicted: pred_area.len(),
        ..SegCounts::default()
    };
    for (x, g, p) in pairs {
        if gt_match.contains_key(&g) || pred_matched.contains_key(&p) {
            continue;
        }
        gt_match.insert(g, p);
        pred_matched.insert(p, true);
        c.tp += 1;
        c.iou_sum += x;
    }
    // Which items make up a mask: those holding at least SUBSTANTIAL of its pixels.
    let items_in = |p: u16| -> usize {
        let area = pred_area[&p];
        inter
            .iter()
            .filter(|((pp, _), n)| *pp == p && **n as f64 >= SUBSTANTIAL * area as f64)
            .count()
    };
    for &p in pred_area.keys() {
        if pred_matched.contains_key(&p) {
            continue;
        }
        let covers_ignored = gt_area
            .iter()
            .any(|(&g, &a)| a < min_gt_pixels && iou(p, g) >= IOU_THRESHOLD);
        if covers_ignored {
            c.ignored_predictions += 1;
            continue;
        }
        c.fp += 1;
        let kind = match items_in(p) {
            0 => 2,
            1 => 0,
            _ => 1,
        };
        c.fp_kind[kind] += 1;
        if kind == 0 {
            // A fragment: charge it to the shape of the item it lies on.
            let on = inter
                .iter()
                .filter(|((pp, _), _)| *pp == p)
                .max_by_key(|(k, n)| (**n, std::cmp::Reverse(k.1)))
                .map(|(&(_, g), _)| g);
            if let Some(g) = on {
                c.by_shape.entry(shape_of(g)).or_default()[6] += 1;
            }
        }
    }
    // Why each unmatched item failed (see `SegCounts::by_shape`).
    for &g in &evaluated {
        let e = c.by_shape.entry(shape_of(g)).or_default();
        e[0] += 1;
        if gt_match.contains_key(&g) {
            e[1] += 1;
            continue;
        }
        let area = gt_area[&g] as f64;
        let mut overlaps: Vec<(usize, u16)> = inter
            .iter()
            .filter(|((_, gg), _)| *gg == g)
            .map(|(&(p, _), &n)| (n, p))
            .collect();
        overlaps.sort_unstable_by(|a, b| b.cmp(a));
        let covered: usize = overlaps.iter().map(|o| o.0).sum();
        let holders = overlaps
            .iter()
            .filter(|o| o.0 as f64 >= SUBSTANTIAL * area)
            .count();
        let kind = match overlaps.first() {
            Some(&(n, p)) if n as f64 >= 0.5 * area && items_in(p) >= 2 => 2,
            _ if holders >= 2 => 3,
            _ if (covered as f64) < 0.5 * area => 4,
            _ => 5,
        };
        e[kind] += 1;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 × 10 frame, one label per row span: `rows` of `(first row, last row, label)`.
    fn image(rows: &[(usize, usize, u16)]) -> Vec<u16> {
        let mut px = vec![0u16; 100];
        for &(a, b, l) in rows {
            px[a * 10..(b + 1) * 10].fill(l);
        }
        px
    }

    #[test]
    fn matches_merges_ignored_items_and_background_masks_are_told_apart() {
        // Items: 1 rows 0–1, 2 rows 3–4, 3 rows 5–6 (20 px each), 4 the first 4 px of row 9
        // (under the 5 px minimum: ignored).
        let mut gt = image(&[(0, 1, 1), (3, 4, 2), (5, 6, 3)]);
        gt[90..94].fill(4);
        // Masks: 1 exactly item 1; 2 items 2 and 3 and row 7 (IoU 0.4 with each: a merge that
        // matches nothing); 3 exactly item 4; 4 row 8, on no item.
        let mut labels = image(&[(0, 1, 1), (3, 7, 2), (8, 8, 4)]);
        labels[90..94].fill(3);
        let masks = InstanceMasks::from_labels(10, 10, labels).unwrap();
        let c = evaluate_segmentation(&masks, &gt, &|_| "box", 5);
        assert_eq!(
            (c.evaluated, c.ignored_items, c.predicted),
            (3, 1, 4),
            "{c:?}"
        );
        assert_eq!((c.tp, c.fp, c.ignored_predictions), (1, 2, 1), "{c:?}");
        assert_eq!(c.iou_sum, 1.0);
        // The false positives: none a fragment of one item, one spanning two, one on no item.
        assert_eq!(c.fp_kind, [0, 1, 1]);
        // Of the three boxes one matched and two were merged.
        assert_eq!(c.by_shape["box"], [3, 1, 2, 0, 0, 0, 0]);
        assert_eq!(c.precision(), 1.0 / 3.0);
        assert_eq!(c.recall(), 1.0 / 3.0);
        assert_eq!(c.mean_iou(), 1.0);
        let mut pooled = SegCounts::default();
        pooled.add(&c);
        pooled.add(&c);
        assert_eq!((pooled.tp, pooled.by_shape["box"][2]), (2, 4));
    }

    #[test]
    fn a_mask_on_the_rest_of_a_matched_item_is_a_fragment_of_it() {
        // Item 1 rows 0–3 (40 px); mask 1 rows 0–2 (IoU 0.75), mask 2 row 3 (IoU 0.25).
        let gt = image(&[(0, 3, 1)]);
        let mut labels = vec![0u16; 100];
        labels[0..30].fill(1);
        labels[30..40].fill(2);
        let split = InstanceMasks::from_labels(10, 10, labels).unwrap();
        let c = evaluate_segmentation(&split, &gt, &|_| "ball", 5);
        // Mask 1 (IoU 0.75) matches; mask 2 (one row, IoU 0.25) is a fragment on the item.
        assert_eq!((c.tp, c.fp), (1, 1), "{c:?}");
        assert_eq!(c.iou_sum, 0.75);
        assert_eq!(c.fp_kind, [1, 0, 0]);
        assert_eq!(c.by_shape["ball"], [1, 1, 0, 0, 0, 0, 1]);
    }
}
