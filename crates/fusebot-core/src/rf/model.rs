//! A measurement model of the wrist-antenna RFID reader, for tests and the simulator.
//!
//! Ranges: true distance + Gaussian noise (σ = 1.5 cm by default), and with probability 7 % a
//! non-line-of-sight read with a positive bias uniform in 5–50 cm. Phases:
//! `(4π d / λ + θ_tag,channel + noise) mod 2π` with σ = 0.1 rad over the 50 FCC hopping
//! channels 902.75–927.25 MHz, where θ is an unknown offset per tag and channel. A read is
//! produced only when the tag is within the reader's range.

use super::reads::{Measurement, RfidRead};
use crate::catalog::Epc;
use crate::geometry::PointWorld;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Speed of light in vacuum, m/s.
pub const SPEED_OF_LIGHT: f64 = 299_792_458.0;

/// Noise of time-of-flight range reads.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeNoise {
    /// Standard deviation of line-of-sight reads, metres.
    pub sigma_m: f64,
    /// Fraction of reads that are non-line-of-sight outliers, in `[0, 1]`.
    pub nlos_fraction: f64,
    /// The outliers' positive bias is uniform in this interval, metres.
    pub nlos_bias_m: [f64; 2],
}

impl Default for RangeNoise {
    fn default() -> Self {
        Self {
            sigma_m: 0.015,
            nlos_fraction: 0.07,
            nlos_bias_m: [0.05, 0.50],
        }
    }
}

/// Noise and channels of phase reads.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseNoise {
    /// Standard deviation of the phase, radians.
    pub sigma_rad: f64,
    /// The hopping channels' carrier frequencies, hertz.
    pub channels_hz: Vec<f64>,
}

impl Default for PhaseNoise {
    fn default() -> Self {
        Self {
            sigma_rad: 0.1,
            channels_hz: (0..50).map(|i| 902.75e6 + 0.5e6 * i as f64).collect(),
        }
    }
}

/// The reader: its range and noise.
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderModel {
    /// Tags farther than this from the antenna are not read, metres.
    pub max_range_m: f64,
    /// Range-read noise.
    pub range: RangeNoise,
    /// Phase-read noise and channels.
    pub phase: PhaseNoise,
}

impl Default for ReaderModel {
    fn default() -> Self {
        Self {
            max_range_m: 2.0,
            range: RangeNoise::default(),
            phase: PhaseNoise::default(),
        }
    }
}

/// A nominal received power for a backscatter link at distance `d` metres (round-trip
/// free-space loss, 40 dB per decade, −30 dBm at 10 cm).
fn nominal_rssi_dbm(d: f64) -> f64 {
    -30.0 - 40.0 * (d.max(1e-3) / 0.1).log10()
}

impl ReaderModel {
    /// One range read per antenna stop within range, in stop order. `time_per_stop_s` sets the
    /// timestamps (stop `i` at `i · time_per_stop_s`).
    pub fn range_reads<R: Rng + ?Sized>(
        &self,
        epc: &Epc,
        tag_world: &PointWorld,
        antennas_world: &[PointWorld],
        time_per_stop_s: f64,
        rng: &mut R,
    ) -> Vec<RfidRead> {
        let normal = Normal::new(0.0, self.range.sigma_m.max(0.0)).expect("finite sigma");
        let mut out = Vec::new();
        for (i, a) in antennas_world.iter().enumerate() {
            let d = (a - tag_world).norm();
            if d > self.max_range_m {
                continue;
            }
            let mut r = d + normal.sample(rng);
            if rng.random::<f64>() < self.range.nlos_fraction {
                let [lo, hi] = self.range.nlos_bias_m;
                r += lo + (hi - lo) * rng.random::<f64>();
            }
            out.push(RfidRead {
                epc: epc.clone(),
                antenna_world: *a,
                measurement: Measurement::Range {
                    range_m: r.max(0.0),
                },
                rssi_dbm: Some(nominal_rssi_dbm(d)),
                timestamp_s: Some(i as f64 * time_per_stop_s),
            });
        }
        out
    }

