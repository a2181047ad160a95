//! The feed-forward preference network (Sec. IV): sigmoid hidden layers, a
//! linear output layer of `K` values, on faer.
//!
//! All parameters live in one flat vector (so an optimiser step, a snapshot
//! and a transfer are plain slice operations). Layer `l` stores its weight
//! matrix `W_l` (`outputs x inputs`, column-major) followed by its bias
//! (`outputs`). A batch is a matrix with one example per row; a layer
//! computes `Z = A W^T + 1 b^T` and, if hidden, `A' = sigmoid(Z)`.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result, invalid};

/// The shape of a network: inputs, hidden layer widths, outputs.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Architecture {
    /// Number of inputs (`K * M` for a preference model).
    pub inputs: usize,
    /// Width of each sigmoid hidden layer, first to last (may be empty: a
    /// linear model).
    pub hidden: Vec<usize>,
    /// Number of linear outputs (`K`).
    pub outputs: usize,
}

impl Architecture {
    /// A validated architecture: every size positive.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the zero size.
    pub fn new(inputs: usize, hidden: Vec<usize>, outputs: usize) -> Result<Self> {
        let a = Self {
            inputs,
            hidden,
            outputs,
        };
        a.validate()?;
        Ok(a)
    }

    /// Checks that every size is positive.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`].
    pub fn validate(&self) -> Result<()> {
        if self.inputs == 0 {
            return Err(invalid("architecture.inputs", "must be positive"));
        }
        if self.outputs == 0 {
            return Err(invalid("architecture.outputs", "must be positive"));
        }
        if let Some(i) = self.hidden.iter().position(|&h| h == 0) {
            return Err(invalid(
                "architecture.hidden",
                format!("layer {i} has width 0"),
            ));
        }
        // The parameters must be countable and fit in memory at all (a
        // model file can declare any sizes).
        let fits = self
            .checked_parameter_count()
            .and_then(|n| n.checked_mul(std::mem::size_of::<f64>()))
            .is_some_and(|bytes| bytes <= isize::MAX as usize);
        if !fits {
            return Err(invalid(
                "architecture",
                format!(
                    "{} inputs, hidden {:?}, {} outputs: too many parameters",
                    self.inputs, self.hidden, self.outputs
                ),
            ));
        }
        Ok(())
    }

    /// The number of parameters, `None` if it overflows `usize`.
    fn checked_parameter_count(&self) -> Option<usize> {
        (0..self.layer_count())
            .filter_map(|l| self.layer_shape(l))
            .try_fold(0usize, |sum, (o, i)| {
                o.checked_mul(i)?.checked_add(o)?.checked_add(sum)
            })
    }

    /// Number of weight layers (hidden layers + the output layer).
    pub fn layer_count(&self) -> usize {
        self.hidden.len() + 1
    }

    /// `(outputs, inputs)` of weight layer `l`, or `None` if out of range.
    pub fn layer_shape(&self, l: usize) -> Option<(usize, usize)> {
        let n = self.hidden.len();
        if l > n {
            return None;
        }
        let inp = if l == 0 {
            self.inputs
        } else {
            self.hidden[l - 1]
        };
        let out = if l == n { self.outputs } else { self.hidden[l] };
        Some((out, inp))
    }

    /// Total number of parameters (weights and biases); `usize::MAX` for an
    /// architecture too large to count (which [`Architecture::validate`]
    /// rejects).
    pub fn parameter_count(&self) -> usize {
        self.checked_parameter_count().unwrap_or(usize::MAX)
    }

    fn layout(&self) -> Vec<LayerLayout> {
        let mut off = 0;
        (0..self.layer_count())
            .filter_map(|l| self.layer_shape(l))
            .map(|(outputs, inputs)| {
                let weights = off;
                let bias = off + outputs * inputs;
                off = bias + outputs;
                LayerLayout {
                    inputs,
                    outputs,
                    weights,
                    bias,
                }
            })
            .collect()
    }

    fn widest(&self) -> usize {
        self.hidden
            .iter()
            .copied()
            .chain([self.inputs, self.outputs])
            .max()
            .unwrap_or(1)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LayerLayout {
    inputs: usize,
    outputs: usize,
    weights: usize,
    bias: usize,
}

/// A read-only view of one weight layer.
#[derive(Clone, Copy, Debug)]
pub struct Layer<'a> {
    /// `outputs x inputs`: row `o` holds the incoming weights of neuron `o`.
    pub weights: MatRef<'a, f64>,
    /// One bias per neuron.
    pub bias: &'a [f64],
}

/// A mutable view of one weight layer (for transfer methods).
#[derive(Debug)]
pub struct LayerMut<'a> {
    /// `outputs x inputs`: row `o` holds the incoming weights of neuron `o`.
    pub weights: MatMut<'a, f64>,
    /// One bias per neuron.
    pub bias: &'a mut [f64],
}

