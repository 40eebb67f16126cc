//! PyTorch checkpoints (`torch.save`, the zip format of PyTorch 1.6 and later) read as named
//! float32 tensors, without Python.
//!
//! Such a file is a zip archive of stored (uncompressed) entries under one top folder `P/`
//! (`archive/`, or the name the file was saved under): `P/data.pkl`, a pickle of the saved
//! object in which every tensor's storage is a persistent id, `P/data/KEY`, each storage's raw
//! little-endian bytes, and optionally `P/byteorder` (`little`). The pickle is read by
//! [`pickle`], which runs nothing; this module interprets what it records:
//!
//! - a **state_dict** (`collections.OrderedDict` or a dict of name → tensor), its entries in
//!   order;
//! - a **whole `nn.Module`** (`torch.save(net)`), whose state is its `__dict__`: its
//!   `_parameters` (then its persistent `_buffers`) under the module's prefix, then each of its
//!   `_modules` in order, under `prefix.name.`; the names and the order of the module's own
//!   `state_dict()`;
//! - a **tensor** is `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, …)`, a
//!   parameter `torch._utils._rebuild_parameter(tensor, …)`; the storage's persistent id is
//!   `('storage', torch.FloatStorage, KEY, location, numel)`.
//!
//! Each tensor is copied out of its storage as a C-order (row-major) array of its `size`,
//! following its `stride` and `offset` (in elements), so a transposed or sliced view reads as
//! what it shows; a view with more elements than its storage (an expanded, stride-0 tensor) is
//! refused. Only float32 storages are converted, value for value; any other dtype is an error
//! naming the tensor. Sizes are bounded ([`MAX_PICKLE_BYTES`], [`MAX_TENSOR_ELEMENTS`],
//! [`MAX_MODULE_VISITS`]) and every fault is a [`TorchError`], never a panic.

#[doc(hidden)]
pub mod fixture;
pub mod pickle;

use pickle::{Node, Pickle, PickleError, Value};
use std::collections::HashMap;
use std::io::{Cursor, Read};

/// The largest `data.pkl`, bytes: 64 MiB (a checkpoint's pickle holds names and shapes, not
/// values; GG-CNN's is a few KB).
pub const MAX_PICKLE_BYTES: u64 = 64 << 20;

/// The most elements one tensor may have: 2^28 (1 GiB of float32).
pub const MAX_TENSOR_ELEMENTS: usize = 1 << 28;

/// The most modules visited while walking a whole pickled `nn.Module` (shared or cyclic
/// submodules in a hostile file are cut off here).
pub const MAX_MODULE_VISITS: usize = 100_000;

/// How deep submodules may nest.
pub const MAX_MODULE_DEPTH: usize = 64;

/// A named float32 tensor: C-order (row-major) values of `shape`.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTensor {
    /// The state_dict key, e.g. `conv1.weight`.
    pub name: String,
    /// The dimensions, outermost first.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values, row-major.
    pub values: Vec<f32>,
}

