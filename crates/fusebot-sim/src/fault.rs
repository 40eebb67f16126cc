//! Faults injected into a search beyond the sensors' and the gripper's own noise: tags that are
//! never read, extra range outliers, holes in the depth frames, frames that never arrive,
//! grasps that slip beyond the physics, and tagged items disturbed between the scan and the
//! first grasp.
//!
//! A [`FaultSpec`] is the scenario's `[faults]` table, or `fusebot bench --faults SPEC` as
//! `name=value` pairs separated by commas:
//!
//! ```toml
//! [faults]
//! tag_dropout = 0.3      # fraction of tags never read (in the scan nor from a lifted item)
//! range_outliers = 0.2   # fraction of range reads given an extra non-line-of-sight bias
//! depth_holes = 0.1      # fraction of every depth frame's pixels lost, in round holes
//! dropped_frames = 0.1   # fraction of frames that never arrive
//! extra_slip = 0.1       # probability that a grasp which would lift slips anyway
//! moved_tags = 0.3       # fraction of tagged items disturbed right after the scan
//! ```
//!
//! ```
//! use fusebot_sim::FaultSpec;
//! let f = FaultSpec::parse("tag_dropout=0.3, depth_holes=0.1").unwrap();
//! assert_eq!((f.tag_dropout, f.depth_holes, f.extra_slip), (0.3, 0.1, 0.0));
//! assert_eq!(f.name(), "tag_dropout=0.3,depth_holes=0.1");
//! assert_eq!(FaultSpec::parse("none").unwrap(), FaultSpec::default());
//! assert!(FaultSpec::parse("tag_dropout=1.5").is_err());
//! ```
//!
//! Every fault draws from its own random stream of the scene's seed, so a fault changes
//! nothing when it is 0 and the others' draws do not depend on it; with no faults the episode
//! is the clean one, bit for bit.

use fusebot_core::DepthImage;
use fusebot_core::catalog::Epc;
use fusebot_core::rf::{Measurement, RfidRead};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// How often each fault strikes; every field is a fraction or probability, 0 (the default)
/// for none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultSpec {
    /// Fraction of tags that are never read: each tag, independently, with this probability
    /// gives no read in the scan nor when its item is lifted. `[0, 1]`.
    pub tag_dropout: f64,
    /// Fraction of range reads that get an extra non-line-of-sight bias, uniform in the reader
    /// model's outlier interval (5–50 cm by default), on top of the reader's own outliers.
    /// `[0, 1]`.
    pub range_outliers: f64,
    /// Fraction of every depth frame's pixels lost (depth 0), in round holes of 4–16 px radius
    /// at uniform centres. `[0, 0.9]`.
    pub depth_holes: f64,
    /// Fraction of frames that never arrive: a lost scan frame is missing from the scan; a
    /// lost frame of a step is taken again from the same pose (one more stop's wait), at most
    /// [`MAX_FRAME_RETRIES`] times, after which the step gets a frame with no readings.
    /// `[0, 0.9]`.
    pub dropped_frames: f64,
    /// Probability that a grasp which the physics would let lift slips anyway. `[0, 1]`.
    pub extra_slip: f64,
    /// Fraction of tagged items disturbed right after the scan (before the first look): each,
    /// independently with this probability, is moved 5–15 cm in a random direction, turned by
    /// up to 90°, dropped from 2 cm above the pile there, and the pile re-settles. Their tag
    /// estimates from the scan are then stale. `[0, 1]`.
    pub moved_tags: f64,
}

/// How many times a step's lost frame is taken again before the step goes on without one.
pub const MAX_FRAME_RETRIES: u32 = 5;

