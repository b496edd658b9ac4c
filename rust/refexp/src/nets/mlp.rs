//! Dense multilayer perceptrons in f32, evaluated pair by pair without allocation.
//!
//! Weights are stored column-major as `out x in` nalgebra matrices, so column `i` (the weights
//! that input `i` contributes to every output) is contiguous: a layer is `in` AXPY updates of
//! width `out`, which the compiler vectorises. The summation order is fixed (bias, then inputs
//! in order), so a pair's result does not depend on which batch it is evaluated in.

use nalgebra::{DMatrix, DVector};

use crate::error::{model_err, Result};

/// The widest layer accepted from a weights file.
pub const MAX_WIDTH: usize = 1024;

/// A layer's non-linearity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    Identity,
    Relu,
    Sigmoid,
    Softmax,
}

impl Activation {
    /// Parses the name used in weights metadata.
    pub fn parse(name: &str) -> Option<Activation> {
        match name {
            "identity" | "linear" => Some(Activation::Identity),
            "relu" => Some(Activation::Relu),
            "sigmoid" => Some(Activation::Sigmoid),
            "softmax" => Some(Activation::Softmax),
            _ => None,
        }
    }

    /// The name used in weights metadata.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Identity => "identity",
            Activation::Relu => "relu",
            Activation::Sigmoid => "sigmoid",
            Activation::Softmax => "softmax",
        }
    }

    fn apply(self, v: &mut [f32]) {
        match self {
            Activation::Identity => {}
            Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
            Activation::Sigmoid => v.iter_mut().for_each(|x| *x = 1.0 / (1.0 + (-*x).exp())),
            Activation::Softmax => {
                let m = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let mut sum = 0.0;
                for x in v.iter_mut() {
                    *x = (*x - m).exp();
                    sum += *x;
                }
                let inv = 1.0 / sum;
                v.iter_mut().for_each(|x| *x *= inv);
            }
        }
    }
}

/// One fully connected layer `y = act(W x + b)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    weight: DMatrix<f32>,
    bias: DVector<f32>,
    activation: Activation,
}

impl Dense {
    /// A layer from a row-major `out x in` weight (the torch / safetensors layout) and a bias.
    pub fn from_row_major(
        out: usize,
        inp: usize,
        weight: &[f32],
        bias: &[f32],
        activation: Activation,
    ) -> Result<Dense> {
        if out == 0 || inp == 0 || out > MAX_WIDTH || inp > MAX_WIDTH {
            return Err(model_err!(
                "layer of shape {out} x {inp} is outside the supported 1..={MAX_WIDTH}"
            ));
        }
        if weight.len() != out * inp || bias.len() != out {
            return Err(model_err!(
                "layer weight has {} values and bias {}, expected {} and {out}",
                weight.len(),
                bias.len(),
                out * inp
            ));
        }
        if weight.iter().chain(bias).any(|v| !v.is_finite()) {
            return Err(model_err!(
                "layer of shape {out} x {inp} contains NaN or infinite weights"
            ));
        }
        Ok(Dense {
            weight: DMatrix::from_row_slice(out, inp, weight),
            bias: DVector::from_column_slice(bias),
            activation,
        })
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.weight.ncols()
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.weight.nrows()
    }

    /// The activation.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Column `i` of the weight: what input `i` adds to each output.
    pub fn column(&self, i: usize) -> &[f32] {
        let o = self.outputs();
        &self.weight.as_slice()[i * o..(i + 1) * o]
    }

    /// The bias.
    pub fn bias(&self) -> &[f32] {
        self.bias.as_slice()
    }

    /// `out = act(W x + bias)`; `bias` overrides the layer's own (see [`Mlp::split_input`]).
    #[inline]
    fn eval(&self, x: &[f32], bias: &[f32], out: &mut [f32]) {
        let o = self.outputs();
        let out = &mut out[..o];
        out.copy_from_slice(&bias[..o]);
        let w = self.weight.as_slice();
        for (xi, col) in x.iter().zip(w.chunks_exact(o)) {
            for (y, wv) in out.iter_mut().zip(col) {
                *y += wv * xi;
            }
        }
        self.activation.apply(out);
    }
}

