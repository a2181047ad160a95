//! The **simulated** evaluators that stand in for the paper's human
//! subjects (DESIGN.md, "The simulated study").
//!
//! The paper's 20 subjects ranked the three strategies' grasps for 54
//! operator commands on each hand; their data is not public. Here every
//! evaluator `e` ranks the `K = 3` proposals of a command by a noisy
//! utility of the same features the model sees:
//!
//! ```text
//! u_k = b_k - sum_m w_m z_km + noise_k
//! w   = mu_task + shift_hand + eps_e + habit term      (eps_e ~ N(0, spread^2), fixed per evaluator)
//! b   = bias_task + bias_shift_hand + beta_e           (beta_e ~ N(0, bias_spread^2))
//! ```
//!
//! - `z_km` is feature `m` of proposal `k`, standardised per task over the
//!   proposals of *both* hands (so a difference between the hands survives
//!   the normalisation). All features are costs (errors, distances):
//!   a positive weight means "less is better".
//! - `b_k` is the evaluator's attitude to strategy `k` beyond the final
//!   grasp (how autonomous its motion looks; it is what decides between
//!   proposals whose final grasps coincide, which happens often when the
//!   operator's grasp is already a good robot grasp).
//! - Habit: each evaluator has a habit per task (e.g. for Use, handle or
//!   body), drawn from the task's habit shares. When the operator's command
//!   comes from the evaluator's own habit, the evaluator weights following
//!   the operator (O2, O4) more by `habit_gain`; when it comes from another
//!   habit, less by the same amount.
//! - The 2-finger hand shifts each task's population
//!   ([`TaskPopulation::two_finger_shift`]: weights, attitudes and extra
//!   noise): people judge a hand that cannot mimic a 3-finger grasp
//!   differently, so a model learned on the 3-finger hand is not enough on
//!   its own.
//! - Noise: Thurstone (Gaussian, standard deviation `noise`) or
//!   Plackett-Luce (Gumbel, scale `noise`); a new draw per trial.
//!
//! Everything is in one serialisable [`SimulationConfig`]; a seed fixes
//! the commands, the evaluators and the noise, so a run is reproducible bit
//! for bit.

use std::collections::BTreeMap;

use prefgrasp_control::cup::TaskGrounding;
use prefgrasp_features::ExecutionSettings;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Gumbel, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};
use crate::scenario::{
    CommandInfo, HandProposals, Scenario, TASK_NAMES, TWO_FINGER, builtin_robot_hands,
};
use crate::trial::{SourceKind, TrialRecord, TrialSet, TrialSource};

/// Number of features the simulated utility weighs (O1-O5).
pub const FEATURES: usize = 5;
/// Number of strategies (C1, C2, C3).
pub const STRATEGIES: usize = 3;
/// Index of O1 (task success error).
const O1: usize = 0;
/// Index of O2 (kinematic distance to the operator's grasp).
const O2: usize = 1;
/// Index of O4 (fingertip distance to the operator's fingertips).
const O4: usize = 3;

/// The noise on an evaluator's utilities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseModel {
    /// Thurstone: Gaussian noise of standard deviation `noise`.
    Thurstone,
    /// Plackett-Luce: Gumbel noise of scale `noise` (the ranking is then a
    /// Plackett-Luce draw with weights `exp(u / noise)`).
    PlackettLuce,
}

impl NoiseModel {
    /// The unit-scale noise of this model (standard normal or standard
    /// Gumbel), `noise * eps` being a trial's draw.
    ///
    /// # Errors
    /// None in practice (the unit distributions are valid).
    pub(crate) fn unit(self) -> Result<UnitNoise> {
        Ok(match self {
            Self::Thurstone => UnitNoise::Normal(
                Normal::new(0.0, 1.0).map_err(|e| invalid("noise", e.to_string()))?,
            ),
            Self::PlackettLuce => UnitNoise::Gumbel(
                Gumbel::new(0.0, 1.0).map_err(|e| invalid("noise", e.to_string()))?,
            ),
        })
    }
}