/// A fault specification that cannot be used, with the field and value at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("faults: `{field}` = {value}: {reason}")]
pub struct FaultSpecError {
    /// The field (or the text that is not a field).
    pub field: String,
    /// The value as given.
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

impl FaultSpec {
    /// The fields in their canonical order, with their upper bounds.
    const FIELDS: [(&'static str, f64); 6] = [
        ("tag_dropout", 1.0),
        ("range_outliers", 1.0),
        ("depth_holes", 0.9),
        ("dropped_frames", 0.9),
        ("extra_slip", 1.0),
        ("moved_tags", 1.0),
    ];

    fn values(&self) -> [f64; 6] {
        [
            self.tag_dropout,
            self.range_outliers,
            self.depth_holes,
            self.dropped_frames,
            self.extra_slip,
            self.moved_tags,
        ]
    }

    fn field_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "tag_dropout" => &mut self.tag_dropout,
            "range_outliers" => &mut self.range_outliers,
            "depth_holes" => &mut self.depth_holes,
            "dropped_frames" => &mut self.dropped_frames,
            "extra_slip" => &mut self.extra_slip,
            "moved_tags" => &mut self.moved_tags,
            _ => return None,
        })
    }

    /// Parses `name=value` pairs separated by commas (spaces allowed), or `none` (or nothing)
    /// for no faults; fields not named are 0. Unknown names, repeated names and values out of
    /// range are errors.
    pub fn parse(text: &str) -> Result<Self, FaultSpecError> {
        let mut spec = Self::default();
        let text = text.trim();
        if text.is_empty() || text == "none" {
            return Ok(spec);
        }
        let mut seen = BTreeSet::new();
        for pair in text.split(',') {
            let pair = pair.trim();
            let err = |field: &str, value: &str, reason: &str| FaultSpecError {
                field: field.to_owned(),
                value: value.to_owned(),
                reason: reason.to_owned(),
            };
            let Some((name, value)) = pair.split_once('=') else {
                return Err(err(pair, "", "expected name=value"));
            };
            let (name, value) = (name.trim(), value.trim());
            let names = Self::FIELDS.map(|(n, _)| n).join(", ");
            let Some(slot) = spec.field_mut(name) else {
                return Err(err(name, value, &format!("unknown fault (known: {names})")));
            };
            *slot = value
                .parse::<f64>()
                .map_err(|_| err(name, value, "not a number"))?;
            if !seen.insert(name.to_owned()) {
                return Err(err(name, value, "given twice"));
            }
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Checks every field against its range.
    pub fn validate(&self) -> Result<(), FaultSpecError> {
        for ((name, hi), v) in Self::FIELDS.iter().zip(self.values()) {
            if !(0.0..=*hi).contains(&v) {
                return Err(FaultSpecError {
                    field: (*name).to_owned(),
                    value: v.to_string(),
                    reason: format!("must be in [0, {hi}]"),
                });
            }
        }
        Ok(())
    }

    /// Whether no fault is injected.
    pub fn is_none(&self) -> bool {
        self.values().iter().all(|v| *v == 0.0)
    }

    /// The canonical text: the non-zero fields in the order of [`FaultSpec`], `name=value`
    /// joined by commas, or `"none"`. [`FaultSpec::parse`] reads it back.
    pub fn name(&self) -> String {
        let parts: Vec<String> = Self::FIELDS
            .iter()
            .zip(self.values())
            .filter(|(_, v)| *v != 0.0)
            .map(|((n, _), v)| format!("{n}={v}"))
            .collect();
        if parts.is_empty() {
            "none".to_owned()
        } else {
            parts.join(",")
        }
    }
}

/// The random streams of the faults of one scene, and what they decided once.
#[derive(Debug, Clone)]
pub(crate) struct FaultInjector {
    spec: FaultSpec,
    outliers: ChaCha8Rng,
    holes: ChaCha8Rng,
    frames: ChaCha8Rng,
    slip: ChaCha8Rng,
    moves: ChaCha8Rng,
    /// The tags that are never read.
    unread: BTreeSet<Epc>,
    /// Frames lost so far (scan and steps).
    frames_dropped: u64,
}

impl FaultInjector {
    /// The faults of `spec` for a scene whose tags are `tags` (in object order); `seeds` gives
    /// independent sub-seeds by stream number.
    pub(crate) fn new(spec: FaultSpec, tags: &[Epc], seeds: impl Fn(u64) -> u64) -> Self {
        let stream = |k| ChaCha8Rng::seed_from_u64(seeds(k));
        let mut dropout = stream(0);
        let unread = if spec.tag_dropout > 0.0 {
            tags.iter()
                .filter(|_| dropout.random::<f64>() < spec.tag_dropout)
                .cloned()
                .collect()
        } else {
            BTreeSet::new()
        };
        Self {
            spec,
            outliers: stream(1),
            holes: stream(2),
            frames: stream(3),
            slip: stream(4),
            moves: stream(5),
            unread,
            frames_dropped: 0,
        }
    }

    /// The specification.
    pub(crate) fn spec(&self) -> &FaultSpec {
        &self.spec
    }

    /// Whether the tag `epc` is ever read.
    pub(crate) fn reads_tag(&self, epc: &Epc) -> bool {
        !self.unread.contains(epc)
    }

    /// Adds the extra outliers to range reads; `bias_m` is the reader's outlier interval.
    pub(crate) fn corrupt_ranges(&mut self, reads: &mut [RfidRead], bias_m: [f64; 2]) {
        let p = self.spec.range_outliers;
        if p <= 0.0 {
            return;
        }
        let [lo, hi] = bias_m;
        for r in reads {
            if let Measurement::Range { range_m } = &mut r.measurement
                && self.outliers.random::<f64>() < p
            {
                *range_m += lo + (hi - lo) * self.outliers.random::<f64>();
            }
        }
    }

    /// Punches round holes (depth 0) into `depth` until [`FaultSpec::depth_holes`] of its
    /// pixels are lost.
    pub(crate) fn punch_holes(&mut self, depth: &mut DepthImage) {
        let f = self.spec.depth_holes;
        if f <= 0.0 {
            return;
        }
        let (w, h) = (depth.width(), depth.height());
        if w == 0 || h == 0 {
            return;
        }
        let want = (f * (w * h) as f64).ceil() as usize;
        let mut lost = vec![false; w * h];
        let mut count = 0usize;
        let data = depth.as_mut_slice();
        while count < want {
            let cu = self.holes.random_range(0..w) as i64;
            let cv = self.holes.random_range(0..h) as i64;
            let r = self.holes.random_range(4.0..=16.0f64);
            let ri = r.ceil() as i64;
            for v in (cv - ri).max(0)..=(cv + ri).min(h as i64 - 1) {
                for u in (cu - ri).max(0)..=(cu + ri).min(w as i64 - 1) {
                    let (du, dv) = ((u - cu) as f64, (v - cv) as f64);
                    let i = v as usize * w + u as usize;
                    if du * du + dv * dv <= r * r && !lost[i] {
                        lost[i] = true;
                        data[i] = 0.0;
                        count += 1;
                    }
                }
            }
        }
    }

    /// Whether the next frame is lost (and counts it).
    pub(crate) fn drops_frame(&mut self) -> bool {
        let p = self.spec.dropped_frames;
        let dropped = p > 0.0 && self.frames.random::<f64>() < p;
        self.frames_dropped += u64::from(dropped);
        dropped
    }

    /// Frames lost so far.
    pub(crate) fn frames_dropped(&self) -> u64 {
        self.frames_dropped
    }

    /// Whether a grasp that would lift slips anyway.
    pub(crate) fn slips(&mut self) -> bool {
        let p = self.spec.extra_slip;
        p > 0.0 && self.slip.random::<f64>() < p
    }

    /// For each tagged item in turn: whether it is disturbed after the scan, and if so the
    /// horizontal shift (metres, world frame) and the turn about z (radians).
    pub(crate) fn disturbance(&mut self) -> Option<([f64; 2], f64)> {
        let p = self.spec.moved_tags;
        if !(p > 0.0 && self.moves.random::<f64>() < p) {
            return None;
        }
        let r = self.moves.random_range(0.05..=0.15f64);
        let a = std::f64::consts::TAU * self.moves.random::<f64>();
        let yaw = std::f64::consts::FRAC_PI_2 * (2.0 * self.moves.random::<f64>() - 1.0);
        Some(([r * a.cos(), r * a.sin()], yaw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn injector(spec: FaultSpec, tags: usize) -> FaultInjector {
        let epcs: Vec<Epc> = (0..tags).map(|i| Epc(format!("E{i:03}"))).collect();
        FaultInjector::new(spec, &epcs, |k| 77 + k)
    }

    #[test]
    fn parse_reads_back_the_canonical_name_and_refuses_bad_text() {
        let f = FaultSpec::parse("moved_tags=1,extra_slip = 0.1").unwrap();
        assert_eq!(f.name(), "extra_slip=0.1,moved_tags=1");
        assert_eq!(FaultSpec::parse(&f.name()).unwrap(), f);
        assert_eq!(FaultSpec::default().name(), "none");
        assert!(FaultSpec::default().is_none() && !f.is_none());
        for (bad, field) in [
            ("tag_dropout=-0.1", "tag_dropout"),
            ("depth_holes=0.95", "depth_holes"),
            ("dropped_frames=NaN", "dropped_frames"),
            ("tag_dropout=x", "tag_dropout"),
            ("tag_dropuot=0.1", "tag_dropuot"),
            ("tag_dropout=0.1,tag_dropout=0.2", "tag_dropout"),
            ("tag_dropout", "tag_dropout"),
        ] {
            let e = FaultSpec::parse(bad).unwrap_err();
            assert_eq!(e.field, field, "{bad}: {e}");
            assert!(e.to_string().contains(field), "{e}");
        }
    }

    #[test]
    fn the_toml_table_refuses_unknown_fields() {
        let f: FaultSpec = toml::from_str("tag_dropout = 0.3\n").unwrap();
        assert_eq!(f.tag_dropout, 0.3);
        assert!(toml::from_str::<FaultSpec>("tag_drop = 0.3\n").is_err());
    }

    #[test]
    fn no_faults_draw_nothing_and_change_nothing() {
        let mut f = injector(FaultSpec::default(), 10);
        let mut depth = DepthImage::new(8, 8, vec![0.5; 64]).unwrap();
        f.punch_holes(&mut depth);
        assert!(depth.as_slice().iter().all(|d| *d == 0.5));
        assert!((0..100).all(|_| !f.drops_frame() && !f.slips()));
        assert!((0..100).all(|_| f.disturbance().is_none()));
        assert!((0..10).all(|i| f.reads_tag(&Epc(format!("E{i:03}")))));
    }

    #[test]
    fn holes_take_the_asked_fraction_of_the_frame() {
        let spec = FaultSpec {
            depth_holes: 0.1,
            ..FaultSpec::default()
        };
        let mut f = injector(spec, 0);
        let (w, h) = (640, 480);
        let mut depth = DepthImage::new(w, h, vec![0.5; w * h]).unwrap();
        f.punch_holes(&mut depth);
        let lost = depth.as_slice().iter().filter(|d| **d == 0.0).count() as f64;
        let frac = lost / (w * h) as f64;
        // At least the fraction, and at most one hole more.
        assert!(
            (0.1..0.1 + 900.0 / (w * h) as f64).contains(&frac),
            "{frac}"
        );
    }

    #[test]
    fn dropout_frames_and_slips_strike_at_their_rates() {
        let spec = FaultSpec {
            tag_dropout: 0.3,
            dropped_frames: 0.1,
            extra_slip: 0.2,
            ..FaultSpec::default()
        };
        let n = 4000;
        let mut f = injector(spec, n);
        let unread = (0..n)
            .filter(|i| !f.reads_tag(&Epc(format!("E{i:03}"))))
            .count() as f64
            / n as f64;
        assert!((unread - 0.3).abs() < 0.03, "{unread}");
        let dropped = (0..n).filter(|_| f.drops_frame()).count() as f64 / n as f64;
        assert!((dropped - 0.1).abs() < 0.02, "{dropped}");
        assert_eq!(f.frames_dropped(), (dropped * n as f64) as u64);
        let slipped = (0..n).filter(|_| f.slips()).count() as f64 / n as f64;
        assert!((slipped - 0.2).abs() < 0.03, "{slipped}");
    }

    #[test]
    fn outliers_only_lengthen_ranges_by_the_reader_bias() {
        let spec = FaultSpec {
            range_outliers: 0.2,
            ..FaultSpec::default()
        };
        let mut f = injector(spec, 0);
        let read = RfidRead {
            epc: Epc("E".into()),
            antenna_world: nalgebra::Point3::origin(),
            measurement: Measurement::Range { range_m: 1.0 },
            rssi_dbm: None,
            timestamp_s: None,
        };
        let mut reads = vec![read; 5000];
        f.corrupt_ranges(&mut reads, [0.05, 0.5]);
        let ranges: Vec<f64> = reads
            .iter()
            .map(|r| match r.measurement {
                Measurement::Range { range_m } => range_m,
                _ => unreachable!(),
            })
            .collect();
        let hit = ranges.iter().filter(|r| **r > 1.0).count() as f64 / 5000.0;
        assert!((hit - 0.2).abs() < 0.02, "{hit}");
        assert!(ranges.iter().all(|r| *r == 1.0 || (1.05..=1.5).contains(r)));
    }
}
