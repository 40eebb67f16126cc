//! Small PyTorch checkpoints made opcode by opcode, the way `torch.save` (pickle protocol 2)
//! writes them, for tests of [`super::read_checkpoint`] here and in the `fusebot` command's
//! tests. Not a general writer: the library never writes checkpoints.

use std::io::Write;

/// A pickle under construction. Each method appends the opcodes of one value (pushing it on
/// the unpickler's stack); memo puts are written as `torch.save` writes them (`BINPUT n` after
/// most values) so that the reader sees the same shapes of input.
#[derive(Debug, Default)]
pub struct Pickler {
    bytes: Vec<u8>,
    memo: u32,
}

impl Pickler {
    /// A pickle that starts with `PROTO 2`.
    pub fn new() -> Self {
        Self {
            bytes: vec![0x80, 2],
            memo: 0,
        }
    }

    /// Raw opcodes.
    pub fn raw(&mut self, bytes: &[u8]) -> &mut Self {
        self.bytes.extend_from_slice(bytes);
        self
    }

    /// `BINPUT` (or `LONG_BINPUT`) of the value on top of the stack.
    pub fn put(&mut self) -> &mut Self {
        match u8::try_from(self.memo) {
            Ok(k) => self.bytes.extend([b'q', k]),
            Err(_) => {
                self.bytes.push(b'r');
                self.bytes.extend(self.memo.to_le_bytes());
            }
        }
        self.memo += 1;
        self
    }

    /// The memo index the next [`Pickler::put`] stores to (for a `BINGET` of it later).
    pub fn memo_index(&self) -> u8 {
        self.memo as u8
    }

    /// `MARK`.
    pub fn mark(&mut self) -> &mut Self {
        self.raw(b"(")
    }

    /// `GLOBAL module name`.
    pub fn global(&mut self, module: &str, name: &str) -> &mut Self {
        self.bytes.push(b'c');
        self.bytes.extend(format!("{module}\n{name}\n").bytes());
        self.put()
    }

    /// A `str` (`BINUNICODE`).
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.bytes.push(b'X');
        self.bytes.extend((s.len() as u32).to_le_bytes());
        self.bytes.extend(s.bytes());
        self.put()
    }

    /// An `int` (`BININT1`, `BININT2` or `BININT`, as pickle picks).
    pub fn int(&mut self, v: i64) -> &mut Self {
        if let Ok(v) = u8::try_from(v) {
            self.raw(&[b'K', v])
        } else if let Ok(v) = u16::try_from(v) {
            self.bytes.push(b'M');
            self.raw(&v.to_le_bytes())
        } else {
            self.bytes.push(b'J');
            let v = v as i32;
            self.raw(&v.to_le_bytes())
        }
    }

    /// A tuple of ints (`EMPTY_TUPLE`, `TUPLE1`-`TUPLE3`, or `MARK … TUPLE`).
    pub fn int_tuple(&mut self, v: &[usize]) -> &mut Self {
        if v.len() > 3 {
            self.mark();
        }
        for &d in v {
            self.int(d as i64);
        }
        match v.len() {
            0 => self.raw(b")"),
            1 => self.raw(&[0x85]),
            2 => self.raw(&[0x86]),
            3 => self.raw(&[0x87]),
            _ => self.raw(b"t"),
        };
        self.put()
    }

    /// `collections.OrderedDict()`, empty (`GLOBAL`, `EMPTY_TUPLE`, `REDUCE`).
    pub fn ordered_dict(&mut self) -> &mut Self {
        self.global("collections", "OrderedDict");
        self.raw(b")R");
        self.put()
    }

    /// A tensor: `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, False,
    /// OrderedDict())`, its storage `('storage', torch.<class>, key, 'cpu', numel)`.
    #[allow(clippy::too_many_arguments)]
    pub fn tensor(
        &mut self,
        class: &str,
        key: &str,
        numel: usize,
        offset: usize,
        size: &[usize],
        stride: &[usize],
    ) -> &mut Self {
        self.global("torch._utils", "_rebuild_tensor_v2");
        self.mark();
        self.mark();
        self.str("storage");
        self.global("torch", class);
        self.str(key);
        self.str("cpu");
        self.int(numel as i64);
        self.raw(b"t");
        self.put();
        self.raw(b"Q");
        self.int(offset as i64);
        self.int_tuple(size);
        self.int_tuple(stride);
        self.raw(&[0x89]);
        self.ordered_dict();
        self.raw(b"t");
        self.put();
        self.raw(b"R");
        self.put()
    }

    /// A contiguous float32 tensor of `size` over all of storage `key`.
    pub fn f32_tensor(&mut self, key: &str, size: &[usize]) -> &mut Self {
        let numel = size.iter().product();
        self.tensor(
            "FloatStorage",
            key,
            numel,
            0,
            size,
            &contiguous_stride(size),
        )
    }

    /// `torch._utils._rebuild_parameter(<the tensor pushed by f>, True, OrderedDict())`.
    pub fn parameter(&mut self, f: impl FnOnce(&mut Self)) -> &mut Self {
        self.global("torch._utils", "_rebuild_parameter");
        self.mark();
        f(self);
        self.raw(&[0x88]);
        self.ordered_dict();
        self.raw(b"t");
        self.put();
        self.raw(b"R");
        self.put()
    }

    /// `STOP`, and the pickle's bytes.
    pub fn finish(&mut self) -> Vec<u8> {
        self.raw(b".");
        std::mem::take(&mut self.bytes)
    }
}

