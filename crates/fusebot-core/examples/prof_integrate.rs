use fusebot_core::example::{BoxScene, SceneBox};
use fusebot_core::map::{VisibilityMap, trace_segment};
use fusebot_core::{CameraPose, GridSpec, Intrinsics};
use nalgebra::Vector3;
use std::time::Instant;
fn main() {
    let scene = BoxScene {
        boxes: vec![SceneBox::from_corners(
            [-0.2, -0.2, 0.0],
            [0.2, 0.2, 0.1],
            [1, 1, 1],
        )],
        target: None,
    };
    let obs = scene.render(
        &Intrinsics::d415_default(),
        &CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7)),
    );
    for res in [0.025, 0.01] {
        let spec = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.5], res).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        for _ in 0..3 {
            let mut map = VisibilityMap::new(spec);
            let t = Instant::now();
            let s = pool.install(|| map.integrate(&obs, 2.0));
            println!(
                "res {res}: {:.2} ms {:?}",
                t.elapsed().as_secs_f64() * 1e3,
                s
            );
        }
        // count steps
        let mut steps = 0usize;
        let t = Instant::now();
        let o = [0.0, 0.0, 0.7];
        for v in 0..480 {
            for u in 0..640 {
                let d = obs.depth.at(u, v) as f64;
                let p = obs
                    .pose
                    .camera_to_world(&obs.intrinsics.deproject(u as f64, v as f64, d));
                trace_segment(&spec, o, [p.x, p.y, p.z], |_| steps += 1);
            }
        }
        println!("steps {steps} in {:.2} ms", t.elapsed().as_secs_f64() * 1e3);
    }
}