/// A feed-forward network with sigmoid hidden layers and a linear output
/// layer (Sec. IV).
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    arch: Architecture,
    params: Vec<f64>,
    layout: Vec<LayerLayout>,
}

use crate::fastmath::sigmoid;

impl Network {
    /// A network with seeded Glorot-uniform weights
    /// (`U(-sqrt(6 / (in + out)), +sqrt(6 / (in + out)))`) and zero biases.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for an invalid architecture.
    pub fn new(arch: Architecture, seed: u64) -> Result<Self> {
        arch.validate()?;
        let layout = arch.layout();
        let mut params = vec![0.0; arch.parameter_count()];
        let mut rng = StdRng::seed_from_u64(seed);
        for l in &layout {
            let limit = (6.0 / (l.inputs + l.outputs) as f64).sqrt();
            for w in &mut params[l.weights..l.bias] {
                *w = rng.random_range(-limit..limit);
            }
        }
        Ok(Self {
            arch,
            params,
            layout,
        })
    }

    /// A network with the given flat parameters (see the module docs for the
    /// order).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] for a wrong length,
    /// [`ModelError::InvalidConfig`] for a non-finite parameter or an invalid
    /// architecture.
    pub fn from_parameters(arch: Architecture, params: Vec<f64>) -> Result<Self> {
        arch.validate()?;
        check_params(&arch, &params)?;
        let layout = arch.layout();
        Ok(Self {
            arch,
            params,
            layout,
        })
    }

    /// The shape.
    pub fn architecture(&self) -> &Architecture {
        &self.arch
    }

    /// All parameters, flat.
    pub fn parameters(&self) -> &[f64] {
        &self.params
    }

    /// All parameters, flat and mutable.
    pub fn parameters_mut(&mut self) -> &mut [f64] {
        &mut self.params
    }

    /// Replaces all parameters.
    ///
    /// # Errors
    /// As [`Network::from_parameters`].
    pub fn set_parameters(&mut self, params: &[f64]) -> Result<()> {
        check_params(&self.arch, params)?;
        self.params.copy_from_slice(params);
        Ok(())
    }

    /// Number of weight layers.
    pub fn layer_count(&self) -> usize {
        self.layout.len()
    }

