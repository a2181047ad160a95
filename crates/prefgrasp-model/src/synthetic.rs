//! Generated ranking problems with a known linear utility, for tests,
//! benchmarks and examples (the paper's human data is not public).

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Gumbel, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::dataset::{GroupKey, RankingDataset};
use crate::error::{ModelError, Result, invalid};

/// A ranking problem: features `~ N(0, 1)`, strategy `k`'s utility
/// `u_k = w . f_k`, rank 1 = highest utility. Optional noise:
/// Plackett-Luce (Gumbel noise of scale `noise` added to each utility
/// before ranking) and, with probability `random_rank`, a uniformly random
/// rank instead (an inattentive evaluator).
///
/// ```
/// use prefgrasp_model::synthetic::LinearUtilityProblem;
/// let data = LinearUtilityProblem::default().examples(30).generate(1).unwrap();
/// assert_eq!((data.len(), data.strategies(), data.features()), (30, 3, 5));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearUtilityProblem {
    /// `K`.
    pub strategies: usize,
    /// Utility weights, one per feature (`M = weights.len()`).
    pub weights: Vec<f64>,
    /// Number of examples.
    pub examples: usize,
    /// Gumbel scale of the utility noise (0 = none).
    pub noise: f64,
    /// Probability of a uniformly random rank.
    pub random_rank: f64,
    /// Examples are assigned to subjects `i % subjects`...
    pub subjects: u32,
    /// ... and to commands `(i / subjects) % commands` (task 0).
    pub commands: u32,
}

impl Default for LinearUtilityProblem {
    /// The paper's size for one task: 3 strategies x 5 features, 756
    /// examples (70 % of 1080 trials), 20 subjects, 18 commands; no noise.
    fn default() -> Self {
        Self {
            strategies: 3,
            weights: vec![1.0, -0.8, 0.6, -0.4, 0.3],
            examples: 756,
            noise: 0.0,
            random_rank: 0.0,
            subjects: 20,
            commands: 18,
        }
    }
}

impl LinearUtilityProblem {
    /// Sets [`LinearUtilityProblem::examples`].
    pub fn examples(mut self, n: usize) -> Self {
        self.examples = n;
        self
    }
    /// Sets [`LinearUtilityProblem::noise`].
    pub fn noise(mut self, scale: f64) -> Self {
        self.noise = scale;
        self
    }
    /// Sets [`LinearUtilityProblem::random_rank`].
    pub fn random_rank(mut self, p: f64) -> Self {
        self.random_rank = p;
        self
    }
    /// Sets [`LinearUtilityProblem::strategies`].
    pub fn strategies(mut self, k: usize) -> Self {
        self.strategies = k;
        self
    }
    /// Sets [`LinearUtilityProblem::weights`].
    pub fn weights(mut self, w: Vec<f64>) -> Self {
        self.weights = w;
        self
    }

    /// The noiseless utility of each strategy for flattened features.
    pub fn utilities(&self, features: &[f64]) -> Vec<f64> {
        features
            .chunks_exact(self.weights.len().max(1))
            .map(|f| f.iter().zip(&self.weights).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// The rank implied by utilities (highest = 1; ties by index).
    pub fn rank_of(utilities: &[f64]) -> Vec<u32> {
        let neg: Vec<f64> = utilities.iter().map(|u| -u).collect();
        crate::metrics::predicted_ranks(&neg)
    }

    /// Generates the dataset (seeded).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the bad field,
    /// [`ModelError::BadShape`].
    pub fn generate(&self, seed: u64) -> Result<RankingDataset> {
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Err(invalid("noise", "must be finite and >= 0"));
        }
        if !(0.0..=1.0).contains(&self.random_rank) {
            return Err(invalid("random_rank", "must be in [0, 1]"));
        }
        if self.subjects == 0 || self.commands == 0 {
            return Err(invalid(
                "subjects",
                "subjects and commands must be positive",
            ));
        }
        if self.weights.iter().any(|w| !w.is_finite()) {
            return Err(invalid("weights", "must be finite"));
        }
        let (k, m) = (self.strategies, self.weights.len());
        let mut data = RankingDataset::new(k, m)?;
        let mut rng = StdRng::seed_from_u64(seed);
        let gumbel = Gumbel::new(0.0, self.noise.max(f64::MIN_POSITIVE)).map_err(|e| {
            ModelError::InvalidConfig {
                field: "noise",
                reason: e.to_string(),
            }
        })?;
        let mut f = vec![0.0; k * m];
        for i in 0..self.examples {
            for v in f.iter_mut() {
                *v = StandardNormal.sample(&mut rng);
            }
            let mut u = self.utilities(&f);
            if self.noise > 0.0 {
                for v in u.iter_mut() {
                    *v += gumbel.sample(&mut rng);
                }
            }
            let mut rank = Self::rank_of(&u);
            if self.random_rank > 0.0 && rng.random::<f64>() < self.random_rank {
                rank.shuffle(&mut rng);
            }
            let idx = i as u64;
            let subject = (idx % u64::from(self.subjects)) as u32;
            let command = ((idx / u64::from(self.subjects)) % u64::from(self.commands)) as u32;
            data.push(&f, &rank, GroupKey::new(subject, command, 0))?;
        }
        Ok(data)
    }
}
