//! Preference-aware assistance as one call: the [`Assistant`].

use serde::{Deserialize, Serialize};

use crate::control::prelude::{
    CupModels, IntentModel, Proposal, SolveReport, Strategy, StrategyInput, TaskDistribution,
};
use crate::features::{
    Environment, FeatureMatrix, InterpretationLayer, Operator, PreparedHand, ProposedGrasp,
};
use crate::kinematics::{
    AttributeBounds, GraspAttributes, Hand, HandConfiguration, Vector, WorkspaceBox, builtin,
};
use crate::model::PreferenceModel;

/// Everything that can go wrong building or calling an [`Assistant`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AssistError {
    /// A kinematics error (the command, the hands).
    #[error(transparent)]
    Kinematics(#[from] crate::kinematics::Error),
    /// A geometry error (shapes, contacts, settling, quality).
    #[error(transparent)]
    Geometry(#[from] crate::geometry::GeometryError),
    /// A control error (intent, strategies).
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// A feature error.
    #[error(transparent)]
    Features(#[from] crate::features::FeatureError),
    /// A model error.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The parts do not fit together.
    #[error("assistant set-up: {reason}")]
    Setup {
        /// What does not fit.
        reason: String,
    },
    /// An assistant model file is invalid.
    #[error("assistant model: {reason}")]
    ModelFile {
        /// What is wrong.
        reason: String,
    },
}

/// The result type of the facade.
pub type Result<T> = std::result::Result<T, AssistError>;

/// How a trained preference model's raw score margin becomes a confidence:
/// `confidence = 1 / (1 + exp(-(a * margin + b)))`, the probability that the
/// predicted most preferred strategy is the evaluator's, fitted by logistic
/// regression on validation data ([`Calibration::fit`]).
///
/// The margin is the gap between the best and the second best output (the
/// outputs estimate ranks, lower = preferred). Trained against the ranks of
/// evaluators who disagree, the network puts strategies that split the
/// evaluators close together, so a small margin means "people split here".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Slope on the margin.
    pub a: f64,
    /// Intercept.
    pub b: f64,
}

impl Default for Calibration {
    /// An uncalibrated map: a margin of one rank gives about 0.88.
    fn default() -> Self {
        Self { a: 4.0, b: -2.0 }
    }
}

/// The margin between the best and the second best output (0 for one output).
pub fn score_margin(outputs: &[f64]) -> f64 {
    let mut best = f64::INFINITY;
    let mut second = f64::INFINITY;
    for &o in outputs {
        if o < best {
            second = best;
            best = o;
        } else if o < second {
            second = o;
        }
    }
    if second.is_finite() {
        second - best
    } else {
        0.0
    }
}

impl Calibration {
    /// The confidence of a margin.
    pub fn confidence(&self, margin: f64) -> f64 {
        1.0 / (1.0 + (-(self.a * margin + self.b)).exp())
    }

    /// Fits the map by logistic regression (Newton's method, a small ridge)
    /// of "the predicted most preferred strategy is the evaluator's" on the
    /// score margin, over the examples of `data`.
    ///
    /// # Errors
    /// The model's errors for data of another shape or an empty set.
    pub fn fit(model: &PreferenceModel, data: &crate::model::RankingDataset) -> Result<Self> {
        if data.is_empty() {
            return Err(AssistError::Setup {
                reason: "no examples to calibrate the confidence on".into(),
            });
        }
        let mut xs = Vec::with_capacity(data.len());
        for i in 0..data.len() {
            let (Some(f), Some(r)) = (data.example_features(i), data.rank(i)) else {
                continue;
            };
            let ranking = model.rank(f)?;
            let top = ranking.most_preferred();
            xs.push((
                score_margin(&ranking.outputs),
                f64::from(u8::from(r[top] == 1)),
            ));
        }
        let (mut a, mut b) = (0.0_f64, 0.0_f64);
        let ridge = 1e-3;
        for _ in 0..50 {
            let (mut ga, mut gb, mut haa, mut hab, mut hbb) =
                (ridge * a, ridge * b, ridge, 0.0, ridge);
            for &(x, y) in &xs {
                let p = 1.0 / (1.0 + (-(a * x + b)).exp());
                let w = (p * (1.0 - p)).max(1e-12);
                ga += (p - y) * x;
                gb += p - y;
                haa += w * x * x;
                hab += w * x;
                hbb += w;
            }
            let det = haa * hbb - hab * hab;
            if !(det.is_finite() && det.abs() > 1e-300) {
                break;
            }
            let (da, db) = ((hbb * ga - hab * gb) / det, (haa * gb - hab * ga) / det);
            a -= da;
            b -= db;
            if da.abs() + db.abs() < 1e-12 {
                break;
            }
        }
        if !(a.is_finite() && b.is_finite()) {
            return Err(AssistError::Setup {
                reason: "confidence calibration did not converge".into(),
            });
        }
        Ok(Self { a, b })
    }
}

/// A trained preference model with what it needs to be used: the feature
/// names it was trained on, its confidence calibration and provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssistantModel {
    /// Format version (1).
    pub format_version: u32,
    /// The robot hand it was trained for.
    pub hand: String,
    /// The strategy names, in output order.
    pub strategies: Vec<String>,
    /// The feature names, in input order.
    pub features: Vec<String>,
    /// The network (with its normaliser), in the model crate's own file
    /// format (validated on load).
    #[serde(with = "model_as_json")]
    pub model: PreferenceModel,
    /// The confidence calibration.
    pub calibration: Calibration,
    /// How it was made (e.g. "simulated study, seed 1, SMUWT").
    pub provenance: String,
}

