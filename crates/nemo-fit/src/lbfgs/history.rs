//! The L-BFGS memory: the last `capacity` pairs `s = x_{k+1} − x_k`, `y = ∇f_{k+1} − ∇f_k` and
//! `ρ = 1 / yᵀs`, oldest first, as torch's `old_stps`, `old_dirs` and `ro` lists.
//!
//! A ring of vectors allocated once. A candidate pair is written into a scratch pair first and
//! only swapped into the ring (an O(1) exchange of vectors) when it passes the curvature guard,
//! so a rejected pair never overwrites the oldest accepted one.

use crate::problem::Real;

/// The ring buffer of `(s, y, ρ)`.
#[derive(Debug, Clone)]
pub struct History<F> {
    steps: Vec<Vec<F>>,
    gradient_changes: Vec<Vec<F>>,
    inverse_curvatures: Vec<F>,
    oldest: usize,
    len: usize,
    scratch_step: Vec<F>,
    scratch_gradient_change: Vec<F>,
}

impl<F: Real> History<F> {
    /// Room for `capacity` pairs of `dimension`-vectors.
    pub fn new(dimension: usize, capacity: usize) -> Self {
        Self {
            steps: vec![vec![F::zero(); dimension]; capacity],
            gradient_changes: vec![vec![F::zero(); dimension]; capacity],
            inverse_curvatures: vec![F::zero(); capacity],
            oldest: 0,
            len: 0,
            scratch_step: vec![F::zero(); dimension],
            scratch_gradient_change: vec![F::zero(); dimension],
        }
    }

    /// Pairs held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no pair is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The most pairs held.
    pub fn capacity(&self) -> usize {
        self.steps.len()
    }

    /// Forgets every pair.
    pub fn clear(&mut self) {
        self.oldest = 0;
        self.len = 0;
    }

    /// The candidate pair `(s, y)` to fill before [`Self::commit`].
    pub fn scratch_mut(&mut self) -> (&mut [F], &mut [F]) {
        (&mut self.scratch_step, &mut self.scratch_gradient_change)
    }

    /// The candidate pair as filled.
    pub fn scratch(&self) -> (&[F], &[F]) {
        (&self.scratch_step, &self.scratch_gradient_change)
    }

    /// Appends the candidate pair with `ρ = inverse_curvature`, dropping the oldest when full
    /// (torch's `pop(0)` then `append`). With capacity 0 it keeps nothing.
    pub fn commit(&mut self, inverse_curvature: F) {
        let capacity = self.capacity();
        if capacity == 0 {
            return;
        }
        let slot = if self.len == capacity {
            let slot = self.oldest;
            self.oldest = (self.oldest + 1) % capacity;
            slot
        } else {
            self.len += 1;
            (self.oldest + self.len - 1) % capacity
        };
        std::mem::swap(&mut self.steps[slot], &mut self.scratch_step);
        std::mem::swap(&mut self.gradient_changes[slot], &mut self.scratch_gradient_change);
        self.inverse_curvatures[slot] = inverse_curvature;
    }

    /// Pair `index` in age order (0 = oldest): `(s, y, ρ)`.
    pub fn get(&self, index: usize) -> (&[F], &[F], F) {
        let slot = (self.oldest + index) % self.capacity().max(1);
        (&self.steps[slot], &self.gradient_changes[slot], self.inverse_curvatures[slot])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_newest_pairs_in_age_order() {
        let mut history = History::<f64>::new(1, 3);
        for k in 0..5 {
            let (s, y) = history.scratch_mut();
            s[0] = k as f64;
            y[0] = -(k as f64);
            history.commit(k as f64 * 10.0);
        }
        assert_eq!(history.len(), 3);
        for index in 0..3 {
            let (s, y, rho) = history.get(index);
            let k = (index + 2) as f64;
            assert_eq!((s[0], y[0], rho), (k, -k, k * 10.0));
        }
        history.clear();
        assert!(history.is_empty());
    }
}
