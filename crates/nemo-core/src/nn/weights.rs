//! Named tensors (a state_dict) and scoped access to them that collects every problem.
//!
//! Building a model reads each tensor through a [`Scope`] (`scope.pp("encoder").pp("layers.0")`
//! gives the names `encoder.layers.0.…`, as in the PyTorch state_dict). A missing or
//! mis-shaped tensor is recorded, not fatal, so [`WeightStore::finish`] can report all of
//! them at once — and every tensor the model never asked for — in one error.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use crate::tensor::Tensor;

/// Why a set of weights does not fit the architecture.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{origin}: the weights do not fit the architecture:{}", describe(.missing, .unexpected, .misshaped))]
pub struct WeightError {
    pub origin: String,
    /// (name, expected shape)
    pub missing: Vec<(String, Vec<usize>)>,
    pub unexpected: Vec<String>,
    /// (name, expected shape, found shape)
    pub misshaped: Vec<(String, Vec<usize>, Vec<usize>)>,
}

fn describe(
    missing: &[(String, Vec<usize>)],
    unexpected: &[String],
    misshaped: &[(String, Vec<usize>, Vec<usize>)],
) -> String {
    let mut s = String::new();
    if !missing.is_empty() {
        s += &format!(
            "\n  missing ({}): {}",
            missing.len(),
            missing.iter().map(|(n, sh)| format!("{n} {sh:?}")).collect::<Vec<_>>().join(", ")
        );
    }
    if !unexpected.is_empty() {
        s += &format!("\n  unexpected ({}): {}", unexpected.len(), unexpected.join(", "));
    }
    if !misshaped.is_empty() {
        s += &format!(
            "\n  mis-shaped ({}): {}",
            misshaped.len(),
            misshaped.iter().map(|(n, e, f)| format!("{n} expected {e:?} found {f:?}")).collect::<Vec<_>>().join(", ")
        );
    }
    s
}

/// A state_dict: tensor name → tensor.
#[derive(Debug, Default)]
pub struct WeightStore {
    origin: String,
    tensors: BTreeMap<String, Tensor>,
    used: RefCell<BTreeSet<String>>,
    missing: RefCell<Vec<(String, Vec<usize>)>>,
    misshaped: RefCell<Vec<(String, Vec<usize>, Vec<usize>)>>,
}

impl WeightStore {
    pub fn new(origin: impl Into<String>, tensors: BTreeMap<String, Tensor>) -> Self {
        Self { origin: origin.into(), tensors, ..Self::default() }
    }

    pub fn origin(&self) -> &str {
        &self.origin
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(String::as_str)
    }

    pub fn root(&self) -> Scope<'_> {
        Scope { store: self, prefix: String::new() }
    }

    fn take(&self, name: &str, shape: &[usize]) -> Tensor {
        self.used.borrow_mut().insert(name.to_string());
        match self.tensors.get(name) {
            Some(t) if t.shape() == shape => t.clone(),
            Some(t) => {
                self.misshaped.borrow_mut().push((name.to_string(), shape.to_vec(), t.shape().to_vec()));
                Tensor::zeros(shape)
            }
            None => {
                self.missing.borrow_mut().push((name.to_string(), shape.to_vec()));
                Tensor::zeros(shape)
            }
        }
    }

    /// Every problem met while building, and every tensor nobody asked for; `Ok` when none.
    pub fn finish(&self) -> Result<(), WeightError> {
        let used = self.used.borrow();
        let unexpected: Vec<String> = self.tensors.keys().filter(|k| !used.contains(*k)).cloned().collect();
        let (missing, misshaped) = (self.missing.borrow().clone(), self.misshaped.borrow().clone());
        if missing.is_empty() && unexpected.is_empty() && misshaped.is_empty() {
            Ok(())
        } else {
            Err(WeightError { origin: self.origin.clone(), missing, unexpected, misshaped })
        }
    }
}

/// A prefix into a [`WeightStore`]: names are `prefix.name`.
#[derive(Debug, Clone)]
pub struct Scope<'a> {
    store: &'a WeightStore,
    prefix: String,
}

impl<'a> Scope<'a> {
    /// The sub-scope `prefix.name` (candle's `pp`).
    pub fn pp(&self, name: impl std::fmt::Display) -> Scope<'a> {
        let prefix = if self.prefix.is_empty() { name.to_string() } else { format!("{}.{name}", self.prefix) };
        Scope { store: self.store, prefix }
    }

    /// The tensor `prefix.name`, which must have `shape` (recorded if not; zeros stand in).
    pub fn get(&self, name: &str, shape: &[usize]) -> Tensor {
        self.store.take(&self.pp(name).prefix, shape)
    }
}
