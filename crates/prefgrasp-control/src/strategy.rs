//! The [`Strategy`] trait and the paper's three strategies: intent (C1,
//! eq. 9), mimic (C2, eq. 11) and intent-mimic hybrid (C3, eq. 14).

use std::sync::Arc;
use std::time::Instant;

use prefgrasp_kinematics::{
    AttributeBounds, GraspAttributes, Hand, HandConfiguration, LimitMode, Vector,
};
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::feasible::{project, validate_bounds, violation};
use crate::gaussian::{Attr, DIM, GaussianTaskModel};
use crate::kl::MimicWeights;
use crate::roll::RollLibrary;
use crate::search::{CandidateCache, Chain, Search};
use crate::solver::{Objective, SolveReport, SolveStatus, SqpSettings};
use crate::support::{DEFAULT_SUPPORT_QUANTILE, support_threshold};
use crate::task::TaskDistribution;

/// What a strategy is given: the operator's grasp `H`, the intent `T`, the
/// robot hand and its bounds `L_a, U_a`.
#[derive(Debug, Clone, Copy)]
pub struct StrategyInput<'a> {
    /// The operator's grasp attributes `H`.
    pub human: &'a GraspAttributes,
    /// The task intent `T` (eq. 5).
    pub intent: &'a TaskDistribution,
    /// The robot hand.
    pub hand: &'a Hand,
    /// The bounds `L_a`, `U_a` (e.g. [`Hand::attribute_bounds`]).
    pub bounds: &'a AttributeBounds,
    /// The roll about the palm normal of the robot configuration, which the
    /// attributes leave free (object frame; e.g. the operator's palm
    /// forward direction). `None`: the object's z axis.
    pub forward_hint: Option<Vector>,
    /// A start for the solver, typically the previous control cycle's
    /// grasp in streaming use.
    pub warm_start: Option<&'a GraspAttributes>,
}

impl<'a> StrategyInput<'a> {
    /// An input without forward hint or warm start.
    pub fn new(
        human: &'a GraspAttributes,
        intent: &'a TaskDistribution,
        hand: &'a Hand,
        bounds: &'a AttributeBounds,
    ) -> Self {
        Self {
            human,
            intent,
            hand,
            bounds,
            forward_hint: None,
            warm_start: None,
        }
    }

    /// Sets the forward hint.
    pub fn forward_hint(mut self, hint: Vector) -> Self {
        self.forward_hint = Some(hint);
        self
    }

    /// Sets the warm start.
    pub fn warm_start(mut self, start: &'a GraspAttributes) -> Self {
        self.warm_start = Some(start);
        self
    }
}

/// A strategy's proposal: a robot grasp and how it was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    /// The strategy's name.
    pub strategy: String,
    /// The robot grasp attributes `R` (inside the bounds, unit palm
    /// direction).
    pub attributes: GraspAttributes,
    /// A configuration of the robot hand realising them.
    pub configuration: HandConfiguration,
    /// The solve report.
    pub report: SolveReport,
}

/// An assistance strategy: proposes a robot grasp for an operator command.
///
/// Implement it to add a strategy; the shipped ones are [`IntentStrategy`],
/// [`MimicStrategy`] and [`HybridStrategy`].
pub trait Strategy {
    /// A short name (`intent`, `mimic`, `hybrid`).
    fn name(&self) -> &str;

