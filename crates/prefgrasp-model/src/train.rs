//! The full-batch trainer: one *iteration* is one optimiser step on the
//! whole training set, of a [`Loss`].

use serde::{Deserialize, Serialize};

use crate::dataset::RankingDataset;
use crate::error::{ModelError, Result};
use crate::kernel::Blocked;
pub use crate::loss::Loss;
use crate::metrics::Metrics;
use crate::model::{Batch, PreferenceModel};
use crate::network::{Network, Workspace};
use crate::optim::{Optimizer, OptimizerState};

/// Settings of the optimisation itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The loss.
    pub loss: Loss,
    /// The optimiser.
    pub optimizer: Optimizer,
}

impl TrainConfig {
    /// Sets the loss.
    pub fn loss(mut self, loss: Loss) -> Self {
        self.loss = loss;
        self
    }

    /// Sets the optimiser.
    pub fn optimizer(mut self, optimizer: Optimizer) -> Self {
        self.optimizer = optimizer;
        self
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.optimizer.validate()
    }
}

/// Which implementation runs a training iteration ([`Trainer::with_kernel`]).
///
/// Both compute the same loss and gradient (to rounding: they sum in a
/// different order); training with either is deterministic for a seed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum IterationKernel {
    /// The faster of the two for the network's shape and the batch size
    /// (measured on the project machine; see `docs/benchmarks.md`).
    #[default]
    Auto,
    /// Fused forward, loss and backward over blocks of examples, in
    /// vectorised safe Rust (AVX2 + FMA chosen at run time where present).
    Blocked,
    /// Layer by layer with faer's matrix products (the original
    /// implementation, kept as the reference).
    Faer,
}

impl IterationKernel {
    /// The kernel `Auto` stands for, for a batch of `n` examples and `arch`.
    ///
    /// Measured on the project machine (issue 17, `docs/benchmarks.md`), the
    /// blocked kernel was faster at every shape the method uses, from
    /// 100 x 15-10-3 to 5000 x 40-64-8 (where faer's products are at their
    /// best): `Auto` is `Blocked`. The arguments are kept so that a shape
    /// rule can be added where a future measurement says so.
    pub fn resolve(self, arch: &crate::Architecture, n: usize) -> Self {
        let _ = (arch, n);
        match self {
            Self::Auto => Self::Blocked,
            k => k,
        }
    }
}

/// A model being trained full-batch on a fixed training set, with
/// preallocated buffers; [`Trainer::step`] is one iteration.
#[derive(Clone, Debug)]
pub struct Trainer {
    model: PreferenceModel,
    config: TrainConfig,
    state: OptimizerState,
    batch: Batch,
    ws: Workspace,
    grad: Vec<f64>,
    iterations: usize,
    kernel: IterationKernel,
    /// The training set in the blocked layout (when that kernel runs).
    blocked: Option<Blocked>,
}

impl Trainer {
    /// A trainer of `model` on all of `data`.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`], [`ModelError::ShapeMismatch`] if `data`
    /// does not fit the model, [`ModelError::EmptySet`] if it is empty.
    pub fn new(model: PreferenceModel, data: &RankingDataset, config: TrainConfig) -> Result<Self> {
        Self::with_indices(model, data, None, config)
    }

    /// A trainer of `model` on the examples `indices` of `data`.
    ///
    /// # Errors
    /// As [`Trainer::new`], and [`ModelError::IndexOutOfRange`].
    pub fn on_subset(
        model: PreferenceModel,
        data: &RankingDataset,
        indices: &[usize],
        config: TrainConfig,
    ) -> Result<Self> {
        Self::with_indices(model, data, Some(indices), config)
    }

