//! `fusebot models list` and `fusebot models fetch` against a small HTTP server on the loopback
//! address started here: a torch-style checkpoint made in the test is downloaded, verified,
//! converted to safetensors and checked tensor by tensor; wrong hashes, a 404, a truncated
//! file and a file that is not a checkpoint are refused and leave nothing behind; with no
//! weights anywhere, the commands that need them name the fetch command.

mod common;

use common::{fresh_dir, test_weights};
use fusebot_core::io::safetensors;
use fusebot_core::io::torch::NamedTensor;
use fusebot_core::io::torch::fixture::{
    Params, checkpoint_zip, f32_bytes, module_pickle, state_dict_pickle,
};
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

/// What the server answers for one path.
#[derive(Clone)]
enum Reply {
    /// 200 with these bytes.
    Body(Vec<u8>),
    /// This status, an empty body.
    Status(u16),
    /// 200 declaring `Content-Length` of the whole, then only the first half and a close.
    CutShort(Vec<u8>),
}

/// Serves `routes` on 127.0.0.1 (a thread per connection, until the test process ends);
/// returns the base address `http://127.0.0.1:PORT`.
fn serve(routes: HashMap<String, Reply>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind the loopback address");
    let base = format!("http://{}", listener.local_addr().unwrap());
    let routes = Arc::new(routes);
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let routes = Arc::clone(&routes);
            std::thread::spawn(move || {
                let mut reader = BufReader::new(stream.try_clone().unwrap());
                let mut request = String::new();
                if reader.read_line(&mut request).is_err() {
                    return;
                }
                // Skip the headers.
                let mut line = String::new();
                while reader.read_line(&mut line).is_ok_and(|n| n > 2) {
                    line.clear();
                }
                let path = request.split_whitespace().nth(1).unwrap_or("/").to_owned();
                let reply = routes.get(&path).cloned().unwrap_or(Reply::Status(404));
                let head = |status: &str, len: usize| {
                    format!(
                        "HTTP/1.1 {status}\r\nContent-Length: {len}\r\n\
                         Content-Type: application/octet-stream\r\nConnection: close\r\n\r\n"
                    )
                };
                let _ = match reply {
                    Reply::Body(b) => stream
                        .write_all(head("200 OK", b.len()).as_bytes())
                        .and_then(|()| stream.write_all(&b)),
                    Reply::Status(s) => stream.write_all(head(&format!("{s} Nope"), 0).as_bytes()),
                    Reply::CutShort(b) => stream
                        .write_all(head("200 OK", b.len()).as_bytes())
                        .and_then(|()| stream.write_all(&b[..b.len() / 2])),
                };
                let _ = stream.flush();
            });
        }
    });
    base
}

/// A manifest entry `[[model]]` with the given fields (TOML lines).
fn entry(name: &str, url: &str, format: &str, file: &str, extra: &str) -> String {
    format!(
        "[[model]]\nname = \"{name}\"\nurl = \"{url}\"\nformat = \"{format}\"\n\
         file = \"{file}\"\n{extra}\n"
    )
}