    /// Proposes a robot grasp.
    ///
    /// # Errors
    /// Invalid inputs (bounds, an intent over the wrong number of tasks),
    /// and solver set-up failures.
    fn propose(&self, input: &StrategyInput<'_>) -> Result<Proposal>;
}

/// Builds the proposal from a feasible attribute vector.
fn finish(
    name: &str,
    x: Attr,
    input: &StrategyInput<'_>,
    rolls: Option<&RollLibrary>,
    mut report: SolveReport,
    t0: Instant,
) -> Result<Proposal> {
    let attributes = GraspAttributes::from_array(x)?;
    let hint = input.forward_hint.unwrap_or(Vector::Z);
    // a task-pursuing plan takes the roll of a nearby holding grasp
    let hint = rolls.map_or(hint, |r| r.forward(&x, hint));
    let configuration =
        input
            .hand
            .configuration_from_attributes(&attributes, hint, LimitMode::Clamp)?;
    report.elapsed = t0.elapsed();
    Ok(Proposal {
        strategy: name.to_owned(),
        attributes,
        configuration,
        report,
    })
}

fn check_input(input: &StrategyInput<'_>, model: Option<&GaussianTaskModel>) -> Result<()> {
    validate_bounds(input.bounds)?;
    if let Some(m) = model
        && m.task_count() != input.intent.len()
    {
        return Err(ControlError::InvalidDistribution {
            reason: format!(
                "the intent has {} probabilities, the task model {} tasks",
                input.intent.len(),
                m.task_count()
            ),
        });
    }
    if let Some(h) = input.forward_hint
        && let Some((index, &value)) = h
            .to_array()
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
    {
        return Err(ControlError::NonFinite {
            what: "forward_hint",
            index,
            value,
        });
    }
    Ok(())
}

/// The input's check against the task model, then the support setting's
/// check and threshold: how C1 and C3 start.
fn checked_threshold(
    input: &StrategyInput<'_>,
    model: &GaussianTaskModel,
    quantile: Option<f64>,
) -> Result<Option<f64>> {
    check_input(input, Some(model))?;
    support_threshold(quantile)
}

/// What the global search of C1 and C3 ([`crate::search`]) shares: the
/// support threshold, the settings and the strategy's candidate cache.
struct SearchStart<'s> {
    threshold: Option<f64>,
    settings: &'s SqpSettings,
    cache: &'s CandidateCache,
    rolls: Option<&'s RollLibrary>,
    /// C1's pull toward the intended task's mean within the optimum's
    /// plateau: `(mean, tolerance)` ([`IntentStrategy::plateau_tolerance`]).
    pull: Option<(Attr, f64)>,
}

