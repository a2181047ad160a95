//! Scenario families: documented, serialisable, seeded presets of the
//! **simulated** study, each encoding one hypothesis about when the
//! paper's methods should matter (issue 14).
//!
//! A [`ScenarioFamily`] is a [`SimulationConfig`] and a [`SimulationLayer`]
//! on top of it. The families and their presets:
//!
//! | family | presets | what is changed |
//! |---|---|---|
//! | `paper-default` | `paper-default` | nothing: [`SimulationConfig::default`] |
//! | `related-hands` | `related-hands-rectified`, `-enhanced`, `-unrelated` | the 2-finger weights are a known transform of the 3-finger ones |
//! | `noisy-raters` | `noisy-raters-10`, `-30`, `-pl` | 10 % / 30 % uniformly random rankings; Plackett-Luce noise 3 x |
//! | `small-data` | `small-data-5`, `small-data-10` | 5 or 10 evaluators x 18 commands per task |
//! | `nonlinear` | `nonlinear` | a task-failure threshold and an O2 x O4 interaction |
//! | `individuals` | `individuals` | personal deviations 4 x as large (as [`crate::adaptation`]) |
//!
//! ```
//! use prefgrasp_study::families::ScenarioFamily;
//! let presets = ScenarioFamily::resolve(&["related-hands".to_owned()])?;
//! assert_eq!(presets.len(), 3);
//! assert!(ScenarioFamily::resolve(&["no-such-family".to_owned()]).is_err());
//! # Ok::<(), prefgrasp_study::StudyError>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{Result, StudyError, invalid};
use crate::scenario::{Scenario, builtin_robot_hands};
use crate::simulate::{
    LayerTrace, NoiseModel, Simulation, SimulationConfig, SimulationLayer, TwoFingerRule,
};

/// The family names, in sweep order (each expands to its presets in
/// [`ScenarioFamily::family`]).
pub const FAMILIES: [&str; 6] = [
    "paper-default",
    "related-hands",
    "noisy-raters",
    "small-data",
    "nonlinear",
    "individuals",
];

/// One preset of the simulated study: a name, the family it belongs to,
/// its hypothesis, and the simulation with its layer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFamily {
    /// The preset's name (`"related-hands-rectified"`).
    pub name: String,
    /// The family (`"related-hands"`).
    pub family: String,
    /// The hypothesis the preset encodes, in one sentence.
    pub hypothesis: String,
    /// The simulation.
    pub simulation: SimulationConfig,
    /// What is layered over it.
    #[serde(default)]
    pub layer: SimulationLayer,
}

/// A simulation of a family with what its layer did.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilySimulation {
    /// The simulation (config, scenario, evaluators, trials).
    pub simulation: Simulation,
    /// The layer's trace (2-finger weights, random trials).
    pub trace: LayerTrace,
}

impl ScenarioFamily {
    fn new(name: &str, family: &str, hypothesis: &str, simulation: SimulationConfig) -> Self {
        Self {
            name: name.to_owned(),
            family: family.to_owned(),
            hypothesis: hypothesis.to_owned(),
            simulation,
            layer: SimulationLayer::default(),
        }
    }

    /// `paper-default`: today's default study ([`SimulationConfig::default`]).
    ///
    /// Hypothesis: none beyond the paper's; the reference every other
    /// family is compared with.
    pub fn paper_default() -> Self {
        Self::new(
            "paper-default",
            "paper-default",
            "the default simulated study (reference)",
            SimulationConfig::default(),
        )
    }

    /// The populations of `related-hands`: the default task means with
    /// O3 and O5 weighed negatively (more is better) and personal spreads
    /// of 0.35, so that evaluators differ in the sign of several weights,
    /// no habit term (the 2-finger weights are exactly the transform) and
    /// no 2-finger shift.
    fn related_base() -> SimulationConfig {
        let mut c = SimulationConfig::default();
        for p in &mut c.tasks {
            p.weights[2] = -0.4;
            p.weights[4] = -0.3;
            p.spread = 0.35;
            p.habit_gain = 0.0;
            p.two_finger_shift.weights = [0.0; 5];
            p.two_finger_shift.strategy_bias = [0.0; 3];
        }
        c
    }