/// (De)serialises a [`PreferenceModel`] through its own validated JSON format.
mod model_as_json {
    use serde::de::Error as _;
    use serde::ser::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::model::PreferenceModel;

    pub fn serialize<S: Serializer>(
        m: &PreferenceModel,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        let text = m.to_json().map_err(S::Error::custom)?;
        let value: serde_json::Value = serde_json::from_str(&text).map_err(S::Error::custom)?;
        value.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> std::result::Result<PreferenceModel, D::Error> {
        let value = serde_json::Value::deserialize(d)?;
        PreferenceModel::from_json(&value.to_string()).map_err(D::Error::custom)
    }
}

/// The format version of [`AssistantModel`] files.
pub const ASSISTANT_MODEL_VERSION: u32 = 1;

impl AssistantModel {
    /// Parses a model file (JSON).
    ///
    /// # Errors
    /// [`AssistError::ModelFile`] for malformed JSON, another version, or
    /// names that do not fit the network.
    pub fn from_json(text: &str) -> Result<Self> {
        let m: Self = serde_json::from_str(text).map_err(|e| AssistError::ModelFile {
            reason: e.to_string(),
        })?;
        if m.format_version != ASSISTANT_MODEL_VERSION {
            return Err(AssistError::ModelFile {
                reason: format!(
                    "version {} is not the supported {ASSISTANT_MODEL_VERSION}",
                    m.format_version
                ),
            });
        }
        if m.strategies.len() != m.model.strategies() || m.features.len() != m.model.features() {
            return Err(AssistError::ModelFile {
                reason: format!(
                    "{} strategies x {} features named, the network takes {} x {}",
                    m.strategies.len(),
                    m.features.len(),
                    m.model.strategies(),
                    m.model.features()
                ),
            });
        }
        Ok(m)
    }

    /// The model as JSON.
    ///
    /// # Errors
    /// [`AssistError::ModelFile`] if serialisation fails.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| AssistError::ModelFile {
            reason: e.to_string(),
        })
    }
}

/// How [`AssistantModel::train`] trains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainSettings {
    /// Hidden layer widths (default one layer of 10).
    pub hidden: &'static [usize],
    /// The trainer (default SMUWT, the paper's 20 stages x 200 iterations).
    pub smu: crate::model::SmuConfig,
    /// Train / validation / test fractions (default 70 / 15 / 15).
    pub fractions: crate::model::SplitFractions,
    /// Seed of the split and of the initial weights.
    pub seed: u64,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            hidden: crate::model::DEFAULT_HIDDEN,
            smu: crate::model::SmuConfig::default().metric(crate::model::SmuMetric::WeightTendency),
            fractions: crate::model::SplitFractions {
                train: 0.7,
                validation: 0.15,
                test: 0.15,
            },
            seed: 1,
        }
    }
}