/// The point of the segment from `x` to `mean` (palm direction made unit)
/// farthest toward `mean` whose objective stays within `tolerance` of
/// `x`'s: the mean itself when it qualifies, else 30 bisection steps
/// (the objective is not monotone along the segment in general; the point
/// returned always qualifies).
fn pull_toward(obj: &Objective<'_>, x: &Attr, mean: &Attr, tolerance: f64) -> Attr {
    let at = |t: f64| -> Attr {
        let mut y = [0.0; DIM];
        for a in 0..DIM {
            y[a] = (1.0 - t) * x[a] + t * mean[a];
        }
        let n = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        if n > 1e-9 {
            for v in &mut y[..3] {
                *v /= n;
            }
        }
        y
    };
    let limit = obj.value(x) + tolerance;
    let end = at(1.0);
    if obj.value(&end) <= limit {
        return end;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if obj.value(&at(mid)) <= limit {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if lo > 0.0 { at(lo) } else { *x }
}

impl SearchStart<'_> {
    /// Searches `obj` from the input's command and warm start (and the
    /// continuation `chains`), and builds the proposal named `name`.
    fn run(
        &self,
        name: &str,
        input: &StrategyInput<'_>,
        obj: &Objective<'_>,
        chains: Vec<Chain<'_>>,
        t0: Instant,
    ) -> Result<Proposal> {
        let (x, report) = Search {
            obj,
            bounds: input.bounds,
            threshold: self.threshold,
            human: *input.human.as_array(),
            warm: input.warm_start.map(|w| *w.as_array()),
            chains,
            settings: self.settings,
            cache: Some(self.cache),
        }
        .run()?;
        let x = match self.pull {
            Some((mean, tolerance)) => {
                let y = pull_toward(obj, &x, &mean, tolerance);
                // the pulled point must stay feasible: in the bounds and
                // the support (both convex; the palm direction made unit)
                let inside = violation(&y, input.bounds) <= 1e-9
                    && self.threshold.is_none_or(|t| {
                        obj.model
                            .mahalanobis_squared(&y)
                            .is_ok_and(|m| m.iter().any(|&e| e <= t))
                    });
                if inside { y } else { x }
            }
            None => x,
        };
        finish(name, x, input, self.rolls, report, t0)
    }
}

/// The default [`IntentStrategy::plateau_tolerance`].
pub const DEFAULT_PLATEAU_TOLERANCE: f64 = 1e-4;

/// Intent-based strategy C1 (eq. 9): the robot grasp whose task posterior
/// under the robot task model `M_r` matches the intent,
/// `min ½ Σ_b (P_b(R) - T_b)²` s.t. `L <= R <= U`, `|R_dir| = 1`, and —
/// our reading, DESIGN.md decision 4 — `R` in the support of `M_r`
/// ([`crate::support`]), solved by the global search of [`crate::search`].
#[derive(Debug, Clone)]
pub struct IntentStrategy {
    /// The robot task model `M_r`.
    pub model: GaussianTaskModel,
    /// The support quantile `q`: the grasp stays inside the union of the
    /// tasks' `χ²_9(q)` Mahalanobis ellipsoids. Default `Some(0.99)`;
    /// `None` solves the literal program of eq. 9.
    pub support_quantile: Option<f64>,
    /// Solver settings.
    pub settings: SqpSettings,
    /// Where the plan's roll comes from ([`crate::roll`]; `None`: the
    /// operator's forward axis).
    pub rolls: Option<Arc<RollLibrary>>,
    /// The plateau of eq. 9's optimum: where the posterior saturates, every
    /// point matches the intent equally well and the search's answer lies
    /// anywhere on it, often on the support's boundary (the 99 % contour,
    /// grasps the task's samples hardly ever show). With `Some(δ)` the
    /// answer moves along the segment toward the intent's most likely
    /// task's anchor ([`RollLibrary::anchor`], a grasp that held; without
    /// rolls, the task's mean) as far as the objective stays within `δ` of the
    /// search's (our reading, docs/paper-map.md; [`DEFAULT_PLATEAU_TOLERANCE`]
    /// `= 1e-4`, a posterior off by about 0.01, with grounded task models,
    /// [`crate::cup::CupModels::strategies`]); `None` (the default of
    /// [`IntentStrategy::new`]): the search's answer as it is.
    pub plateau_tolerance: Option<f64>,
    /// The search's command-independent candidates, kept between calls.
    cache: CandidateCache,
}

impl IntentStrategy {
    /// C1 over the robot task model `model`, default solver settings and
    /// the 99 % support region.
    pub fn new(model: GaussianTaskModel) -> Self {
        Self {
            model,
            support_quantile: Some(DEFAULT_SUPPORT_QUANTILE),
            settings: SqpSettings::default(),
            rolls: None,
            plateau_tolerance: None,
            cache: CandidateCache::default(),
        }
    }

    /// Sets the support quantile (`None`: the literal program).
    pub fn support(mut self, quantile: Option<f64>) -> Self {
        self.support_quantile = quantile;
        self
    }

    /// Sets the solver settings.
    pub fn settings(mut self, settings: SqpSettings) -> Self {
        self.settings = settings;
        self
    }
}

impl Strategy for IntentStrategy {
    fn name(&self) -> &str {
        "intent"
    }

    fn propose(&self, input: &StrategyInput<'_>) -> Result<Proposal> {
        let t0 = Instant::now();
        self.settings.validate()?;
        let threshold = checked_threshold(input, &self.model, self.support_quantile)?;
        let obj = Objective {
            model: &self.model,
            target: input.intent.probabilities(),
            mimic: None,
        };
        if let Some(d) = self.plateau_tolerance
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(ControlError::InvalidSetting {
                field: "plateau_tolerance",
                reason: format!("{d} must be finite and >= 0"),
            });
        }
        let likely = input.intent.most_likely();
        // toward the task's anchor (a grasp that held) when the rolls have
        // one, else its mean
        let target = self
            .rolls
            .as_deref()
            .and_then(|r| r.anchor(likely))
            .or_else(|| self.model.means().get(likely));
        let pull = self.plateau_tolerance.and_then(|d| target.map(|m| (*m, d)));
        let search = SearchStart {
            threshold,
            settings: &self.settings,
            cache: &self.cache,
            rolls: self.rolls.as_deref(),
            pull,
        };
        search.run(self.name(), input, &obj, Vec::new(), t0)
    }
}

