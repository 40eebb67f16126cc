//! The transform buffer: the tf tree of a bag (`/tf` and `/tf_static`), looked up at any time
//! within its history, as `tf2`'s `lookupTransform` does.
//!
//! Each transform is an edge `T_parent_child` of a tree (every frame has at most one parent).
//! A static edge (from `/tf_static`) holds at every time. A dynamic edge (from `/tf`) is known
//! from its first sample's stamp to its last one's; between two samples its translation is
//! interpolated linearly and its rotation by slerp, and at a sample's stamp it is that sample.
//! A lookup outside an edge's history is an error naming the stamp and the history's range
//! ([`TfError::OutsideHistory`]); frames that no chain of edges joins are an error naming both
//! frames and the roots of their trees ([`TfError::BrokenChain`]).
//!
//! Frame names lose a leading `/`, as in `tf2` (`/world` is `world`). Stamps are ROS times
//! ([`Stamp`]), translations metres.

use super::messages::{Stamp, TransformStamped};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

/// How far a quaternion's norm may be from 1 before a transform is refused instead of
/// renormalized (`tf2`'s own tolerance).
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// Why a transform could not be added or looked up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TfError {
    /// A frame that no transform names.
    #[error("frame `{frame}` appears in no transform on /tf or /tf_static (frames there: {known})")]
    UnknownFrame {
        /// The frame asked for.
        frame: String,
        /// The frames the buffer knows, comma-separated (the first 20).
        known: String,
    },
    /// No chain of transforms joins the two frames.
    #[error(
        "no chain of transforms joins `{target_frame}` and `{source_frame}`: the tree of `{target_frame}` has root `{target_root}`, the tree of `{source_frame}` has root `{source_root}` (a transform between the two trees is missing from /tf and /tf_static)"
    )]
    BrokenChain {
        /// The frame the pose is expressed in (the world frame).
        target_frame: String,
        /// The frame whose pose is asked (the camera frame).
        source_frame: String,
        /// The root of `target`'s tree.
        target_root: String,
        /// The root of `source`'s tree.
        source_root: String,
    },
    /// A dynamic transform of the chain is not known at the stamp.
    #[error(
        "transform `{parent}` -> `{child}` is not known at {stamp}: its history on /tf runs from {first} to {last}"
    )]
    OutsideHistory {
        /// The edge's parent frame.
        parent: String,
        /// The edge's child frame.
        child: String,
        /// The stamp asked for.
        stamp: Stamp,
        /// The edge's first sample.
        first: Stamp,
        /// The edge's last sample.
        last: Stamp,
    },
    /// The transforms form a loop.
    #[error("the transforms form a loop: {frames}")]
    Loop {
        /// The frames of the loop, `a -> b -> a`.
        frames: String,
    },
    /// A frame given two different parents.
    #[error(
        "frame `{child}` has two parents, `{first}` and `{second}`: a tf tree gives each frame one"
    )]
    TwoParents {
        /// The child frame.
        child: String,
        /// The parent it had.
        first: String,
        /// The other parent.
        second: String,
    },
    /// A frame published both as static and dynamic.
    #[error("transform `{parent}` -> `{child}` is on both /tf_static and /tf")]
    StaticAndDynamic {
        /// The edge's parent frame.
        parent: String,
        /// The edge's child frame.
        child: String,
    },
    /// A transform field holds a value no transform may hold.
    #[error("field `{field}` = {value}: {reason}")]
    Invalid {
        /// The field of the `TransformStamped` (`transform.rotation`, `child_frame_id`, …).
        field: String,
        /// The value found.
        value: String,
        /// Why it is wrong.
        reason: String,
    },
}

/// One edge of the tree: `T_parent_child`.
#[derive(Debug, Clone)]
struct Edge {
    parent: String,
    history: History,
}

#[derive(Debug, Clone)]
enum History {
    /// Holds at every time.
    Static(Isometry3<f64>),
    /// Samples sorted by stamp, one per stamp.
    Dynamic(Vec<(Stamp, Isometry3<f64>)>),
}

/// The tf tree of a recording: add every transform with [`TransformBuffer::insert`], then
/// [`TransformBuffer::lookup`] `T_target_source` at any stamp.
///
/// ```
/// use fusebot_core::io::bag::messages::{Header, Stamp, TransformStamped};
/// use fusebot_core::io::bag::tf::TransformBuffer;
/// let edge = |parent: &str, child: &str, t: i64, x: f64| TransformStamped {
///     header: Header { stamp: Stamp(t), frame_id: parent.into() },
///     child_frame_id: child.into(),
///     translation: [x, 0.0, 0.0],
///     rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
/// };
/// let mut tf = TransformBuffer::new();
/// tf.insert(&edge("world", "tool", 0, 0.0), false).unwrap();
/// tf.insert(&edge("world", "tool", 10, 1.0), false).unwrap();
/// tf.insert(&edge("tool", "camera", 0, 0.5), true).unwrap();
/// let t = tf.lookup("world", "camera", Stamp(5)).unwrap();
/// assert!((t.translation.vector.x - 1.0).abs() < 1e-12); // 0.5 of the tool + 0.5 of the way
/// assert!(tf.lookup("world", "camera", Stamp(11)).is_err());
/// ```
#[derive(Debug, Clone, Default)]
pub struct TransformBuffer {
    /// Edges by child frame.
    edges: BTreeMap<String, Edge>,
}