impl AssistantModel {
    /// Trains an assistant model on the trials of one hand: a preference
    /// network with a feature normaliser fitted on the training split, SMU
    /// training, and the confidence calibrated on the validation split.
    /// Returns the model and its metrics on the held-out test split.
    ///
    /// `hand_name` is the [`Hand::name`] the model is for; `keep` selects the
    /// trials (e.g. `|t| t.hand == "three_finger"`). Works on simulated and
    /// on a lab's trials alike; `provenance` says which.
    ///
    /// # Errors
    /// The model crate's errors (too few trials, shapes) and
    /// [`AssistError::Setup`] when no trial is selected.
    pub fn train(
        trials: &crate::study::TrialSet,
        hand_name: &str,
        keep: impl FnMut(&crate::study::TrialRecord) -> bool,
        settings: &TrainSettings,
        provenance: impl Into<String>,
    ) -> Result<(Self, crate::model::Metrics)> {
        use crate::model::{Normaliser, PreferenceModel};
        let data = trials.to_dataset(keep).map_err(|e| AssistError::Setup {
            reason: e.to_string(),
        })?;
        if data.is_empty() {
            return Err(AssistError::Setup {
                reason: "no trials selected to train on".into(),
            });
        }
        let split = data.split(settings.fractions, settings.seed);
        let normaliser = Normaliser::fit(&data.subset(&split.train)?)?;
        let initial = PreferenceModel::new(
            data.strategies(),
            data.features(),
            settings.hidden,
            settings.seed,
        )?
        .with_normaliser(Some(normaliser))?;
        let outcome = settings
            .smu
            .seed(settings.seed)
            .fit(&initial, &data, &split)?;
        let calibration = Calibration::fit(&outcome.model, &data.subset(&split.validation)?)?;
        let test = outcome.model.evaluate(&data.subset(&split.test)?)?;
        Ok((
            Self {
                format_version: ASSISTANT_MODEL_VERSION,
                hand: hand_name.to_owned(),
                strategies: trials.strategies.clone(),
                features: trials.features.clone(),
                model: outcome.model,
                calibration,
                provenance: provenance.into(),
            },
            test,
        ))
    }
}

/// One strategy's place in the predicted ranking.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RankedStrategy {
    /// The strategy's name.
    pub strategy: String,
    /// The model's raw output (an estimate of the rank; lower = preferred).
    pub score: f64,
    /// The predicted rank (1 = most preferred).
    pub rank: u32,
    /// How well the proposal serves the inferred task: the robot task
    /// model's probability of the most likely intended task at the grasp.
    pub task_success: f64,
}

/// What a [`Policy`] chooses from.
#[derive(Debug)]
pub struct PolicyInput<'a> {
    /// The ranking, in strategy order.
    pub ranking: &'a [RankedStrategy],
    /// The proposals, in strategy order.
    pub proposals: &'a [Proposal],
    /// The inferred intent.
    pub intent: &'a TaskDistribution,
}

/// Chooses the strategy to execute from the predicted ranking (Sec. VIII.1).
pub trait Policy: Send + Sync + std::fmt::Debug {
    /// A short name.
    fn name(&self) -> &str;
    /// The index of the strategy to execute.
    fn choose(&self, input: &PolicyInput<'_>) -> usize;
}

/// "Provide the first-ranked (most preferred) assistance to maximise
/// operator preference."
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MostPreferred;

impl Policy for MostPreferred {
    fn name(&self) -> &str {
        "most_preferred"
    }
    fn choose(&self, input: &PolicyInput<'_>) -> usize {
        input
            .ranking
            .iter()
            .enumerate()
            .min_by_key(|(_, r)| r.rank)
            .map(|(i, _)| i)
            .unwrap_or(0)
    }
}

/// "Avoid the least preferred strategies and find the preferred assistance
/// in the rest of candidates that maximise task reward" — the more
/// aggressive scheme: among all but the least preferred, the highest task
/// success (ties to the better rank).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AvoidLeastPreferred;

impl Policy for AvoidLeastPreferred {
    fn name(&self) -> &str {
        "avoid_least_preferred"
    }
    fn choose(&self, input: &PolicyInput<'_>) -> usize {
        let worst = input.ranking.iter().map(|r| r.rank).max().unwrap_or(0);
        input
            .ranking
            .iter()
            .enumerate()
            .filter(|(_, r)| r.rank != worst || input.ranking.len() == 1)
            .max_by(|(_, a), (_, b)| {
                a.task_success
                    .total_cmp(&b.task_success)
                    .then(b.rank.cmp(&a.rank))
            })
            .map(|(i, _)| i)
            .unwrap_or(0)
    }
}

/// The outcome of one [`Assistant::assist`] call.
#[derive(Debug, Clone)]
pub struct Assistance {
    /// Index of the chosen strategy.
    pub chosen: usize,
    /// Every strategy's proposal (attributes, joint configuration, solve
    /// report), in strategy order.
    pub proposals: Vec<Proposal>,
    /// Every strategy's place in the predicted ranking, in strategy order.
    pub ranking: Vec<RankedStrategy>,
    /// The confidence that the most preferred strategy is the operator's
    /// ([`Calibration`]), in (0, 1).
    pub confidence: f64,
    /// The inferred intent `T`.
    pub intent: TaskDistribution,
    /// The feature matrix the model saw (raw, before normalisation).
    pub features: FeatureMatrix,
}

impl Assistance {
    /// The grasp to execute: the chosen strategy's proposal.
    pub fn grasp(&self) -> &Proposal {
        &self.proposals[self.chosen]
    }

