//! Just enough pickle to read PyTorch state_dicts — and nothing else.
//!
//! A `torch.save(model.state_dict())` file's `data.pkl` builds an `OrderedDict` of tensors,
//! each `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, requires_grad, hooks)`
//! whose storage is a persistent id `('storage', torch.FloatStorage, key, location, numel)`.
//! This reader interprets exactly the opcodes that needs; it never imports a module or calls
//! anything: the only "callables" it accepts are the globals listed in [`ALLOWED_GLOBALS`],
//! each replaced by a fixed Rust interpretation. Any other opcode or global is an error.
//!
//! Opcodes: PROTO, FRAME, STOP, MARK, GLOBAL, STACK_GLOBAL, BINPERSID, REDUCE, BUILD, NEWOBJ,
//! EMPTY_DICT, EMPTY_LIST, EMPTY_TUPLE, TUPLE, TUPLE1, TUPLE2, TUPLE3, SETITEM, SETITEMS,
//! APPEND, APPENDS, BINPUT, LONG_BINPUT, MEMOIZE, BINGET, LONG_BINGET, BININT, BININT1,
//! BININT2, LONG1, BINFLOAT, BINUNICODE, SHORT_BINUNICODE, BINUNICODE8, SHORT_BINSTRING,
//! BINSTRING, NONE, NEWTRUE, NEWFALSE.
//!
//! Bounded: values nest at most [`MAX_PICKLE_DEPTH`] deep (a state_dict needs 5; deeper is
//! refused before the nesting could exhaust the stack in a recursive drop), and memo stores
//! and recalls share a value instead of copying it (every container and string is reference
//! counted and knows its own depth), so each opcode costs O(1) beyond the bytes it reads, and
//! a "billion laughs" pickle that doubles a list through the memo at every step builds a
//! small graph, not 2^n values. What could still multiply work is bounded where it happens:
//! a container changed after it was memoized is copied first (Python would mutate the shared
//! object; a state_dict never relies on it), those copies count against
//! [`MAX_PICKLE_COPIED`]; a tensor has at most [`MAX_TENSOR_DIMS`] dimensions; and the
//! state_dict's names and storage keys, the only text copied out, total at most
//! [`MAX_STATE_DICT_TEXT`] bytes. Memory is therefore bounded by a constant times the
//! pickle's length plus those bounds.

use std::collections::HashMap;
use std::rc::Rc;

/// The deepest nesting of tuples, lists and dicts accepted.
pub const MAX_PICKLE_DEPTH: usize = 32;

/// The most items copied in all when a shared list or dict is changed (copy on write).
/// `torch.save` memoizes each dict while it is still empty, so a state_dict copies none.
pub const MAX_PICKLE_COPIED: usize = 1 << 20;

/// The most dimensions a tensor may have (PyTorch's own kernels stop at 25 for CUDA).
pub const MAX_TENSOR_DIMS: usize = 32;

/// The most bytes of tensor names and storage keys a state_dict may hold in all (16 MiB:
/// 100 k tensors with 160-byte names).
pub const MAX_STATE_DICT_TEXT: usize = 16 << 20;

/// Globals the unpickler recognises, each given a fixed meaning; nothing else may appear.
pub const ALLOWED_GLOBALS: [(&str, &str); 7] = [
    ("collections", "OrderedDict"),
    ("torch._utils", "_rebuild_tensor_v2"),
    ("torch", "FloatStorage"),
    ("torch", "BFloat16Storage"),
    ("torch", "HalfStorage"),
    ("torch", "DoubleStorage"),
    ("torch", "LongStorage"),
];

#[derive(Debug, thiserror::Error)]
#[error("data.pkl at byte {offset}: {message}")]
pub struct PickleError {
    pub offset: usize,
    pub message: String,
}

/// Element type of a storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageDtype {
    F32,
    Bf16,
    F16,
    F64,
    I64,
}

impl StorageDtype {
    pub fn size(self) -> usize {
        match self {
            Self::F32 => 4,
            Self::Bf16 | Self::F16 => 2,
            Self::F64 | Self::I64 => 8,
        }
    }
}

