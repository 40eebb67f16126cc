//! ROS 2 bags in: reading a rosbag2 recording (MCAP storage).
//!
//! - [`cdr`]: the CDR serialization of ROS 2 messages;
//! - [`messages`]: the messages read (`sensor_msgs/msg/Image`, `sensor_msgs/msg/CameraInfo`,
//!   `tf2_msgs/msg/TFMessage`, `std_msgs/msg/String`);
//! - [`tf`]: the transform buffer, camera poses `T_world_camera` at any stamp.

pub mod cdr;
pub mod messages;
pub mod tf;

pub use messages::Stamp;
pub use tf::{TfError, TransformBuffer};
