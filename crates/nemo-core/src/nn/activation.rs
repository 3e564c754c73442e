//! Element-wise activations, in place.

/// `nn.LeakyReLU()`'s default negative slope.
pub const LEAKY_RELU_SLOPE: f32 = 0.01;

// Both as selects, so the loops vectorise (a conditional store did not), and NaN stays NaN as
// in PyTorch (`f32::max(NaN, 0)` is 0).

pub fn leaky_relu_in_place(x: &mut [f32], slope: f32) {
    for v in x {
        *v = if *v < 0.0 { *v * slope } else { *v };
    }
}

pub fn relu_in_place(x: &mut [f32]) {
    for v in x {
        *v = if *v < 0.0 { 0.0 } else { *v };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activations_match_pytorch_including_nan() {
        let mut x = [-2.0, -0.5, 0.0, 3.0, f32::NAN];
        relu_in_place(&mut x);
        assert_eq!(&x[..4], &[0.0, 0.0, 0.0, 3.0]);
        assert!(x[4].is_nan());
        let mut x = [-2.0, 0.5, f32::NAN];
        leaky_relu_in_place(&mut x, LEAKY_RELU_SLOPE);
        assert_eq!(&x[..2], &[-2.0 * LEAKY_RELU_SLOPE, 0.5]);
        assert!(x[2].is_nan());
    }
}