    fn with_indices(
        model: PreferenceModel,
        data: &RankingDataset,
        indices: Option<&[usize]>,
        config: TrainConfig,
    ) -> Result<Self> {
        config.validate()?;
        model.check_data(data)?;
        let batch = make_batch(&model, data, indices, "training")?;
        let ws = Workspace::new(model.network().architecture(), batch.n);
        let len = model.network().parameters().len();
        Ok(Self {
            model,
            config,
            state: OptimizerState::new(len),
            batch,
            ws,
            grad: vec![0.0; len],
            iterations: 0,
            kernel: IterationKernel::Auto,
            blocked: None,
        }
        .with_kernel(IterationKernel::Auto))
    }

    /// Chooses the implementation of an iteration (default
    /// [`IterationKernel::Auto`]).
    pub fn with_kernel(mut self, kernel: IterationKernel) -> Self {
        self.kernel = kernel.resolve(self.model.network().architecture(), self.batch.n);
        self.blocked = (self.kernel == IterationKernel::Blocked)
            .then(|| Blocked::new(&self.batch, self.model.network().layer_shapes()));
        self
    }

    /// The implementation that runs the iterations (never `Auto`).
    pub fn kernel(&self) -> IterationKernel {
        self.kernel
    }

    /// One iteration: forward, loss, backpropagation, one optimiser step.
    /// Returns the loss at the parameters before the step.
    ///
    /// # Errors
    /// [`ModelError::Diverged`] if the loss is not finite (the parameters are
    /// then left as they were).
    pub fn step(&mut self) -> Result<f64> {
        self.iterations += 1;
        let loss = if let Some(blocked) = &mut self.blocked {
            let params = self.model.network().parameters();
            blocked.loss_and_gradient(params, self.config.loss, Some(&mut self.grad))
        } else {
            let net = self.model.network();
            net.forward(self.batch.x.as_ref(), &mut self.ws);
            let (y, g) = self.ws.output_and_delta();
            let loss = self.config.loss.value_and_grad(y, &self.batch, g);
            if loss.is_finite() {
                net.backward(self.batch.x.as_ref(), &mut self.ws, &mut self.grad);
            }
            loss
        };
        if !loss.is_finite() {
            return Err(ModelError::Diverged {
                iteration: self.iterations,
                loss,
            });
        }
        let params = self.model.network_mut().parameters_mut();
        self.state.step(&self.config.optimizer, params, &self.grad);
        Ok(loss)
    }

    /// Runs `iterations` steps; returns the last loss (or the current loss if
    /// `iterations == 0`).
    ///
    /// # Errors
    /// As [`Trainer::step`].
    pub fn run(&mut self, iterations: usize) -> Result<f64> {
        let mut loss = self.loss();
        for _ in 0..iterations {
            loss = self.step()?;
        }
        Ok(loss)
    }

    /// The loss at the current parameters.
    pub fn loss(&mut self) -> f64 {
        if let Some(blocked) = &mut self.blocked {
            let params = self.model.network().parameters();
            return blocked.loss_and_gradient(params, self.config.loss, None);
        }
        let net = self.model.network();
        net.forward(self.batch.x.as_ref(), &mut self.ws);
        let (y, g) = self.ws.output_and_delta();
        self.config.loss.value_and_grad(y, &self.batch, g)
    }

    /// Loss and metrics of another network of the same shape on this
    /// trainer's training set (reuses the buffers).
    pub(crate) fn evaluate_network(&mut self, net: &Network) -> (f64, Metrics) {
        net.forward(self.batch.x.as_ref(), &mut self.ws);
        let (y, g) = self.ws.output_and_delta();
        let loss = self.config.loss.value_and_grad(y, &self.batch, g);
        (loss, self.batch.metrics_of(self.ws.output()))
    }

    /// Gradient of the loss at the current parameters (flat, same layout as
    /// the parameters) and the loss.
    pub fn gradient(&mut self) -> (f64, Vec<f64>) {
        if let Some(blocked) = &mut self.blocked {
            let params = self.model.network().parameters();
            let loss = blocked.loss_and_gradient(params, self.config.loss, Some(&mut self.grad));
            return (loss, self.grad.clone());
        }
        let net = self.model.network();
        net.forward(self.batch.x.as_ref(), &mut self.ws);
        let (y, g) = self.ws.output_and_delta();
        let loss = self.config.loss.value_and_grad(y, &self.batch, g);
        net.backward(self.batch.x.as_ref(), &mut self.ws, &mut self.grad);
        (loss, self.grad.clone())
    }

