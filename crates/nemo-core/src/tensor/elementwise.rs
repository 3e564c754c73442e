//! Element-wise work that is worth vectorising: the GRU update (two sigmoids and a tanh per
//! hidden unit). The functions of `math.rs` are branch-free, so the loop below vectorises
//! when it is compiled for a wider instruction set; each lane runs the same IEEE operations
//! in the same order (Rust never fuses a multiply and an add on its own), so every path gives
//! the scalar bits.

// `#[target_feature]` functions are `unsafe` to call; each call sits behind the `Path` the CPU
// was checked for.
#![allow(unsafe_code)]

use super::kernels::Path;
use super::math::{sigmoid, tanh};

/// `h' = (1 − z) ⊙ n + z ⊙ h` with `r = σ(gi_r + gh_r)`, `z = σ(gi_z + gh_z)`,
/// `n = tanh(gi_n + r ⊙ gh_n)`: PyTorch's GRUCell, one row. `gi`, `gh` are [3·H] (r, z, n).
#[inline(always)]
fn update<'a>(h: &mut [f32], gi: &'a [f32], gh: &'a [f32]) {
    let n = h.len();
    // Each gate exactly n long, so the loop below needs no bounds checks (which would keep it
    // from vectorising).
    let gate = |g: &'a [f32], i: usize| &g[i * n..(i + 1) * n];
    let (gi_r, gi_z, gi_n) = (gate(gi, 0), gate(gi, 1), gate(gi, 2));
    let (gh_r, gh_z, gh_n) = (gate(gh, 0), gate(gh, 1), gate(gh, 2));
    #[inline(always)]
    fn unit(h: f32, gi: [f32; 3], gh: [f32; 3]) -> f32 {
        let r = sigmoid(gi[0] + gh[0]);
        let z = sigmoid(gi[1] + gh[1]);
        let cand = tanh(gi[2] + r * gh[2]);
        (1.0 - z) * cand + z * h
    }
    // Units k and k + n/2 side by side: each unit is one long chain of dependent operations
    // (σ, then tanh of what σ gave), so two independent chains per vector step keep the
    // arithmetic units busier: 4.2 → 2.6 ns per unit (64 × 256 units, `product_times`).
    // (Four chains did not vectorise.)
    let half = n / 2;
    let cut = |g: &'a [f32]| (&g[..half], &g[half..2 * half]);
    let (h_lo, h_hi) = h.split_at_mut(half);
    let h_hi = &mut h_hi[..half];
    let ((ar, br), (az, bz), (an, bn)) = (cut(gi_r), cut(gi_z), cut(gi_n));
    let ((cr, dr), (cz, dz), (cn, dn)) = (cut(gh_r), cut(gh_z), cut(gh_n));
    for k in 0..half {
        h_lo[k] = unit(h_lo[k], [ar[k], az[k], an[k]], [cr[k], cz[k], cn[k]]);
        h_hi[k] = unit(h_hi[k], [br[k], bz[k], bn[k]], [dr[k], dz[k], dn[k]]);
    }
    if n % 2 == 1 {
        let k = n - 1;
        h[k] = unit(h[k], [gi_r[k], gi_z[k], gi_n[k]], [gh_r[k], gh_z[k], gh_n[k]]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn update_avx2(h: &mut [f32], gi: &[f32], gh: &[f32]) {
    update(h, gi, gh);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
fn update_avx512(h: &mut [f32], gi: &[f32], gh: &[f32]) {
    update(h, gi, gh);
}

/// One GRU row's update on `path`. Panics unless `gi.len() == gh.len() == 3 · h.len()`.
pub fn gru_update_on(path: Path, h: &mut [f32], gi: &[f32], gh: &[f32]) {
    assert!(gi.len() == 3 * h.len() && gh.len() == 3 * h.len(), "GRU update: gates are not [3 x hidden]");
    match path {
        // SAFETY: `Path::Avx2Fma`/`Avx512` exist only where `detect`/`available` saw the features.
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma => unsafe { update_avx2(h, gi, gh) },
        #[cfg(target_arch = "x86_64")]
        Path::Avx512 => unsafe { update_avx512(h, gi, gh) },
        _ => update(h, gi, gh),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The GRU update written out unit by unit, in PyTorch's formula.
    fn reference(h: &mut [f32], gi: &[f32], gh: &[f32]) {
        let n = h.len();
        for k in 0..n {
            let r = sigmoid(gi[k] + gh[k]);
            let z = sigmoid(gi[n + k] + gh[n + k]);
            let cand = tanh(gi[2 * n + k] + r * gh[2 * n + k]);
            h[k] = (1.0 - z) * cand + z * h[k];
        }
    }

    #[test]
    fn every_path_gives_the_written_out_bits() {
        // Pre-activations from −40 to 40 (saturating both ends), plus specials; odd widths
        // leave a unit after the two halves.
        for hidden in [1, 7, 33, 256] {
            let mut s = 7u32;
            let mut next = || {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((s >> 8) as f32 / (1 << 24) as f32 - 0.5) * 80.0
            };
            let mut gi: Vec<f32> = (0..3 * hidden).map(|_| next()).collect();
            let gh: Vec<f32> = (0..3 * hidden).map(|_| next() * 0.1).collect();
            let h0: Vec<f32> = (0..hidden).map(|_| next() / 40.0).collect();
            if hidden == 256 {
                gi[3] = f32::NAN;
                gi[hidden + 5] = f32::INFINITY;
                gi[2 * hidden + 7] = f32::NEG_INFINITY;
                gi[2 * hidden + 9] = 1e-30;
            }
            let mut want = h0.clone();
            reference(&mut want, &gi, &gh);
            for path in Path::available() {
                let mut got = h0.clone();
                gru_update_on(path, &mut got, &gi, &gh);
                assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{path:?}, hidden {hidden}");
            }
        }
    }
}