/// Why a file could not be read as a PyTorch checkpoint.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TorchError {
    /// Not a `torch.save` zip archive at all.
    #[error("not a PyTorch checkpoint: {0}")]
    NotTorch(String),
    /// The archive's `data.pkl` is not a pickle this reader can load.
    #[error("{entry}: {source}")]
    Pickle {
        /// The pickle's entry in the archive.
        entry: String,
        /// What the unpickler said.
        #[source]
        source: PickleError,
    },
    /// The pickle loads but does not hold a state_dict or a module of tensors.
    #[error("{0}")]
    Structure(String),
    /// One tensor cannot be converted.
    #[error("tensor `{name}`: {reason}")]
    Tensor {
        /// The tensor's state_dict key.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// Reads the float32 tensors of a `torch.save` file held in `bytes`, in state_dict order.
pub fn read_checkpoint(bytes: &[u8]) -> Result<Vec<NamedTensor>, TorchError> {
    let mut archive = open(bytes)?;
    let prefix = top_folder(&mut archive)?;
    if let Some(order) = read_small(&mut archive, &format!("{prefix}/byteorder"))? {
        let order = String::from_utf8_lossy(&order);
        if order.trim() != "little" {
            return Err(TorchError::NotTorch(format!(
                "{prefix}/byteorder says {:?}: only little-endian checkpoints are read",
                order.trim()
            )));
        }
    }
    let entry = format!("{prefix}/data.pkl");
    let pkl = read_small(&mut archive, &entry)?
        .ok_or_else(|| TorchError::NotTorch(format!("no {entry} in the archive")))?;
    let pickle = Pickle::load(&pkl).map_err(|source| TorchError::Pickle {
        entry: entry.clone(),
        source,
    })?;
    let refs = tensor_refs(&pickle)?;
    let mut storages = Storages {
        archive,
        prefix,
        read: HashMap::new(),
    };
    let mut names = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(refs.len());
    for (name, tensor) in refs {
        if !names.insert(name.clone()) {
            return Err(TorchError::Structure(format!(
                "the tensor name `{name}` appears twice"
            )));
        }
        let t = materialize(&pickle, &mut storages, &name, &tensor)?;
        out.push(t);
    }
    Ok(out)
}

type Archive<'a> = zip::ZipArchive<Cursor<&'a [u8]>>;

fn open(bytes: &[u8]) -> Result<Archive<'_>, TorchError> {
    // The legacy format (before PyTorch 1.6) is a bare pickle starting with PROTO 2.
    if bytes.starts_with(&[0x80, 0x02, 0x8a]) {
        return Err(TorchError::NotTorch(
            "this is the legacy torch.save format (PyTorch before 1.6), which is not read: \
             load it and save it again with a newer PyTorch"
                .into(),
        ));
    }
    zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| TorchError::NotTorch(format!("not a zip archive ({e})")))
}

/// The archive's one top folder holding a `data.pkl`.
fn top_folder(archive: &mut Archive<'_>) -> Result<String, TorchError> {
    let mut found = Vec::new();
    for name in archive.file_names() {
        let name = name.map_err(|e| TorchError::NotTorch(format!("a bad entry name ({e})")))?;
        if let Some(prefix) = name.strip_suffix("/data.pkl")
            && !prefix.is_empty()
            && !prefix.contains('/')
        {
            found.push(prefix.to_owned());
        }
    }
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(TorchError::NotTorch(
            "a zip archive without a FOLDER/data.pkl entry".into(),
        )),
        _ => Err(TorchError::NotTorch(format!(
            "a zip archive with {} FOLDER/data.pkl entries ({})",
            found.len(),
            found.join(", ")
        ))),
    }
}

/// The bytes of entry `name` (at most [`MAX_PICKLE_BYTES`]), `None` if there is none.
fn read_small(archive: &mut Archive<'_>, name: &str) -> Result<Option<Vec<u8>>, TorchError> {
    read_entry(archive, name, MAX_PICKLE_BYTES)
}

/// The bytes of entry `name` (at most `limit`), `None` if there is none.
fn read_entry(
    archive: &mut Archive<'_>,
    name: &str,
    limit: u64,
) -> Result<Option<Vec<u8>>, TorchError> {
    let mut file = match archive.by_name(name) {
        Ok(f) => f,
        Err(zip::result::ZipError::FileNotFound) => return Ok(None),
        Err(e) => return Err(TorchError::NotTorch(format!("{name}: {e}"))),
    };
    let size = file.size();
    if size > limit {
        return Err(TorchError::NotTorch(format!(
            "{name} is {size} bytes, more than the {limit} read"
        )));
    }
    // What an entry declares is not trusted for the allocation: the vector grows as it reads.
    let mut out = Vec::with_capacity(size.min(1 << 20) as usize);
    (&mut file)
        .take(limit)
        .read_to_end(&mut out)
        .map_err(|e| TorchError::NotTorch(format!("{name}: cannot read ({e})")))?;
    Ok(Some(out))
}

