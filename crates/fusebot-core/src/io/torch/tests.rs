//! The checkpoint reader on small files made here ([`super::fixture`]).

use super::fixture::{Pickler, checkpoint_zip, f32_bytes, module_pickle, state_dict_pickle};
use super::{TorchError, read_checkpoint};

fn values(n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|i| scale * (i as f32 - 1.5)).collect()
}

#[test]
fn a_state_dict_reads_in_order_with_names_shapes_and_values() {
    let pkl = state_dict_pickle(&[("fc.weight", &[2, 3]), ("fc.bias", &[2]), ("z", &[])]);
    let zip = checkpoint_zip(
        "archive",
        &pkl,
        &[
            ("0", f32_bytes(&values(6, 0.5))),
            ("1", f32_bytes(&[7.0, -8.0])),
            ("2", f32_bytes(&[42.0])),
        ],
    );
    let t = read_checkpoint(&zip).unwrap();
    let names: Vec<&str> = t.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["fc.weight", "fc.bias", "z"]);
    assert_eq!(t[0].shape, [2, 3]);
    assert_eq!(t[0].values, values(6, 0.5));
    assert_eq!(t[1].values, [7.0, -8.0]);
    assert_eq!(
        (t[2].shape.as_slice(), t[2].values.as_slice()),
        (&[][..], &[42.0][..])
    );
}

#[test]
fn a_whole_module_reads_as_its_state_dict() {
    let pkl = module_pickle(&[
        ("conv1", &[("weight", &[2, 1, 2, 2]), ("bias", &[2])]),
        ("head", &[("weight", &[1, 2, 1, 1]), ("bias", &[1])]),
    ]);
    let storages: Vec<(String, Vec<u8>)> = [8, 2, 2, 1]
        .iter()
        .enumerate()
        .map(|(i, &n)| (i.to_string(), f32_bytes(&values(n, i as f32 + 1.0))))
        .collect();
    let storages: Vec<(&str, Vec<u8>)> = storages
        .iter()
        .map(|(k, b)| (k.as_str(), b.clone()))
        .collect();
    let zip = checkpoint_zip("ggcnn_epoch_23_cornell", &pkl, &storages);
    let t = read_checkpoint(&zip).unwrap();
    let names: Vec<&str> = t.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        ["conv1.weight", "conv1.bias", "head.weight", "head.bias"]
    );
    assert_eq!(t[0].shape, [2, 1, 2, 2]);
    assert_eq!(t[2].values, values(2, 3.0));
}