/// Mimic-based strategy C2 (eq. 11). The constraint `R_a = H_a` (eq. 10)
/// together with the bounds has no solution when the command leaves the
/// robot's range; we read eq. 11 as the nearest feasible point to `H`
/// (DESIGN.md decision 4): every attribute clamped into its bounds, the
/// palm direction projected onto the unit sphere inside its box — the
/// robot follows the operator up to its physical limits. Closed form; the
/// reported objective is `½ Σ_a (R_a - H_a)²`.
#[derive(Debug, Clone, Copy, Default)]
pub struct MimicStrategy;

impl MimicStrategy {
    /// C2.
    pub fn new() -> Self {
        Self
    }
}

impl Strategy for MimicStrategy {
    fn name(&self) -> &str {
        "mimic"
    }

    fn propose(&self, input: &StrategyInput<'_>) -> Result<Proposal> {
        let t0 = Instant::now();
        check_input(input, None)?;
        let h = input.human.as_array();
        let x = project(h, input.bounds);
        let objective = 0.5 * (0..DIM).map(|a| (x[a] - h[a]).powi(2)).sum::<f64>();
        let report = SolveReport {
            status: SolveStatus::ClosedForm,
            iterations: 0,
            qp_solves: 0,
            starts: 1,
            starts_optimised: 0,
            objective,
            kkt_residual: 0.0,
            max_violation: violation(&x, input.bounds),
            regions: 0,
            flat_runs: 0,
            support_task: None,
            curve_runs: 0,
            elapsed: t0.elapsed(),
        };
        finish(self.name(), x, input, None, report, t0)
    }
}

/// Intent-mimic hybrid strategy C3 (eq. 14): the intent objective plus the
/// elastic mimic term `(κ/γ) Σ_a (1/λ_a) (R_a - H_a)²`, with `λ_a`
/// (eq. 12) and `γ` (eq. 13) from the robot and human populations and
/// `κ` = [`HybridStrategy::mimic_weight`] (1 in the paper; κ → ∞ gives C2,
/// κ = 0 gives C1). Like C1 it is solved on the support of `M_r`
/// ([`HybridStrategy::support_quantile`]) by the global search of
/// [`crate::search`], with a continuation in `κ` from both ends.
#[derive(Debug, Clone)]
pub struct HybridStrategy {
    /// The robot task model `M_r`.
    pub model: GaussianTaskModel,
    /// `λ_a` and `γ`.
    pub weights: MimicWeights,
    /// The multiplier `κ >= 0` of the mimic term.
    pub mimic_weight: f64,
    /// The support quantile `q` (as [`IntentStrategy::support_quantile`]);
    /// default `Some(0.99)`, `None` for the literal program of eq. 14.
    pub support_quantile: Option<f64>,
    /// Continuation from the intent end (factors in `(0, 1)`, increasing):
    /// the program is solved with `κ·f` for each `f` in turn, from the
    /// candidate best for the first stage, and the answer joins the starts.
    /// Default `[0.01, 0.1]`; empty to switch it off.
    pub continuation: Vec<f64>,
    /// Continuation from the mimic end (factors above 1, decreasing), in
    /// every task's region, from the operator's grasp brought into the
    /// region. Default `[100, 10]`; empty to switch it off.
    pub continuation_from_mimic: Vec<f64>,
    /// Solver settings.
    pub settings: SqpSettings,
    /// Where the plan's roll comes from ([`crate::roll`]; `None`: the
    /// operator's forward axis).
    pub rolls: Option<Arc<RollLibrary>>,
    /// The search's command-independent candidates, kept between calls.
    cache: CandidateCache,
}

impl HybridStrategy {
    /// C3 with `κ = 1`, default solver settings and the 99 % support
    /// region.
    pub fn new(model: GaussianTaskModel, weights: MimicWeights) -> Self {
        Self {
            model,
            weights,
            mimic_weight: 1.0,
            support_quantile: Some(DEFAULT_SUPPORT_QUANTILE),
            continuation: vec![0.01, 0.1],
            continuation_from_mimic: vec![100.0, 10.0],
            settings: SqpSettings::default(),
            rolls: None,
            cache: CandidateCache::default(),
        }
    }