/// Runs the test binary with `args`, `FUSEBOT_MODEL_MANIFEST` unset.
fn fusebot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(args)
        .env_remove("FUSEBOT_MODEL_MANIFEST")
        .output()
        .expect("run fusebot")
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The files in `dir` (none if it does not exist), hidden ones included.
fn files_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn sha256(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The tiny state_dict of the tests: names, shapes and values.
fn tiny() -> Vec<NamedTensor> {
    let t = |name: &str, shape: &[usize], values: Vec<f32>| NamedTensor {
        name: name.into(),
        shape: shape.to_vec(),
        values,
    };
    vec![
        t(
            "conv.weight",
            &[2, 1, 2, 3],
            (0..12).map(|i| i as f32 * 0.25 - 1.0).collect(),
        ),
        t("conv.bias", &[2], vec![0.5, -0.125]),
        t("head.weight", &[1, 2], vec![f32::MAX, -1e-30]),
    ]
}

/// `tiny()` as a torch.save zip (a state_dict: OrderedDict of name -> tensor).
fn tiny_checkpoint() -> Vec<u8> {
    let tensors = tiny();
    let shapes: Vec<(&str, &[usize])> = tensors
        .iter()
        .map(|t| (t.name.as_str(), t.shape.as_slice()))
        .collect();
    let storages: Vec<(String, Vec<u8>)> = tensors
        .iter()
        .enumerate()
        .map(|(i, t)| (i.to_string(), f32_bytes(&t.values)))
        .collect();
    let storages: Vec<(&str, Vec<u8>)> = storages
        .iter()
        .map(|(k, b)| (k.as_str(), b.clone()))
        .collect();
    checkpoint_zip("archive", &state_dict_pickle(&shapes), &storages)
}

/// A server with every test file, and a manifest of entries over them, in a fresh directory.
struct Fixture {
    dir: PathBuf,
    manifest: PathBuf,
    base: String,
    zip: Vec<u8>,
}

fn fixture(name: &str) -> Fixture {
    let zip = tiny_checkpoint();
    let mut routes = HashMap::new();
    routes.insert("/tiny.pt".to_owned(), Reply::Body(zip.clone()));
    routes.insert("/cut.pt".to_owned(), Reply::CutShort(zip.clone()));
    routes.insert(
        "/half.pt".to_owned(),
        Reply::Body(zip[..zip.len() * 2 / 3].to_vec()),
    );
    routes.insert(
        "/page.pt".to_owned(),
        Reply::Body(b"<!DOCTYPE html><html><body>Not here</body></html>".to_vec()),
    );
    routes.insert("/gone.pt".to_owned(), Reply::Status(404));
    let base = serve(routes);
    let dir = fresh_dir(name);
    let converted = sha256(&safetensors::write(&tiny()).unwrap());
    let dl = sha256(&zip);
    let wrong = "0123456789abcdef".repeat(4);
    let mut m = String::new();
    for (name, path, extra) in [
        ("tiny", "tiny.pt", format!("download_sha256 = \"{dl}\"")),
        (
            "tiny-out-pinned",
            "tiny.pt",
            format!("sha256 = \"{converted}\""),
        ),
        (
            "tiny-wrong-download",
            "tiny.pt",
            format!("download_sha256 = \"{wrong}\""),
        ),
        (
            "tiny-wrong-output",
            "tiny.pt",
            format!("sha256 = \"{wrong}\""),
        ),
        (
            "tiny-small-limit",
            "tiny.pt",
            format!("sha256 = \"{converted}\"\nmax_bytes = 100"),
        ),
        ("cut", "cut.pt", format!("sha256 = \"{converted}\"")),
        ("half", "half.pt", format!("sha256 = \"{converted}\"")),
        ("page", "page.pt", format!("sha256 = \"{converted}\"")),
        ("gone", "gone.pt", format!("sha256 = \"{converted}\"")),
    ] {
        m += &entry(
            name,
            &format!("{base}/{path}"),
            "torch",
            "tiny.safetensors",
            &extra,
        );
    }
    let manifest = dir.join("manifest.toml");
    std::fs::write(&manifest, m).unwrap();
    Fixture {
        dir,
        manifest,
        base,
        zip,
    }
}

impl Fixture {
    fn fetch(&self, name: &str, models: &Path) -> Output {
        fusebot(&[
            "models",
            "fetch",
            name,
            "--manifest",
            self.manifest.to_str().unwrap(),
            "--dir",
            models.to_str().unwrap(),
        ])
    }
}

#[test]
fn fetch_converts_a_torch_state_dict_to_safetensors_tensor_for_tensor() {
    let f = fixture("fetch-ok");
    let models = f.dir.join("models");
    let o = f.fetch("tiny", &models);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files_in(&models), ["tiny.safetensors"], "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&sha256(&f.zip)) && stdout.contains("verified"),
        "{stdout}"
    );

    let bytes = std::fs::read(models.join("tiny.safetensors")).unwrap();
    // The header, read as plain JSON: names, dtypes, shapes.
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    assert_eq!(header["conv.weight"]["dtype"], "F32");
    assert_eq!(
        header["conv.weight"]["shape"],
        serde_json::json!([2, 1, 2, 3])
    );
    assert_eq!(
        header["head.weight"]["data_offsets"],
        serde_json::json!([56, 64])
    );
    // And every value, bit for bit, in order.
    let got = safetensors::read(&bytes).unwrap();
    assert_eq!(got, tiny());
    let bits = |t: &[NamedTensor]| -> Vec<u32> {
        t.iter()
            .flat_map(|t| t.values.iter().map(|v| v.to_bits()))
            .collect()
    };
    assert_eq!(bits(&got), bits(&tiny()));
}

#[test]
fn a_pinned_output_hash_is_checked_and_a_verified_copy_is_not_fetched_again() {
    let f = fixture("fetch-again");
    let models = f.dir.join("models");
    let o = f.fetch("tiny-out-pinned", &models);
    assert!(o.status.success(), "{}", text(&o));
    let o = f.fetch("tiny-out-pinned", &models);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("already there and verified"),
        "{}",
        text(&o)
    );
    let list = fusebot(&[
        "models",
        "list",
        "--manifest",
        f.manifest.to_str().unwrap(),
        "--dir",
        models.to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&list.stdout);
    assert!(list.status.success(), "{}", text(&list));
    assert!(out.contains("tiny.safetensors (verified)"), "{out}");
    assert!(out.contains("download:  sha256 not pinned"), "{out}");
}