/// A tensor as the pickle describes it: where its data lie, not the data.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorRef {
    pub storage_key: String,
    pub dtype: StorageDtype,
    pub offset: usize,
    pub size: Vec<usize>,
    pub stride: Vec<usize>,
}

/// A tensor inside the machine: its key shared, so recalling it copies nothing.
#[derive(Debug)]
struct SharedTensor {
    storage_key: Rc<str>,
    dtype: StorageDtype,
    offset: usize,
    size: Vec<usize>,
    stride: Vec<usize>,
}

/// The items of a tuple, list or dict (a dict's as key, value, key, value, …) and the
/// container's depth (1 + its deepest item's), kept up to date as items are added.
#[derive(Debug, Clone)]
struct Items {
    values: Vec<Value>,
    depth: usize,
}

impl Items {
    fn new(values: Vec<Value>) -> Self {
        Self { depth: container_depth(&values), values }
    }
}

/// The depth of a container holding `values`: 1 + the deepest value's (a scalar's is 1).
fn container_depth(values: &[Value]) -> usize {
    1 + values.iter().map(Value::depth).max().unwrap_or(0)
}

/// A value on the stack or in the memo. Cloning one is O(1): strings and containers are
/// shared (`Rc`), never copied.
#[derive(Debug, Clone)]
enum Value {
    None,
    /// A bool or a float: what a state_dict holds of them (`requires_grad`, metadata) is
    /// never needed, only that they are there.
    Bool,
    Int(i64),
    Float,
    Str(Rc<str>),
    Tuple(Rc<Items>),
    List(Rc<Items>),
    Dict(Rc<Items>),
    Global(Rc<str>, Rc<str>),
    Storage {
        dtype: StorageDtype,
        key: Rc<str>,
    },
    Tensor(Rc<SharedTensor>),
    Mark,
}

impl Value {
    fn depth(&self) -> usize {
        match self {
            Value::Tuple(items) | Value::List(items) | Value::Dict(items) => items.depth,
            _ => 1,
        }
    }
}

/// Interpret `data.pkl`: the state_dict's (name, tensor) pairs in file order.
pub fn read_state_dict(bytes: &[u8]) -> Result<Vec<(String, TensorRef)>, PickleError> {
    let mut m = Machine { bytes, pos: 0, stack: Vec::new(), memo: HashMap::new(), copied: 0 };
    let value = m.run()?;
    let Value::Dict(items) = value else {
        return Err(m.err("the pickle is not a dict of tensors (a state_dict)".into()));
    };
    let mut text = 0usize;
    items
        .values
        .chunks_exact(2)
        .map(|pair| match pair {
            [Value::Str(name), Value::Tensor(t)] => {
                text = text.saturating_add(name.len()).saturating_add(t.storage_key.len());
                if text > MAX_STATE_DICT_TEXT {
                    return Err(m.err(format!(
                        "the state_dict's names and storage keys exceed {MAX_STATE_DICT_TEXT} bytes (at '{}')",
                        truncated(name)
                    )));
                }
                let tensor = TensorRef {
                    storage_key: t.storage_key.to_string(),
                    dtype: t.dtype,
                    offset: t.offset,
                    size: t.size.clone(),
                    stride: t.stride.clone(),
                };
                Ok((name.to_string(), tensor))
            }
            [Value::Str(name), other] => {
                Err(m.err(format!("entry '{}' is not a tensor but {}", truncated(name), kind(other))))
            }
            [other, _] => Err(m.err(format!("a key is not a string but {}", kind(other)))),
            _ => Err(m.err("a dict entry without a value".into())),
        })
        .collect()
}