/// The storages read so far, by key.
struct Storages<'a> {
    archive: Archive<'a>,
    prefix: String,
    read: HashMap<String, Vec<u8>>,
}

impl Storages<'_> {
    fn get(&mut self, key: &str, tensor: &str) -> Result<&[u8], TorchError> {
        if !self.read.contains_key(key) {
            let entry = format!("{}/data/{key}", self.prefix);
            let limit = 4 * MAX_TENSOR_ELEMENTS as u64;
            let bytes = read_entry(&mut self.archive, &entry, limit)?.ok_or_else(|| {
                TorchError::Tensor {
                    name: tensor.to_owned(),
                    reason: format!("its storage {entry} is not in the archive"),
                }
            })?;
            self.read.insert(key.to_owned(), bytes);
        }
        Ok(&self.read[key])
    }
}

/// The `(name, tensor value)` pairs of the checkpoint, in state_dict order.
fn tensor_refs(p: &Pickle) -> Result<Vec<(String, Value)>, TorchError> {
    let root = p.root();
    if is_module(p, root) {
        let mut out = Vec::new();
        let mut visits = 0;
        walk_module(p, root, "", 0, &mut visits, &mut out)?;
        return Ok(out);
    }
    if let Some(entries) = p.entries(root)
        && !entries.is_empty()
    {
        let mut out = Vec::with_capacity(entries.len());
        for (k, v) in entries {
            let Some(name) = k.as_str() else {
                return Err(TorchError::Structure(format!(
                    "a state_dict key is {}, not a string",
                    p.describe(k)
                )));
            };
            if tensor_of(p, v).is_none() {
                return Err(TorchError::Structure(format!(
                    "the checkpoint is a {}, and `{name}` is a {}, not a tensor: a state_dict \
                     or a whole nn.Module is read",
                    p.describe(root),
                    p.describe(v)
                )));
            }
            out.push((name.to_owned(), v.clone()));
        }
        return Ok(out);
    }
    Err(TorchError::Structure(format!(
        "the checkpoint holds a {}, not a state_dict or an nn.Module",
        p.describe(root)
    )))
}

/// Whether `v` is a pickled `nn.Module`: an object whose state has `_parameters` and
/// `_modules`.
fn is_module(p: &Pickle, v: &Value) -> bool {
    p.object(v)
        .and_then(|o| o.state.as_ref())
        .is_some_and(|s| p.get(s, "_parameters").is_some() && p.get(s, "_modules").is_some())
}

/// Appends a module's tensors (parameters, persistent buffers, then submodules) to `out`.
fn walk_module(
    p: &Pickle,
    module: &Value,
    prefix: &str,
    depth: usize,
    visits: &mut usize,
    out: &mut Vec<(String, Value)>,
) -> Result<(), TorchError> {
    *visits += 1;
    if *visits > MAX_MODULE_VISITS || depth > MAX_MODULE_DEPTH {
        return Err(TorchError::Structure(format!(
            "the module tree is deeper than {MAX_MODULE_DEPTH} or has more than \
             {MAX_MODULE_VISITS} modules (at `{prefix}`)"
        )));
    }
    let Some(state) = p.object(module).and_then(|o| o.state.as_ref()) else {
        return Err(TorchError::Structure(format!(
            "submodule `{prefix}` is a {}, not an nn.Module",
            p.describe(module)
        )));
    };
    let non_persistent = string_set(p, p.get(state, "_non_persistent_buffers_set"));
    for (field, skip) in [("_parameters", &Vec::new()), ("_buffers", &non_persistent)] {
        let Some(dict) = p.get(state, field) else {
            continue;
        };
        for (k, v) in p.entries(dict).unwrap_or(&[]) {
            let name = k.as_str().ok_or_else(|| {
                TorchError::Structure(format!("a {field} key of `{prefix}` is not a string"))
            })?;
            if *v == Value::None || skip.iter().any(|s| s == name) {
                continue;
            }
            if tensor_of(p, v).is_none() {
                return Err(TorchError::Structure(format!(
                    "`{prefix}{name}` in {field} is a {}, not a tensor",
                    p.describe(v)
                )));
            }
            out.push((format!("{prefix}{name}"), v.clone()));
        }
    }
    if let Some(children) = p.get(state, "_modules") {
        for (k, child) in p.entries(children).unwrap_or(&[]) {
            let name = k.as_str().ok_or_else(|| {
                TorchError::Structure(format!("a _modules key of `{prefix}` is not a string"))
            })?;
            if *child == Value::None {
                continue;
            }
            walk_module(
                p,
                child,
                &format!("{prefix}{name}."),
                depth + 1,
                visits,
                out,
            )?;
        }
    }
    Ok(())
}