/// A [`NoiseModel`]'s unit-scale distribution ([`NoiseModel::unit`]).
pub(crate) enum UnitNoise {
    Normal(Normal<f64>),
    Gumbel(Gumbel<f64>),
}

impl UnitNoise {
    /// One draw.
    pub(crate) fn sample(&self, rng: &mut StdRng) -> f64 {
        match self {
            Self::Normal(d) => d.sample(rng),
            Self::Gumbel(d) => d.sample(rng),
        }
    }
}

/// The evaluator population of one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskPopulation {
    /// The task (`"use"`, `"move"`, `"hand_over"`).
    pub task: String,
    /// Mean feature weights `mu_task`, O1-O5 (positive: less is better).
    pub weights: [f64; FEATURES],
    /// Mean strategy attitudes `bias_task`, C1-C3 (intent, mimic, hybrid).
    pub strategy_bias: [f64; STRATEGIES],
    /// Standard deviation of an evaluator's personal weight offsets.
    pub spread: f64,
    /// Standard deviation of an evaluator's personal strategy attitudes.
    pub bias_spread: f64,
    /// Scale of the per-trial utility noise.
    pub noise: f64,
    /// Added to (own habit) or taken from (another habit) the weights of
    /// O2 and O4.
    pub habit_gain: f64,
    /// The evaluators' habits and their shares (summing to 1; empty for no
    /// habit effect). Names are the control crate's habit modes.
    pub habits: Vec<(String, f64)>,
    /// How the 2-finger hand shifts this task's population.
    pub two_finger_shift: HandShift,
}

/// How the 2-finger hand shifts a task's population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandShift {
    /// Added to the feature weights.
    pub weights: [f64; FEATURES],
    /// Added to the strategy attitudes.
    pub strategy_bias: [f64; STRATEGIES],
    /// Added to the utility noise scale (people are less sure about an
    /// unfamiliar hand).
    #[serde(default)]
    pub extra_noise: f64,
}

/// Every setting of the simulated study. `Default` is the paper-like
/// setting used by `reproduce_paper` and `docs/results.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationConfig {
    /// Seed of the evaluators and the noise.
    pub seed: u64,
    /// Seed of the operator commands.
    pub command_seed: u64,
    /// Operator commands per task (the paper: 18).
    pub commands_per_task: usize,
    /// Evaluators (the paper: 20).
    pub evaluators: usize,
    /// Side of O5's depth images in pixels.
    pub image_side: usize,
    /// Thurstone or Plackett-Luce noise.
    pub noise_model: NoiseModel,
    /// The populations of Use, Move and HandOver, in that order.
    pub tasks: Vec<TaskPopulation>,
    /// How every proposal is executed on the cup and which grasp the
    /// features see (default: [`ExecutionSettings::default`], features on
    /// the executed grasp; absent in config files written before the
    /// execution stage, which still load with the default).
    pub execution: ExecutionSettings,
    /// The robot task models `M_r` of the built-in hands (default:
    /// [`TaskGrounding::Grounded`], fitted on each hand's own sampled
    /// holding grasps, issue 31; [`TaskGrounding::Written`]: the
    /// hand-written distributions of the study before it).
    pub grounding: TaskGrounding,
}

