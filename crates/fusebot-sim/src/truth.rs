//! Ground truth of a simulated scene (`truth.json`): for evaluation and oracle code only.
//!
//! Poses are `T_world_body` (body → world), metres; the body frame is the shape's local frame
//! of [`ItemShape`].

use crate::shapes::ItemShape;
use fusebot_core::Epc;
use rapier3d::glamx::Pose3;
use serde::Serialize;

/// A body pose `T_world_body`: translation in metres, rotation as a unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseTruth {
    /// Body origin in the world frame, metres.
    pub translation: [f64; 3],
    /// Rotation body → world as `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl PoseTruth {
    /// Converts rapier's single-precision pose.
    pub fn from_glam(p: &Pose3) -> Self {
        Self {
            translation: crate::convert::to_array(p.translation),
            rotation_xyzw: crate::convert::quat_to_array(p.rotation),
        }
    }
}

/// One item of the scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectTruth {
    /// Object id, 1-based; the value of `frames/NNN.instances.png`.
    pub id: u16,
    /// The shape in the body frame.
    pub shape: ItemShape,
    /// `T_world_body`.
    pub pose: PoseTruth,
    /// Sides of the body-frame bounding box, metres.
    pub bbox_sides_m: [f64; 3],
    /// Base colour, 8-bit RGB.
    pub color_rgb: [u8; 3],
    /// The pile it was dropped into (0-based; the target's pile is 0).
    pub pile: usize,
    /// Its tag's EPC, when tagged.
    pub epc: Option<Epc>,
    /// False once lifted out or fallen off the table.
    pub present: bool,
}

/// A tag's true position.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TagTruth {
    /// The tag's EPC.
    pub epc: Epc,
    /// The tagged object's id.
    pub object_id: u16,
    /// World-frame position, metres.
    pub position: [f64; 3],
}

/// The ground truth of a scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Truth {
    /// The scenario's seed.
    pub seed: u64,
    /// How many scenes were drawn to find this one.
    pub draws: usize,
    /// How many items the `paper` burial laid over the target (`None` for other burials).
    pub covers_laid: Option<usize>,
    /// All items, by id.
    pub objects: Vec<ObjectTruth>,
    /// The target's id.
    pub target_id: u16,
    /// Tags of the items still in the scene.
    pub tags: Vec<TagTruth>,
}

impl Truth {
    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("truth always serializes")
    }
}
