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
//! refused before the nesting could exhaust the stack in a recursive clone, comparison or
//! drop), and memo stores and recalls — which copy a value — copy at most
//! [`MAX_PICKLE_RECALLED`] values in all, so a "billion laughs" pickle that doubles a list
//! through the memo at every step is refused instead of growing exponentially. Every other
//! opcode adds at most one value, so memory is otherwise bounded by the pickle's length.

use std::collections::HashMap;

/// The deepest nesting of tuples, lists and dicts accepted.
pub const MAX_PICKLE_DEPTH: usize = 32;

/// The most values memo stores and recalls may copy in all, strings counted per 32 bytes
/// (`torch.save` memoizes every object, about 50 values per tensor: 1 M allows 20 k
/// tensors, and bounds the copies to ~100 MB).
pub const MAX_PICKLE_RECALLED: usize = 1 << 20;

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

#[derive(Debug, Clone, PartialEq)]
enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    Global(String, String),
    Storage { dtype: StorageDtype, key: String },
    Tensor(TensorRef),
    Mark,
}

/// Interpret `data.pkl`: the state_dict's (name, tensor) pairs in file order.
pub fn read_state_dict(bytes: &[u8]) -> Result<Vec<(String, TensorRef)>, PickleError> {
    let mut m = Machine { bytes, pos: 0, stack: Vec::new(), memo: HashMap::new(), copied: 0 };
    let value = m.run()?;
    let Value::Dict(items) = value else {
        return Err(m.err("the pickle is not a dict of tensors (a state_dict)".into()));
    };
    items
        .into_iter()
        .map(|(k, v)| match (k, v) {
            (Value::Str(name), Value::Tensor(t)) => Ok((name, t)),
            (Value::Str(name), other) => Err(m.err(format!("entry '{name}' is not a tensor but {}", kind(&other)))),
            (other, _) => Err(m.err(format!("a key is not a string but {}", kind(&other)))),
        })
        .collect()
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::None => "None",
        Value::Bool(_) => "a bool",
        Value::Int(_) => "an int",
        Value::Float(_) => "a float",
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
    /// Values copied by memo stores and recalls so far (bounded by MAX_PICKLE_RECALLED).
    copied: usize,
}

/// A value's size in values (itself and all it holds, a string or a tensor's dimensions
/// counted by their length too: cloning them costs that much) and its depth (a scalar's
/// is 1). Recursion is bounded: every value on the stack or in the memo is at most
/// MAX_PICKLE_DEPTH deep (checked where containers are built, `Machine::nest`).
fn extent(v: &Value) -> (usize, usize) {
    let fold = |(n, d): (usize, usize), x: &Value| {
        let (xn, xd) = extent(x);
        (n.saturating_add(xn), d.max(xd + 1))
    };
    // One value per 32 bytes of text or 4 dimensions, beside the value itself.
    let text = |t: &str| 1 + t.len() / 32;
    match v {
        Value::Tuple(items) | Value::List(items) => items.iter().fold((1, 1), fold),
        Value::Dict(pairs) => pairs.iter().flat_map(|(k, v)| [k, v]).fold((1, 1), fold),
        Value::Str(t) | Value::Storage { key: t, .. } => (text(t), 1),
        Value::Global(m, n) => (text(m) + text(n), 1),
        Value::Tensor(t) => (text(&t.storage_key) + (t.size.len() + t.stride.len()) / 4, 1),
        Value::None | Value::Bool(_) | Value::Int(_) | Value::Float(_) | Value::Mark => (1, 1),
    }
}

