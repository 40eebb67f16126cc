//! The PyTorch checkpoint reader (`fusebot models fetch`'s converter) on arbitrary bytes, as a
//! zip archive and as a bare pickle: tensors or an error, never a panic. Tensors read from a
//! checkpoint write as safetensors that read back to the same names, shapes and value bits.
#![no_main]

use fusebot_core::io::safetensors;
use fusebot_core::io::torch::{pickle::Pickle, read_checkpoint};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = Pickle::load(data) {
        let _ = p.describe(p.root());
    }
    if let Ok(tensors) = read_checkpoint(data) {
        let bytes = safetensors::write(&tensors).expect("read tensors write");
        let back = safetensors::read(&bytes).expect("written safetensors read");
        assert_eq!(back.len(), tensors.len());
        for (a, b) in back.iter().zip(&tensors) {
            assert_eq!((&a.name, &a.shape), (&b.name, &b.shape));
            let bits = |t: &[f32]| t.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.values), bits(&b.values));
        }
    }
});
