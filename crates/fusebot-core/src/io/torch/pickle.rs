//! A small unpickler: the subset of Python's pickle protocol (versions 2 to 5) that `torch.save`
//! writes in a checkpoint's `data.pkl`.
//!
//! Nothing is executed: `GLOBAL` only names a callable and `REDUCE` / `NEWOBJ` record a call
//! ([`Object`]) for the caller to interpret ([`super`] knows the few torch callables). Compound
//! values (tuples, lists, dicts, objects, persistent ids) live in an arena of [`Node`]s and a
//! [`Value`] refers to them by index, so the memo (`BINPUT`/`BINGET`) shares a node the way
//! Python shares an object: a dict filled by `SETITEMS` after it was memoized is seen filled
//! wherever it is fetched, and fetching a large value again costs nothing.
//!
//! Hostile input fails with a [`PickleError`] naming the byte offset and the opcode, never a
//! panic: every length is checked against the bytes left before anything is allocated, and
//! every opcode adds at most a few values, so the arena, the stack and the memo are bounded by
//! the input's length (the caller bounds that; see [`super::MAX_PICKLE_BYTES`]).

use std::collections::HashMap;
use std::rc::Rc;

/// Why a pickle could not be read: where (byte offset into the pickle) and what.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("pickle byte {offset}: {reason}")]
pub struct PickleError {
    /// The offset of the opcode at fault, bytes from the start of the pickle.
    pub offset: usize,
    /// What was wrong.
    pub reason: String,
}

/// The index of a [`Node`] in a [`Pickle`]'s arena.
pub type NodeId = usize;

/// One pickled value. Scalars are held inline; compound values are [`Node`]s in the arena.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// `True` or `False`.
    Bool(bool),
    /// An integer that fits in 64 bits (larger ones are refused).
    Int(i64),
    /// A float (`BINFLOAT`, an IEEE double).
    Float(f64),
    /// A `str`.
    Str(Rc<str>),
    /// A `bytes`.
    Bytes(Rc<[u8]>),
    /// A global name (`GLOBAL` / `STACK_GLOBAL`): a class or function, never resolved.
    Global {
        /// The module, e.g. `torch._utils`.
        module: Rc<str>,
        /// The name inside it, e.g. `_rebuild_tensor_v2`.
        name: Rc<str>,
    },
    /// A compound value in the arena.
    Node(NodeId),
}

impl Value {
    /// The string, if this is a `str`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The integer, if this is an `int`.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// Whether this is the global `module.name`.
    pub fn is_global(&self, module: &str, name: &str) -> bool {
        matches!(self, Value::Global { module: m, name: n } if &**m == module && &**n == name)
    }
}

/// A compound value.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// A tuple (also a frozenset).
    Tuple(Vec<Value>),
    /// A list (also a set: `EMPTY_SET` / `ADDITEMS`).
    List(Vec<Value>),
    /// A dict, in insertion order.
    Dict(Vec<(Value, Value)>),
    /// The result of a call, recorded instead of made.
    Object(Object),
    /// What `BINPERSID` asked the loader for (in torch: a storage's description).
    Persistent(Value),
}

/// A call `callable(*args)` (`REDUCE`, or `NEWOBJ`: `cls.__new__(cls, *args)`), with what the
/// pickle did to its result afterwards.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// The callable (usually a [`Value::Global`]).
    pub callable: Value,
    /// The argument tuple.
    pub args: Value,
    /// Items added by `APPEND(S)` (a list subclass).
    pub items: Vec<Value>,
    /// Entries added by `SETITEM(S)` (a dict subclass such as `collections.OrderedDict`).
    pub entries: Vec<(Value, Value)>,
    /// The state given by `BUILD` (`__setstate__`, or the instance `__dict__`).
    pub state: Option<Value>,
}

/// A loaded pickle: the arena and the root value (what `STOP` returned).
#[derive(Debug, Clone, PartialEq)]
pub struct Pickle {
    nodes: Vec<Node>,
    root: Value,
}

impl Pickle {
    /// Reads one pickle from `bytes` (bytes after its `STOP` are ignored).
    pub fn load(bytes: &[u8]) -> Result<Self, PickleError> {
        Machine::new(bytes).run()
    }

    /// The value the pickle returns.
    pub fn root(&self) -> &Value {
        &self.root
    }

