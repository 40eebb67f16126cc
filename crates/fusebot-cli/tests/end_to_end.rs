//! The whole mapping pipeline on simulated data, through the files a robot would write:
//! `fusebot render` (simulator) → `fusebot distribution` (core, localizing rfid.csv).

mod common;
use common::fusebot;

use fusebot_core::io::npy::{self, NpyData};
use std::path::PathBuf;

#[test]
fn the_buried_target_is_among_the_most_probable_voxels() {
    let root: PathBuf = std::env::temp_dir().join(format!("fusebot-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let scan = root.join("scan");
    // Tags only in the other pile: a tagged item touching the target would (rightly) push the
    // distribution away from it (paper Fig. 6c).
    std::fs::create_dir_all(&root).unwrap();
    let scenario = root.join("scenario.toml");
    std::fs::write(
        &scenario,
        "piles = 2\ndistractors = 20\ntagged = 3\nnearest_tag = \"other_piles\"\n",
    )
    .unwrap();
    let r = fusebot(&[
        "render",
        scenario.to_str().unwrap(),
        "--seed",
        "1",
        "--out",
        scan.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let p = root.join("p.npy");
    let r = fusebot(&[
        "distribution",
        scan.to_str().unwrap(),
        "--out",
        p.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.with_extension("json")).unwrap()).unwrap();
    assert_eq!(side["tag_source"], "rfid.csv");
    // Evaluation only: the simulator's truth says where the target is.
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scan.join("truth.json")).unwrap()).unwrap();
    let id = truth["target_id"].as_u64().unwrap();
    let target = truth["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["id"].as_u64() == Some(id))
        .unwrap();
    let t: Vec<f64> = target["pose"]["translation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let min: Vec<f64> = side["min"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let shape: Vec<usize> = side["shape"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    let res = side["resolution"].as_f64().unwrap();
    let idx: Vec<usize> = (0..3)
        .map(|a| ((t[a] - min[a]) / res).floor() as usize)
        .collect();
    let NpyData::F32(v) = npy::read(&p).unwrap().data else {
        panic!("float32 expected")
    };
    let at = v[(idx[0] * shape[1] + idx[1]) * shape[2] + idx[2]];
    let mut sorted: Vec<f32> = v.iter().copied().filter(|&x| x > 0.0).collect();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let top10 = sorted[sorted.len() / 10];
    assert!(
        at >= top10,
        "P at the target's centre {at} is below the top-10 % threshold {top10}"
    );
    let _ = std::fs::remove_dir_all(&root);
}
