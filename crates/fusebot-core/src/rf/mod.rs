//! RFID: raw reads, the reader's measurement model, localization of tags from reads, and the
//! localization accuracy protocol.

pub mod accuracy;
pub mod localize;
pub mod model;
pub mod reads;

pub use localize::{LocalizeError, LocalizeParams, Method, localize_all, localize_tag};
pub use reads::{Measurement, RfidRead};

use crate::catalog::Epc;
use crate::geometry::PointWorld;
use nalgebra::Matrix3;

/// A localized RFID tag: its world-frame position (metres) and, when the localizer gave one,
/// the 3×3 position covariance (m²).
#[derive(Debug, Clone, PartialEq)]
pub struct TagEstimate {
    /// The tag's EPC.
    pub epc: Epc,
    /// Position in the world frame, metres.
    pub position: PointWorld,
    /// Position covariance in the world frame, m².
    pub covariance: Option<Matrix3<f64>>,
}
