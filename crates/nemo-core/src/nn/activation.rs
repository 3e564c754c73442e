//! Element-wise activations, in place.

/// `nn.LeakyReLU()`'s default negative slope.
pub const LEAKY_RELU_SLOPE: f32 = 0.01;

pub fn leaky_relu_in_place(x: &mut [f32], slope: f32) {
    for v in x {
        if *v < 0.0 {
            *v *= slope;
        }
    }
}

pub fn relu_in_place(x: &mut [f32]) {
    for v in x {
        *v = v.max(0.0);
    }
}