    /// Number of iterations run so far.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The model as trained so far.
    pub fn model(&self) -> &PreferenceModel {
        &self.model
    }

    /// The trained model.
    pub fn into_model(self) -> PreferenceModel {
        self.model
    }

    /// The settings.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Number of training examples.
    pub fn examples(&self) -> usize {
        self.batch.n
    }

    /// Replaces the parameters (e.g. to restart from a snapshot).
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] / [`ModelError::InvalidConfig`] as
    /// [`crate::Network::set_parameters`].
    pub fn set_parameters(&mut self, params: &[f64]) -> Result<()> {
        self.model.network_mut().set_parameters(params)
    }

    /// Clears the optimiser's moment buffers and step count.
    pub fn reset_optimizer(&mut self) {
        self.state.reset();
    }

    /// Trains on other examples from now on, keeping the parameters and the
    /// optimiser state (the baseline's fresh split each epoch).
    ///
    /// # Errors
    /// As [`Trainer::on_subset`].
    pub fn set_training_set(&mut self, data: &RankingDataset, indices: &[usize]) -> Result<()> {
        self.model.check_data(data)?;
        self.batch = make_batch(&self.model, data, Some(indices), "training")?;
        if self.ws.n != self.batch.n {
            self.ws = Workspace::new(self.model.network().architecture(), self.batch.n);
        }
        if self.blocked.is_some() {
            self.blocked = Some(Blocked::new(
                &self.batch,
                self.model.network().layer_shapes(),
            ));
        }
        Ok(())
    }
}

pub(crate) fn make_batch(
    model: &PreferenceModel,
    data: &RankingDataset,
    indices: Option<&[usize]>,
    part: &'static str,
) -> Result<Batch> {
    if let Some(&index) = indices.into_iter().flatten().find(|&&i| i >= data.len()) {
        return Err(ModelError::IndexOutOfRange {
            index,
            len: data.len(),
        });
    }
    let n = indices.map_or(data.len(), |i| i.len());
    if n == 0 {
        return Err(ModelError::EmptySet { part });
    }
    Ok(Batch::new(data, indices, model.normaliser()))
}

/// A prepared evaluation set with its buffers.
#[derive(Clone, Debug)]
pub(crate) struct EvalSet {
    batch: Batch,
    ws: Workspace,
}

impl EvalSet {
    /// `None` for an empty index list.
    pub(crate) fn new(
        model: &PreferenceModel,
        data: &RankingDataset,
        indices: &[usize],
    ) -> Result<Option<Self>> {
        if indices.is_empty() {
            return Ok(None);
        }
        let batch = make_batch(model, data, Some(indices), "evaluation")?;
        let ws = Workspace::new(model.network().architecture(), batch.n);
        Ok(Some(Self { batch, ws }))
    }