    /// Layer `l` (0 = first hidden layer, last = output layer).
    pub fn layer(&self, l: usize) -> Option<Layer<'_>> {
        let ly = *self.layout.get(l)?;
        Some(Layer {
            weights: MatRef::from_column_major_slice(
                &self.params[ly.weights..ly.bias],
                ly.outputs,
                ly.inputs,
            ),
            bias: &self.params[ly.bias..ly.bias + ly.outputs],
        })
    }

    /// Layer `l`, mutable.
    pub fn layer_mut(&mut self, l: usize) -> Option<LayerMut<'_>> {
        let ly = *self.layout.get(l)?;
        let (w, b) =
            self.params[ly.weights..ly.bias + ly.outputs].split_at_mut(ly.bias - ly.weights);
        Some(LayerMut {
            weights: MatMut::from_column_major_slice_mut(w, ly.outputs, ly.inputs),
            bias: b,
        })
    }

    /// Shapes and parameter offsets of the weight layers, for the blocked
    /// kernels.
    pub(crate) fn layer_shapes(&self) -> Vec<crate::kernel::LayerShape> {
        self.layout
            .iter()
            .map(|l| crate::kernel::LayerShape {
                inputs: l.inputs,
                outputs: l.outputs,
                weights: l.weights,
                bias: l.bias,
            })
            .collect()
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.params.iter().all(|p| p.is_finite())
    }

    /// Outputs of one input vector, into `out` (length `outputs`).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] for wrong lengths.
    pub fn forward_one(&self, x: &[f64], out: &mut [f64]) -> Result<()> {
        if x.len() != self.arch.inputs {
            return Err(ModelError::ShapeMismatch {
                what: "network inputs",
                expected: self.arch.inputs,
                found: x.len(),
            });
        }
        if out.len() != self.arch.outputs {
            return Err(ModelError::ShapeMismatch {
                what: "network outputs",
                expected: self.arch.outputs,
                found: out.len(),
            });
        }
        let w = self.arch.widest();
        let mut a = vec![0.0; 2 * w];
        let (cur, next) = a.split_at_mut(w);
        cur[..x.len()].copy_from_slice(x);
        let (mut cur, mut next) = (cur, next);
        let last = self.layout.len() - 1;
        for (l, ly) in self.layout.iter().enumerate() {
            let wts = &self.params[ly.weights..ly.bias];
            let dst = &mut next[..ly.outputs];
            dst.copy_from_slice(&self.params[ly.bias..ly.bias + ly.outputs]);
            for (i, &ai) in cur[..ly.inputs].iter().enumerate() {
                let col = &wts[i * ly.outputs..(i + 1) * ly.outputs];
                for (d, &wi) in dst.iter_mut().zip(col) {
                    *d += wi * ai;
                }
            }
            if l < last {
                for d in dst.iter_mut() {
                    *d = sigmoid(*d);
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        out.copy_from_slice(&cur[..self.arch.outputs]);
        Ok(())
    }

    /// Outputs of a batch (`n x inputs`, one example per row) as an
    /// `n x outputs` matrix.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] if the batch has the wrong width.
    pub fn forward_batch(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>> {
        if x.ncols() != self.arch.inputs {
            return Err(ModelError::ShapeMismatch {
                what: "batch columns (network inputs)",
                expected: self.arch.inputs,
                found: x.ncols(),
            });
        }
        let mut ws = Workspace::new(&self.arch, x.nrows());
        self.forward(x, &mut ws);
        Ok(ws.acts.pop().unwrap_or_else(|| Mat::zeros(0, 0)))
    }

    /// Forward pass of a batch into the workspace; `ws.output()` holds the
    /// result. `x` must be `ws.n x inputs`.
    pub(crate) fn forward(&self, x: MatRef<'_, f64>, ws: &mut Workspace) {
        let last = self.layout.len() - 1;
        for (l, ly) in self.layout.iter().enumerate() {
            let w = MatRef::from_column_major_slice(
                &self.params[ly.weights..ly.bias],
                ly.outputs,
                ly.inputs,
            );
            let bias = &self.params[ly.bias..ly.bias + ly.outputs];
            let (prev, rest) = ws.acts.split_at_mut(l);
            let z = &mut rest[0];
            let a_prev = if l == 0 { x } else { prev[l - 1].as_ref() };
            matmul(
                z.as_mut(),
                Accum::Replace,
                a_prev,
                w.transpose(),
                1.0,
                Par::Seq,
            );
            clear_upper_simd_state();
            for (j, &b) in bias.iter().enumerate() {
                let col = z.col_as_slice_mut(j);
                if l < last {
                    for v in col.iter_mut() {
                        *v = sigmoid(*v + b);
                    }
                } else {
                    for v in col.iter_mut() {
                        *v += b;
                    }
                }
            }
        }
    }

    /// Backpropagation. Expects `ws` to hold a forward pass of `x` and
    /// `ws.deltas[last]` to hold `dL/dY` (`n x outputs`); writes `dL/dtheta`
    /// into `grad` (same layout as the parameters).
    pub(crate) fn backward(&self, x: MatRef<'_, f64>, ws: &mut Workspace, grad: &mut [f64]) {
        let layers = self.layout.len();
        for l in (0..layers).rev() {
            let ly = self.layout[l];
            let (dprev, drest) = ws.deltas.split_at_mut(l);
            let g = &drest[0];
            let a_prev = if l == 0 { x } else { ws.acts[l - 1].as_ref() };
            let (gw, gb) =
                grad[ly.weights..ly.bias + ly.outputs].split_at_mut(ly.bias - ly.weights);
            let gw = MatMut::from_column_major_slice_mut(gw, ly.outputs, ly.inputs);
            matmul(gw, Accum::Replace, g.transpose(), a_prev, 1.0, Par::Seq);
            for (j, b) in gb.iter_mut().enumerate() {
                *b = g.col_as_slice(j).iter().sum();
            }
            if l > 0 {
                let w = MatRef::from_column_major_slice(
                    &self.params[ly.weights..ly.bias],
                    ly.outputs,
                    ly.inputs,
                );
                let d = &mut dprev[l - 1];
                matmul(d.as_mut(), Accum::Replace, g.as_ref(), w, 1.0, Par::Seq);
                let a = &ws.acts[l - 1];
                for j in 0..ly.inputs {
                    let ac = a.col_as_slice(j);
                    for (dv, &av) in d.col_as_slice_mut(j).iter_mut().zip(ac) {
                        *dv *= av * (1.0 - av);
                    }
                }
            }
        }
        clear_upper_simd_state();
    }
}

/// Works around a performance trap: faer's x86 matrix-multiply kernels
/// (hand-written assembly in `private-gemm-x86`) return with the upper
/// halves of the vector registers dirty and no `vzeroupper`. Until
/// something clears that state, every libm call (`exp`, `ln`) runs ~40x
/// slower (measured on this machine: `exp` on 7560 values 29 us -> 1.1 ms),
/// which made the sigmoid, not the matmul, the cost of training. A faer
/// reduction runs through a `#[target_feature]` SIMD function, whose
/// compiled epilogue contains `vzeroupper`; summing a tiny matrix therefore
/// clears the state safely, for about 10 ns.
#[inline]
pub(crate) fn clear_upper_simd_state() {
    thread_local! {
        static TINY: Mat<f64> = Mat::zeros(4, 1);
    }
    TINY.with(|m| {
        std::hint::black_box(m.sum());
    });
}

fn check_params(arch: &Architecture, params: &[f64]) -> Result<()> {
    if params.len() != arch.parameter_count() {
        return Err(ModelError::ShapeMismatch {
            what: "network parameters",
            expected: arch.parameter_count(),
            found: params.len(),
        });
    }
    if let Some(i) = params.iter().position(|p| !p.is_finite()) {
        return Err(invalid(
            "parameters",
            format!("parameter {i} is {}", params[i]),
        ));
    }
    Ok(())
}

/// Preallocated activations and deltas for a batch of `n` examples.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    pub(crate) n: usize,
    /// Layer outputs, `n x outputs_l` (after the sigmoid for hidden layers).
    pub(crate) acts: Vec<Mat<f64>>,
    /// `dL/dZ_l`, `n x outputs_l`.
    pub(crate) deltas: Vec<Mat<f64>>,
}

impl Workspace {
    pub(crate) fn new(arch: &Architecture, n: usize) -> Self {
        let widths: Vec<usize> = (0..arch.layer_count())
            .filter_map(|l| arch.layer_shape(l))
            .map(|(o, _)| o)
            .collect();
        Self {
            n,
            acts: widths.iter().map(|&w| Mat::zeros(n, w)).collect(),
            deltas: widths.iter().map(|&w| Mat::zeros(n, w)).collect(),
        }
    }

    /// The network outputs of the last forward pass.
    pub(crate) fn output(&self) -> &Mat<f64> {
        &self.acts[self.acts.len() - 1]
    }

    /// The outputs and the output-delta buffer, together.
    pub(crate) fn output_and_delta(&mut self) -> (&Mat<f64>, &mut Mat<f64>) {
        let l = self.acts.len() - 1;
        (&self.acts[l], &mut self.deltas[l])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn architecture_layout() {
        let a = Architecture::new(15, vec![10, 4], 3).unwrap();
        assert_eq!(a.layer_count(), 3);
        assert_eq!(a.layer_shape(0), Some((10, 15)));
        assert_eq!(a.layer_shape(2), Some((3, 4)));
        assert_eq!(a.layer_shape(3), None);
        assert_eq!(a.parameter_count(), 160 + 44 + 15);
        assert!(Architecture::new(15, vec![0], 3).is_err());
        assert!(Architecture::new(0, vec![], 3).is_err());
    }

    #[test]
    fn batched_and_single_forward_agree() {
        let net = Network::new(Architecture::new(6, vec![5, 4], 3).unwrap(), 3).unwrap();
        let x = Mat::<f64>::from_fn(7, 6, |i, j| (i as f64 - 3.0) * 0.3 + j as f64 * 0.1);
        let y = net.forward_batch(x.as_ref()).unwrap();
        let mut out = [0.0; 3];
        for i in 0..7 {
            let row: Vec<f64> = (0..6).map(|j| x[(i, j)]).collect();
            net.forward_one(&row, &mut out).unwrap();
            for k in 0..3 {
                assert_abs_diff_eq!(out[k], y[(i, k)], epsilon = 1e-12);
            }
        }
        assert!(net.forward_one(&[0.0; 5], &mut out).is_err());
    }

    #[test]
    fn seeded_init_is_deterministic_and_layers_view_the_parameters() {
        let a = Architecture::new(4, vec![3], 2).unwrap();
        let n1 = Network::new(a.clone(), 9).unwrap();
        assert_eq!(n1, Network::new(a.clone(), 9).unwrap());
        assert_ne!(n1, Network::new(a.clone(), 10).unwrap());
        let mut n = n1.clone();
        let l = n.layer_mut(1).unwrap();
        let mut w = l.weights;
        w[(1, 2)] = 7.0;
        l.bias[0] = -1.0;
        assert_eq!(n.layer(1).unwrap().weights[(1, 2)], 7.0);
        // layer 1 starts after 3 x 4 weights + 3 biases; column-major 2 x 3
        assert_eq!(n.parameters()[15 + 2 * 2 + 1], 7.0);
        assert_eq!(n.parameters()[15 + 6], -1.0);
        assert!(n.layer(2).is_none());
        assert!(Network::from_parameters(a.clone(), vec![0.0; 3]).is_err());
        assert!(Network::from_parameters(a, vec![f64::NAN; 23]).is_err());
    }
}