    /// Every strategy's solve report, in strategy order.
    pub fn reports(&self) -> impl Iterator<Item = &SolveReport> {
        self.proposals.iter().map(|p| &p.report)
    }
}

/// The operator's command: a configuration of the human hand in the object
/// frame, and optionally an intent given directly (a UI, a speech command)
/// instead of the intent model's.
#[derive(Debug, Clone)]
pub struct Command {
    /// The human hand's configuration.
    pub configuration: HandConfiguration,
    /// An intent that overrides the intent model.
    pub intent: Option<TaskDistribution>,
}

impl Command {
    /// A command from a human hand configuration.
    pub fn new(configuration: HandConfiguration) -> Self {
        Self {
            configuration,
            intent: None,
        }
    }
}

/// Preference-aware assistance for one robot hand: strategies propose
/// grasps, the interpretation layer turns them into features, the
/// preference model ranks them, the policy chooses.
///
/// An assistant is meant to be called once per control cycle: it keeps each
/// strategy's last grasp as the next solve's warm start. A bad command (NaN,
/// wrong length) returns an error and leaves the assistant as it was.
pub struct Assistant {
    human: PreparedHand,
    robot: PreparedHand,
    bounds: AttributeBounds,
    intent_model: Box<dyn IntentModelDyn>,
    strategies: Vec<Box<dyn Strategy + Send + Sync>>,
    layer: InterpretationLayer,
    model: AssistantModel,
    policy: Box<dyn Policy>,
    warm: Vec<Option<GraspAttributes>>,
}

/// [`IntentModel`] with `Debug`, for storage in the assistant.
pub trait IntentModelDyn: IntentModel + Send + Sync + std::fmt::Debug {}
impl<T: IntentModel + Send + Sync + std::fmt::Debug> IntentModelDyn for T {}

/// Builds an [`Assistant`]; every part has a default.
pub struct AssistantBuilder {
    robot: Hand,
    human: Option<Hand>,
    workspace: WorkspaceBox,
    strategies: Option<Vec<Box<dyn Strategy + Send + Sync>>>,
    extra: Vec<Box<dyn Strategy + Send + Sync>>,
    layer: Option<InterpretationLayer>,
    intent_model: Option<Box<dyn IntentModelDyn>>,
    model: Option<AssistantModel>,
    policy: Box<dyn Policy>,
    image_side: usize,
}

impl AssistantBuilder {
    /// Sets the human hand (default: the built-in human right hand).
    pub fn human(mut self, hand: Hand) -> Self {
        self.human = Some(hand);
        self
    }
    /// Sets the workspace box of the bounds.
    pub fn workspace(mut self, workspace: WorkspaceBox) -> Self {
        self.workspace = workspace;
        self
    }
    /// Replaces the strategies (default: the built-in C1, C2, C3).
    pub fn strategies(mut self, strategies: Vec<Box<dyn Strategy + Send + Sync>>) -> Self {
        self.strategies = Some(strategies);
        self
    }
    /// Adds a strategy after the others.
    pub fn add_strategy(mut self, strategy: Box<dyn Strategy + Send + Sync>) -> Self {
        self.extra.push(strategy);
        self
    }
    /// Sets the interpretation layer (default: O1-O5 over the built-in
    /// environment, O5 at 32 x 32).
    pub fn layer(mut self, layer: InterpretationLayer) -> Self {
        self.layer = Some(layer);
        self
    }
    /// Sets the intent model (default: the built-in cup intent model).
    pub fn intent_model(mut self, model: Box<dyn IntentModelDyn>) -> Self {
        self.intent_model = Some(model);
        self
    }
    /// Sets the trained model (default: the shipped model of a built-in
    /// hand, when the robot is one).
    pub fn model(mut self, model: AssistantModel) -> Self {
        self.model = Some(model);
        self
    }
    /// Sets the policy (default: [`MostPreferred`]).
    pub fn policy(mut self, policy: Box<dyn Policy>) -> Self {
        self.policy = policy;
        self
    }

