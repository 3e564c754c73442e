//! A weight matrix packed for the kernels: PyTorch's [out, in] rows regrouped into panels of
//! 16 outputs, each panel stored input by input (`panel[p][k][l] = W[16p + l, k]`), so one
//! 16-lane load holds one input's weight for 16 outputs and a frame streams every panel front
//! to back. Outputs past the last multiple of 16 are padded with zero weights (computed,
//! never written).
//!
//! bf16 weights pair inputs up: one u32 per lane holds inputs 2j (low half) and 2j + 1 (high
//! half), so one 64-byte load brings two inputs of a panel and widening each is one shift or
//! one mask (`bf16 << 16` is the f32, and so is `pair & 0xFFFF_0000`) instead of a widening
//! move and a shift per input: fewer instructions beside the FMAs, which is what kept the
//! bf16 product above its memory floor. An odd last input pairs with a zero.

use std::sync::Arc;

use super::arena::WeightArena;
use super::kernels::LANES;

#[derive(Debug, Clone)]
enum Data {
    F32(Vec<f32>),
    /// Round-to-nearest-even upper halves of the f32 weights, two inputs per u32
    /// (`panel[p][j][l] = bf16(W[16p + l, 2j]) | bf16(W[16p + l, 2j + 1]) << 16`).
    Bf16(Vec<u32>),
    /// Either of the above moved into a model's one buffer (`arena.rs`): words
    /// `offset..offset + len`.
    Shared {
        arena: Arc<WeightArena>,
        offset: usize,
        len: usize,
        bf16: bool,
    },
}

// By bits, not by value: the same bits is what moving weights between buffers must keep (a
// NaN weight equals itself, 0.0 and -0.0 differ).
impl PartialEq for Data {
    fn eq(&self, other: &Self) -> bool {
        match (self.view(), other.view()) {
            (PackedData::F32(a), PackedData::F32(b)) => a.iter().map(|v| v.to_bits()).eq(b.iter().map(|v| v.to_bits())),
            (PackedData::Bf16(a), PackedData::Bf16(b)) => a == b,
            _ => false,
        }
    }
}

impl Data {
    fn view(&self) -> PackedData<'_> {
        match self {
            Data::F32(d) => PackedData::F32(d),
            Data::Bf16(d) => PackedData::Bf16(d),
            Data::Shared { arena, offset, len, bf16: false } => PackedData::F32(arena.f32s(*offset, *len)),
            Data::Shared { arena, offset, len, bf16: true } => PackedData::Bf16(arena.u32s(*offset, *len)),
        }
    }

    fn is_bf16(&self) -> bool {
        matches!(self, Data::Bf16(_) | Data::Shared { bf16: true, .. })
    }

    /// Stored 4-byte words: f32 weights or bf16 pairs.
    fn words(&self) -> usize {
        match self.view() {
            PackedData::F32(d) => d.len(),
            PackedData::Bf16(d) => d.len(),
        }
    }
}

/// Words each matrix starts on in a shared buffer: one 64-byte line.
const LINE_WORDS: usize = 16;

/// `W` [out, in] and `b` [out], packed.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedMatrix {
    data: Data,
    /// [panels × 16], zero-padded.
    bias: Vec<f32>,
    inputs: usize,
    outputs: usize,
}

/// What the kernels read: a borrowed [`PackedMatrix`].
#[derive(Debug, Clone, Copy)]
pub struct PackedRef<'a> {
    pub(crate) data: PackedData<'a>,
    pub(crate) bias: &'a [f32],
    pub inputs: usize,
    pub outputs: usize,
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum PackedData<'a> {
    F32(&'a [f32]),
    Bf16(&'a [u32]),
}

impl PackedRef<'_> {
    pub fn panels(&self) -> usize {
        self.outputs.div_ceil(LANES)
    }
}

/// f32 → bf16 by round to nearest, ties to even (what `torch.Tensor.bfloat16()` does); NaN
/// stays NaN.
pub fn f32_to_bf16(v: f32) -> u16 {
    let bits = v.to_bits();
    if v.is_nan() {
        return ((bits >> 16) | 0x40) as u16;
    }
    let round = 0x7FFF + ((bits >> 16) & 1);
    (bits.wrapping_add(round) >> 16) as u16
}

/// bf16 → f32, exactly: the bf16 bits are the upper half of the f32.
#[inline(always)]
pub fn bf16_to_f32(v: u16) -> f32 {
    f32::from_bits(u32::from(v) << 16)
}

impl PackedMatrix {
    /// From row-major `w` [outputs, inputs] and `bias` [outputs] (lengths checked by the
    /// caller's shapes; a short slice panics, a programming error).
    pub fn from_rows(w: &[f32], bias: &[f32], outputs: usize, inputs: usize) -> Self {
        assert_eq!(w.len(), outputs * inputs, "weight is not [out, in]");
        assert_eq!(bias.len(), outputs, "bias is not [out]");
        let panels = outputs.div_ceil(LANES);
        let mut data = vec![0.0f32; panels * inputs * LANES];
        for o in 0..outputs {
            let (p, l) = (o / LANES, o % LANES);
            for k in 0..inputs {
                data[(p * inputs + k) * LANES + l] = w[o * inputs + k];
            }
        }
        let mut padded = vec![0.0f32; panels * LANES];
        padded[..outputs].copy_from_slice(bias);
        Self { data: Data::F32(data), bias: padded, inputs, outputs }
    }