    /// Sets the support quantile (`None`: the literal program).
    pub fn support(mut self, quantile: Option<f64>) -> Self {
        self.support_quantile = quantile;
        self
    }

    /// Sets the continuation factors from the intent end.
    pub fn continuation(mut self, factors: Vec<f64>) -> Self {
        self.continuation = factors;
        self
    }

    /// Sets the continuation factors from the mimic end.
    pub fn continuation_from_mimic(mut self, factors: Vec<f64>) -> Self {
        self.continuation_from_mimic = factors;
        self
    }

    /// Sets `κ`.
    pub fn mimic_weight(mut self, kappa: f64) -> Self {
        self.mimic_weight = kappa;
        self
    }

    /// Sets the solver settings.
    pub fn settings(mut self, settings: SqpSettings) -> Self {
        self.settings = settings;
        self
    }

    /// The coefficients `w_a = κ / (γ λ_a)` of `(R_a - H_a)²`.
    pub fn coefficients(&self) -> Attr {
        self.weights.coefficients().map(|c| c * self.mimic_weight)
    }
}

impl Strategy for HybridStrategy {
    fn name(&self) -> &str {
        "hybrid"
    }

    fn propose(&self, input: &StrategyInput<'_>) -> Result<Proposal> {
        let t0 = Instant::now();
        self.settings.validate()?;
        if !(self.mimic_weight.is_finite() && self.mimic_weight >= 0.0) {
            return Err(ControlError::InvalidSetting {
                field: "mimic_weight",
                reason: format!("{} must be finite and >= 0", self.mimic_weight),
            });
        }
        if self
            .continuation
            .iter()
            .any(|f| !(f.is_finite() && *f > 0.0 && *f < 1.0))
        {
            return Err(ControlError::InvalidSetting {
                field: "continuation",
                reason: format!("{:?}: factors must lie in (0, 1)", self.continuation),
            });
        }
        if self
            .continuation_from_mimic
            .iter()
            .any(|f| !(f.is_finite() && *f > 1.0))
        {
            return Err(ControlError::InvalidSetting {
                field: "continuation_from_mimic",
                reason: format!(
                    "{:?}: factors must be finite and above 1",
                    self.continuation_from_mimic
                ),
            });
        }
        let threshold = checked_threshold(input, &self.model, self.support_quantile)?;
        let coefficients = self.coefficients();
        let h = *input.human.as_array();
        let target = input.intent.probabilities();
        let obj = Objective {
            model: &self.model,
            target,
            mimic: Some((coefficients, h)),
        };
        // In streaming use the previous cycle's answer already sits in the
        // right basin: no continuation then.
        let chain = |factors: &[f64], from_human: Option<Attr>| Chain {
            from_human,
            stages: factors
                .iter()
                .map(|f| Objective {
                    model: &self.model,
                    target,
                    mimic: Some((coefficients.map(|c| c * f), h)),
                })
                .collect(),
        };
        let chains = if input.warm_start.is_none() && self.mimic_weight > 0.0 {
            let inverse = coefficients.map(|c| if c > 0.0 { 1.0 / c } else { 1.0 });
            vec![
                chain(&self.continuation, None),
                chain(&self.continuation_from_mimic, Some(inverse)),
            ]
        } else {
            Vec::new()
        };
        let search = SearchStart {
            threshold,
            settings: &self.settings,
            cache: &self.cache,
            rolls: self.rolls.as_deref(),
            pull: None,
        };
        search.run(self.name(), input, &obj, chains, t0)
    }
}

/// The objective of C1 (eq. 9, `mimic = None`) or C3 (eq. 14, `mimic =
/// Some((w, H))`) at `x`, and the scaled KKT residual there, as the solver
/// measures them (for tests and diagnostics). `x` must be feasible.
///
/// # Errors
/// [`ControlError::WrongLength`] / [`ControlError::NonFinite`] for `x`, an
/// intent of the wrong length.
pub fn objective_and_kkt(
    model: &GaussianTaskModel,
    intent: &TaskDistribution,
    mimic: Option<(Attr, Attr)>,
    bounds: &AttributeBounds,
    x: &[f64],
) -> Result<(f64, f64)> {
    objective_and_kkt_in(model, intent, mimic, bounds, None, x)
}