    /// Builds the assistant.
    ///
    /// # Errors
    /// [`AssistError::Setup`] when the model's strategies or features are not
    /// those of the assistant, or no model is given for a hand without a
    /// shipped one; the errors of building the defaults.
    pub fn build(self) -> Result<Assistant> {
        let need_models =
            self.strategies.is_none() || self.intent_model.is_none() || self.layer.is_none();
        let cup_models = if need_models {
            Some(CupModels::builtin()?)
        } else {
            None
        };
        let mut strategies = match (self.strategies, &cup_models) {
            (Some(s), _) => s,
            (None, Some(m)) => m.strategies(),
            (None, None) => Vec::new(),
        };
        strategies.extend(self.extra);
        let intent_model: Box<dyn IntentModelDyn> = match (self.intent_model, &cup_models) {
            (Some(m), _) => m,
            (None, Some(m)) => Box::new(m.intent.clone()),
            (None, None) => {
                return Err(AssistError::Setup {
                    reason: "no intent model".into(),
                });
            }
        };
        let layer = match (self.layer, &cup_models) {
            (Some(l), _) => l,
            (None, Some(m)) => InterpretationLayer::standard(
                Environment::from_models(m, &crate::geometry::Cup::default())?,
                self.image_side,
            )?,
            (None, None) => {
                return Err(AssistError::Setup {
                    reason: "no interpretation layer".into(),
                });
            }
        };
        let model = match self.model {
            Some(m) => m,
            None => shipped_model(self.robot.name())?,
        };
        let names: Vec<String> = strategies.iter().map(|s| s.name().to_owned()).collect();
        if names != model.strategies {
            return Err(AssistError::Setup {
                reason: format!(
                    "the model ranks strategies {:?}, the assistant has {names:?}",
                    model.strategies
                ),
            });
        }
        if layer.names() != model.features {
            return Err(AssistError::Setup {
                reason: format!(
                    "the model was trained on features {:?}, the layer computes {:?}",
                    model.features,
                    layer.names()
                ),
            });
        }
        let bounds = self.robot.attribute_bounds(&self.workspace)?;
        let human = PreparedHand::new(match self.human {
            Some(h) => h,
            None => builtin::human()?,
        })?;
        let warm = vec![None; strategies.len()];
        Ok(Assistant {
            human,
            robot: PreparedHand::new(self.robot)?,
            bounds,
            intent_model,
            strategies,
            layer,
            model,
            policy: self.policy,
            warm,
        })
    }
}

impl std::fmt::Debug for Assistant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Assistant")
            .field("robot", &self.robot.hand.name())
            .field("strategies", &self.strategy_names())
            .field("features", &self.layer.names())
            .field("policy", &self.policy.name())
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for AssistantBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AssistantBuilder")
            .field("robot", &self.robot.name())
            .field("policy", &self.policy.name())
            .finish_non_exhaustive()
    }
}

/// The model shipped for a built-in robot hand, by hand name.
///
/// # Errors
/// [`AssistError::Setup`] for a hand without a shipped model.
pub fn shipped_model(hand_name: &str) -> Result<AssistantModel> {
    let text = match hand_name {
        n if n == builtin::three_finger()?.name() => SHIPPED_THREE_FINGER,
        n if n == builtin::two_finger()?.name() => SHIPPED_TWO_FINGER,
        other => {
            return Err(AssistError::Setup {
                reason: format!(
                    "no model is shipped for hand `{other}`: train one and pass it with AssistantBuilder::model"
                ),
            });
        }
    };
    AssistantModel::from_json(text)
}