    /// The same matrix with its weights rounded to bf16 (the bias stays f32).
    pub fn to_bf16(&self) -> Self {
        let data = match self.data.view() {
            PackedData::F32(d) => {
                let (inputs, pairs) = (self.inputs, self.inputs.div_ceil(2));
                let panels = self.outputs.div_ceil(LANES);
                let mut packed = vec![0u32; panels * pairs * LANES];
                for p in 0..panels {
                    let panel = &d[p * inputs * LANES..][..inputs * LANES];
                    for k in 0..inputs {
                        for l in 0..LANES {
                            let half = u32::from(f32_to_bf16(panel[k * LANES + l]));
                            packed[(p * pairs + k / 2) * LANES + l] |= half << (16 * (k % 2));
                        }
                    }
                }
                Data::Bf16(packed)
            }
            PackedData::Bf16(d) => Data::Bf16(d.to_vec()),
        };
        Self { data, bias: self.bias.clone(), inputs: self.inputs, outputs: self.outputs }
    }

    pub fn inputs(&self) -> usize {
        self.inputs
    }

    pub fn outputs(&self) -> usize {
        self.outputs
    }

    pub fn view(&self) -> PackedRef<'_> {
        PackedRef { data: self.data.view(), bias: &self.bias, inputs: self.inputs, outputs: self.outputs }
    }

    /// Bytes one product streams (weights as stored, f32 bias).
    pub fn weight_bytes(&self) -> usize {
        let per = if self.data.is_bf16() { 2 } else { 4 };
        per * self.inputs * self.outputs + 4 * self.outputs
    }

    /// Words this matrix takes in a shared buffer, its start rounded to a line.
    fn words_in_arena(&self) -> usize {
        self.data.words().next_multiple_of(LINE_WORDS)
    }

    /// Whether this matrix's weights live in `arena`.
    #[cfg(test)]
    pub(crate) fn is_in(&self, arena: &Arc<WeightArena>) -> bool {
        matches!(&self.data, Data::Shared { arena: a, .. } if Arc::ptr_eq(a, arena))
    }
}

/// Moves every matrix's weights into one buffer, in the order given (a frame's reading order
/// keeps the frame one walk through it), and returns the buffer. Values, and so results,
/// are unchanged.
pub(crate) fn share_one_buffer(matrices: &mut [&mut PackedMatrix]) -> Arc<WeightArena> {
    let words: usize = matrices.iter().map(|m| m.words_in_arena()).sum();
    let arena = Arc::new(WeightArena::new(words, |all| {
        let mut at = 0;
        for m in matrices.iter() {
            match m.data.view() {
                PackedData::F32(d) => all[at..at + d.len()].iter_mut().zip(d).for_each(|(w, v)| *w = v.to_bits()),
                PackedData::Bf16(d) => all[at..at + d.len()].copy_from_slice(d),
            }
            at += m.words_in_arena();
        }
    }));
    let mut at = 0;
    for m in matrices.iter_mut() {
        let step = m.words_in_arena();
        m.data = Data::Shared { arena: Arc::clone(&arena), offset: at, len: m.data.words(), bf16: m.data.is_bf16() };
        at += step;
    }
    arena
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(f32_to_bf16(1.0), 0x3F80);
        // 1 + 2^-8 is halfway between bf16 1.0 and 1.0078125: ties to even (1.0).
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F80_8000)), 0x3F80);
        // Just above halfway rounds up.
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F80_8001)), 0x3F81);
        // Halfway with an odd lower bit rounds up to even.
        assert_eq!(f32_to_bf16(f32::from_bits(0x3F81_8000)), 0x3F82);
        assert_eq!(f32_to_bf16(-2.5), 0xC020);
        assert!(bf16_to_f32(f32_to_bf16(f32::NAN)).is_nan());
        assert_eq!(f32_to_bf16(f32::INFINITY), 0x7F80);
    }

    #[test]
    fn packing_puts_each_weight_in_its_panel_lane() {
        let (outputs, inputs) = (19, 3);
        let w: Vec<f32> = (0..outputs * inputs).map(|i| i as f32).collect();
        let m = PackedMatrix::from_rows(&w, &vec![0.5; outputs], outputs, inputs);
        let PackedData::F32(d) = m.view().data else { panic!("f32") };
        assert_eq!(d.len(), 2 * inputs * LANES);
        // Output 17 = panel 1, lane 1; input 2.
        assert_eq!(d[(inputs + 2) * LANES + 1], w[17 * inputs + 2]);
        // Padding outputs 19..32 are zero.
        assert_eq!(d[(inputs + 2) * LANES + 5], 0.0);
        assert_eq!(m.view().bias.len(), 32);
    }

    #[test]
    fn bf16_packing_pairs_inputs_in_each_lane() {
        let (outputs, inputs) = (19, 3);
        let w: Vec<f32> = (0..outputs * inputs).map(|i| i as f32).collect();
        let m = PackedMatrix::from_rows(&w, &vec![0.5; outputs], outputs, inputs).to_bf16();
        let PackedData::Bf16(d) = m.view().data else { panic!("bf16") };
        // Two pairs per panel (inputs 0–1, 2 and a zero).
        assert_eq!(d.len(), 2 * 2 * LANES);
        // Output 17 = panel 1, lane 1: inputs 0 and 1 share pair 0, input 2 is alone in pair 1.
        let lane = |j: usize| d[(2 + j) * LANES + 1];
        assert_eq!(bf16_to_f32(lane(0) as u16), w[17 * inputs]);
        assert_eq!(bf16_to_f32((lane(0) >> 16) as u16), w[17 * inputs + 1]);
        assert_eq!(bf16_to_f32(lane(1) as u16), w[17 * inputs + 2]);
        assert_eq!(lane(1) >> 16, 0);
        assert_eq!(m.weight_bytes(), 2 * outputs * inputs + 4 * outputs);
    }
}