impl Default for SimulationConfig {
    /// The paper-like setting (see `docs/results.md` for its measured
    /// agreement; measured on the executed-grasp features, Move is the
    /// hardest task there): Use is meant as the hardest task (noisier, and the evaluators'
    /// handle/body habits weigh following the operator differently); on
    /// the 2-finger hand task success (O1) matters more for Use and Move,
    /// following the operator's palm (O2) more for Hand Over, where the
    /// attitudes to the intent and mimic strategies also swap, and everyone
    /// is less sure (more noise) — so a 3-finger model transferred as it is
    /// gets many commands wrong.
    fn default() -> Self {
        let habits = |a: &str, pa: f64, b: &str| vec![(a.to_owned(), pa), (b.to_owned(), 1.0 - pa)];
        // (task, O1 weight, O2 = O4 weight, attitudes, spread, attitude spread, noise)
        let pop = |task: &str,
                   (w1, w24): (f64, f64),
                   bias: [f64; 3],
                   (spread, bias_spread, noise): (f64, f64, f64),
                   habits,
                   two_finger_shift| TaskPopulation {
            task: task.to_owned(),
            weights: [w1, w24, 0.2, w24, 0.2],
            strategy_bias: bias,
            spread,
            bias_spread,
            noise,
            habit_gain: if task == "use" { 0.3 } else { 0.2 },
            habits,
            two_finger_shift,
        };
        Self {
            seed: 8,
            command_seed: 1,
            commands_per_task: 18,
            evaluators: 20,
            image_side: 32,
            noise_model: NoiseModel::Thurstone,
            execution: ExecutionSettings::default(),
            grounding: TaskGrounding::default(),
            tasks: vec![
                pop(
                    "use",
                    (1.2, 0.6),
                    [-1.2, 0.8, 0.4],
                    (0.1, 0.15, 0.25),
                    habits("handle", 0.7, "body"),
                    HandShift {
                        weights: [0.5, 0.0, 0.0, 0.0, 0.0],
                        strategy_bias: [0.0, 0.0, 0.0],
                        extra_noise: 0.1,
                    },
                ),
                pop(
                    "move",
                    (1.2, 0.5),
                    [0.8, -0.8, 0.0],
                    (0.12, 0.1, 0.18),
                    habits("top", 0.5, "side"),
                    HandShift {
                        weights: [0.4, -0.3, 0.0, -0.3, 0.0],
                        strategy_bias: [0.0, 0.0, 0.0],
                        extra_noise: 0.15,
                    },
                ),
                pop(
                    "hand_over",
                    (1.8, 0.4),
                    [-0.6, 0.6, 0.0],
                    (0.15, 0.12, 0.2),
                    habits("rim", 0.6, "body"),
                    HandShift {
                        weights: [0.0, 0.5, 0.0, 0.0, 0.0],
                        strategy_bias: [1.2, -1.2, 0.0],
                        extra_noise: 0.15,
                    },
                ),
            ],
        }
    }
}

fn finite(field: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} is not finite")))
    }
}

impl SimulationConfig {
    /// A small study for smoke tests and CI: 6 commands per task, 8
    /// evaluators, 16 x 16 images; the populations are the default ones.
    pub fn quick() -> Self {
        Self {
            commands_per_task: 6,
            evaluators: 8,
            image_side: 16,
            ..Self::default()
        }
    }