/// The strings of a pickled `set` (`builtins.set([...])` or `EMPTY_SET` + `ADDITEMS`).
fn string_set(p: &Pickle, v: Option<&Value>) -> Vec<String> {
    let Some(v) = v else { return Vec::new() };
    let items = match p.node(v) {
        Some(Node::List(items)) | Some(Node::Tuple(items)) => items.as_slice(),
        Some(Node::Object(o)) => p
            .sequence(&o.args)
            .and_then(|a| a.first())
            .and_then(|l| p.sequence(l))
            .unwrap_or(&[]),
        _ => &[],
    };
    items
        .iter()
        .filter_map(|s| s.as_str().map(str::to_owned))
        .collect()
}

/// The arguments of `_rebuild_tensor_v2` for a tensor or a parameter value.
fn tensor_of<'a>(p: &'a Pickle, v: &Value) -> Option<&'a [Value]> {
    let o = p.object(v)?;
    if o.callable.is_global("torch._utils", "_rebuild_tensor_v2") {
        return p.sequence(&o.args);
    }
    if o.callable.is_global("torch._utils", "_rebuild_parameter")
        || o.callable
            .is_global("torch._utils", "_rebuild_parameter_with_state")
    {
        let inner = p.sequence(&o.args)?.first()?;
        let inner = p.object(inner)?;
        if inner
            .callable
            .is_global("torch._utils", "_rebuild_tensor_v2")
        {
            return p.sequence(&inner.args);
        }
    }
    None
}

/// The bytes per element of a storage class, and whether this reader converts it.
fn storage_dtype(class: &str) -> Option<(&'static str, usize)> {
    Some(match class {
        "FloatStorage" => ("float32", 4),
        "DoubleStorage" => ("float64", 8),
        "HalfStorage" => ("float16", 2),
        "BFloat16Storage" => ("bfloat16", 2),
        "LongStorage" => ("int64", 8),
        "IntStorage" => ("int32", 4),
        "ShortStorage" => ("int16", 2),
        "CharStorage" => ("int8", 1),
        "ByteStorage" => ("uint8", 1),
        "BoolStorage" => ("bool", 1),
        _ => return None,
    })
}

/// A list of non-negative integers (a tensor's size or stride).
fn dims(p: &Pickle, v: &Value) -> Option<Vec<usize>> {
    p.sequence(v)?
        .iter()
        .map(|d| d.as_int().and_then(|d| usize::try_from(d).ok()))
        .collect()
}