    /// The node `value` refers to, if it is a [`Value::Node`].
    pub fn node(&self, value: &Value) -> Option<&Node> {
        match value {
            Value::Node(id) => self.nodes.get(*id),
            _ => None,
        }
    }

    /// The elements of a tuple or list value.
    pub fn sequence(&self, value: &Value) -> Option<&[Value]> {
        match self.node(value)? {
            Node::Tuple(v) | Node::List(v) => Some(v),
            _ => None,
        }
    }

    /// The call `value` records, if it is an [`Object`].
    pub fn object(&self, value: &Value) -> Option<&Object> {
        match self.node(value)? {
            Node::Object(o) => Some(o),
            _ => None,
        }
    }

    /// The key-value entries of a dict, or of a dict-like [`Object`] (`OrderedDict`).
    pub fn entries(&self, value: &Value) -> Option<&[(Value, Value)]> {
        match self.node(value)? {
            Node::Dict(e) => Some(e),
            Node::Object(o) => Some(&o.entries),
            _ => None,
        }
    }

    /// The value under the string key `key` of a dict or dict-like object.
    pub fn get<'a>(&'a self, value: &Value, key: &str) -> Option<&'a Value> {
        self.entries(value)?
            .iter()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
    }

    /// A short description of a value for error messages (`dict with keys [a, b]`, `int 3`).
    pub fn describe(&self, value: &Value) -> String {
        match value {
            Value::None => "None".into(),
            Value::Bool(b) => format!("bool {b}"),
            Value::Int(i) => format!("int {i}"),
            Value::Float(f) => format!("float {f}"),
            Value::Str(s) => format!("str {s:?}"),
            Value::Bytes(b) => format!("{} bytes", b.len()),
            Value::Global { module, name } => format!("global {module}.{name}"),
            Value::Node(_) => match self.node(value) {
                Some(Node::Tuple(v)) => format!("tuple of {}", v.len()),
                Some(Node::List(v)) => format!("list of {}", v.len()),
                Some(Node::Dict(e)) => format!("dict with keys [{}]", self.keys(e)),
                Some(Node::Object(o)) => {
                    let what = match &o.callable {
                        Value::Global { module, name } => format!("{module}.{name}"),
                        other => self.describe(other),
                    };
                    if o.entries.is_empty() {
                        format!("object made by {what}")
                    } else {
                        format!("{what} with keys [{}]", self.keys(&o.entries))
                    }
                }
                Some(Node::Persistent(_)) => "persistent id".into(),
                None => "dangling reference".into(),
            },
        }
    }

    /// The first few keys of `entries`, for [`Pickle::describe`].
    fn keys(&self, entries: &[(Value, Value)]) -> String {
        let mut keys: Vec<String> = entries
            .iter()
            .take(8)
            .map(|(k, _)| match k.as_str() {
                Some(s) => s.to_owned(),
                None => self.describe(k),
            })
            .collect();
        if entries.len() > 8 {
            keys.push(format!("… {} more", entries.len() - 8));
        }
        keys.join(", ")
    }
}

/// The pickle virtual machine's state while loading.
struct Machine<'a> {
    bytes: &'a [u8],
    /// The next byte to read.
    pos: usize,
    /// The offset of the opcode being run, for errors.
    op_at: usize,
    stack: Vec<Value>,
    /// Stack lengths at each `MARK`.
    marks: Vec<usize>,
    memo: HashMap<u32, Value>,
    nodes: Vec<Node>,
}