/// A frame name as `tf2` keeps it: without a leading `/`.
fn frame_name(name: &str) -> &str {
    name.strip_prefix('/').unwrap_or(name)
}

impl TransformBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether no transform was added.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Adds `T_parent_child` (`is_static`: from `/tf_static`). A second sample of a dynamic edge
    /// at a stamp it already has replaces the first. Refused: an empty or self-referencing frame,
    /// a non-finite number, a quaternion whose norm is more than
    /// [`QUATERNION_NORM_TOLERANCE`] from 1 (closer ones are renormalized), a second parent
    /// for a frame, an edge both static and dynamic.
    pub fn insert(&mut self, t: &TransformStamped, is_static: bool) -> Result<(), TfError> {
        let parent = frame_name(&t.header.frame_id);
        let child = frame_name(&t.child_frame_id);
        for (field, name) in [("header.frame_id", parent), ("child_frame_id", child)] {
            if name.is_empty() {
                return Err(invalid(field, "\"\"", "a frame name may not be empty"));
            }
        }
        if parent == child {
            return Err(invalid(
                "child_frame_id",
                format!("{child:?}"),
                "a frame cannot be its own parent",
            ));
        }
        let iso = isometry(t)?;
        let edge = self.edges.entry(child.to_owned()).or_insert_with(|| Edge {
            parent: parent.to_owned(),
            history: if is_static {
                History::Static(iso)
            } else {
                History::Dynamic(Vec::new())
            },
        });
        if edge.parent != parent {
            return Err(TfError::TwoParents {
                child: child.to_owned(),
                first: edge.parent.clone(),
                second: parent.to_owned(),
            });
        }
        match (&mut edge.history, is_static) {
            (History::Static(old), true) => *old = iso,
            (History::Dynamic(samples), false) => {
                let stamp = t.header.stamp;
                let i = samples.partition_point(|(s, _)| *s < stamp);
                match samples.get_mut(i) {
                    Some((s, old)) if *s == stamp => *old = iso,
                    _ => samples.insert(i, (stamp, iso)),
                }
            }
            _ => {
                return Err(TfError::StaticAndDynamic {
                    parent: parent.to_owned(),
                    child: child.to_owned(),
                });
            }
        }
        Ok(())
    }

    /// Whether `frame` is named by some transform (as a parent or a child).
    pub fn knows(&self, frame: &str) -> bool {
        let frame = frame_name(frame);
        self.edges.contains_key(frame) || self.edges.values().any(|e| e.parent == frame)
    }

    /// The frames from `frame` up to the root of its tree, both included.
    fn chain_up<'s>(&'s self, frame: &'s str) -> Result<Vec<&'s str>, TfError> {
        let mut chain = vec![frame];
        let mut at = frame;
        while let Some(edge) = self.edges.get(at) {
            at = edge.parent.as_str();
            if let Some(i) = chain.iter().position(|f| *f == at) {
                let mut frames: Vec<&str> = chain[i..].to_vec();
                frames.push(at);
                return Err(TfError::Loop {
                    frames: frames.join(" -> "),
                });
            }
            chain.push(at);
        }
        Ok(chain)
    }

    fn unknown(&self, frame: &str) -> TfError {
        let mut names: Vec<&str> = self
            .edges
            .iter()
            .flat_map(|(c, e)| [c.as_str(), e.parent.as_str()])
            .collect();
        names.sort_unstable();
        names.dedup();
        let mut known = names
            .iter()
            .take(20)
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ");
        if names.is_empty() {
            known = "none".into();
        } else if names.len() > 20 {
            known.push_str(&format!(", … ({} in all)", names.len()));
        }
        TfError::UnknownFrame {
            frame: frame.to_owned(),
            known,
        }
    }

    /// The root of `frame`'s tree: the frame reached by following parents from it.
    pub fn root_of(&self, frame: &str) -> Result<String, TfError> {
        let frame = frame_name(frame);
        if !self.knows(frame) {
            return Err(self.unknown(frame));
        }
        let chain = self.chain_up(frame)?;
        Ok(chain.last().expect("a chain holds its frame").to_string())
    }

    /// `T_target_source` at `stamp`: maps `source`-frame coordinates to `target`-frame ones
    /// (for `target` the world frame and `source` a camera's optical frame, the camera pose
    /// `T_world_camera`). Found through the two frames' lowest common ancestor, each edge
    /// taken at `stamp`.
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        stamp: Stamp,
    ) -> Result<Isometry3<f64>, TfError> {
        let (target, source) = (frame_name(target), frame_name(source));
        for f in [target, source] {
            if !self.knows(f) {
                return Err(self.unknown(f));
            }
        }
        let up_target = self.chain_up(target)?;
        let up_source = self.chain_up(source)?;
        let Some(ancestor) = up_source.iter().find(|f| up_target.contains(f)) else {
            return Err(TfError::BrokenChain {
                target_frame: target.to_owned(),
                source_frame: source.to_owned(),
                target_root: up_target.last().expect("non-empty").to_string(),
                source_root: up_source.last().expect("non-empty").to_string(),
            });
        };
        let ancestor_from = |chain: &[&str]| -> Result<Isometry3<f64>, TfError> {
            // T_ancestor_frame = T_ancestor_… · … · T_parent_frame.
            let mut t = Isometry3::identity();
            for f in chain.iter().take_while(|f| *f != ancestor) {
                t = self.edge_at(f, stamp)? * t;
            }
            Ok(t)
        };
        let t_ancestor_source = ancestor_from(&up_source)?;
        let t_ancestor_target = ancestor_from(&up_target)?;
        Ok(t_ancestor_target.inverse() * t_ancestor_source)
    }

    /// `T_parent_child` of the edge of `child` at `stamp`.
    fn edge_at(&self, child: &str, stamp: Stamp) -> Result<Isometry3<f64>, TfError> {
        let edge = &self.edges[child];
        let samples = match &edge.history {
            History::Static(t) => return Ok(*t),
            History::Dynamic(samples) => samples,
        };
        let outside = || TfError::OutsideHistory {
            parent: edge.parent.clone(),
            child: child.to_owned(),
            stamp,
            first: samples.first().map_or(stamp, |s| s.0),
            last: samples.last().map_or(stamp, |s| s.0),
        };
        let i = samples.partition_point(|(s, _)| *s < stamp);
        let (s1, t1) = samples.get(i).ok_or_else(outside)?;
        if *s1 == stamp {
            return Ok(*t1);
        }
        let (s0, t0) = i
            .checked_sub(1)
            .and_then(|j| samples.get(j))
            .ok_or_else(outside)?;
        let f = (stamp.0 - s0.0) as f64 / (s1.0 - s0.0) as f64;
        Ok(interpolate(t0, t1, f))
    }
}

