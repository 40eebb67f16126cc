//! The CDR decoders of `fusebot import-bag` on arbitrary bytes: every message type the importer
//! reads (`sensor_msgs/msg/Image`, `sensor_msgs/msg/CameraInfo`, `tf2_msgs/msg/TFMessage`,
//! `std_msgs/msg/String`), and what it does next with a decoded message (depth and colour
//! pixels, the tf tree and its lookups, RFID lines), gives a value or an error, never a panic.
//! A decoded message encodes to bytes that decode to a message encoding to the same bytes.
#![no_main]

use fusebot_core::io::bag::images::{check_color, depth_millimetres, rgb};
use fusebot_core::io::bag::messages::{CameraInfo, Image, TfMessage, string_data, string_to_cdr};
use fusebot_core::io::bag::rfid::reads_of_message;
use fusebot_core::io::bag::{Stamp, TransformBuffer};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(image) = Image::from_cdr(data) {
        let bytes = image.to_cdr();
        let again = Image::from_cdr(&bytes).expect("an encoded image decodes");
        assert_eq!(again.to_cdr(), bytes);
        if let Ok(mm) = depth_millimetres(&image) {
            assert_eq!(mm.len(), image.width as usize * image.height as usize);
        }
        if check_color(&image).is_ok() {
            let c = rgb(&image).expect("a checked colour image converts");
            assert_eq!(
                (c.width(), c.height()),
                (image.width as usize, image.height as usize)
            );
        }
    }
    if let Ok(info) = CameraInfo::from_cdr(data) {
        let bytes = info.to_cdr();
        let again = CameraInfo::from_cdr(&bytes).expect("an encoded camera info decodes");
        assert_eq!(again.to_cdr(), bytes);
    }
    if let Ok(tf) = TfMessage::from_cdr(data) {
        let bytes = tf.to_cdr();
        let again = TfMessage::from_cdr(&bytes).expect("an encoded TF message decodes");
        assert_eq!(again.to_cdr(), bytes);
        // Half the transforms static, as the bytes say; then every pair of frames looked up
        // at every stamp the message holds.
        let mut buffer = TransformBuffer::new();
        for (i, t) in tf.transforms.iter().enumerate() {
            let _ = buffer.insert(t, data.get(i).is_some_and(|b| b & 1 == 1));
        }
        let frames: Vec<&str> = tf
            .transforms
            .iter()
            .flat_map(|t| [t.header.frame_id.as_str(), t.child_frame_id.as_str()])
            .take(8)
            .collect();
        let stamps: Vec<Stamp> = tf
            .transforms
            .iter()
            .map(|t| t.header.stamp)
            .take(4)
            .collect();
        for a in &frames {
            let _ = buffer.root_of(a);
            for b in &frames {
                for s in &stamps {
                    if let Ok(t) = buffer.lookup(a, b, *s) {
                        let _ = t.to_homogeneous();
                    }
                }
            }
        }
    }
    if let Ok(text) = string_data(data) {
        assert_eq!(string_data(&string_to_cdr(text)), Ok(text));
        let _ = reads_of_message(text, Stamp(1_700_000_000_000_000_000));
    }
});