impl Machine<'_> {
    fn err(&self, message: String) -> PickleError {
        PickleError { offset: self.pos, message }
    }

    /// Refuse to put `items` into a container if that would nest deeper than the bound.
    fn nest(&self, items: &[Value]) -> Result<(), PickleError> {
        let deepest = items.iter().map(|v| extent(v).1).max().unwrap_or(0);
        if deepest >= MAX_PICKLE_DEPTH {
            return Err(self.err(format!("structures nested more than {MAX_PICKLE_DEPTH} deep (a state_dict needs 5)")));
        }
        Ok(())
    }

    /// Count a copy of `v` against the bound, then make it.
    fn copy(&mut self, v: &Value) -> Result<Value, PickleError> {
        self.copied = self.copied.saturating_add(extent(v).0);
        if self.copied > MAX_PICKLE_RECALLED {
            return Err(self.err(format!(
                "memo stores and recalls copy more than {MAX_PICKLE_RECALLED} values (a state_dict needs a few per \
                 tensor): refusing what would grow without bound"
            )));
        }
        Ok(v.clone())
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

    fn line(&mut self) -> Result<String, PickleError> {
        let start = self.pos;
        let end = self.bytes[start..]
            .iter()
            .position(|b| *b == b'\n')
            .map(|i| start + i)
            .ok_or_else(|| self.err("unterminated line".into()))?;
        self.pos = end + 1;
        String::from_utf8(self.bytes[start..end].to_vec()).map_err(|_| self.err("line is not UTF-8".into()))
    }

    fn string(&mut self, n: usize) -> Result<String, PickleError> {
        let b = self.take(n)?.to_vec();
        String::from_utf8(b).map_err(|_| self.err("string is not UTF-8".into()))
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        self.stack.pop().ok_or_else(|| self.err("stack underflow".into()))
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let at = self
            .stack
            .iter()
            .rposition(|v| *v == Value::Mark)
            .ok_or_else(|| self.err("no MARK on the stack".into()))?;
        let items = self.stack.split_off(at + 1);
        self.stack.pop();
        Ok(items)
    }

    fn top(&mut self) -> Result<&mut Value, PickleError> {
        let pos = self.pos;
        self.stack.last_mut().ok_or(PickleError { offset: pos, message: "stack underflow".into() })
    }

    fn global(&self, module: String, name: String) -> Result<Value, PickleError> {
        if ALLOWED_GLOBALS.iter().any(|(m, n)| *m == module && *n == name) {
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
                b'}' => self.stack.push(Value::Dict(Vec::new())),
                b']' => self.stack.push(Value::List(Vec::new())),
                b')' => self.stack.push(Value::Tuple(Vec::new())),
                b't' => {
                    let items = self.pop_mark()?;
                    self.nest(&items)?;
                    self.stack.push(Value::Tuple(items));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    if self.stack.len() < n {
                        return Err(self.err("stack underflow".into()));
                    }
                    self.nest(&self.stack[self.stack.len() - n..])?;
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(items));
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
                    let b = self.take(8)?;
                    let v = f64::from_be_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                    self.stack.push(Value::Float(v));
                }
                b'X' => {
                    let n = self.u32()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s));
                }
                0x8c | b'U' => {
                    let n = usize::from(self.u8()?);
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s));
                }
                b'T' => {
                    let n = self.u32()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s));
                }
                0x8d => {
                    let b = self.take(8)?;
                    let n = u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                    let n = usize::try_from(n).map_err(|_| self.err("string too long".into()))?;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s));
                }
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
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

    fn memoize(&mut self, k: u32) -> Result<(), PickleError> {
        let top = self.stack.pop().ok_or_else(|| self.err("memoize on an empty stack".into()))?;
        let v = self.copy(&top);
        self.stack.push(top);
        self.memo.insert(k, v?);
        Ok(())
    }

    fn recall(&mut self, k: u32) -> Result<(), PickleError> {
        let stored = self.memo.remove(&k).ok_or_else(|| self.err(format!("memo {k} was never stored")))?;
        let v = self.copy(&stored);
        self.memo.insert(k, stored);
        self.stack.push(v?);
        Ok(())
    }

    fn dict_insert(&mut self, items: Vec<Value>) -> Result<(), PickleError> {
        if items.len() % 2 != 0 {
            return Err(self.err("odd number of items for a dict".into()));
        }
        self.nest(&items)?;
        let pos = self.pos;
        let Value::Dict(d) = self.top()? else {
            return Err(PickleError { offset: pos, message: "SETITEM(S) on something other than a dict".into() });
        };
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            d.push((k, v));
        }
        Ok(())
    }

    fn list_extend(&mut self, items: Vec<Value>) -> Result<(), PickleError> {
        self.nest(&items)?;
        let pos = self.pos;
        let Value::List(l) = self.top()? else {
            return Err(PickleError { offset: pos, message: "APPEND(S) on something other than a list".into() });
        };
        l.extend(items);
        Ok(())
    }

    fn persistent(&self, pid: Value) -> Result<Value, PickleError> {
        let Value::Tuple(items) = pid else {
            return Err(self.err("persistent id is not a tuple".into()));
        };
        match items.as_slice() {
            [
                Value::Str(tag),
                Value::Global(module, name),
                Value::Str(key),
                Value::Str(_location),
                Value::Int(_numel),
            ] if tag == "storage" => {
                let dtype = match (module.as_str(), name.as_str()) {
                    ("torch", "FloatStorage") => StorageDtype::F32,
                    ("torch", "BFloat16Storage") => StorageDtype::Bf16,
                    ("torch", "HalfStorage") => StorageDtype::F16,
                    ("torch", "DoubleStorage") => StorageDtype::F64,
                    ("torch", "LongStorage") => StorageDtype::I64,
                    _ => {
                        return Err(self.err(format!("storage type '{module}.{name}' is not supported")));
                    }
                };
                Ok(Value::Storage { dtype, key: key.clone() })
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
        match (module.as_str(), name.as_str()) {
            ("collections", "OrderedDict") if args.is_empty() => Ok(Value::Dict(Vec::new())),
            ("torch._utils", "_rebuild_tensor_v2") => {
                let [Value::Storage { dtype, key }, Value::Int(offset), Value::Tuple(size), Value::Tuple(stride), ..] =
                    args.as_slice()
                else {
                    return Err(
                        self.err("_rebuild_tensor_v2 arguments are not (storage, offset, size, stride, …)".into())
                    );
                };
                let dims = |t: &[Value]| -> Result<Vec<usize>, PickleError> {
                    t.iter()
                        .map(|v| match v {
                            Value::Int(i) if *i >= 0 => Ok(*i as usize),
                            _ => Err(self.err("a tensor size or stride is not a non-negative int".into())),
                        })
                        .collect()
                };
                let offset = usize::try_from(*offset).map_err(|_| self.err("negative storage offset".into()))?;
                Ok(Value::Tensor(TensorRef {
                    storage_key: key.clone(),
                    dtype: *dtype,
                    offset,
                    size: dims(size)?,
                    stride: dims(stride)?,
                }))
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

    #[test]
    fn a_billion_laughs_through_the_memo_is_refused() {
        // l = []; then 64 times: l = [l, l] via memo recalls: 2^64 values, were it allowed.
        let mut pickle = vec![0x80, 2, b']', b'q', 0];
        for i in 0..64u8 {
            pickle.extend([b']', b'(', b'h', i, b'h', i, b'e', b'q', i + 1]);
        }
        pickle.push(b'.');
        let e = read_state_dict(&pickle).expect_err("exponential");
        assert!(e.message.contains("copy more than"), "{e}");
        // Refused early: within about log2 of the bound's steps (each step is 9 bytes).
        assert!(e.offset < 5 + 9 * 25, "{e}");
    }

    #[test]
    fn recalling_a_long_string_is_charged_by_its_length() {
        // A 64 KB string memoized once, then recalled 100 k times: 6.4 GB of copies were the
        // strings counted as one value each.
        let mut pickle = vec![0x80, 2, b'('];
        pickle.push(b'X');
        pickle.extend(65_536u32.to_le_bytes());
        pickle.extend(std::iter::repeat_n(b'a', 65_536));
        pickle.extend([b'q', 0]);
        for _ in 0..100_000 {
            pickle.extend([b'h', 0]);
        }
        pickle.extend([b'l', b'.']);
        let e = read_state_dict(&pickle).expect_err("bounded");
        assert!(e.message.contains("copy more than"), "{e}");
        assert!(e.offset < 70_000, "refused after about 500 recalls, not 100 k: {e}");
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