    /// `related-hands-rectified`: each 2-finger evaluator weighs a feature
    /// only where their 3-finger weight is positive, with that weight
    /// ([`TwoFingerRule::Rectified`]).
    ///
    /// Hypothesis: when the target preferences are what a rectifier keeps of
    /// the source's, TrPW / TrNW start closer to the target than direct
    /// transfer.
    pub fn related_rectified() -> Self {
        let mut f = Self::new(
            "related-hands-rectified",
            "related-hands",
            "2-finger weights = max(3-finger weights, 0): TrPW/TrNW's rectifiers should help",
            Self::related_base(),
        );
        f.layer.two_finger = TwoFingerRule::Rectified;
        f
    }

    /// `related-hands-enhanced`: the 2-finger weights are each evaluator's
    /// 3-finger weights pushed away from their mean by `alpha = 1`
    /// ([`TwoFingerRule::Enhanced`]).
    ///
    /// Hypothesis: when the target preferences are an enhanced version of
    /// the source's, TrEW (and TrEW-distance) start closer to the target
    /// than direct transfer.
    pub fn related_enhanced() -> Self {
        let mut f = Self::new(
            "related-hands-enhanced",
            "related-hands",
            "2-finger weights = w + 1.0 (w - mean w): TrEW's enhancement should help",
            Self::related_base(),
        );
        f.layer.two_finger = TwoFingerRule::Enhanced { alpha: 1.0 };
        f
    }

    /// `related-hands-unrelated`: the control, a 2-finger population of its
    /// own (reversed means, fresh deviations; [`TwoFingerRule::Unrelated`]).
    ///
    /// Hypothesis: no transfer method beats direct transfer, and refining
    /// after transfer is no better than training from scratch.
    pub fn related_unrelated() -> Self {
        let mut f = Self::new(
            "related-hands-unrelated",
            "related-hands",
            "an unrelated 2-finger population (control): no transfer method should help",
            Self::related_base(),
        );
        f.layer.two_finger = TwoFingerRule::Unrelated;
        f
    }

    /// `noisy-raters-<percent>`: a share of the trials ranked uniformly at
    /// random (inattentive evaluators), on the default populations.
    ///
    /// Hypothesis: with labels this noisy, training stability (SMU over the
    /// baseline, SMUWT's KL check) matters, and the ceiling drops by about
    /// `share * 5/6`.
    pub fn noisy(share: f64) -> Self {
        let pct = (share * 100.0).round();
        let mut f = Self::new(
            &format!("noisy-raters-{pct}"),
            "noisy-raters",
            &format!(
                "{pct} % of the rankings uniformly random: training stability (SMU, SMUWT) should matter"
            ),
            SimulationConfig::default(),
        );
        f.layer.random_share = share;
        f
    }

    /// `noisy-raters-pl`: Plackett-Luce noise at 3 times the default scale.
    ///
    /// Hypothesis: as `noisy-raters-<percent>`, with noise that depends on
    /// how close the utilities are (a near tie is flipped more often).
    pub fn noisy_plackett_luce() -> Self {
        let mut c = SimulationConfig {
            noise_model: NoiseModel::PlackettLuce,
            ..SimulationConfig::default()
        };
        for p in &mut c.tasks {
            p.noise *= 3.0;
        }
        Self::new(
            "noisy-raters-pl",
            "noisy-raters",
            "Plackett-Luce noise 3x the default scale: training stability should matter",
            c,
        )
    }

    /// `small-data-<evaluators>`: `evaluators` x 18 commands per task
    /// (5 x 18 = 270 trials per hand).
    ///
    /// Hypothesis: with few trials the baseline overfits and varies, SMU's
    /// snapshots and transfer's head start matter more.
    pub fn small_data(evaluators: usize) -> Self {
        Self::new(
            &format!("small-data-{evaluators}"),
            "small-data",
            &format!(
                "{evaluators} evaluators x 18 commands per task: stability and transfer's head start should matter"
            ),
            SimulationConfig {
                evaluators,
                ..SimulationConfig::default()
            },
        )
    }

    /// `nonlinear`: a proposal whose standardised task error O1 is above 0.5
    /// is ranked last whatever else it does, and following the operator
    /// in palm and fingertips interacts (`0.8 z_O2 z_O4`).
    ///
    /// Hypothesis: a linear score of the features cannot express this; the
    /// hidden layer matters, and the gap to the ceiling shows whether the
    /// network learned the threshold.
    pub fn nonlinear() -> Self {
        let mut f = Self::new(
            "nonlinear",
            "nonlinear",
            "task-failing grasps ranked last, O2 x O4 interaction: the hidden layer should matter",
            SimulationConfig::default(),
        );
        f.layer.task_failure_z = Some(0.5);
        f.layer.interaction = 0.8;
        f
    }