/// A refused fetch exits 1, names the address, and leaves the models directory empty.
fn assert_refused(f: &Fixture, name: &str, path: &str, needles: &[&str]) {
    let models = f.dir.join(format!("models-{name}"));
    let o = f.fetch(name, &models);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}/{path}", f.base)), "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: no {n:?} in {err}");
    }
    assert!(
        files_in(&models).is_empty(),
        "{name}: left {:?}",
        files_in(&models)
    );
}

#[test]
fn wrong_hashes_are_refused_naming_the_address_the_pin_and_what_came() {
    let f = fixture("fetch-hash");
    let wrong = "0123456789abcdef".repeat(4);
    let dl = sha256(&f.zip);
    assert_refused(
        &f,
        "tiny-wrong-download",
        "tiny.pt",
        &["downloaded file", &wrong, &dl],
    );
    let converted = sha256(&safetensors::write(&tiny()).unwrap());
    assert_refused(
        &f,
        "tiny-wrong-output",
        "tiny.pt",
        &["converted file", &wrong, &converted],
    );
}

#[test]
fn a_404_a_cut_transfer_a_truncated_file_and_a_web_page_are_refused() {
    let f = fixture("fetch-bad");
    assert_refused(&f, "gone", "gone.pt", &["404"]);
    assert_refused(&f, "cut", "cut.pt", &["transfer failed"]);
    assert_refused(&f, "half", "half.pt", &["not a PyTorch checkpoint"]);
    assert_refused(
        &f,
        "page",
        "page.pt",
        &["not a PyTorch checkpoint", "not a zip"],
    );
    assert_refused(&f, "tiny-small-limit", "tiny.pt", &["more than 100 bytes"]);
}

