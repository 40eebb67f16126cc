//! Writes the first scan view of a scene as /tmp/look_SEED.png (a quick manual check).
use fusebot_sim::{ScenarioSpec, Simulator};
fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0);
    let spec = ScenarioSpec {
        seed,
        fully_occluded: false,
        ..Default::default()
    };
    let mut sim = Simulator::new(&spec).unwrap();
    let pose = fusebot_core::CameraPose::looking_down(nalgebra::Vector3::new(0.0, 0.0, 0.65));
    let obs = sim.capture(&pose);
    fusebot_core::io::png_image::write_rgb_png(
        std::path::Path::new(&format!("/tmp/look_{seed}.png")),
        obs.color.as_ref().unwrap(),
    )
    .unwrap();
    let t = sim.truth();
    println!("{:?}", t.objects[0].bbox_sides_m);
    println!("{:?}", t.objects[0].pose);
}