/// The C-order (row-major) strides of `size`, in elements.
pub fn contiguous_stride(size: &[usize]) -> Vec<usize> {
    let mut stride = vec![1; size.len()];
    for d in (0..size.len().saturating_sub(1)).rev() {
        stride[d] = stride[d + 1] * size[d + 1];
    }
    stride
}

/// The little-endian bytes of `values`, as a float32 storage is stored.
pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The pickle of a state_dict (`OrderedDict` of name → contiguous float32 tensor, storage keys
/// `"0"`, `"1"`, … in order).
pub fn state_dict_pickle(tensors: &[(&str, &[usize])]) -> Vec<u8> {
    let mut p = Pickler::new();
    p.ordered_dict().mark();
    for (i, (name, size)) in tensors.iter().enumerate() {
        p.str(name).f32_tensor(&i.to_string(), size);
    }
    p.raw(b"u").finish()
}

/// A module's parameters for [`module_pickle`]: name and size of each, in order.
pub type Params<'a> = &'a [(&'a str, &'a [usize])];

/// The pickle of a whole `nn.Module` (`torch.save(net)`): an object of class `__main__.Net`,
/// made by `copyreg._reconstructor`, whose `_modules` are `layers` in order, each a module with
/// `_parameters` (`weight`, `bias`, … as given, storage keys `"0"`, `"1"`, … in order).
pub fn module_pickle(layers: &[(&str, Params<'_>)]) -> Vec<u8> {
    fn module_start(p: &mut Pickler, class: &str) {
        p.global("copyreg", "_reconstructor").mark();
        p.global("__main__", class)
            .global("__builtin__", "object")
            .raw(b"N")
            .raw(b"t")
            .put()
            .raw(b"R")
            .put();
        p.raw(b"}").put().mark();
        p.str("training").raw(&[0x88]);
    }
    let mut p = Pickler::new();
    module_start(&mut p, "Net");
    p.str("_parameters").ordered_dict();
    p.str("_buffers").ordered_dict();
    p.str("_modules").ordered_dict().mark();
    let mut key = 0;
    for (name, params) in layers {
        p.str(name);
        module_start(&mut p, "Conv2d");
        p.str("_parameters").ordered_dict().mark();
        for (param, size) in *params {
            p.str(param);
            p.parameter(|p| {
                p.f32_tensor(&key.to_string(), size);
            });
            key += 1;
        }
        p.raw(b"u");
        p.str("_buffers").ordered_dict();
        p.str("_modules").ordered_dict();
        p.raw(b"ub");
    }
    p.raw(b"u"); // the top module's _modules
    p.raw(b"ub").finish()
}

/// A `torch.save` zip archive: `FOLDER/data.pkl`, `FOLDER/byteorder` and each storage as
/// `FOLDER/data/KEY`, all stored (uncompressed).
pub fn checkpoint_zip(folder: &str, pickle: &[u8], storages: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let stored =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    let mut add = |name: String, bytes: &[u8]| {
        zip.start_file(name, stored).expect("zip entry");
        zip.write_all(bytes).expect("zip write");
    };
    add(format!("{folder}/data.pkl"), pickle);
    add(format!("{folder}/byteorder"), b"little");
    for (key, bytes) in storages {
        add(format!("{folder}/data/{key}"), bytes);
    }
    add(format!("{folder}/version"), b"3\n");
    zip.finish().expect("zip finish").into_inner()
}