    /// Draws a tag's unknown phase offset for every channel, radians in `[0, 2π)`.
    pub fn draw_phase_offsets<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        self.phase
            .channels_hz
            .iter()
            .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
            .collect()
    }

    /// Phase reads: at stop `i`, `channels_per_stop` consecutive channels of the hopping list
    /// starting at channel `(i · channels_per_stop) mod n`, each with the tag's offset from
    /// `offsets` (one per channel, see [`ReaderModel::draw_phase_offsets`]).
    ///
    /// # Panics
    /// If `offsets.len()` differs from the number of channels (a programming error: draw the
    /// offsets from the same model).
    #[allow(clippy::too_many_arguments)]
    pub fn phase_reads<R: Rng + ?Sized>(
        &self,
        epc: &Epc,
        tag_world: &PointWorld,
        antennas_world: &[PointWorld],
        channels_per_stop: usize,
        offsets: &[f64],
        time_per_stop_s: f64,
        rng: &mut R,
    ) -> Vec<RfidRead> {
        let n = self.phase.channels_hz.len();
        assert_eq!(offsets.len(), n, "one phase offset per channel");
        let normal = Normal::new(0.0, self.phase.sigma_rad.max(0.0)).expect("finite sigma");
        let mut out = Vec::new();
        for (i, a) in antennas_world.iter().enumerate() {
            let d = (a - tag_world).norm();
            if d > self.max_range_m || n == 0 {
                continue;
            }
            for j in 0..channels_per_stop {
                let ch = (i * channels_per_stop + j) % n;
                let f = self.phase.channels_hz[ch];
                let lambda = SPEED_OF_LIGHT / f;
                let phase =
                    (4.0 * std::f64::consts::PI * d / lambda + offsets[ch] + normal.sample(rng))
                        .rem_euclid(std::f64::consts::TAU);
                out.push(RfidRead {
                    epc: epc.clone(),
                    antenna_world: *a,
                    measurement: Measurement::Phase {
                        phase_rad: phase,
                        frequency_hz: f,
                    },
                    rssi_dbm: Some(nominal_rssi_dbm(d)),
                    timestamp_s: Some(i as f64 * time_per_stop_s + j as f64 * 1e-3),
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use rand::SeedableRng;

    #[test]
    fn noiseless_ranges_are_distances_and_range_limits_reads() {
        let model = ReaderModel {
            max_range_m: 0.5,
            range: RangeNoise {
                sigma_m: 0.0,
                nlos_fraction: 0.0,
                nlos_bias_m: [0.0, 0.0],
            },
            ..Default::default()
        };
        let tag = Point3::new(0.0, 0.0, 0.0);
        let antennas = [Point3::new(0.3, 0.0, 0.4), Point3::new(1.0, 0.0, 0.4)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let reads = model.range_reads(&Epc("A".into()), &tag, &antennas, 0.1, &mut rng);
        assert_eq!(reads.len(), 1);
        assert!(
            matches!(reads[0].measurement, Measurement::Range { range_m } if (range_m - 0.5).abs() < 1e-12)
        );
    }

    #[test]
    fn outlier_fraction_and_bias_follow_the_model() {
        let model = ReaderModel::default();
        let tag = Point3::new(0.0, 0.0, 0.0);
        let antennas: Vec<_> = (0..20000).map(|_| Point3::new(0.0, 0.0, 0.35)).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let reads = model.range_reads(&Epc("A".into()), &tag, &antennas, 0.0, &mut rng);
        let errs: Vec<f64> = reads
            .iter()
            .map(|r| match r.measurement {
                Measurement::Range { range_m } => range_m - 0.35,
                _ => unreachable!(),
            })
            .collect();
        let outliers = errs.iter().filter(|e| **e > 0.05).count() as f64 / errs.len() as f64;
        assert!((outliers - 0.07).abs() < 0.01, "{outliers}");
        assert!(errs.iter().all(|e| *e < 0.5 + 0.1));
    }
}
