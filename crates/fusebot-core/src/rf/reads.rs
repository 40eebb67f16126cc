//! Raw RFID reads: what a wrist-antenna reader reports for one tag response.

use crate::catalog::Epc;
use crate::geometry::PointWorld;

/// What one read measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement {
    /// Antenna-to-tag distance from time-of-flight ranging, metres.
    Range {
        /// Distance in metres.
        range_m: f64,
    },
    /// Wrapped round-trip phase of a commercial UHF reader.
    Phase {
        /// Phase in radians, wrapped to `[0, 2π)` (any real is accepted on input).
        phase_rad: f64,
        /// Carrier frequency in hertz.
        frequency_hz: f64,
    },
}

/// One tag response heard by the wrist antenna.
#[derive(Debug, Clone, PartialEq)]
pub struct RfidRead {
    /// The responding tag.
    pub epc: Epc,
    /// The antenna's phase centre in the world frame at read time, metres.
    pub antenna_world: PointWorld,
    /// The measurement.
    pub measurement: Measurement,
    /// Received signal strength, dBm, when the reader reports it.
    pub rssi_dbm: Option<f64>,
    /// Read time, seconds, when the reader reports it.
    pub timestamp_s: Option<f64>,
}