/// The shipped model of the built-in 3-finger hand (trained on the
/// simulated study; `cargo run --release --example train_shipped_models`
/// regenerates it).
pub const SHIPPED_THREE_FINGER: &str = include_str!("../models/three_finger.json");
/// The shipped model of the built-in 2-finger hand.
pub const SHIPPED_TWO_FINGER: &str = include_str!("../models/two_finger.json");

impl Assistant {
    /// A builder for `robot` with every default: the built-in human hand,
    /// strategies, features, intent model, the shipped model and
    /// [`MostPreferred`].
    pub fn builder(robot: Hand) -> AssistantBuilder {
        AssistantBuilder {
            robot,
            human: None,
            workspace: WorkspaceBox::default(),
            strategies: None,
            extra: Vec::new(),
            layer: None,
            intent_model: None,
            model: None,
            policy: Box::new(MostPreferred),
            image_side: 32,
        }
    }

    /// The robot hand.
    pub fn robot(&self) -> &Hand {
        &self.robot.hand
    }

    /// The human hand commands are given for.
    pub fn human(&self) -> &Hand {
        &self.human.hand
    }

    /// The strategies' names, in order.
    pub fn strategy_names(&self) -> Vec<String> {
        self.strategies
            .iter()
            .map(|s| s.name().to_owned())
            .collect()
    }

    /// The model in use.
    pub fn model(&self) -> &AssistantModel {
        &self.model
    }

    /// Forgets the warm starts (e.g. when the operator lets go).
    pub fn reset(&mut self) {
        self.warm.iter_mut().for_each(|w| *w = None);
    }

    /// One decision: every strategy proposes a grasp for the command, the
    /// features are computed, the model ranks the proposals, the policy
    /// chooses.
    ///
    /// # Errors
    /// A command that does not fit the human hand or is not finite, and the
    /// errors of the strategies, features and model; on error the assistant
    /// is unchanged.
    pub fn assist(&mut self, command: &Command) -> Result<Assistance> {
        let human_attrs = self
            .human
            .hand
            .attributes_with(&command.configuration, crate::kinematics::LimitMode::Clamp)?;
        let intent = match &command.intent {
            Some(t) => t.clone(),
            None => self.intent_model.infer(&human_attrs)?,
        };
        let operator = Operator::new(&self.human, &command.configuration, &intent)?;
        // The operator's palm forward axis, from the link poses the operator
        // already holds (no second FK).
        let forward: Vector = self.human.hand.palm_pose(&operator.poses).rotation * Vector::X;
        let mut proposals = Vec::with_capacity(self.strategies.len());
        for (s, warm) in self.strategies.iter().zip(&self.warm) {
            let mut input = StrategyInput::new(
                &operator.attributes,
                &intent,
                &self.robot.hand,
                &self.bounds,
            )
            .forward_hint(forward);
            if let Some(w) = warm {
                input = input.warm_start(w);
            }
            proposals.push(s.propose(&input)?);
        }
        let grasps: Vec<ProposedGrasp<'_>> = proposals.iter().map(ProposedGrasp::from).collect();
        let features = self.layer.compute(&operator, &self.robot, &grasps)?;
        let ranking = self.model.model.rank(features.as_slice())?;
        let task = intent.most_likely();
        let task_model = &self.layer.environment().task_model;
        let mut ranked = Vec::with_capacity(proposals.len());
        for (k, p) in proposals.iter().enumerate() {
            let success = task_model
                .posterior(p.attributes.as_slice())?
                .get(task)
                .copied()
                .unwrap_or(0.0);
            ranked.push(RankedStrategy {
                strategy: p.strategy.clone(),
                score: ranking.outputs[k],
                rank: ranking.ranks[k],
                task_success: success,
            });
        }
        let chosen = self
            .policy
            .choose(&PolicyInput {
                ranking: &ranked,
                proposals: &proposals,
                intent: &intent,
            })
            .min(proposals.len() - 1);
        let confidence = self
            .model
            .calibration
            .confidence(score_margin(&ranking.outputs));
        // Success: remember the grasps as the next cycle's warm starts.
        for (w, p) in self.warm.iter_mut().zip(&proposals) {
            *w = Some(p.attributes);
        }
        Ok(Assistance {
            chosen,
            proposals,
            ranking: ranked,
            confidence,
            intent,
            features,
        })
    }
}