    /// `individuals`: every evaluator's personal deviation (weights and
    /// attitudes) 4 times the default, as the individual evaluators of the
    /// adaptation protocol ([`crate::adaptation`],
    /// [`SimulationConfig::scale_spread`]).
    ///
    /// Hypothesis: with no population majority on many commands the
    /// ceiling drops and a population model is not enough: the case for
    /// per-operator models.
    pub fn individuals() -> Self {
        let mut c = SimulationConfig::default();
        c.scale_spread(4.0);
        Self::new(
            "individuals",
            "individuals",
            "personal deviations 4x the default: no population majority on many commands",
            c,
        )
    }

    /// Every preset of a family, or the one preset of that name.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] with field `family` for an unknown
    /// name.
    pub fn family(name: &str) -> Result<Vec<Self>> {
        let all = Self::all();
        let of_family: Vec<Self> = all.iter().filter(|f| f.family == name).cloned().collect();
        if !of_family.is_empty() {
            return Ok(of_family);
        }
        if let Some(f) = all.into_iter().find(|f| f.name == name) {
            return Ok(vec![f]);
        }
        let presets: Vec<String> = Self::all().into_iter().map(|f| f.name).collect();
        Err(invalid(
            "family",
            format!(
                "unknown scenario family `{name}` (families: {}; presets: {})",
                FAMILIES.join(", "),
                presets.join(", ")
            ),
        ))
    }

    /// The presets of `names` (family or preset names) in order, each
    /// validated, duplicates dropped.
    ///
    /// # Errors
    /// As [`ScenarioFamily::family`] and [`ScenarioFamily::validate`].
    pub fn resolve(names: &[String]) -> Result<Vec<Self>> {
        let mut out: Vec<Self> = Vec::new();
        for n in names {
            for f in Self::family(n)? {
                f.validate()?;
                if !out.iter().any(|o| o.name == f.name) {
                    out.push(f);
                }
            }
        }
        Ok(out)
    }

    /// Every preset of every family, in sweep order.
    pub fn all() -> Vec<Self> {
        vec![
            Self::paper_default(),
            Self::related_rectified(),
            Self::related_enhanced(),
            Self::related_unrelated(),
            Self::noisy(0.1),
            Self::noisy(0.3),
            Self::noisy_plackett_luce(),
            Self::small_data(5),
            Self::small_data(10),
            Self::nonlinear(),
            Self::individuals(),
        ]
    }

    /// Checks the simulation and the layer.
    ///
    /// # Errors
    /// [`StudyError::InvalidConfig`] naming the field, prefixed
    /// `simulation.` or `layer.` (e.g. `simulation.evaluators`,
    /// `layer.random_share`).
    pub fn validate(&self) -> Result<()> {
        self.simulation.validate().map_err(|e| match e {
            StudyError::InvalidConfig { field, reason } => StudyError::InvalidConfig {
                field: format!("{}: simulation.{field}", self.name),
                reason,
            },
            other => other,
        })?;
        self.layer.validate().map_err(|e| match e {
            StudyError::InvalidConfig { field, reason } => StudyError::InvalidConfig {
                field: format!("{}: {field}", self.name),
                reason,
            },
            other => other,
        })
    }

    /// Simulates the study: commands, proposals and features on both
    /// built-in hands, then the layered rankings.
    ///
    /// # Errors
    /// As [`ScenarioFamily::validate`] and [`SimulationConfig::rank_layered`].
    pub fn simulate(&self) -> Result<FamilySimulation> {
        self.validate()?;
        let s = &self.simulation;
        let scenario = Scenario::generate_grounded(
            s.grounding,
            &s.execution,
            s.commands_per_task,
            s.command_seed,
            s.image_side,
            builtin_robot_hands()?,
            |_, _| {},
        )?;
        self.rank(scenario)
    }

    /// The layered rankings of an already generated scenario (presets that
    /// share `commands_per_task`, `command_seed` and `image_side` share it).
    ///
    /// # Errors
    /// As [`SimulationConfig::rank_layered`].
    pub fn rank(&self, scenario: Scenario) -> Result<FamilySimulation> {
        self.validate()?;
        let (simulation, trace) = self.simulation.rank_layered(scenario, &self.layer)?;
        Ok(FamilySimulation { simulation, trace })
    }
}
