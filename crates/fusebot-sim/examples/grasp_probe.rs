//! Oracle grasp statistics: repeatedly grasp the most visible item (seen from above) at the
//! centroid of its pixels, trying 12 closing angles, and tally the outcomes.
//! `cargo run --release -p fusebot-sim --example grasp_probe`.
use fusebot_core::CameraPose;
use fusebot_core::vision::grasp::Grasp;
use fusebot_sim::{Lifted, ScenarioSpec, Simulator};
use nalgebra::Vector3;
use std::collections::BTreeMap;

fn main() {
    let mut tally: BTreeMap<String, usize> = BTreeMap::new();
    let mut lifted_items = 0;
    let mut target_found = 0;
    for seed in 0..10 {
        let mut sim = Simulator::new(&ScenarioSpec {
            seed,
            ..Default::default()
        })
        .unwrap();
        let pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.65));
        'items: for _ in 0..10 {
            let obs = sim.capture(&pose);
            let ids = sim.instances(&pose);
            let mut px: BTreeMap<u16, (usize, f64, f64)> = BTreeMap::new();
            for (i, &id) in ids.iter().enumerate() {
                if id != 0 {
                    let e = px.entry(id).or_default();
                    e.0 += 1;
                    e.1 += (i % 640) as f64;
                    e.2 += (i / 640) as f64;
                }
            }
            let Some((_, &(n, su, sv))) = px.iter().max_by_key(|(_, v)| v.0) else {
                break;
            };
            let (u, v) = ((su / n as f64) as usize, (sv / n as f64) as usize);
            let mut min_w = f64::INFINITY;
            for a in 0..12 {
                let pixel = Grasp {
                    u,
                    v,
                    quality: 1.0,
                    angle: (a as f64 * std::f64::consts::PI / 12.0) as f32,
                    width: 0.0,
                };
                let Some(g) = pixel.lift(&obs, 0.085, 0.03) else {
                    *tally.entry("no depth".into()).or_default() += 1;
                    continue;
                };
                let out = sim.execute(&g).unwrap();
                if let Some(fusebot_sim::GraspFailure::TooWide { width_m }) = out.failure {
                    min_w = min_w.min(width_m);
                }
                let key = match out.failure {
                    None => "lifted".to_string(),
                    Some(f) => format!("{f:?}")
                        .split([' ', '{'])
                        .next()
                        .unwrap()
                        .to_string(),
                };
                *tally.entry(key).or_default() += 1;
                if out.lifted != Lifted::Nothing {
                    lifted_items += 1;
                    if out.lifted == Lifted::Target {
                        target_found += 1;
                        break 'items;
                    }
                    continue 'items;
                }
            }
            let id = ids[v * 640 + u];
            let o = &sim.truth().objects[(id.max(1) - 1) as usize];
            println!(
                "seed {seed}: stuck on id {id} {} {:?}, narrowest {min_w:.3} m",
                o.shape.kind_name(),
                o.bbox_sides_m
            );
            break;
        }
    }
    println!("attempt outcomes: {tally:?}");
    println!("items lifted: {lifted_items}, targets retrieved: {target_found} of 10 scenes");
}