    /// Checks every setting, with one population per task of the built-in
    /// cup ([`TASK_NAMES`], in that order).
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.validate_for(&TASK_NAMES)
    }

    /// [`SimulationConfig::validate`] for a scenario of the tasks `names`
    /// (another object's: [`Scenario::tasks`]): one population per task,
    /// named as the task, in the same order.
    ///
    /// # Errors
    /// As [`SimulationConfig::validate`].
    pub fn validate_for<S: AsRef<str>>(&self, names: &[S]) -> Result<()> {
        if self.commands_per_task == 0 {
            return Err(invalid("commands_per_task", "must be at least 1"));
        }
        if self.evaluators == 0 {
            return Err(invalid("evaluators", "must be at least 1"));
        }
        if self.image_side < 2 {
            return Err(invalid("image_side", "must be at least 2"));
        }
        self.execution
            .validate()
            .map_err(|e| invalid("execution", e.to_string()))?;
        let names: Vec<&str> = names.iter().map(AsRef::as_ref).collect();
        if self.tasks.len() != names.len() {
            return Err(invalid(
                "tasks",
                format!(
                    "{} populations, need one per task {names:?}",
                    self.tasks.len()
                ),
            ));
        }
        for (i, (p, &want)) in self.tasks.iter().zip(&names).enumerate() {
            let f = |name: &str| format!("tasks[{i}].{name}");
            if p.task != want {
                return Err(invalid(
                    f("task"),
                    format!("`{}` where `{want}` belongs", p.task),
                ));
            }
            for (m, w) in p.weights.iter().enumerate() {
                finite(&f(&format!("weights[{m}]")), *w)?;
            }
            for (k, b) in p.strategy_bias.iter().enumerate() {
                finite(&f(&format!("strategy_bias[{k}]")), *b)?;
            }
            for (m, w) in p.two_finger_shift.weights.iter().enumerate() {
                finite(&f(&format!("two_finger_shift.weights[{m}]")), *w)?;
            }
            for (k, b) in p.two_finger_shift.strategy_bias.iter().enumerate() {
                finite(&f(&format!("two_finger_shift.strategy_bias[{k}]")), *b)?;
            }
            for (name, v) in [
                ("spread", p.spread),
                ("bias_spread", p.bias_spread),
                ("noise", p.noise),
                ("habit_gain", p.habit_gain),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(invalid(f(name), format!("{v} must be finite and >= 0")));
                }
            }
            let extra = p.two_finger_shift.extra_noise;
            if !(extra.is_finite() && p.noise + extra >= 0.0) {
                return Err(invalid(
                    f("two_finger_shift.extra_noise"),
                    format!("{extra} must be finite and leave the noise >= 0"),
                ));
            }
            if !p.habits.is_empty() {
                let total: f64 = p.habits.iter().map(|h| h.1).sum();
                if p.habits.iter().any(|h| !(h.1.is_finite() && h.1 >= 0.0))
                    || (total - 1.0).abs() > 1e-9
                {
                    return Err(invalid(f("habits"), "shares must be >= 0 and sum to 1"));
                }
            }
        }
        Ok(())
    }

    /// A one-line description for reports and trial files.
    pub fn describe(&self) -> String {
        format!(
            "SIMULATED evaluators (prefgrasp-study SimulationConfig): seed {}, command seed {}, \
             {} commands per task, {} evaluators, {:?} noise, O5 at {}x{}, features on the {} grasps, \
             {} task models",
            self.seed,
            self.command_seed,
            self.commands_per_task,
            self.evaluators,
            self.noise_model,
            self.image_side,
            self.image_side,
            self.execution.features_on.name(),
            self.grounding.name()
        )
    }

    /// Runs the whole simulation: commands, proposals and features on both
    /// built-in robot hands, then every evaluator's ranking of every
    /// command on every hand. `on_progress(done, total)` follows the
    /// proposals.
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`], and the lower crates' errors
    /// (none in practice for the built-in models).
    pub fn simulate_with_progress(
        &self,
        on_progress: impl FnMut(usize, usize),
    ) -> Result<Simulation> {
        self.validate()?;
        let scenario = Scenario::generate_grounded(
            self.grounding,
            &self.execution,
            self.commands_per_task,
            self.command_seed,
            self.image_side,
            builtin_robot_hands()?,
            on_progress,
        )?;
        self.rank(scenario)
    }

    /// [`SimulationConfig::simulate_with_progress`] without progress.
    ///
    /// # Errors
    /// As [`SimulationConfig::simulate_with_progress`].
    pub fn simulate(&self) -> Result<Simulation> {
        self.simulate_with_progress(|_, _| {})
    }

    /// The evaluators' rankings of an already generated scenario.
    ///
    /// The scenario may have more strategies than the three built-in ones
    /// (a user strategy added with [`Scenario::generate_with`]): the
    /// evaluators have no attitude toward those (strategy bias 0) and judge
    /// them by their features alone.
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`] if the scenario's features do not
    /// match the utility's `FEATURES`, or it has fewer than `STRATEGIES`
    /// strategies.
    pub fn rank(&self, scenario: Scenario) -> Result<Simulation> {
        self.rank_layered(scenario, &SimulationLayer::default())
            .map(|(sim, _)| sim)
    }

    /// [`SimulationConfig::rank`] with the mechanics of a
    /// [`SimulationLayer`] on top (inattentive evaluators, a 2-finger
    /// population that is a known transform of the 3-finger one, task
    /// failure thresholds and a feature interaction), returning what the
    /// layer did beside the simulation. The default layer gives exactly
    /// [`SimulationConfig::rank`]'s trials (the layer draws from its own
    /// random streams).
    ///
    /// # Errors
    /// As [`SimulationConfig::rank`], and [`crate::StudyError::InvalidConfig`]
    /// for an invalid layer (`layer.<field>`).
    pub fn rank_layered(
        &self,
        scenario: Scenario,
        layer: &SimulationLayer,
    ) -> Result<(Simulation, LayerTrace)> {
        self.validate_for(&scenario.tasks)?;
        layer.validate()?;
        if scenario.features.len() != FEATURES || scenario.strategies.len() < STRATEGIES {
            return Err(invalid(
                "scenario",
                format!(
                    "the utility weighs {FEATURES} features of at least {STRATEGIES} strategies, the scenario has {} and {}",
                    scenario.features.len(),
                    scenario.strategies.len()
                ),
            ));
        }
        let mut rng = StdRng::seed_from_u64(self.seed);
        let evaluators = self.draw_evaluators(&mut rng)?;
        let two_finger = self.two_finger_population(&evaluators, layer)?;
        let mut random_rng = StdRng::seed_from_u64(self.seed ^ 0x5EED_0000_0000_0001);
        let mut random = Vec::new();
        let z = standardise(&scenario);
        let source = TrialSource {
            kind: SourceKind::Simulated,
            description: self.describe(),
        };
        let mut trials = TrialSet::new(
            source,
            scenario.strategies.clone(),
            scenario.features.clone(),
        )?;
        let eps = self.noise_model.unit()?;
        for (hp, zk) in scenario.proposals.iter().zip(&z) {
            let c = &scenario.commands[hp.command];
            for e in 0..evaluators.len() {
                let (mut u, noise) =
                    self.noiseless_utility(&evaluators, two_finger.as_deref(), layer, e, hp, c, zk);
                for uk in &mut u {
                    *uk += noise * eps.sample(&mut rng);
                }
                let mut rank = ranks_of(&u);
                let is_random =
                    layer.random_share > 0.0 && random_rng.random::<f64>() < layer.random_share;
                if is_random {
                    let mut order: Vec<u32> = (1..=rank.len() as u32).collect();
                    order.shuffle(&mut random_rng);
                    rank = order;
                }
                random.push(is_random);
                trials.push(TrialRecord {
                    subject: e as u32,
                    task: scenario.tasks[c.task].clone(),
                    command: c.index,
                    hand: hp.hand.clone(),
                    proposals: hp.proposals.clone(),
                    rank,
                })?;
            }
        }
        let two_finger_weights = match &two_finger {
            Some(pop2) => pop2.iter().map(|p| p.0.clone()).collect(),
            None => evaluators
                .iter()
                .map(|ev| {
                    ev.weights
                        .iter()
                        .zip(&self.tasks)
                        .map(|(w, p)| {
                            let mut w = *w;
                            for (wm, s) in w.iter_mut().zip(p.two_finger_shift.weights) {
                                *wm += s;
                            }
                            w
                        })
                        .collect()
                })
                .collect(),
        };
        Ok((
            Simulation {
                config: self.clone(),
                scenario,
                evaluators,
                trials,
            },
            LayerTrace {
                two_finger_weights,
                random,
            },
        ))
    }

    /// Evaluator `e`'s utility of `hp`'s proposals before the per-trial
    /// noise (attitudes, weighted standardised features `zk`, the habit
    /// term and the layer's deterministic mechanics), and the noise scale
    /// for that hand: `u_k = noiseless_k + noise * eps_k` (module docs).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn noiseless_utility(
        &self,
        evaluators: &[Evaluator],
        two_finger: Option<&[TwoFingerWeights]>,
        layer: &SimulationLayer,
        e: usize,
        hp: &HandProposals,
        c: &CommandInfo,
        zk: &[[f64; FEATURES]],
    ) -> (Vec<f64>, f64) {
        let pop = &self.tasks[c.task];
        let ev = &evaluators[e];
        let mut w = ev.weights[c.task];
        let mut b = ev.strategy_bias[c.task];
        let mut noise = pop.noise;
        if hp.hand == TWO_FINGER {
            noise += pop.two_finger_shift.extra_noise;
            match two_finger {
                Some(pop2) => {
                    w = pop2[e].0[c.task];
                    b = pop2[e].1[c.task];
                }
                None => {
                    for (wm, s) in w.iter_mut().zip(pop.two_finger_shift.weights) {
                        *wm += s;
                    }
                    for (bk, s) in b.iter_mut().zip(pop.two_finger_shift.strategy_bias) {
                        *bk += s;
                    }
                }
            }
        }
        if let Some(habit) = &ev.habits[c.task]
            && pop.habits.iter().any(|h| h.0 == c.habit)
        {
            let g = if *habit == c.habit {
                pop.habit_gain
            } else {
                -pop.habit_gain
            };
            w[O2] += g;
            w[O4] += g;
        }
        let u = zk
            .iter()
            .enumerate()
            .map(|(k, z)| {
                let cost: f64 = (0..FEATURES).map(|m| w[m] * z[m]).sum();
                let mut uk = b.get(k).copied().unwrap_or(0.0) - cost;
                if layer.interaction != 0.0 {
                    uk -= layer.interaction * z[O2] * z[O4];
                }
                if let Some(t) = layer.task_failure_z
                    && z[O1] > t
                {
                    uk -= TASK_FAILURE_PENALTY;
                }
                uk
            })
            .collect();
        (u, noise)
    }

    /// The 2-finger weights and attitudes of every evaluator (per task)
    /// under a layer's [`TwoFingerRule`] other than `Shift` (`None` for
    /// `Shift`, which is applied per trial as in [`SimulationConfig::rank`]).
    pub(crate) fn two_finger_population(
        &self,
        evaluators: &[Evaluator],
        layer: &SimulationLayer,
    ) -> Result<Option<Vec<TwoFingerWeights>>> {
        let per_eval = |f: &dyn Fn(&[f64; FEATURES]) -> [f64; FEATURES]| {
            evaluators
                .iter()
                .map(|ev| (ev.weights.iter().map(f).collect(), ev.strategy_bias.clone()))
                .collect::<Vec<_>>()
        };
        Ok(match layer.two_finger {
            TwoFingerRule::Shift => None,
            TwoFingerRule::Rectified => Some(per_eval(&|w| w.map(|v| v.max(0.0)))),
            TwoFingerRule::Enhanced { alpha } => Some(per_eval(&|w| {
                let mean = w.iter().sum::<f64>() / FEATURES as f64;
                w.map(|v| v + alpha * (v - mean))
            })),
            TwoFingerRule::Unrelated => {
                // A population of its own: the 3-finger means in reverse
                // feature / strategy order, the same spreads, drawn from a
                // stream of its own.
                let mut rng = StdRng::seed_from_u64(self.seed ^ 0x0DD_0000_0000_0002);
                let mut reversed = self.clone();
                for p in &mut reversed.tasks {
                    p.weights.reverse();
                    p.strategy_bias.reverse();
                }
                let other = reversed.draw_evaluators(&mut rng)?;
                Some(
                    other
                        .into_iter()
                        .map(|ev| (ev.weights, ev.strategy_bias))
                        .collect(),
                )
            }
        })
    }

    /// Multiplies every task's `spread` and `bias_spread` by `factor`:
    /// evaluators further from their population's mean (the individual
    /// evaluators of [`crate::adaptation`] and of the `individuals`
    /// scenario family).
    pub fn scale_spread(&mut self, factor: f64) {
        for t in &mut self.tasks {
            t.spread *= factor;
            t.bias_spread *= factor;
        }
    }

    fn draw_evaluators(&self, rng: &mut StdRng) -> Result<Vec<Evaluator>> {
        let mut out = Vec::with_capacity(self.evaluators);
        for _ in 0..self.evaluators {
            let mut ev = Evaluator {
                weights: Vec::new(),
                strategy_bias: Vec::new(),
                habits: Vec::new(),
            };
            for p in &self.tasks {
                let wn =
                    Normal::new(0.0, p.spread).map_err(|e| invalid("spread", e.to_string()))?;
                let bn = Normal::new(0.0, p.bias_spread)
                    .map_err(|e| invalid("bias_spread", e.to_string()))?;
                let mut w = p.weights;
                for v in &mut w {
                    *v += wn.sample(rng);
                }
                let mut b = p.strategy_bias;
                for v in &mut b {
                    *v += bn.sample(rng);
                }
                let habit = if p.habits.is_empty() {
                    None
                } else {
                    let r: f64 = rng.random();
                    let mut acc = 0.0;
                    let mut pick = p.habits.last().map(|h| h.0.clone());
                    for (name, share) in &p.habits {
                        acc += share;
                        if r < acc {
                            pick = Some(name.clone());
                            break;
                        }
                    }
                    pick
                };
                ev.weights.push(w);
                ev.strategy_bias.push(b);
                ev.habits.push(habit);
            }
            out.push(ev);
        }
        Ok(out)
    }
}