    pub(crate) fn evaluate(&mut self, net: &Network) -> Metrics {
        self.batch.evaluate(net, &mut self.ws)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::GroupKey;
    use crate::normaliser::Normaliser;

    fn data() -> RankingDataset {
        let mut d = RankingDataset::new(3, 2).unwrap();
        let ranks = [[1, 2, 3], [3, 1, 2], [2, 3, 1], [1, 3, 2], [2, 1, 3]];
        for (i, r) in ranks.iter().enumerate() {
            let f: Vec<f64> = (0..6)
                .map(|j| ((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0)
                .collect();
            d.push(&f, r, GroupKey::default()).unwrap();
        }
        d
    }

    /// Central finite differences against backpropagation, every parameter of
    /// every layer (two sigmoid hidden layers and the linear output), both
    /// losses.
    #[test]
    fn gradients_match_finite_differences() {
        for loss in [Loss::SquaredError, Loss::PlackettLuce, Loss::Pairwise] {
            for hidden in [vec![], vec![4], vec![4, 3]] {
                let model = PreferenceModel::new(3, 2, &hidden, 11)
                    .unwrap()
                    .with_normaliser(Some(
                        Normaliser::new(vec![0.1, -0.2], vec![0.8, 1.3]).unwrap(),
                    ))
                    .unwrap();
                for kernel in [IterationKernel::Blocked, IterationKernel::Faer] {
                    let mut t =
                        Trainer::new(model.clone(), &data(), TrainConfig::default().loss(loss))
                            .unwrap()
                            .with_kernel(kernel);
                    // move away from the symmetric start
                    t.run(5).unwrap();
                    let (_, grad) = t.gradient();
                    let p0 = t.model().network().parameters().to_vec();
                    let h = 1e-6;
                    for i in 0..p0.len() {
                        let mut p = p0.clone();
                        p[i] = p0[i] + h;
                        t.set_parameters(&p).unwrap();
                        let lp = t.loss();
                        p[i] = p0[i] - h;
                        t.set_parameters(&p).unwrap();
                        let lm = t.loss();
                        let fd = (lp - lm) / (2.0 * h);
                        assert!(
                            (fd - grad[i]).abs() < 1e-6 + 1e-5 * fd.abs(),
                            "{kernel:?} {loss:?} {hidden:?} parameter {i}: fd {fd} vs analytic {}",
                            grad[i]
                        );
                    }
                }
            }
        }
    }

    /// A dataset of `n` examples, `k` strategies x `m` features, seeded.
    fn random_data(n: usize, k: usize, m: usize, seed: u64) -> RankingDataset {
        crate::synthetic::LinearUtilityProblem::default()
            .examples(n)
            .strategies(k)
            .weights((0..m).map(|j| 1.0 - 0.3 * j as f64).collect())
            .noise(0.3)
            .random_rank(0.1)
            .generate(seed)
            .unwrap()
    }

    /// The blocked kernel against the original faer implementation (an
    /// independent computation: layer by layer, faer's products, the losses
    /// over whole matrices) at the same parameters: loss to 1e-12 relative,
    /// every gradient component to 1e-12 relative to the gradient's largest
    /// component. Batch sizes that are not whole blocks, several
    /// superblocks, widths that are not whole tiles, one and two hidden
    /// layers, both losses.
    #[test]
    fn blocked_kernel_agrees_with_the_faer_reference() {
        let cases: &[(usize, usize, usize, &[usize])] = &[
            (1, 3, 5, &[10]),
            (37, 3, 5, &[10]),
            (100, 3, 5, &[20]),
            (203, 3, 5, &[10, 7]),
            (300, 8, 5, &[64]),
            (61, 2, 5, &[5]),
            (29, 4, 3, &[]),
            (90, 5, 8, &[33, 6]),
        ];
        let mut worst: f64 = 0.0;
        for &(n, k, m, hidden) in cases {
            for loss in [Loss::SquaredError, Loss::PlackettLuce, Loss::Pairwise] {
                let d = random_data(n, k, m, n as u64);
                let model = PreferenceModel::new(k, m, hidden, 3).unwrap();
                let cfg = TrainConfig::default().loss(loss);
                let mut fast = Trainer::new(model.clone(), &d, cfg)
                    .unwrap()
                    .with_kernel(IterationKernel::Blocked);
                let mut reference = Trainer::new(model, &d, cfg)
                    .unwrap()
                    .with_kernel(IterationKernel::Faer);
                assert_eq!(fast.kernel(), IterationKernel::Blocked);
                assert_eq!(reference.kernel(), IterationKernel::Faer);
                // away from the start, then compare at the same parameters
                reference.run(7).unwrap();
                let p = reference.model().network().parameters().to_vec();
                fast.set_parameters(&p).unwrap();
                let (lf, gf) = fast.gradient();
                let (lr, gr) = reference.gradient();
                let rel = (lf - lr).abs() / lr.abs();
                assert!(rel <= 1e-12, "{n} {hidden:?} {loss:?}: loss {lf} vs {lr}");
                assert!((fast.loss() - lr).abs() <= 1e-12 * lr.abs());
                let scale = gr.iter().fold(0.0f64, |a, g| a.max(g.abs()));
                assert!(scale > 0.0);
                for (i, (a, b)) in gf.iter().zip(&gr).enumerate() {
                    let e = (a - b).abs() / scale;
                    worst = worst.max(e);
                    assert!(
                        e <= 1e-12,
                        "{n} {hidden:?} {loss:?} parameter {i}: {a} vs {b}"
                    );
                }
            }
        }
        // (the two sum in different orders: `worst` is rounding, ~1e-16)
        eprintln!("largest gradient difference / largest component: {worst:e}");
    }

    /// Same seed, same data: the same parameters bit for bit after training,
    /// with each kernel; and the two kernels train to the same loss.
    #[test]
    fn training_is_deterministic_with_each_kernel() {
        let d = random_data(150, 3, 5, 4);
        let mut losses = Vec::new();
        for kernel in [IterationKernel::Blocked, IterationKernel::Faer] {
            let run = || {
                let model = PreferenceModel::new(3, 5, &[10], 8).unwrap();
                let mut t = Trainer::new(model, &d, TrainConfig::default())
                    .unwrap()
                    .with_kernel(kernel);
                let l = t.run(60).unwrap();
                (l, t.into_model().network().parameters().to_vec())
            };
            let (l1, p1) = run();
            let (l2, p2) = run();
            assert_eq!(p1, p2, "{kernel:?}");
            assert_eq!(l1.to_bits(), l2.to_bits());
            losses.push(l1);
        }
        assert!((losses[0] - losses[1]).abs() <= 1e-9 * losses[1]);
    }

    #[test]
    fn plackett_luce_loss_of_a_known_case() {
        // K = 2, one example, true order (strategy 1, strategy 0), outputs y = (0, 0):
        // L = log(e^0 + e^0) - 0 = ln 2.
        let mut d = RankingDataset::new(2, 1).unwrap();
        d.push(&[0.0, 0.0], &[2, 1], GroupKey::default()).unwrap();
        let mut m = PreferenceModel::new(2, 1, &[], 0).unwrap();
        m.network_mut().parameters_mut().fill(0.0);
        let mut t = Trainer::new(m, &d, TrainConfig::default().loss(Loss::PlackettLuce)).unwrap();
        approx::assert_abs_diff_eq!(t.loss(), std::f64::consts::LN_2, epsilon = 1e-12);
        let mut t = Trainer::new(t.into_model(), &d, TrainConfig::default()).unwrap();
        // squared error: 1/2 ((0 - 2)^2 + (0 - 1)^2) = 2.5
        approx::assert_abs_diff_eq!(t.loss(), 2.5, epsilon = 1e-12);
    }

    #[test]
    fn training_reduces_the_loss_with_both_optimisers() {
        for opt in [Optimizer::adam(0.02), Optimizer::sgd(0.05, 0.9)] {
            let m = PreferenceModel::new(3, 2, &[6], 1).unwrap();
            let mut t = Trainer::new(m, &data(), TrainConfig::default().optimizer(opt)).unwrap();
            let l0 = t.loss();
            let l1 = t.run(300).unwrap();
            assert!(l1 < 0.5 * l0, "{opt:?}: {l0} -> {l1}");
            assert_eq!(t.iterations(), 300);
        }
        let m = PreferenceModel::new(3, 2, &[6], 1).unwrap();
        assert!(Trainer::on_subset(m.clone(), &data(), &[], TrainConfig::default()).is_err());
        assert!(Trainer::on_subset(m, &data(), &[9], TrainConfig::default()).is_err());
    }
}