/// A stack of dense layers.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    layers: Vec<Dense>,
    widest: usize,
}

impl Mlp {
    /// Chains layers, checking that each layer's input width is the previous output width.
    pub fn new(layers: Vec<Dense>) -> Result<Mlp> {
        let Some(first) = layers.first() else {
            return Err(model_err!("a network needs at least one layer"));
        };
        let mut width = first.inputs();
        for (k, l) in layers.iter().enumerate() {
            if l.inputs() != width {
                return Err(model_err!(
                    "layer {k} takes {} inputs but the previous layer gives {width}",
                    l.inputs()
                ));
            }
            width = l.outputs();
        }
        let widest = layers.iter().map(Dense::outputs).max().unwrap_or(0);
        Ok(Mlp { layers, widest })
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs()
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs()
    }

    /// The layers.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Scratch space [`Mlp::forward`] needs: allocate once per call, reuse for every pair.
    pub fn scratch(&self) -> Vec<f32> {
        vec![0.0; 2 * self.widest]
    }

    /// Evaluates one input vector; `out` receives [`Mlp::outputs`] values. The plain
    /// definition of the networks: [`crate::nets::kernel`] evaluates them in batches and is tested
    /// against this.
    pub fn forward(&self, x: &[f32], scratch: &mut [f32], out: &mut [f32]) {
        let (a, b) = scratch.split_at_mut(self.widest);
        let last = self.layers.len() - 1;
        let mut cur: &mut [f32] = a;
        let mut next: &mut [f32] = b;
        for (k, layer) in self.layers.iter().enumerate() {
            let input: &[f32] = if k == 0 {
                x
            } else {
                &cur[..self.layers[k - 1].outputs()]
            };
            if k == last {
                layer.eval(input, layer.bias(), out);
            } else {
                layer.eval(input, layer.bias(), next);
                std::mem::swap(&mut cur, &mut next);
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    fn layer(out: usize, inp: usize, w: &[f32], b: &[f32], a: Activation) -> Dense {
        Dense::from_row_major(out, inp, w, b, a).unwrap()
    }

    #[test]
    fn forward_matches_hand_computation() {
        // 2 -> 2 (relu) -> 2 (softmax)
        let l1 = layer(2, 2, &[1.0, -1.0, 0.5, 2.0], &[0.0, -1.0], Activation::Relu);
        let l2 = layer(
            2,
            2,
            &[1.0, 0.0, 0.0, 1.0],
            &[0.0, 0.0],
            Activation::Softmax,
        );
        let net = Mlp::new(vec![l1, l2]).unwrap();
        let mut s = net.scratch();
        let mut out = [0.0; 2];
        net.forward(&[3.0, 1.0], &mut s, &mut out);
        // hidden = relu([3-1, 1.5+2-1]) = [2, 2.5]
        let e = [(-0.5f32).exp(), 1.0];
        let z = e[0] + e[1];
        assert!((out[0] - e[0] / z).abs() < 1e-6 && (out[1] - e[1] / z).abs() < 1e-6);
    }

    #[test]
    fn bad_layers_are_rejected() {
        assert!(Dense::from_row_major(2, 2, &[1.0; 3], &[0.0; 2], Activation::Relu).is_err());
        assert!(
            Dense::from_row_major(2, 1, &[f32::NAN, 1.0], &[0.0; 2], Activation::Relu).is_err()
        );
        assert!(Dense::from_row_major(0, 1, &[], &[], Activation::Relu).is_err());
        let a = layer(2, 3, &[0.0; 6], &[0.0; 2], Activation::Relu);
        let b = layer(1, 3, &[0.0; 3], &[0.0], Activation::Sigmoid);
        assert!(Mlp::new(vec![a, b]).is_err());
        assert!(Mlp::new(vec![]).is_err());
    }
}