/// Copies one tensor out of its storage.
fn materialize(
    p: &Pickle,
    storages: &mut Storages<'_>,
    name: &str,
    tensor: &Value,
) -> Result<NamedTensor, TorchError> {
    let bad = |reason: String| TorchError::Tensor {
        name: name.to_owned(),
        reason,
    };
    let args = tensor_of(p, tensor).ok_or_else(|| bad("not a tensor".into()))?;
    if args.len() < 4 {
        return Err(bad(format!(
            "_rebuild_tensor_v2 with {} arguments (storage, offset, size, stride expected)",
            args.len()
        )));
    }
    let pid = match p.node(&args[0]) {
        Some(Node::Persistent(pid)) => pid,
        _ => {
            return Err(bad(format!(
                "its storage is a {}, not a persistent id",
                p.describe(&args[0])
            )));
        }
    };
    let fields = p
        .sequence(pid)
        .filter(|f| f.len() >= 5 && f[0].as_str() == Some("storage"))
        .ok_or_else(|| {
            bad("its storage id is not ('storage', type, key, location, numel)".into())
        })?;
    let class = match &fields[1] {
        Value::Global { module, name } if &**module == "torch" => name.to_string(),
        other => return Err(bad(format!("storage type {}", p.describe(other)))),
    };
    let Some((dtype, width)) = storage_dtype(&class) else {
        return Err(bad(format!("unknown storage type torch.{class}")));
    };
    if dtype != "float32" {
        return Err(bad(format!(
            "its dtype is {dtype} (torch.{class}); only float32 tensors are converted"
        )));
    }
    let key = fields[2]
        .as_str()
        .filter(|k| !k.is_empty() && !k.contains('/') && !k.contains(".."))
        .ok_or_else(|| bad(format!("storage key {}", p.describe(&fields[2]))))?
        .to_owned();
    let offset = args[1]
        .as_int()
        .and_then(|o| usize::try_from(o).ok())
        .ok_or_else(|| bad(format!("storage offset {}", p.describe(&args[1]))))?;
    let shape = dims(p, &args[2]).ok_or_else(|| bad(format!("size {}", p.describe(&args[2]))))?;
    let stride =
        dims(p, &args[3]).ok_or_else(|| bad(format!("stride {}", p.describe(&args[3]))))?;
    if stride.len() != shape.len() {
        return Err(bad(format!(
            "size {shape:?} and stride {stride:?} differ in length"
        )));
    }
    let count = shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .filter(|&n| n <= MAX_TENSOR_ELEMENTS)
        .ok_or_else(|| {
            bad(format!(
                "size {shape:?} has more than {MAX_TENSOR_ELEMENTS} elements"
            ))
        })?;
    let storage = storages.get(&key, name)?;
    let numel = storage.len() / width;
    // A view may not hold more elements than its storage (an expanded, stride-0 tensor could,
    // and a hostile file would make gigabytes of a few bytes that way).
    if count > numel {
        return Err(bad(format!(
            "size {shape:?} has {count} elements, more than its storage's {numel} (an expanded \
             view: save the tensor with .contiguous())"
        )));
    }
    let values = if count == 0 {
        Vec::new()
    } else {
        // The last element the view reaches must lie inside the storage.
        let last = shape
            .iter()
            .zip(&stride)
            .try_fold(offset, |acc, (&d, &s)| {
                (d - 1).checked_mul(s).and_then(|x| acc.checked_add(x))
            })
            .filter(|&last| last < numel)
            .ok_or_else(|| {
                bad(format!(
                    "offset {offset}, size {shape:?} and stride {stride:?} reach past its \
                     storage of {numel} elements"
                ))
            })?;
        debug_assert!(last < numel);
        gather(storage, offset, &shape, &stride, count)
    };
    Ok(NamedTensor {
        name: name.to_owned(),
        shape,
        values,
    })
}

/// The float32 elements of a strided view, in C order; every index was checked to lie in
/// `storage`.
fn gather(
    storage: &[u8],
    offset: usize,
    shape: &[usize],
    stride: &[usize],
    count: usize,
) -> Vec<f32> {
    let at = |i: usize| {
        let b = &storage[4 * i..4 * i + 4];
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    };
    let mut out = Vec::with_capacity(count);
    let mut index = vec![0usize; shape.len()];
    let mut pos = offset;
    for _ in 0..count {
        out.push(at(pos));
        // Advance the multi-index, innermost dimension first.
        for d in (0..shape.len()).rev() {
            index[d] += 1;
            pos += stride[d];
            if index[d] < shape[d] {
                break;
            }
            pos -= stride[d] * shape[d];
            index[d] = 0;
        }
    }
    out
}

#[cfg(test)]
mod tests;