#[test]
fn a_transposed_view_with_an_offset_reads_as_it_shows() {
    // storage 0..8; the tensor is storage[1..7] seen as 2x3, then transposed to 3x2.
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    p.str("t")
        .tensor("FloatStorage", "0", 8, 1, &[3, 2], &[1, 3]);
    let pkl = p.raw(b"u").finish();
    let data: Vec<f32> = (0..8).map(|i| i as f32).collect();
    let zip = checkpoint_zip("archive", &pkl, &[("0", f32_bytes(&data))]);
    let t = read_checkpoint(&zip).unwrap();
    assert_eq!(t[0].shape, [3, 2]);
    assert_eq!(t[0].values, [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
}

fn refused(zip: &[u8]) -> String {
    match read_checkpoint(zip) {
        Ok(t) => panic!("read: {t:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_view_past_its_storage_is_refused_by_name() {
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    p.str("w")
        .tensor("FloatStorage", "0", 4, 2, &[2, 2], &[2, 1]);
    let pkl = p.raw(b"u").finish();
    let zip = checkpoint_zip("archive", &pkl, &[("0", f32_bytes(&[0.0; 4]))]);
    let e = refused(&zip);
    assert!(e.contains("tensor `w`") && e.contains("reach past"), "{e}");
}

#[test]
fn a_huge_size_is_refused_before_allocating() {
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    p.str("w").tensor(
        "FloatStorage",
        "0",
        1,
        0,
        &[65535, 65535, 65535],
        &[0, 0, 0],
    );
    let pkl = p.raw(b"u").finish();
    let zip = checkpoint_zip("archive", &pkl, &[("0", f32_bytes(&[0.0]))]);
    assert!(refused(&zip).contains("more than"));
    // An expanded view: 2^20 elements of one stored float.
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    p.str("w")
        .tensor("FloatStorage", "0", 1, 0, &[1024, 1024], &[0, 0]);
    let pkl = p.raw(b"u").finish();
    let zip = checkpoint_zip("archive", &pkl, &[("0", f32_bytes(&[0.0]))]);
    let e = refused(&zip);
    assert!(e.contains("more than its storage's 1"), "{e}");
}

#[test]
fn other_dtypes_and_missing_storages_are_refused_by_name() {
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    p.str("steps").tensor("LongStorage", "0", 1, 0, &[], &[]);
    let pkl = p.raw(b"u").finish();
    let zip = checkpoint_zip("archive", &pkl, &[("0", vec![0; 8])]);
    let e = refused(&zip);
    assert!(e.contains("`steps`") && e.contains("int64"), "{e}");

    let pkl = state_dict_pickle(&[("a", &[2])]);
    let zip = checkpoint_zip("archive", &pkl, &[]);
    let e = refused(&zip);
    assert!(e.contains("`a`") && e.contains("archive/data/0"), "{e}");
}

#[test]
fn files_that_are_not_checkpoints_say_so() {
    assert!(matches!(
        read_checkpoint(b"<html>404</html>"),
        Err(TorchError::NotTorch(_))
    ));
    assert!(matches!(read_checkpoint(&[]), Err(TorchError::NotTorch(_))));
    let legacy = [0x80, 0x02, 0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46, 0xf9];
    assert!(refused(&legacy).contains("legacy"));
    // A zip without data.pkl.
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    zip.start_file("readme.txt", zip::write::SimpleFileOptions::default())
        .unwrap();
    let zip = zip.finish().unwrap().into_inner();
    assert!(refused(&zip).contains("data.pkl"));
    // A checkpoint holding a plain list, and a dict of non-tensors.
    let list = Pickler::new().raw(b"]").finish();
    assert!(refused(&checkpoint_zip("archive", &list, &[])).contains("list"));
    let mut p = Pickler::new();
    let dict = p.raw(b"}").str("epoch").int(23).raw(b"s").finish();
    let e = refused(&checkpoint_zip("archive", &dict, &[]));
    assert!(e.contains("`epoch`") && e.contains("int 23"), "{e}");
}

#[test]
fn a_broken_pickle_inside_a_zip_names_the_entry_and_offset() {
    let pkl = state_dict_pickle(&[("a", &[2])]);
    let zip = checkpoint_zip("archive", &pkl[..pkl.len() / 2], &[]);
    let e = refused(&zip);
    assert!(e.starts_with("archive/data.pkl: pickle byte"), "{e}");
}

#[test]
fn a_self_containing_module_is_cut_off() {
    // m = Net(); m._modules["m"] = m
    let mut p = Pickler::new();
    p.global("copyreg", "_reconstructor").mark();
    p.global("__main__", "Net")
        .global("__builtin__", "object")
        .raw(b"Nt")
        .raw(b"R");
    let module = p.memo_index();
    p.put().raw(b"}").mark();
    p.str("_parameters").ordered_dict();
    p.str("_modules").ordered_dict();
    p.str("m").raw(&[b'h', module]).raw(b"s");
    let pkl = p.raw(b"ub").finish();
    let e = refused(&checkpoint_zip("archive", &pkl, &[]));
    assert!(e.contains("deeper than"), "{e}");
}

#[test]
fn every_truncation_and_corruption_of_a_checkpoint_is_an_error_not_a_panic() {
    let pkl = module_pickle(&[("l", &[("weight", &[2, 2]), ("bias", &[2])])]);
    let zip = checkpoint_zip(
        "archive",
        &pkl,
        &[("0", f32_bytes(&[1.0; 4])), ("1", f32_bytes(&[2.0; 2]))],
    );
    assert_eq!(read_checkpoint(&zip).unwrap().len(), 2);
    for n in (0..zip.len()).step_by(7) {
        assert!(read_checkpoint(&zip[..n]).is_err(), "{n} bytes read");
    }
    for i in 0..pkl.len() {
        for b in [0x00, 0x2e, 0x71, 0xff, b'h', b'u', b'b', b'R', b'Q', b't'] {
            let mut bad = pkl.clone();
            bad[i] = b;
            let zip = checkpoint_zip(
                "archive",
                &bad,
                &[("0", f32_bytes(&[1.0; 4])), ("1", f32_bytes(&[2.0; 2]))],
            );
            let _ = read_checkpoint(&zip);
        }
    }
}