impl<'a> Machine<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            pos: 0,
            op_at: 0,
            stack: Vec::new(),
            marks: Vec::new(),
            memo: HashMap::new(),
            nodes: Vec::new(),
        }
    }

    fn err<T>(&self, reason: impl Into<String>) -> Result<T, PickleError> {
        Err(PickleError {
            offset: self.op_at,
            reason: reason.into(),
        })
    }

    /// The next `n` bytes of the opcode's argument.
    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        let bytes = self.bytes;
        match self
            .pos
            .checked_add(n)
            .and_then(|end| bytes.get(self.pos..end))
        {
            Some(s) => {
                self.pos += n;
                Ok(s)
            }
            None => self.err(format!(
                "the pickle ends inside an opcode's argument ({n} bytes wanted, {} left)",
                bytes.len() - self.pos.min(bytes.len())
            )),
        }
    }

    fn take_array<const N: usize>(&mut self) -> Result<[u8; N], PickleError> {
        let s = self.take(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    /// A length field: checked against what is left before anything is allocated.
    fn take_len(&mut self, len: u64) -> Result<&'a [u8], PickleError> {
        let left = (self.bytes.len() - self.pos) as u64;
        if len > left {
            return self.err(format!(
                "a length of {len} bytes runs past the end ({left} left)"
            ));
        }
        self.take(len as usize)
    }

    /// A newline-terminated line (`GLOBAL`'s module and name).
    fn take_line(&mut self) -> Result<&'a str, PickleError> {
        let rest = &self.bytes[self.pos..];
        let Some(end) = rest.iter().position(|&b| b == b'\n') else {
            return self.err("a GLOBAL name has no terminating newline");
        };
        let line = &rest[..end];
        self.pos += end + 1;
        std::str::from_utf8(line).or_else(|_| self.err("a GLOBAL name is not UTF-8"))
    }

    fn text(&self, bytes: &[u8]) -> Result<Rc<str>, PickleError> {
        match std::str::from_utf8(bytes) {
            Ok(s) => Ok(Rc::from(s)),
            Err(e) => self.err(format!("a string is not UTF-8: {e}")),
        }
    }

    fn push_node(&mut self, node: Node) {
        self.nodes.push(node);
        self.stack.push(Value::Node(self.nodes.len() - 1));
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        self.top()?;
        // `top` found a value above the last MARK.
        Ok(self.stack.pop().unwrap_or(Value::None))
    }

    fn top(&self) -> Result<&Value, PickleError> {
        let floor = self.marks.last().copied().unwrap_or(0);
        if self.stack.len() <= floor {
            return self.err("the stack is empty (or only a MARK is left)");
        }
        self.stack
            .last()
            .map_or_else(|| self.err("the stack is empty"), Ok)
    }

    /// Everything pushed since the last `MARK`, which is removed.
    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let Some(mark) = self.marks.pop() else {
            return self.err("no MARK to pop to");
        };
        Ok(self.stack.split_off(mark))
    }

    fn memo_put(&mut self, key: u32) -> Result<(), PickleError> {
        let v = self.top()?.clone();
        self.memo.insert(key, v);
        Ok(())
    }

    fn memo_get(&mut self, key: u32) -> Result<(), PickleError> {
        match self.memo.get(&key) {
            Some(v) => {
                self.stack.push(v.clone());
                Ok(())
            }
            None => self.err(format!("memo key {key} was never stored")),
        }
    }

    /// The node a value refers to, mutably, for `SETITEM(S)`, `APPEND(S)` and `BUILD`.
    fn node_mut(&mut self, v: &Value) -> Result<&mut Node, PickleError> {
        match v {
            Value::Node(id) if *id < self.nodes.len() => Ok(&mut self.nodes[*id]),
            other => {
                let what = format!("{other:?}");
                self.err(format!("expected a container, found {what}"))
            }
        }
    }

    /// Adds key-value pairs to the dict (or dict-like object) at `target`.
    fn set_items(&mut self, target: &Value, pairs: Vec<Value>) -> Result<(), PickleError> {
        if !pairs.len().is_multiple_of(2) {
            return self.err("SETITEMS with an odd number of values");
        }
        let mut it = pairs.into_iter();
        let mut kv = Vec::new();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            kv.push((k, v));
        }
        match self.node_mut(target)? {
            Node::Dict(e) => e.extend(kv),
            Node::Object(o) => o.entries.extend(kv),
            _ => return self.err("SETITEM(S) on something that is not a dict"),
        }
        Ok(())
    }

    /// Appends to the list (or list-like object) at `target`.
    fn append(&mut self, target: &Value, items: Vec<Value>) -> Result<(), PickleError> {
        match self.node_mut(target)? {
            Node::List(l) => l.extend(items),
            Node::Object(o) => o.items.extend(items),
            _ => return self.err("APPEND(S) on something that is not a list"),
        }
        Ok(())
    }

    fn call(&mut self, callable: Value, args: Value) {
        self.push_node(Node::Object(Object {
            callable,
            args,
            items: Vec::new(),
            entries: Vec::new(),
            state: None,
        }));
    }

    fn run(mut self) -> Result<Pickle, PickleError> {
        loop {
            self.op_at = self.pos;
            let Some(&op) = self.bytes.get(self.pos) else {
                return self.err("the pickle ends without STOP");
            };
            self.pos += 1;
            match op {
                // PROTO
                0x80 => {
                    let v = self.take_array::<1>()?[0];
                    if !(2..=5).contains(&v) {
                        return self.err(format!("pickle protocol {v} (2 to 5 are read)"));
                    }
                }
                // FRAME: a length hint, nothing to do.
                0x95 => {
                    self.take(8)?;
                }
                b'.' => {
                    let root = self.pop()?;
                    return Ok(Pickle {
                        nodes: self.nodes,
                        root,
                    });
                }
                // GLOBAL
                b'c' => {
                    let module = Rc::from(self.take_line()?);
                    let name = Rc::from(self.take_line()?);
                    self.stack.push(Value::Global { module, name });
                }
                // STACK_GLOBAL
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(module), Value::Str(name)) => {
                            self.stack.push(Value::Global { module, name })
                        }
                        _ => return self.err("STACK_GLOBAL of something other than two strings"),
                    }
                }
                // BINPUT, LONG_BINPUT, MEMOIZE
                b'q' => {
                    let k = self.take_array::<1>()?[0];
                    self.memo_put(u32::from(k))?;
                }
                b'r' => {
                    let k = u32::from_le_bytes(self.take_array()?);
                    self.memo_put(k)?;
                }
                0x94 => {
                    let k =
                        u32::try_from(self.memo.len()).or_else(|_| self.err("the memo is full"))?;
                    self.memo_put(k)?;
                }
                // BINGET, LONG_BINGET
                b'h' => {
                    let k = self.take_array::<1>()?[0];
                    self.memo_get(u32::from(k))?;
                }
                b'j' => {
                    let k = u32::from_le_bytes(self.take_array()?);
                    self.memo_get(k)?;
                }
                // MARK
                b'(' => self.marks.push(self.stack.len()),
                // POP, POP_MARK, DUP
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.stack.push(v);
                }
                // EMPTY_DICT, EMPTY_LIST, EMPTY_TUPLE, EMPTY_SET
                b'}' => self.push_node(Node::Dict(Vec::new())),
                b']' | 0x8f => self.push_node(Node::List(Vec::new())),
                b')' => self.push_node(Node::Tuple(Vec::new())),
                // TUPLE, FROZENSET, TUPLE1-3
                b't' | 0x91 => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::Tuple(items));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push_node(Node::Tuple(items));
                }
                // LIST, DICT (with a MARK)
                b'l' => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::List(items));
                }
                b'd' => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::Dict(Vec::new()));
                    let target = self.top()?.clone();
                    self.set_items(&target, items)?;
                }
                // SETITEM, SETITEMS
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    let target = self.top()?.clone();
                    self.set_items(&target, vec![k, v])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    let target = self.top()?.clone();
                    self.set_items(&target, items)?;
                }
                // APPEND, APPENDS, ADDITEMS
                b'a' => {
                    let v = self.pop()?;
                    let target = self.top()?.clone();
                    self.append(&target, vec![v])?;
                }
                b'e' | 0x90 => {
                    let items = self.pop_mark()?;
                    let target = self.top()?.clone();
                    self.append(&target, items)?;
                }
                // REDUCE, NEWOBJ
                b'R' | 0x81 => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    self.call(callable, args);
                }
                // BUILD
                b'b' => {
                    let state = self.pop()?;
                    let target = self.top()?.clone();
                    match self.node_mut(&target)? {
                        Node::Object(o) => o.state = Some(state),
                        _ => return self.err("BUILD on something that is not an object"),
                    }
                }
                // BINPERSID
                b'Q' => {
                    let pid = self.pop()?;
                    self.push_node(Node::Persistent(pid));
                }
                // BININT, BININT1, BININT2, LONG1
                b'J' => {
                    let v = i32::from_le_bytes(self.take_array()?);
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'K' => {
                    let v = self.take_array::<1>()?[0];
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'M' => {
                    let v = u16::from_le_bytes(self.take_array()?);
                    self.stack.push(Value::Int(i64::from(v)));
                }
                0x8a => {
                    let n = usize::from(self.take_array::<1>()?[0]);
                    if n > 8 {
                        return self.err(format!("a {n}-byte integer (at most 8 are read)"));
                    }
                    let b = self.take(n)?;
                    let mut v: i64 = 0;
                    for (i, byte) in b.iter().enumerate() {
                        v |= i64::from(*byte) << (8 * i);
                    }
                    // Sign-extend from the top byte.
                    if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.stack.push(Value::Int(v));
                }
                // BINUNICODE, SHORT_BINUNICODE, BINUNICODE8
                b'X' => {
                    let n = u32::from_le_bytes(self.take_array()?);
                    let b = self.take_len(u64::from(n))?;
                    let s = self.text(b)?;
                    self.stack.push(Value::Str(s));
                }
                0x8c => {
                    let n = self.take_array::<1>()?[0];
                    let b = self.take_len(u64::from(n))?;
                    let s = self.text(b)?;
                    self.stack.push(Value::Str(s));
                }
                0x8d => {
                    let n = u64::from_le_bytes(self.take_array()?);
                    let b = self.take_len(n)?;
                    let s = self.text(b)?;
                    self.stack.push(Value::Str(s));
                }
                // SHORT_BINBYTES, BINBYTES, BINBYTES8
                b'C' => {
                    let n = self.take_array::<1>()?[0];
                    let b = self.take_len(u64::from(n))?;
                    self.stack.push(Value::Bytes(Rc::from(b)));
                }
                b'B' => {
                    let n = u32::from_le_bytes(self.take_array()?);
                    let b = self.take_len(u64::from(n))?;
                    self.stack.push(Value::Bytes(Rc::from(b)));
                }
                0x8e => {
                    let n = u64::from_le_bytes(self.take_array()?);
                    let b = self.take_len(n)?;
                    self.stack.push(Value::Bytes(Rc::from(b)));
                }
                // NEWTRUE, NEWFALSE, NONE
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'N' => self.stack.push(Value::None),
                // BINFLOAT (big-endian)
                b'G' => {
                    let v = f64::from_be_bytes(self.take_array()?);
                    self.stack.push(Value::Float(v));
                }
                other => {
                    return self.err(format!(
                        "opcode 0x{other:02x} ({}) is not one torch.save writes",
                        if other.is_ascii_graphic() {
                            format!("{:?}", other as char)
                        } else {
                            "binary".into()
                        }
                    ));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `{"a": (1, -2, "x"), "b": [True, None, 1.5]}` as protocol 2 writes it, with memo puts.
    fn small_dict() -> Vec<u8> {
        let mut p = vec![0x80, 2, b'}', b'q', 0, b'('];
        p.extend([0x8c, 1, b'a']);
        p.extend([b'K', 1, b'J']);
        p.extend((-2i32).to_le_bytes());
        p.extend([0x8c, 1, b'x', 0x87, b'q', 1]);
        p.extend([0x8c, 1, b'b', b']', b'q', 2, b'(', 0x88, b'N', b'G']);
        p.extend(1.5f64.to_be_bytes());
        p.extend([b'e', b'u', b'.']);
        p
    }

    #[test]
    fn a_small_dict_reads_back() {
        let p = Pickle::load(&small_dict()).unwrap();
        let a = p.get(p.root(), "a").unwrap();
        assert_eq!(
            p.sequence(a).unwrap(),
            &[Value::Int(1), Value::Int(-2), Value::Str(Rc::from("x"))]
        );
        let b = p.get(p.root(), "b").unwrap();
        assert_eq!(
            p.sequence(b).unwrap(),
            &[Value::Bool(true), Value::None, Value::Float(1.5)]
        );
    }

    #[test]
    fn a_memoized_dict_is_seen_filled_when_fetched_again() {
        // d = {}; memo[0] = d; d["k"] = 7; return (d, memo[0])
        let p = [
            0x80, 2, b'}', b'q', 0, 0x8c, 1, b'k', b'K', 7, b's', b'h', 0, 0x86, b'.',
        ];
        let p = Pickle::load(&p).unwrap();
        let both = p.sequence(p.root()).unwrap();
        assert_eq!(both[0], both[1]);
        assert_eq!(p.get(&both[1], "k"), Some(&Value::Int(7)));
    }

    #[test]
    fn long1_is_signed_little_endian() {
        for (bytes, want) in [
            (vec![0x8a, 0], 0i64),
            (vec![0x8a, 1, 0xff], -1),
            (vec![0x8a, 2, 0x00, 0x80], -32768),
            (vec![0x8a, 2, 0xff, 0x7f], 32767),
            (vec![0x8a, 8, 0, 0, 0, 0, 0, 0, 0, 0x80], i64::MIN),
        ] {
            let mut p = bytes.clone();
            p.push(b'.');
            assert_eq!(
                Pickle::load(&p).unwrap().root(),
                &Value::Int(want),
                "{bytes:?}"
            );
        }
    }

    #[test]
    fn reduce_and_build_are_recorded_not_run() {
        let mut p = b"\x80\x02cos\nsystem\nq\x00".to_vec();
        p.extend([0x8c, 2, b'l', b's', 0x85, b'R', b'}', b'b', b'.']);
        let p = Pickle::load(&p).unwrap();
        let o = p.object(p.root()).unwrap();
        assert!(o.callable.is_global("os", "system"));
        assert!(o.state.is_some());
    }

    fn refused(bytes: &[u8]) -> PickleError {
        match Pickle::load(bytes) {
            Ok(p) => panic!("{bytes:?} was read: {:?}", p.root()),
            Err(e) => e,
        }
    }

    #[test]
    fn hostile_pickles_are_refused_with_the_offset() {
        // A string longer than the file.
        let e = refused(&[0x80, 2, b'X', 0xff, 0xff, 0xff, 0xff, b'a']);
        assert_eq!(e.offset, 2);
        assert!(e.reason.contains("runs past the end"), "{e}");
        // BINUNICODE8 claiming 2^64 - 1 bytes.
        let e = refused(&[0x8d, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff]);
        assert!(e.reason.contains("runs past the end"), "{e}");
        // No STOP.
        assert!(refused(&small_dict()[..10]).reason.contains("ends"));
        // An empty input.
        assert!(refused(&[]).reason.contains("without STOP"));
        // STOP on an empty stack, and popping through a MARK.
        assert!(refused(b".").reason.contains("stack is empty"));
        assert!(refused(b"K\x01(0.").reason.contains("stack is empty"));
        // A memo key never stored.
        assert!(refused(b"h\x05.").reason.contains("memo key 5"));
        // An unknown opcode, an unknown protocol, a 9-byte integer.
        assert!(refused(b"I12\n.").reason.contains("opcode 0x49"));
        assert!(
            refused(&[0x80, 9, b'N', b'.'])
                .reason
                .contains("protocol 9")
        );
        assert!(
            refused(&[0x8a, 9, 0, 0, 0, 0, 0, 0, 0, 0, 0, b'.'])
                .reason
                .contains("9-byte")
        );
        // SETITEM on a tuple, APPEND on an int, BUILD on a list, odd SETITEMS.
        assert!(refused(b")K\x01K\x02s.").reason.contains("not a dict"));
        assert!(refused(b"K\x01K\x02a.").reason.contains("container"));
        assert!(refused(b"]}b.").reason.contains("not an object"));
        assert!(refused(b"}(K\x01u.").reason.contains("odd"));
        // TUPLE without a MARK, GLOBAL without a newline, invalid UTF-8.
        assert!(refused(b"K\x01t.").reason.contains("MARK"));
        assert!(refused(b"cos\nsystem").reason.contains("newline"));
        assert!(refused(&[0x8c, 1, 0xff, b'.']).reason.contains("UTF-8"));
        // STACK_GLOBAL of non-strings.
        assert!(refused(b"K\x01K\x02\x93.").reason.contains("STACK_GLOBAL"));
    }

    #[test]
    fn a_billion_laughs_costs_nothing() {
        // x = (); 60 times: x = (x, x) — 2^60 leaves if copied, 60 nodes when shared.
        let mut p = vec![b')', b'q', 0];
        for _ in 0..60 {
            p.extend([b'h', 0, b'h', 0, 0x86, b'q', 0]);
        }
        p.push(b'.');
        let loaded = Pickle::load(&p).unwrap();
        assert_eq!(loaded.sequence(loaded.root()).unwrap().len(), 2);
        assert_eq!(loaded.nodes.len(), 61);
    }

    #[test]
    fn every_truncation_of_a_valid_pickle_is_an_error_not_a_panic() {
        let full = small_dict();
        for n in 0..full.len() {
            assert!(Pickle::load(&full[..n]).is_err(), "{n} bytes read");
        }
        // And every single-byte corruption returns (either way) without panicking.
        for i in 0..full.len() {
            for b in [0x00, 0x2e, 0x80, 0xff, b'h', b'u', b'e', b'b', b'R'] {
                let mut p = full.clone();
                p[i] = b;
                let _ = Pickle::load(&p);
            }
        }
    }
}