#[test]
fn unknown_names_and_bad_manifests_are_bad_input() {
    let f = fixture("fetch-args");
    let o = f.fetch("nope", &f.dir.join("m"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("it has: tiny,"),
        "{}",
        text(&o)
    );
    let bad = f.dir.join("bad.toml");
    std::fs::write(
        &bad,
        entry("x", "http://127.0.0.1:1/x", "torch", "x.safetensors", ""),
    )
    .unwrap();
    let o = fusebot(&["models", "list", "--manifest", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no hash is pinned"),
        "{}",
        text(&o)
    );
}

#[test]
fn the_builtin_manifest_lists_ggcnn_with_its_pins() {
    let o = fusebot(&[
        "models",
        "list",
        "--dir",
        fresh_dir("list-builtin").to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.contains("ggcnn-cornell"), "{out}");
    assert!(
        out.contains("raw.githubusercontent.com/xArm-Developer/ufactory_vision/9c1d1f11"),
        "{out}"
    );
    assert!(
        out.contains("converted: sha256 e0a7e7e55b7d05f4089c9dcc6f9e3aa44ef7cec7427b208317c052057d8c6858 (pinned)"),
        "{out}"
    );
    assert!(out.contains("download:  sha256 not pinned"), "{out}");
    assert!(
        out.contains("not installed (fusebot models fetch ggcnn-cornell)"),
        "{out}"
    );
}

/// The `fusebot` binary copied (or linked) into `dir`, so that the weights search beside the
/// executable finds no `shared/models` of the checkout.
fn lone_binary(dir: &Path) -> PathBuf {
    let exe = dir.join("bin").join("fusebot");
    std::fs::create_dir_all(exe.parent().unwrap()).unwrap();
    if std::fs::hard_link(env!("CARGO_BIN_EXE_fusebot"), &exe).is_err() {
        std::fs::copy(env!("CARGO_BIN_EXE_fusebot"), &exe).unwrap();
    }
    exe
}

/// Runs a lone binary in `home` as if that were the user's home (data directory
/// `home/data`), with no models named.
fn run_lone(exe: &Path, home: &Path, args: &[&str]) -> Output {
    Command::new(exe)
        .args(args)
        .current_dir(home)
        .env_remove("FUSEBOT_MODELS")
        .env_remove("FUSEBOT_MODEL_MANIFEST")
        .env("HOME", home)
        .env("XDG_DATA_HOME", home.join("data"))
        .output()
        .expect("run fusebot")
}

/// `fusebot ggcnn` of a lone binary on a zero input `home/x.npy`, into `home/raw`.
fn raw_ggcnn(exe: &Path, home: &Path) -> Output {
    std::fs::write(
        home.join("x.npy"),
        fusebot_core::io::npy::encode(&[300, 300], &vec![0.0f32; 90_000]),
    )
    .unwrap();
    run_lone(
        exe,
        home,
        &["ggcnn", "--input", "x.npy", "--out-dir", "raw"],
    )
}

#[test]
fn without_weights_the_commands_that_need_them_name_the_fetch_command() {
    let home = fresh_dir("no-weights");
    let exe = lone_binary(&home);
    let o = raw_ggcnn(&exe, &home);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("run `fusebot models fetch ggcnn-cornell`"),
        "{err}"
    );
    assert!(
        err.contains(&home.join("data/fusebot/models").display().to_string()),
        "{err}"
    );
    // A named place without weights says how to fill it.
    let o = run_lone(
        &exe,
        &home,
        &[
            "ggcnn",
            "--input",
            "x.npy",
            "--out-dir",
            "raw",
            "--models",
            "empty",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("fusebot models fetch ggcnn-cornell --dir empty"),
        "{err}"
    );
    // grasp-map falls back to the analytic model and says where the weights come from.
    let scan = home.join("scan");
    let o = run_lone(&exe, &home, &["example", "--out", scan.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run_lone(
        &exe,
        &home,
        &["grasp-map", "scan", "--frame", "0", "--out-dir", "grasp"],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("fusebot models fetch ggcnn-cornell"),
        "{}",
        text(&o)
    );
}

/// A module's name and its parameters' names and sizes.
type Layer<'a> = (&'a str, Vec<(&'a str, &'a [usize])>);

/// The reference tensors, or a loud skip.
fn reference() -> Option<(PathBuf, Vec<u8>)> {
    match test_weights() {
        Some(w) => {
            let bytes = std::fs::read(&w).unwrap();
            Some((w, bytes))
        }
        None => {
            eprintln!(
                "SKIPPED: shared/models/ggcnn_cornell.safetensors not found (set FUSEBOT_MODELS)"
            );
            None
        }
    }
}

/// The reference GG-CNN tensors pickled as a whole `nn.Module` (`torch.save(net)`, as the
/// publisher's file is), fetched under the built-in entry's pinned hash, convert to the very
/// bytes of the reference file, land in the per-user directory, and are found there.
#[test]
fn a_pickled_ggcnn_module_converts_to_the_pinned_reference_bytes_and_is_found_by_default() {
    let Some((_, reference)) = reference() else {
        return;
    };
    let tensors = safetensors::read(&reference).unwrap();
    // Group `layer.param` names into modules, in order.
    let mut layers: Vec<Layer> = Vec::new();
    for t in &tensors {
        let (layer, param) = t.name.split_once('.').unwrap();
        match layers.last_mut() {
            Some((l, params)) if *l == layer => params.push((param, &t.shape)),
            _ => layers.push((layer, vec![(param, &t.shape)])),
        }
    }
    let modules: Vec<(&str, Params)> = layers.iter().map(|(l, ps)| (*l, ps.as_slice())).collect();
    let keys: Vec<String> = (0..tensors.len()).map(|i| i.to_string()).collect();
    let storages: Vec<(&str, Vec<u8>)> = keys
        .iter()
        .zip(&tensors)
        .map(|(k, t)| (k.as_str(), f32_bytes(&t.values)))
        .collect();
    let zip = checkpoint_zip(
        "ggcnn_epoch_23_cornell",
        &module_pickle(&modules),
        &storages,
    );

    let base = serve(HashMap::from([(
        "/ggcnn_epoch_23_cornell".to_owned(),
        Reply::Body(zip),
    )]));
    let home = fresh_dir("ggcnn-default");
    // The built-in entry, its address moved to the loopback server.
    let builtin = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/manifest.toml"),
    )
    .unwrap();
    let url_line = builtin.lines().find(|l| l.starts_with("url = ")).unwrap();
    let manifest = home.join("manifest.toml");
    std::fs::write(
        &manifest,
        builtin.replace(
            url_line,
            &format!("url = \"{base}/ggcnn_epoch_23_cornell\""),
        ),
    )
    .unwrap();
    let exe = lone_binary(&home);
    let o = run_lone(
        &exe,
        &home,
        &[
            "models",
            "fetch",
            "ggcnn-cornell",
            "--manifest",
            manifest.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let installed = home.join("data/fusebot/models/ggcnn_cornell.safetensors");
    assert!(
        std::fs::read(&installed).unwrap() == reference,
        "{} differs",
        installed.display()
    );

    // The default search finds it: the raw network runs without --models.
    let o = raw_ggcnn(&exe, &home);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files_in(&home.join("raw")).len(), 4, "{}", text(&o));
}
