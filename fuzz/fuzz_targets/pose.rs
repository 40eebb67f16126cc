//! The pose reader (`NNN.pose.json`, quaternion or matrix form) on arbitrary text: a pose or
//! an error, never a panic. A pose read back from what the writer makes is the same pose.
#![no_main]

use fusebot_core::io::pose::{parse_pose, pose_json};
use fusebot_fuzz::round_trip;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("frames/000.pose.json");
    round_trip(
        data,
        |t| parse_pose(path, t),
        pose_json,
        |a, b| {
            let (a, b) = (a.isometry(), b.isometry());
            assert_eq!(a.translation, b.translation);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9, "{a:?} vs {b:?}");
        },
    );
});
