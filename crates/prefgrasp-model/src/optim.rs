//! Optimisers: Adam and SGD with momentum, over the flat parameter vector.

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// An optimiser and its hyper-parameters.
///
/// `Default` is Adam with learning rate 0.01 (the paper does not name its
/// optimiser; Adam trains the small full-batch problem reliably).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Optimizer {
    /// Adam (Kingma & Ba) with bias correction.
    Adam {
        /// Step size.
        learning_rate: f64,
        /// Decay of the first moment.
        beta1: f64,
        /// Decay of the second moment.
        beta2: f64,
        /// Added to the root of the second moment.
        epsilon: f64,
    },
    /// Gradient descent with (heavy-ball) momentum:
    /// `v = momentum * v + g; theta -= learning_rate * v`.
    Sgd {
        /// Step size.
        learning_rate: f64,
        /// Momentum in `[0, 1)`.
        momentum: f64,
    },
}

impl Default for Optimizer {
    fn default() -> Self {
        Self::adam(0.01)
    }
}

impl Optimizer {
    /// Adam with the usual moments (0.9, 0.999, 1e-8).
    pub fn adam(learning_rate: f64) -> Self {
        Self::Adam {
            learning_rate,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
        }
    }

    /// SGD with momentum.
    pub fn sgd(learning_rate: f64, momentum: f64) -> Self {
        Self::Sgd {
            learning_rate,
            momentum,
        }
    }

    /// Checks the hyper-parameters.
    ///
    /// # Errors
    /// [`crate::ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let pos = |field, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(field, format!("{v} is not a positive number")))
            }
        };
        let unit = |field, v: f64| {
            if v.is_finite() && (0.0..1.0).contains(&v) {
                Ok(())
            } else {
                Err(invalid(field, format!("{v} is not in [0, 1)")))
            }
        };
        match *self {
            Self::Adam {
                learning_rate,
                beta1,
                beta2,
                epsilon,
            } => {
                pos("optimizer.learning_rate", learning_rate)?;
                unit("optimizer.beta1", beta1)?;
                unit("optimizer.beta2", beta2)?;
                pos("optimizer.epsilon", epsilon)
            }
            Self::Sgd {
                learning_rate,
                momentum,
            } => {
                pos("optimizer.learning_rate", learning_rate)?;
                unit("optimizer.momentum", momentum)
            }
        }
    }
}

/// The moment buffers of an optimiser.
#[derive(Clone, Debug)]
pub(crate) struct OptimizerState {
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl OptimizerState {
    pub(crate) fn new(len: usize) -> Self {
        Self {
            m: vec![0.0; len],
            v: vec![0.0; len],
            t: 0,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.m.fill(0.0);
        self.v.fill(0.0);
        self.t = 0;
    }

    pub(crate) fn step(&mut self, opt: &Optimizer, params: &mut [f64], grad: &[f64]) {
        self.t = self.t.saturating_add(1);
        match *opt {
            Optimizer::Adam {
                learning_rate,
                beta1,
                beta2,
                epsilon,
            } => {
                let c1 = 1.0 - beta1.powi(self.t);
                let c2 = 1.0 - beta2.powi(self.t);
                let step = learning_rate * c2.sqrt() / c1;
                let eps = epsilon * c2.sqrt();
                for (((p, &g), m), v) in params
                    .iter_mut()
                    .zip(grad)
                    .zip(&mut self.m)
                    .zip(&mut self.v)
                {
                    *m = beta1 * *m + (1.0 - beta1) * g;
                    *v = beta2 * *v + (1.0 - beta2) * g * g;
                    *p -= step * *m / (v.sqrt() + eps);
                }
            }
            Optimizer::Sgd {
                learning_rate,
                momentum,
            } => {
                for ((p, &g), m) in params.iter_mut().zip(grad).zip(&mut self.m) {
                    *m = momentum * *m + g;
                    *p -= learning_rate * *m;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_optimisers_minimise_a_quadratic() {
        for opt in [Optimizer::adam(0.1), Optimizer::sgd(0.05, 0.9)] {
            let mut p = vec![3.0, -2.0];
            let mut s = OptimizerState::new(2);
            for _ in 0..500 {
                let g = vec![2.0 * p[0], 8.0 * p[1]];
                s.step(&opt, &mut p, &g);
            }
            assert!(p[0].abs() < 1e-3 && p[1].abs() < 1e-3, "{opt:?}: {p:?}");
        }
    }

    #[test]
    fn validation_names_the_field() {
        let e = Optimizer::adam(-1.0).validate().unwrap_err();
        assert!(e.to_string().contains("optimizer.learning_rate"));
        assert!(Optimizer::sgd(0.1, 1.0).validate().is_err());
        assert!(Optimizer::default().validate().is_ok());
    }
}