/// Utility taken from a proposal whose standardised O1 is above
/// [`SimulationLayer::task_failure_z`]: far beyond any other term, so a
/// grasp that fails the task is ranked below every grasp that does not.
pub const TASK_FAILURE_PENALTY: f64 = 1.0e3;

/// How the 2-finger population's weights relate to the 3-finger one's.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "rule")]
pub enum TwoFingerRule {
    /// [`TaskPopulation::two_finger_shift`] added to each evaluator's
    /// weights and attitudes (the default study).
    #[default]
    Shift,
    /// Each evaluator weighs on the 2-finger hand only the features whose
    /// 3-finger weight is positive, with that weight (`max(w, 0)`: what the
    /// rectifiers of TrPW and TrNW keep); attitudes unchanged.
    Rectified,
    /// Each evaluator's weights pushed away from their mean,
    /// `w + alpha (w - mean(w))` (TrEW's reading); attitudes unchanged.
    Enhanced {
        /// The enhancement factor.
        alpha: f64,
    },
    /// An unrelated population: the 3-finger mean weights and attitudes in
    /// reverse order, personal deviations drawn afresh (the control).
    Unrelated,
}

/// Mechanics layered over a [`SimulationConfig`] by the scenario families
/// ([`crate::families`]). `Default` adds nothing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationLayer {
    /// Share of trials (in `[0, 1]`) whose ranking is replaced by a
    /// uniformly random permutation (inattentive evaluators).
    pub random_share: f64,
    /// The 2-finger population.
    pub two_finger: TwoFingerRule,
    /// A task-failure threshold: a proposal whose standardised O1 (task
    /// error) is above it is ranked last, whatever else it does.
    pub task_failure_z: Option<f64>,
    /// Weight of the interaction `z_O2 * z_O4` (a grasp far from the
    /// operator's in both palm and fingertips costs more than the sum).
    pub interaction: f64,
}