/// The transform a fraction `f` of the way from `a` to `b`: translation linear, rotation by
/// slerp along the shorter arc.
pub fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, f: f64) -> Isometry3<f64> {
    let translation = a.translation.vector.lerp(&b.translation.vector, f);
    let rotation = a
        .rotation
        .try_slerp(&b.rotation, f, 1e-12)
        .unwrap_or(if f < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

fn invalid(field: &str, value: impl ToString, reason: &str) -> TfError {
    TfError::Invalid {
        field: field.to_owned(),
        value: value.to_string(),
        reason: reason.to_owned(),
    }
}

/// The transform of a message, its numbers checked.
fn isometry(t: &TransformStamped) -> Result<Isometry3<f64>, TfError> {
    let [x, y, z] = t.translation;
    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
        return Err(invalid(
            "transform.translation",
            format!("{:?}", t.translation),
            "expected finite metres",
        ));
    }
    let [qx, qy, qz, qw] = t.rotation_xyzw;
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if !norm.is_finite() || (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(invalid(
            "transform.rotation",
            format!("{:?}", t.rotation_xyzw),
            &format!("not a unit quaternion [x, y, z, w] (norm {norm})"),
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::new(x, y, z)),
        UnitQuaternion::from_quaternion(q),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::bag::messages::Header;
    use std::f64::consts::FRAC_PI_2;

    fn edge(
        parent: &str,
        child: &str,
        t: i64,
        xyz: [f64; 3],
        q: UnitQuaternion<f64>,
    ) -> TransformStamped {
        let q = q.into_inner();
        TransformStamped {
            header: Header {
                stamp: Stamp(t),
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            translation: xyz,
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    fn id() -> UnitQuaternion<f64> {
        UnitQuaternion::identity()
    }

    #[test]
    fn dynamic_edges_interpolate_translation_and_slerp_rotation() {
        let mut tf = TransformBuffer::new();
        let yaw = |a: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        tf.insert(&edge("world", "arm", 100, [0.0, 0.0, 1.0], yaw(0.0)), false)
            .unwrap();
        tf.insert(
            &edge("world", "arm", 200, [1.0, 0.0, 1.0], yaw(FRAC_PI_2)),
            false,
        )
        .unwrap();
        let t = tf.lookup("world", "arm", Stamp(125)).unwrap();
        assert!((t.translation.vector - Vector3::new(0.25, 0.0, 1.0)).norm() < 1e-12);
        assert!((t.rotation.angle() - FRAC_PI_2 / 4.0).abs() < 1e-12);
        // At a sample's stamp, that sample; the ends of the history are inside it.
        let t = tf.lookup("world", "arm", Stamp(200)).unwrap();
        assert!((t.translation.vector.x - 1.0).abs() < 1e-15);
        assert!(tf.lookup("world", "arm", Stamp(100)).is_ok());
    }

    #[test]
    fn a_stamp_outside_the_history_names_it_and_the_range() {
        let mut tf = TransformBuffer::new();
        tf.insert(&edge("world", "arm", 1_000_000_000, [0.0; 3], id()), false)
            .unwrap();
        tf.insert(&edge("world", "arm", 2_000_000_000, [0.0; 3], id()), false)
            .unwrap();
        let e = tf
            .lookup("world", "arm", Stamp(2_500_000_000))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`world` -> `arm`")
                && e.contains("2.500000000 s")
                && e.contains("1.000000000 s to 2.000000000 s"),
            "{e}"
        );
        assert!(tf.lookup("world", "arm", Stamp(999_999_999)).is_err());
    }

    #[test]
    fn chains_compose_through_the_common_ancestor() {
        let mut tf = TransformBuffer::new();
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        tf.insert(&edge("world", "base", 0, [1.0, 0.0, 0.0], id()), true)
            .unwrap();
        tf.insert(&edge("base", "camera", 0, [0.0, 0.0, 0.5], rx), true)
            .unwrap();
        tf.insert(&edge("world", "table", 0, [0.0, 2.0, 0.0], id()), true)
            .unwrap();
        let t = tf.lookup("world", "camera", Stamp(7)).unwrap();
        let p = t * nalgebra::Point3::new(0.0, 0.0, 0.5);
        assert!(
            (p.coords - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12,
            "{p}"
        );
        // From a sibling branch: the table sees the camera at (1, −2, 0.5).
        let t = tf.lookup("table", "camera", Stamp(7)).unwrap();
        assert!((t.translation.vector - Vector3::new(1.0, -2.0, 0.5)).norm() < 1e-12);
        assert_eq!(tf.root_of("/camera").unwrap(), "world");
    }

    #[test]
    fn a_broken_chain_names_both_frames_and_their_roots() {
        let mut tf = TransformBuffer::new();
        tf.insert(&edge("world", "base", 0, [0.0; 3], id()), true)
            .unwrap();
        tf.insert(
            &edge("camera_link", "camera_optical", 0, [0.0; 3], id()),
            true,
        )
        .unwrap();
        let e = tf
            .lookup("world", "camera_optical", Stamp(0))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`world`") && e.contains("`camera_optical`") && e.contains("`camera_link`"),
            "{e}"
        );
        let e = tf.lookup("map", "base", Stamp(0)).unwrap_err().to_string();
        assert!(e.contains("`map`") && e.contains("`camera_link`"), "{e}");
    }

    #[test]
    fn bad_transforms_are_refused() {
        let mut tf = TransformBuffer::new();
        let mut bad = edge("world", "arm", 0, [0.0, f64::NAN, 0.0], id());
        assert!(
            tf.insert(&bad, false)
                .unwrap_err()
                .to_string()
                .contains("translation")
        );
        bad.translation = [0.0; 3];
        bad.rotation_xyzw = [0.0; 4];
        assert!(
            tf.insert(&bad, false)
                .unwrap_err()
                .to_string()
                .contains("rotation")
        );
        bad.rotation_xyzw = [0.0, 0.0, 0.0, 1.005];
        tf.insert(&bad, false).unwrap();
        let e = tf
            .insert(&edge("base", "arm", 0, [0.0; 3], id()), false)
            .unwrap_err();
        assert!(matches!(e, TfError::TwoParents { .. }), "{e}");
        let e = tf
            .insert(&edge("world", "arm", 0, [0.0; 3], id()), true)
            .unwrap_err();
        assert!(matches!(e, TfError::StaticAndDynamic { .. }), "{e}");
        let e = tf
            .insert(&edge("a", "/a", 0, [0.0; 3], id()), true)
            .unwrap_err();
        assert!(e.to_string().contains("own parent"), "{e}");
        tf.insert(&edge("arm", "b", 0, [0.0; 3], id()), true)
            .unwrap();
        tf.insert(&edge("b", "world", 0, [0.0; 3], id()), true)
            .unwrap();
        let e = tf.lookup("world", "b", Stamp(0)).unwrap_err();
        assert!(matches!(e, TfError::Loop { .. }), "{e}");
    }
}