/// A name for an error message: at most 80 characters of it.
fn truncated(name: &str) -> String {
    match name.char_indices().nth(80) {
        Some((at, _)) => format!("{}…", &name[..at]),
        None => name.to_string(),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::None => "None",
        Value::Bool => "a bool",
        Value::Int(_) => "an int",
        Value::Float => "a float",
        Value::Str(_) => "a string",
        Value::Tuple(_) => "a tuple",
        Value::List(_) => "a list",
        Value::Dict(_) => "a dict",
        Value::Global(..) => "a global",
        Value::Storage { .. } => "a storage",
        Value::Tensor(_) => "a tensor",
        Value::Mark => "a mark",
    }
}

struct Machine<'a> {
    bytes: &'a [u8],
    pos: usize,
    stack: Vec<Value>,
    memo: HashMap<u32, Value>,
    /// Items copied so far by changes to shared containers (bounded by MAX_PICKLE_COPIED).
    copied: usize,
}

impl Machine<'_> {
    fn err(&self, message: String) -> PickleError {
        PickleError { offset: self.pos, message }
    }

    /// Refuse a container of this depth if it nests deeper than the bound.
    fn nest(&self, depth: usize) -> Result<(), PickleError> {
        if depth > MAX_PICKLE_DEPTH {
            return Err(self.err(format!("structures nested more than {MAX_PICKLE_DEPTH} deep (a state_dict needs 5)")));
        }
        Ok(())
    }

    /// A new tuple of `values`, refused if too deep.
    fn tuple(&self, values: Vec<Value>) -> Result<Value, PickleError> {
        let items = Items::new(values);
        self.nest(items.depth)?;
        Ok(Value::Tuple(Rc::new(items)))
    }

    fn take(&mut self, n: usize) -> Result<&[u8], PickleError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|e| *e <= self.bytes.len())
            .ok_or_else(|| self.err(format!("truncated: wanted {n} more bytes")))?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, PickleError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn line(&mut self) -> Result<Rc<str>, PickleError> {
        let start = self.pos;
        let end = self.bytes[start..]
            .iter()
            .position(|b| *b == b'\n')
            .map(|i| start + i)
            .ok_or_else(|| self.err("unterminated line".into()))?;
        self.pos = end + 1;
        std::str::from_utf8(&self.bytes[start..end]).map(Rc::from).map_err(|_| self.err("line is not UTF-8".into()))
    }

    fn string(&mut self, n: usize) -> Result<Value, PickleError> {
        let b = self.take(n)?;
        match std::str::from_utf8(b) {
            Ok(s) => Ok(Value::Str(Rc::from(s))),
            Err(_) => Err(self.err("string is not UTF-8".into())),
        }
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        self.stack.pop().ok_or_else(|| self.err("stack underflow".into()))
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let at = self
            .stack
            .iter()
            .rposition(|v| matches!(v, Value::Mark))
            .ok_or_else(|| self.err("no MARK on the stack".into()))?;
        let items = self.stack.split_off(at + 1);
        self.stack.pop();
        Ok(items)
    }

    fn top(&self) -> Result<&Value, PickleError> {
        self.stack.last().ok_or_else(|| self.err("stack underflow".into()))
    }

    fn global(&self, module: Rc<str>, name: Rc<str>) -> Result<Value, PickleError> {
        if ALLOWED_GLOBALS.iter().any(|(m, n)| **m == *module && **n == *name) {
            Ok(Value::Global(module, name))
        } else {
            Err(self.err(format!(
                "refusing global '{module}.{name}': a state_dict needs only {}",
                ALLOWED_GLOBALS.map(|(m, n)| format!("{m}.{n}")).join(", ")
            )))
        }
    }

    fn run(&mut self) -> Result<Value, PickleError> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    let proto = self.u8()?;
                    if proto > 5 {
                        return Err(self.err(format!("pickle protocol {proto} is newer than 5")));
                    }
                }
                0x95 => {
                    self.take(8)?; // FRAME: a length hint
                }
                b'.' => return self.pop(),
                b'(' => self.stack.push(Value::Mark),
                b'c' => {
                    let (module, name) = (self.line()?, self.line()?);
                    let g = self.global(module, name)?;
                    self.stack.push(g);
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    let (Value::Str(module), Value::Str(name)) = (module, name) else {
                        return Err(self.err("STACK_GLOBAL needs two strings".into()));
                    };
                    let g = self.global(module, name)?;
                    self.stack.push(g);
                }
                b'Q' => {
                    let pid = self.pop()?;
                    let storage = self.persistent(pid)?;
                    self.stack.push(storage);
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let v = self.reduce(callable, args)?;
                    self.stack.push(v);
                }
                0x81 => {
                    // NEWOBJ: cls.__new__(cls, *args) — only OrderedDict.
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    let v = self.reduce(cls, args)?;
                    self.stack.push(v);
                }
                b'b' => {
                    // BUILD: state for the object below. An OrderedDict's state is its
                    // `_metadata` (module versions): not needed, dropped.
                    self.pop()?;
                    if !matches!(self.top()?, Value::Dict(_) | Value::Tensor(_)) {
                        return Err(self.err("BUILD on something other than a dict or tensor".into()));
                    }
                }
                b'}' => self.stack.push(Value::Dict(Rc::new(Items::new(Vec::new())))),
                b']' => self.stack.push(Value::List(Rc::new(Items::new(Vec::new())))),
                b')' => self.stack.push(Value::Tuple(Rc::new(Items::new(Vec::new())))),
                b't' => {
                    let items = self.pop_mark()?;
                    let t = self.tuple(items)?;
                    self.stack.push(t);
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    if self.stack.len() < n {
                        return Err(self.err("stack underflow".into()));
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    let t = self.tuple(items)?;
                    self.stack.push(t);
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    self.dict_insert(vec![k, v])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    self.dict_insert(items)?;
                }
                b'a' => {
                    let v = self.pop()?;
                    self.list_extend(vec![v])?;
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    self.list_extend(items)?;
                }
                b'q' => {
                    let k = u32::from(self.u8()?);
                    self.memoize(k)?;
                }
                b'r' => {
                    let k = self.u32()?;
                    self.memoize(k)?;
                }
                0x94 => {
                    let k = self.memo.len() as u32;
                    self.memoize(k)?;
                }
                b'h' => {
                    let k = u32::from(self.u8()?);
                    self.recall(k)?;
                }
                b'j' => {
                    let k = self.u32()?;
                    self.recall(k)?;
                }
                b'J' => {
                    let v = self.u32()? as i32;
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(i64::from(v)));
                }
                b'M' => {
                    let b = self.take(2)?;
                    let v = u16::from_le_bytes([b[0], b[1]]);
                    self.stack.push(Value::Int(i64::from(v)));
                }
                0x8a => {
                    let n = usize::from(self.u8()?);
                    if n > 8 {
                        return Err(self.err(format!("LONG1 of {n} bytes does not fit 64 bits")));
                    }
                    let b = self.take(n)?;
                    let mut v: i64 = 0;
                    for (i, byte) in b.iter().enumerate() {
                        v |= i64::from(*byte) << (8 * i);
                    }
                    if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.stack.push(Value::Int(v));
                }
                b'G' => {
                    self.take(8)?;
                    self.stack.push(Value::Float);
                }
                b'X' | b'T' => {
                    let n = self.u32()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(s);
                }
                0x8c | b'U' => {
                    let n = usize::from(self.u8()?);
                    let s = self.string(n)?;
                    self.stack.push(s);
                }
                0x8d => {
                    let b = self.take(8)?;
                    let n = u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                    let n = usize::try_from(n).map_err(|_| self.err("string too long".into()))?;
                    let s = self.string(n)?;
                    self.stack.push(s);
                }
                b'N' => self.stack.push(Value::None),
                0x88 | 0x89 => self.stack.push(Value::Bool),
                other => {
                    self.pos -= 1;
                    return Err(self.err(format!(
                        "unsupported pickle opcode 0x{other:02x} ('{}'): not part of a state_dict",
                        char::from(other).escape_default()
                    )));
                }
            }
        }
    }

    /// Store the top of the stack in the memo: shared, not copied.
    fn memoize(&mut self, k: u32) -> Result<(), PickleError> {
        let top = self.top().map_err(|_| self.err("memoize on an empty stack".into()))?.clone();
        self.memo.insert(k, top);
        Ok(())
    }

    /// Push a memoized value: shared, not copied.
    fn recall(&mut self, k: u32) -> Result<(), PickleError> {
        let v = self.memo.get(&k).ok_or_else(|| self.err(format!("memo {k} was never stored")))?.clone();
        self.stack.push(v);
        Ok(())
    }

    /// The container on top of the stack, for adding `items` to it: the container's
    /// items, copied first if the memo or another container shares them (counted against
    /// the bound), its depth updated and checked.
    fn extend_top(&mut self, items: Vec<Value>, what: &str, dict: bool) -> Result<(), PickleError> {
        let depth = container_depth(&items);
        self.nest(depth)?;
        let pos = self.pos;
        let refused = |message: String| PickleError { offset: pos, message };
        let container = match self.stack.last_mut() {
            Some(Value::Dict(c)) if dict => c,
            Some(Value::List(c)) if !dict => c,
            Some(_) => {
                return Err(refused(format!(
                    "{what} on something other than a {}",
                    if dict { "dict" } else { "list" }
                )));
            }
            None => return Err(refused("stack underflow".into())),
        };
        if Rc::get_mut(container).is_none() {
            self.copied = self.copied.saturating_add(container.values.len());
            if self.copied > MAX_PICKLE_COPIED {
                return Err(refused(format!(
                    "changing shared containers copies more than {MAX_PICKLE_COPIED} items (a state_dict copies none)"
                )));
            }
        }
        let c = Rc::make_mut(container);
        c.depth = c.depth.max(depth);
        c.values.extend(items);
        Ok(())
    }

    fn dict_insert(&mut self, items: Vec<Value>) -> Result<(), PickleError> {
        if items.len() % 2 != 0 {
            return Err(self.err("odd number of items for a dict".into()));
        }
        self.extend_top(items, "SETITEM(S)", true)
    }

    fn list_extend(&mut self, items: Vec<Value>) -> Result<(), PickleError> {
        self.extend_top(items, "APPEND(S)", false)
    }

    fn persistent(&self, pid: Value) -> Result<Value, PickleError> {
        let Value::Tuple(items) = pid else {
            return Err(self.err("persistent id is not a tuple".into()));
        };
        match items.values.as_slice() {
            [
                Value::Str(tag),
                Value::Global(module, name),
                Value::Str(key),
                Value::Str(_location),
                Value::Int(_numel),
            ] if &**tag == "storage" => {
                let dtype = match (&**module, &**name) {
                    ("torch", "FloatStorage") => StorageDtype::F32,
                    ("torch", "BFloat16Storage") => StorageDtype::Bf16,
                    ("torch", "HalfStorage") => StorageDtype::F16,
                    ("torch", "DoubleStorage") => StorageDtype::F64,
                    ("torch", "LongStorage") => StorageDtype::I64,
                    _ => {
                        return Err(self.err(format!("storage type '{module}.{name}' is not supported")));
                    }
                };
                Ok(Value::Storage { dtype, key: Rc::clone(key) })
            }
            _ => Err(self.err("persistent id is not ('storage', type, key, location, numel)".into())),
        }
    }

    fn reduce(&self, callable: Value, args: Value) -> Result<Value, PickleError> {
        let Value::Global(module, name) = callable else {
            return Err(self.err(format!("REDUCE on {}, not a global", kind(&callable))));
        };
        let Value::Tuple(args) = args else {
            return Err(self.err("REDUCE arguments are not a tuple".into()));
        };
        match (&*module, &*name) {
            ("collections", "OrderedDict") if args.values.is_empty() => {
                Ok(Value::Dict(Rc::new(Items::new(Vec::new()))))
            }
            ("torch._utils", "_rebuild_tensor_v2") => {
                let [Value::Storage { dtype, key }, Value::Int(offset), Value::Tuple(size), Value::Tuple(stride), ..] =
                    args.values.as_slice()
                else {
                    return Err(
                        self.err("_rebuild_tensor_v2 arguments are not (storage, offset, size, stride, …)".into())
                    );
                };
                let dims = |t: &Items| -> Result<Vec<usize>, PickleError> {
                    if t.values.len() > MAX_TENSOR_DIMS {
                        return Err(self.err(format!(
                            "a tensor of {} dimensions (at most {MAX_TENSOR_DIMS} are accepted)",
                            t.values.len()
                        )));
                    }
                    t.values
                        .iter()
                        .map(|v| match v {
                            Value::Int(i) if *i >= 0 => Ok(*i as usize),
                            _ => Err(self.err("a tensor size or stride is not a non-negative int".into())),
                        })
                        .collect()
                };
                let offset = usize::try_from(*offset).map_err(|_| self.err("negative storage offset".into()))?;
                Ok(Value::Tensor(Rc::new(SharedTensor {
                    storage_key: Rc::clone(key),
                    dtype: *dtype,
                    offset,
                    size: dims(size)?,
                    stride: dims(stride)?,
                })))
            }
            (m, n) => Err(self.err(format!("refusing to call '{m}.{n}' with these arguments"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_refused_without_exhausting_the_stack() {
        // `)` then a million TUPLE1: a million nested tuples from 1 MB, were it allowed.
        let mut pickle = vec![0x80, 2, b')'];
        pickle.extend(std::iter::repeat_n(0x85u8, 1_000_000));
        pickle.push(b'.');
        let e = read_state_dict(&pickle).expect_err("too deep");
        assert!(e.message.contains("nested more than 32"), "{e}");
        assert_eq!(e.offset, 3 + MAX_PICKLE_DEPTH, "refused at the first tuple past the bound");
        // Nested lists through MARK … APPENDS, and dicts through SETITEM, likewise.
        let mut pickle = vec![0x80, 2];
        for _ in 0..100 {
            pickle.extend([b']', b'(']);
        }
        pickle.push(b']');
        pickle.extend(std::iter::repeat_n(b'e', 100));
        let e = read_state_dict(&pickle).expect_err("too deep");
        assert!(e.message.contains("nested more than"), "{e}");
    }

    /// A pickled `_rebuild_tensor_v2(FloatStorage '0', 0, (2,), (1,), False)`.
    fn tensor_pickle() -> Vec<u8> {
        let mut p = b"ctorch._utils\n_rebuild_tensor_v2\n((".to_vec();
        p.extend(b"X\x07\x00\x00\x00storagectorch\nFloatStorage\nX\x01\x00\x00\x000X\x03\x00\x00\x00cpuK\x02tQ");
        p.extend(b"K\x00K\x02\x85K\x01\x85\x89tR");
        p
    }

    #[test]
    fn a_state_dict_of_one_tensor_reads() {
        let mut pickle = vec![0x80, 2, b'}', b'q', 0, b'X', 1, 0, 0, 0, b'w'];
        pickle.extend(tensor_pickle());
        pickle.extend([b's', b'.']);
        let dict = read_state_dict(&pickle).expect("a state_dict");
        assert_eq!(dict.len(), 1);
        let (name, t) = &dict[0];
        assert_eq!((name.as_str(), t.storage_key.as_str(), t.dtype), ("w", "0", StorageDtype::F32));
        assert_eq!((t.offset, t.size.as_slice(), t.stride.as_slice()), (0, &[2][..], &[1][..]));
    }

    #[test]
    fn a_billion_laughs_through_the_memo_is_shared_not_copied() {
        // l = []; then n times: l = [l, l] via memo recalls: 2^n values, were they copied.
        let laughs = |n: u8| {
            let mut pickle = vec![0x80, 2, b']', b'q', 0];
            for i in 0..n {
                pickle.extend([b']', b'(', b'h', i, b'h', i, b'e', b'q', i + 1]);
            }
            pickle.push(b'.');
            pickle
        };
        // 30 levels stay within the depth bound: 2^30 values logically, 31 lists in memory,
        // read to the end and refused for what they are.
        let pickle = laughs(30);
        let e = read_state_dict(&pickle).expect_err("not a state_dict");
        assert!(e.message.contains("not a dict of tensors"), "{e}");
        assert_eq!(e.offset, pickle.len(), "read to the end");
        // 64 levels: refused at the first list past the depth bound.
        let e = read_state_dict(&laughs(64)).expect_err("too deep");
        assert!(e.message.contains("nested more than 32"), "{e}");
        assert!(e.offset < 5 + 9 * 32, "{e}");
    }

    #[test]
    fn changing_a_shared_list_over_and_over_is_bounded() {
        // A list of 1000 items in the memo; then, again and again, recall it, append one
        // item and memoize the result: each append copies the shared list first.
        let mut pickle = vec![0x80, 2, b']', b'('];
        pickle.extend([b'K', 0].repeat(1000));
        pickle.extend([b'e', b'q', 0]);
        pickle.extend([b'h', 0, b'K', 1, b'a', b'q', 0].repeat(10_000));
        pickle.push(b'.');
        let e = read_state_dict(&pickle).expect_err("bounded");
        assert!(e.message.contains(&format!("copies more than {MAX_PICKLE_COPIED} items")), "{e}");
        // About a thousand rounds of a thousand copies each, not ten thousand.
        assert!(e.offset < 2006 + 7 * 1100, "{e}");
    }

    #[test]
    fn a_state_dict_with_too_much_text_is_refused() {
        // One 64 KB name memoized, then 1000 entries recalling it: 64 MB of names to copy out.
        let mut pickle = vec![0x80, 2, b'}', b'(', b'X'];
        pickle.extend(65_536u32.to_le_bytes());
        pickle.extend(std::iter::repeat_n(b'a', 65_536));
        pickle.extend([b'q', 0]);
        pickle.extend(tensor_pickle());
        pickle.extend([b'q', 1]);
        pickle.extend([b'h', 0, b'h', 1].repeat(999));
        pickle.extend([b'u', b'.']);
        let e = read_state_dict(&pickle).expect_err("bounded");
        assert!(e.message.contains(&format!("exceed {MAX_STATE_DICT_TEXT} bytes")), "{e}");
        assert!(e.message.contains(&format!("at '{}…'", "a".repeat(80))), "{e}");
    }

    #[test]
    fn a_tensor_of_too_many_dimensions_is_refused() {
        let mut pickle = vec![0x80, 2, b'}', b'X', 1, 0, 0, 0, b'w'];
        let mut t = tensor_pickle();
        // size (2,) → 33 dimensions of 1.
        let at = t.windows(4).position(|w| w == b"K\x02\x85K").expect("the size tuple");
        let mut dims = vec![b'('];
        dims.extend([b'K', 1].repeat(MAX_TENSOR_DIMS + 1));
        dims.push(b't');
        t.splice(at..at + 3, dims);
        pickle.extend(t);
        pickle.extend([b's', b'.']);
        let e = read_state_dict(&pickle).expect_err("too many dimensions");
        assert!(e.message.contains("a tensor of 33 dimensions"), "{e}");
    }

    #[test]
    fn every_global_but_the_listed_is_refused_by_name() {
        for (module, name) in [("os", "system"), ("builtins", "eval"), ("subprocess", "Popen"), ("torch", "load")] {
            let mut pickle = vec![0x80, 2, b'c'];
            pickle.extend(format!("{module}\n{name}\n").bytes());
            pickle.extend(b"X\x02\x00\x00\x00ls\x85R.");
            let e = read_state_dict(&pickle).expect_err("refused");
            assert!(e.message.contains(&format!("refusing global '{module}.{name}'")), "{e}");
        }
    }

    #[test]
    fn truncated_pickles_are_errors() {
        let good = b"\x80\x02}q\x00.";
        for n in 0..good.len() {
            assert!(read_state_dict(&good[..n]).is_err(), "{n}");
        }
        assert!(read_state_dict(good).expect("an empty state_dict").is_empty());
    }
}