impl SimulationLayer {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`] naming the field (`layer.<field>`).
    pub fn validate(&self) -> Result<()> {
        if !(self.random_share.is_finite() && (0.0..=1.0).contains(&self.random_share)) {
            return Err(invalid(
                "layer.random_share",
                format!("{} is not a share in [0, 1]", self.random_share),
            ));
        }
        if let TwoFingerRule::Enhanced { alpha } = self.two_finger {
            finite("layer.two_finger.alpha", alpha)?;
        }
        if let Some(t) = self.task_failure_z {
            finite("layer.task_failure_z", t)?;
        }
        finite("layer.interaction", self.interaction)
    }
}

/// What a [`SimulationLayer`] did in [`SimulationConfig::rank_layered`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerTrace {
    /// Each evaluator's 2-finger weights per task, before the habit term.
    pub two_finger_weights: Vec<Vec<[f64; FEATURES]>>,
    /// For every trial, in [`TrialSet::trials`] order: whether its ranking
    /// is a uniformly random one.
    pub random: Vec<bool>,
}

/// Ranks (1 = highest utility) of utilities; ties go to the lower index.
pub(crate) fn ranks_of(u: &[f64]) -> Vec<u32> {
    let mut order: Vec<usize> = (0..u.len()).collect();
    order.sort_by(|&a, &b| u[b].total_cmp(&u[a]).then(a.cmp(&b)));
    let mut rank = vec![0; u.len()];
    for (pos, &k) in order.iter().enumerate() {
        rank[k] = pos as u32 + 1;
    }
    rank
}

/// Per (hand, command) the `K x M` features standardised per task over
/// the proposals of every hand (a zero spread leaves the feature at 0).
pub(crate) fn standardise(s: &Scenario) -> Vec<Vec<[f64; FEATURES]>> {
    let mut stats: BTreeMap<usize, [(f64, f64, f64); FEATURES]> = BTreeMap::new();
    for hp in &s.proposals {
        let task = s.commands[hp.command].task;
        let e = stats.entry(task).or_insert([(0.0, 0.0, 0.0); FEATURES]);
        for p in &hp.proposals {
            for (m, v) in p.features.iter().enumerate().take(FEATURES) {
                e[m].0 += 1.0;
                e[m].1 += v;
                e[m].2 += v * v;
            }
        }
    }
    s.proposals
        .iter()
        .map(|hp| {
            let st = &stats[&s.commands[hp.command].task];
            hp.proposals
                .iter()
                .map(|p| {
                    let mut z = [0.0; FEATURES];
                    for (m, zm) in z.iter_mut().enumerate() {
                        let (n, sum, sq) = st[m];
                        let mean = sum / n;
                        let sd = (sq / n - mean * mean).max(0.0).sqrt();
                        *zm = if sd > 1e-12 {
                            (p.features[m] - mean) / sd
                        } else {
                            0.0
                        };
                    }
                    z
                })
                .collect()
        })
        .collect()
}

/// An evaluator's 2-finger weights and attitudes, per task.
pub(crate) type TwoFingerWeights = (Vec<[f64; FEATURES]>, Vec<[f64; STRATEGIES]>);

/// One simulated evaluator: personal weights, attitudes and habits per
/// task (in [`SimulationConfig::tasks`] order), before the hand shift and
/// the habit term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluator {
    /// Feature weights per task.
    pub weights: Vec<[f64; FEATURES]>,
    /// Strategy attitudes per task.
    pub strategy_bias: Vec<[f64; STRATEGIES]>,
    /// The habit per task (`None` for a task without habits).
    pub habits: Vec<Option<String>>,
}

/// The outcome of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The config that made it.
    pub config: SimulationConfig,
    /// Commands, proposals and raw features.
    pub scenario: Scenario,
    /// The evaluators.
    pub evaluators: Vec<Evaluator>,
    /// The trials (`commands x evaluators` per hand), source `Simulated`.
    pub trials: TrialSet,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_sort_by_utility() {
        assert_eq!(ranks_of(&[0.1, 0.5, -1.0]), vec![2, 1, 3]);
        assert_eq!(ranks_of(&[0.0, 0.0, 0.0]), vec![1, 2, 3]);
    }

    #[test]
    fn default_config_is_valid_and_bad_values_are_named() {
        SimulationConfig::default().validate().expect("default");
        let mut c = SimulationConfig::default();
        c.tasks[1].noise = -1.0;
        let e = c.validate().expect_err("negative noise").to_string();
        assert!(e.contains("tasks[1].noise"), "{e}");
        let mut c = SimulationConfig::default();
        c.tasks[0].habits[0].1 = 0.9;
        assert!(
            c.validate()
                .expect_err("shares")
                .to_string()
                .contains("habits")
        );
    }
}