/// As [`objective_and_kkt`], with the support constraint of task `task`'s
/// ellipsoid `e_b(x) <= threshold` in the linearised feasible set when
/// `region = Some((task, threshold))` (the KKT test of a point the search
/// returned from that region).
///
/// # Errors
/// As [`objective_and_kkt`]; [`ControlError::UnknownTask`] for a task
/// index the model does not have.
pub fn objective_and_kkt_in(
    model: &GaussianTaskModel,
    intent: &TaskDistribution,
    mimic: Option<(Attr, Attr)>,
    bounds: &AttributeBounds,
    region: Option<(usize, f64)>,
    x: &[f64],
) -> Result<(f64, f64)> {
    if let Some((task, _)) = region
        && task >= model.task_count()
    {
        return Err(ControlError::UnknownTask {
            task: format!("#{task}"),
        });
    }
    let x = crate::gaussian::check_attr("attributes", x)?;
    if intent.len() != model.task_count() {
        return Err(ControlError::InvalidDistribution {
            reason: "intent and model differ in their number of tasks".into(),
        });
    }
    let obj = Objective {
        model,
        target: intent.probabilities(),
        mimic,
    };
    let region = region.map(|(task, threshold)| crate::support::Region {
        model,
        task,
        threshold,
    });
    Ok(crate::solver::objective_and_kkt(
        &obj,
        bounds,
        region.as_ref(),
        &x,
    ))
}

/// One local SQP run of C1 (`mimic = None`) or C3 (`mimic = Some((w, H))`)
/// from `start` — projected onto the feasible set and, with `region =
/// Some((task, threshold))`, into that task's support ellipsoid first —
/// without the global search: for references (an exhaustive multistart in
/// the tests) and diagnostics. Returns the point and its report.
///
/// # Errors
/// As [`objective_and_kkt_in`]; invalid settings or bounds;
/// [`ControlError::InvalidSetting`] (`starts`) when the start cannot be
/// brought into the region.
pub fn local_solve(
    model: &GaussianTaskModel,
    intent: &TaskDistribution,
    mimic: Option<(Attr, Attr)>,
    bounds: &AttributeBounds,
    region: Option<(usize, f64)>,
    start: &[f64],
    settings: &SqpSettings,
) -> Result<(Attr, SolveReport)> {
    settings.validate()?;
    validate_bounds(bounds)?;
    let start = crate::gaussian::check_attr("start", start)?;
    if intent.len() != model.task_count() {
        return Err(ControlError::InvalidDistribution {
            reason: "intent and model differ in their number of tasks".into(),
        });
    }
    if let Some((task, threshold)) = region
        && (task >= model.task_count() || !(threshold.is_finite() && threshold > 0.0))
    {
        return Err(ControlError::InvalidSetting {
            field: "region",
            reason: format!("task #{task} with threshold {threshold}"),
        });
    }
    let obj = Objective {
        model,
        target: intent.probabilities(),
        mimic,
    };
    let region = region.map(|(task, threshold)| crate::support::Region {
        model,
        task,
        threshold,
    });
    crate::solver::minimise(&obj, bounds, region.as_ref(), &[start], settings)
}

/// The colour (sRGB `[r, g, b]`) that stands for a strategy in figures and
/// scene files: the palm colour of its hand. The built-in strategies
/// (`intent`, `mimic`, `hybrid`) and the operator (`operator`, `human`)
/// have their own; other names get one of four further colours by a hash
/// of the name, the same for the same name.
pub fn strategy_colour(name: &str) -> [u8; 3] {
    match name {
        "operator" | "human" => [222, 170, 135],
        "intent" => [70, 90, 170],
        "mimic" => [175, 60, 55],
        "hybrid" => [120, 80, 150],
        other => {
            const MORE: [[u8; 3]; 4] = [
                [60, 130, 120],
                [150, 120, 60],
                [100, 100, 100],
                [160, 90, 130],
            ];
            let h = other
                .bytes()
                .fold(0u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
            MORE[h as usize % MORE.len()]
        }
    }
}
