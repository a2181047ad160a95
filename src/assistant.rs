//! Preference-aware assistance as one call: the [`Assistant`].
//!
//! One module per concern: the assistant, its builder and its output here;
//! [`Policy`] and the shipped policies in `policy`; the confidence
//! [`Calibration`] in `calibration`; [`AssistantModel`] files, their training
//! and the shipped models in `model_file`; one operator's adaptation
//! (feedback, queries, [`OperatorProfile`] files) in `operator`; the error
//! type in `error`. Every proposal is executed (approached and closed to contact on the object, DESIGN
//! decision 9) inside [`Assistant::assist`], and the features, the ranking
//! and the task success are computed on the executed grasps — unless the
//! model ranks the paper's planned-grasp features
//! ([`AssistantModel::features_on`]), then nothing is settled. Every
//! item is re-exported here, so its path is `prefgrasp::assistant::Item`.

mod calibration;
mod error;
mod model_file;
mod operator;
mod policy;

pub use calibration::{Calibration, score_margin};
pub use error::{AssistError, Result};
pub use model_file::{
    ASSISTANT_MODEL_VERSION, AssistantModel, SHIPPED_THREE_FINGER, SHIPPED_TWO_FINGER,
    TrainSettings, shipped_model, train_simulated, train_simulated_selected,
};
pub use operator::{OPERATOR_PROFILE_VERSION, OperatorProfile, RECENT_COMMANDS};
pub use policy::{
    AvoidLeastPreferred, Decision, Hysteresis, HysteresisConfig, MostPreferred,
    MostPreferredHolding, Policy, PolicyInput, RankedStrategy,
};

use crate::control::prelude::{
    CupModels, IntentModel, Proposal, SolveReport, SqpSettings, Strategy, TaskDistribution,
    TaskGrounding,
};
use crate::features::{
    CommandStage, Environment, ExecutedProposal, ExecutionSettings, FeatureMatrix,
    InterpretationLayer, Operator, PreparedHand, StageOutcome,
};
use crate::geometry::{CupGeometry, GraspObject};
use crate::grasp::SettleMemory;
use crate::kinematics::builtin::BuiltinHand;
use crate::kinematics::{
    AttributeBounds, GraspAttributes, Hand, HandConfiguration, Vector, WorkspaceBox, builtin,
};

/// The outcome of one [`Assistant::assist`] call.
#[derive(Debug, Clone)]
pub struct Assistance {
    /// Index of the chosen strategy.
    pub chosen: usize,
    /// Every strategy's proposal as planned (attributes, joint
    /// configuration, solve report), in strategy order.
    pub proposals: Vec<Proposal>,
    /// Every proposal as the robot executes it (executed on the object: the
    /// executed configuration and attributes, the settle report with every
    /// finger's contact, the grasp quality), in strategy order. Empty for
    /// an assistant whose model ranks planned-grasp features (nothing is
    /// settled then: [`Assistant::execute`] settles a proposal on request).
    pub executed: Vec<ExecutedProposal>,
    /// Every strategy's place in the predicted ranking, in strategy order.
    pub ranking: Vec<RankedStrategy>,
    /// The confidence that the most preferred strategy is the operator's
    /// ([`Calibration`]), in (0, 1).
    pub confidence: f64,
    /// The inferred intent `T`.
    pub intent: TaskDistribution,
    /// The feature matrix the model saw (raw, before normalisation), on
    /// the grasps [`ExecutionSettings::features_on`] names (the executed
    /// ones by default).
    pub features: FeatureMatrix,
    /// This command's id for [`Assistant::feedback`] (unique per assistant).
    pub id: u64,
    /// When the policy holds the executed strategy against the model's
    /// current top choice (e.g. [`Hysteresis`]), the strategy it holds
    /// against (the wrapped policy's choice); `None` when the executed
    /// strategy is the current choice.
    pub held_against: Option<usize>,
}

impl Assistance {
    /// The chosen strategy's proposal, as planned.
    pub fn grasp(&self) -> &Proposal {
        &self.proposals[self.chosen]
    }

    /// The grasp to execute: the chosen proposal executed on the object (the
    /// configuration the hand reaches, its contacts and quality); `None`
    /// when the assistant ranks planned-grasp features and settles nothing.
    pub fn executed_grasp(&self) -> Option<&ExecutedProposal> {
        self.executed.get(self.chosen)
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
/// grasps, each is executed on the object (the grasp the robot executes), the
/// interpretation layer turns them into features, the preference model
/// ranks them, the policy chooses.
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
    /// Each strategy's last settle, what its next one reuses.
    settled: Vec<SettleMemory>,
    /// Each strategy's last executed proposal, reused when its next plan
    /// is the same to the bit ([`CommandStage::run_reusing`]).
    last_executed: Vec<Option<ExecutedProposal>>,
    operator: operator::OperatorState,
    execution: ExecutionSettings,
    parallel: bool,
    /// Each strategy's stage duration in the last call: the order the next
    /// call's threads claim the stages in.
    stage_times: Vec<std::time::Duration>,
    /// Whether the next calls run the stages side by side.
    pacing: Pacing,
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
    search: Option<SqpSettings>,
    execution: Option<ExecutionSettings>,
    task_models: Option<CupModels>,
    object: Option<GraspObject>,
    parallel: Option<bool>,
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
    /// Sets the solver settings of the default intent and hybrid strategies
    /// (default: [`SqpSettings::default`]); e.g. a run budget,
    /// [`SqpSettings::max_runs`], bounds a control cycle (`teleop_stream`).
    /// With [`AssistantBuilder::strategies`] set the strategies' own
    /// settings apply and `build` refuses this one.
    pub fn search_settings(mut self, settings: SqpSettings) -> Self {
        self.search = Some(settings);
        self
    }
    /// Sets the task models the defaults are made from: the robot task
    /// model, the intent model and the mimic weights (default: for a
    /// built-in robot hand its grounded models,
    /// [`CupModels::for_builtin_hand`] with [`TaskGrounding::Grounded`];
    /// for another hand the hand-written [`CupModels::builtin`]). A lab's own, from its recorded grasps:
    /// [`GraspSamples::fit`](crate::control::samples::GraspSamples::fit).
    /// The default strategies, intent model and layer then use them; parts
    /// set explicitly keep their own.
    pub fn task_models(mut self, models: CupModels) -> Self {
        self.task_models = Some(models);
        self
    }
    /// Sets the object grasped (default: the built-in cup): the default
    /// layer's environment settles and renders on it. With
    /// [`AssistantBuilder::layer`] set the layer's own environment applies
    /// and `build` refuses this one.
    pub fn object(mut self, object: GraspObject) -> Self {
        self.object = Some(object);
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
    /// hand, when the robot is one and the object and task models are the
    /// built-in cup's; with [`AssistantBuilder::object`] or
    /// [`AssistantBuilder::task_models`] a model is required).
    pub fn model(mut self, model: AssistantModel) -> Self {
        self.model = Some(model);
        self
    }
    /// Sets the policy (default: [`MostPreferredHolding`], the most
    /// preferred proposal among those whose executed grasp is in force
    /// closure; [`MostPreferred`] is the paper's).
    pub fn policy(mut self, policy: Box<dyn Policy>) -> Self {
        self.policy = policy;
        self
    }
    /// Sets how proposals are executed (settling, grasp quality) and which
    /// grasp the features see. Default: [`ExecutionSettings::default`] with
    /// the grasp the model's features were computed on
    /// ([`AssistantModel::features_on`]; the shipped models: executed).
    /// Settings whose `features_on` is not the model's are refused at
    /// build: a model ranks the features it was trained on. With
    /// [`FeatureGrasp::Planned`](crate::features::FeatureGrasp::Planned)
    /// (the paper's features, a model trained on them) nothing is settled
    /// in [`Assistant::assist`]: the fast mode for
    /// a control loop whose budget settling would break (docs/benchmarks.md).
    pub fn execution(mut self, execution: ExecutionSettings) -> Self {
        self.execution = Some(execution);
        self
    }

    /// Runs the strategies' stages (each one's search, the settle of its
    /// proposal, its features and task success) on the machine's cores
    /// (default: on where the machine has more than one core). The calling
    /// thread and the helper threads claim the stages longest first (by the
    /// last call's durations), whichever is free: one fewer helper than the
    /// machine has cores, made on the first parallel call and shared by
    /// every assistant of the process (a rayon pool of the library's own;
    /// rayon's global pool is not used). The results are the
    /// same to the bit either way; only [`SolveReport::elapsed`] and the
    /// call's duration change. Side by side pays only if the helpers run
    /// when asked: after a call whose stages took at least 90 % of the time
    /// they would have taken in turn (a machine whose cores are busy), the
    /// next 8 calls run in turn, then side by side is tried again (the
    /// pause doubling, to 1024 calls, while it keeps not paying). Off,
    /// everything runs in the calling thread (e.g. for a control loop
    /// pinned to one core). docs/benchmarks.md has the cycle's latency both
    /// ways.
    pub fn parallel(mut self, on: bool) -> Self {
        self.parallel = Some(on);
        self
    }

    /// Builds the assistant.
    ///
    /// # Errors
    /// [`AssistError::Setup`] when the model's strategies or features are not
    /// those of the assistant, or no model is given for a hand without a
    /// shipped one; [`AssistError::Features`] for invalid execution settings;
    /// the errors of building the defaults.
    pub fn build(self) -> Result<Assistant> {
        self.check_settings()?;
        let custom_object = self.object.is_some() || self.task_models.is_some();
        let need_models =
            self.strategies.is_none() || self.intent_model.is_none() || self.layer.is_none();
        let cup_models = match (need_models, self.task_models) {
            (_, Some(m)) => Some(m),
            // a built-in robot hand: its grounded task models (issue 31)
            (true, None) => Some(match BuiltinHand::of_name(self.robot.name()) {
                Some(which) => CupModels::for_builtin_hand(which, TaskGrounding::default())?,
                None => CupModels::builtin()?,
            }),
            (false, None) => None,
        };
        let mut strategies = match (self.strategies, &cup_models) {
            (Some(s), _) => s,
            (None, Some(m)) => m.strategies_with(self.search.unwrap_or_default()),
            (None, None) => Vec::new(),
        };
        strategies.extend(self.extra);
        let intent_model: Box<dyn IntentModelDyn> = match (self.intent_model, &cup_models) {
            (Some(m), _) => m,
            (None, Some(m)) => Box::new(m.intent.clone()),
            (None, None) => return Err(setup("no intent model")),
        };
        let layer = match (self.layer, &cup_models) {
            (Some(l), _) => l,
            (None, Some(m)) => {
                let object = match self.object {
                    Some(o) => o,
                    None => CupGeometry::new(&crate::geometry::Cup::default())?.into(),
                };
                InterpretationLayer::standard(Environment::new(m, object), self.image_side)?
            }
            (None, None) => return Err(setup("no interpretation layer")),
        };
        let model = match self.model {
            Some(m) => m,
            None if custom_object => {
                return Err(setup(
                    "the shipped models were trained on the built-in cup and its \
                     tasks; give a model trained for this object and these task \
                     models (examples/custom_object.rs trains one)",
                ));
            }
            None => shipped_model(self.robot.name())?,
        };
        let execution = fit_model(&model, &strategies, &layer, self.execution)?;
        let bounds = self.robot.attribute_bounds(&self.workspace)?;
        let human = PreparedHand::new(match self.human {
            Some(h) => h,
            None => builtin::human()?,
        })?;
        let operator = operator::OperatorState::new(
            &model.model,
            layer.environment().task_model.tasks().len(),
        )?;
        Ok(Assistant {
            human,
            robot: PreparedHand::new(self.robot)?,
            bounds,
            intent_model,
            warm: vec![None; strategies.len()],
            settled: vec![SettleMemory::new(); strategies.len()],
            last_executed: vec![None; strategies.len()],
            strategies,
            layer,
            model,
            policy: self.policy,
            operator,
            execution,
            stage_times: Vec::new(),
            pacing: Pacing::default(),
            parallel: self
                .parallel
                .unwrap_or_else(|| std::thread::available_parallelism().is_ok_and(|n| n.get() > 1)),
        })
    }

    /// The settings that do not fit together or are invalid on their own.
    fn check_settings(&self) -> Result<()> {
        if let Some(e) = &self.execution {
            e.validate()?;
        }
        if self.object.is_some() && self.layer.is_some() {
            return Err(setup(
                "the object applies to the default layer; \
                 give the layer's environment the object instead",
            ));
        }
        if let Some(s) = &self.search {
            if self.strategies.is_some() {
                return Err(setup(
                    "search settings apply to the default strategies; \
                     set them on the strategies given",
                ));
            }
            s.validate()?;
        }
        Ok(())
    }
}

/// An [`AssistError::Setup`] with `reason`.
fn setup(reason: &str) -> AssistError {
    AssistError::Setup {
        reason: reason.into(),
    }
}

/// Checks that `model` ranks these strategies on this layer's features and
/// returns the execution settings: `execution`, which must compute the
/// features on the grasps the model was trained on, or by default the
/// default settings on those grasps.
fn fit_model(
    model: &AssistantModel,
    strategies: &[Box<dyn Strategy + Send + Sync>],
    layer: &InterpretationLayer,
    execution: Option<ExecutionSettings>,
) -> Result<ExecutionSettings> {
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
    match execution {
        None => Ok(ExecutionSettings {
            features_on: model.features_on,
            ..ExecutionSettings::default()
        }),
        Some(e) if e.features_on != model.features_on => Err(AssistError::Setup {
            reason: format!(
                "the model was trained on features of the {} grasps, the execution \
                 settings compute them on the {} grasps",
                model.features_on.name(),
                e.features_on.name()
            ),
        }),
        Some(e) => Ok(e),
    }
}

impl std::fmt::Debug for Assistant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Assistant")
            .field("robot", &self.robot.hand.name())
            .field("strategies", &self.strategy_names())
            .field("features", &self.layer.names())
            .field("policy", &self.policy.name())
            .field("parallel", &self.parallel)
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

impl Assistant {
    /// A builder for `robot` with every default: the built-in human hand,
    /// strategies, features, intent model, the shipped model and
    /// [`MostPreferredHolding`].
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
            policy: Box::new(MostPreferredHolding),
            image_side: 32,
            search: None,
            execution: None,
            task_models: None,
            object: None,
            parallel: None,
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

    /// How proposals are executed and which grasp the features see.
    pub fn execution(&self) -> &ExecutionSettings {
        &self.execution
    }

    /// Whether the strategies' stages run on the machine's cores
    /// ([`AssistantBuilder::parallel`]).
    pub fn is_parallel(&self) -> bool {
        self.parallel
    }

    /// A proposal as the robot executes it (settled cold on the cup, its
    /// quality measured) with the assistant's execution settings: what
    /// [`Assistance::executed`] holds when the model ranks executed grasps,
    /// on request when it ranks planned ones (e.g. for the chosen grasp
    /// once the operator commits to it).
    ///
    /// # Errors
    /// [`AssistError::Features`] / [`AssistError::Geometry`] for a grasp
    /// that cannot be settled (the palm or a finger cannot clear the cup)
    /// or a proposal of another hand.
    pub fn execute(&self, proposal: &Proposal) -> Result<ExecutedProposal> {
        Ok(ExecutedProposal::execute(
            proposal.clone(),
            &self.robot,
            self.layer.environment(),
            &self.execution,
        )?)
    }

    /// Forgets the warm starts and the policy's state across cycles (e.g.
    /// a held decision), e.g. when the operator lets go. The operator's
    /// adaptation stays.
    pub fn reset(&mut self) {
        self.warm.iter_mut().for_each(|w| *w = None);
        self.settled
            .iter_mut()
            .for_each(|w| *w = SettleMemory::new());
        self.last_executed.iter_mut().for_each(|e| *e = None);
        self.policy.reset();
    }

    /// One decision: every strategy proposes a grasp for the command, every
    /// proposal is settled on the object (the palm stops clear of it, each
    /// finger at first contact; warm-started from the same strategy's
    /// settle of the previous call) and its quality measured, the features
    /// are computed on the executed grasps, the model ranks the proposals,
    /// the policy chooses. Task success is read at the same grasps. For a
    /// model of planned-grasp features ([`AssistantModel::features_on`])
    /// nothing is settled and everything is read at the planned grasps.
    /// Each strategy's search and settle run side by side on the machine's
    /// cores unless [`AssistantBuilder::parallel`] turned that off; the
    /// decision is the same either way.
    ///
    /// # Errors
    /// A command that does not fit the human hand or is not finite, and the
    /// errors of the strategies, settling ([`AssistError::Geometry`] or
    /// [`AssistError::Features`]: e.g. a finger that cannot clear the cup),
    /// features and model; on error the assistant is unchanged.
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
        // Each strategy's stage: its proposal (warm-started from its last
        // grasp) and, for a model of executed-grasp features, the proposal
        // as the robot executes it (DESIGN decision 9), settled from the
        // same strategy's last settle. The stages share nothing mutable, so
        // they run on the machine's cores when the assistant is parallel,
        // with the same results to the bit as in turn.
        let stages = CommandStage::new(
            &operator,
            &intent,
            &self.robot,
            &self.bounds,
            &self.layer,
            &self.execution,
            forward,
        );
        let stage = |k: usize| -> Result<StageOutcome> {
            stages
                .run_reusing(
                    self.strategies[k].as_ref(),
                    k,
                    self.warm[k].as_ref(),
                    Some(&self.settled[k]),
                    self.last_executed[k].as_ref(),
                )
                .map_err(AssistError::from_stage)
        };
        let n = self.strategies.len();
        let helpers = if self.parallel && n > 1 && self.pacing.side_by_side() {
            helper_pool()
        } else {
            None
        };
        let phase = std::time::Instant::now();
        let order = stage_order(&self.stage_times, n);
        let (staged, durations) = run_stages(&order, helpers, stage)?;
        let phase = phase.elapsed();
        // The first error in strategy order, as in turn.
        let mut proposals = Vec::with_capacity(n);
        let mut executed = Vec::with_capacity(n);
        let mut memories = Vec::with_capacity(n);
        let mut values = Vec::with_capacity(n * self.layer.len());
        let mut successes = Vec::with_capacity(n);
        for s in staged {
            let s = s?;
            proposals.push(s.proposal);
            if let Some((e, m)) = s.executed {
                executed.push(e);
                memories.push(m);
            }
            values.extend(s.row);
            successes.push(s.success);
        }
        let features = FeatureMatrix {
            features: self.layer.names(),
            proposals: proposals.len(),
            values,
        };
        let mut ranking = self.model.model.rank(features.as_slice())?;
        // The operator's adaptation, if they ranked anything.
        self.operator
            .adjust(&self.model.model, &features, &intent, &mut ranking)?;
        let ranked: Vec<RankedStrategy> = proposals
            .iter()
            .zip(successes)
            .enumerate()
            .map(|(k, (p, success))| RankedStrategy {
                strategy: p.strategy.clone(),
                score: ranking.outputs[k],
                rank: ranking.ranks[k],
                task_success: success,
            })
            .collect();
        let decision = self.policy.decide(&PolicyInput {
            ranking: &ranked,
            proposals: &proposals,
            intent: &intent,
            executed: &executed,
        });
        let chosen = decision.chosen.min(proposals.len() - 1);
        let held_against = decision.held_against.filter(|&h| h < proposals.len());
        let confidence = self
            .model
            .calibration
            .confidence(score_margin(&ranking.outputs));
        // Success: remember the grasps as the next cycle's warm starts.
        for (w, p) in self.warm.iter_mut().zip(&proposals) {
            *w = Some(p.attributes);
        }
        for (w, m) in self.settled.iter_mut().zip(memories) {
            *w = m;
        }
        if executed.len() == self.last_executed.len() {
            for (w, e) in self.last_executed.iter_mut().zip(&executed) {
                *w = Some(e.clone());
            }
        }
        if helpers.is_some() {
            // side by side paid if the stages took clearly less than they
            // would have in turn
            let in_turn: std::time::Duration = durations.iter().sum();
            self.pacing
                .record(phase.as_secs_f64() < 0.9 * in_turn.as_secs_f64());
        } else {
            self.pacing.record_in_turn();
        }
        self.stage_times = durations;
        let id = self.operator.remember(&features, &intent);
        Ok(Assistance {
            chosen,
            proposals,
            executed,
            ranking: ranked,
            confidence,
            intent,
            features,
            id,
            held_against,
        })
    }
}

/// When a parallel assistant runs its stages side by side: always, unless
/// the last parallel call did not pay (its stages took at least 90 % of
/// the time they would have taken in turn: the helper threads were not
/// scheduled in time, e.g. on a machine whose cores are busy); then the
/// next `backoff` calls run in turn, `backoff` doubling from 8 to 1024
/// while side by side keeps not paying and back to 8 once it pays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Pacing {
    /// Calls left to run in turn.
    in_turn_for: u32,
    /// How many calls in turn the next failure costs.
    backoff: u32,
}

impl Default for Pacing {
    fn default() -> Self {
        Self {
            in_turn_for: 0,
            backoff: Self::FIRST,
        }
    }
}

impl Pacing {
    const FIRST: u32 = 8;
    const MOST: u32 = 1024;

    fn side_by_side(&self) -> bool {
        self.in_turn_for == 0
    }

    /// After a call side by side.
    fn record(&mut self, paid: bool) {
        if paid {
            self.backoff = Self::FIRST;
        } else {
            self.in_turn_for = self.backoff;
            self.backoff = (2 * self.backoff).min(Self::MOST);
        }
    }

    /// After a call in turn.
    fn record_in_turn(&mut self) {
        self.in_turn_for = self.in_turn_for.saturating_sub(1);
    }
}

/// Where a thread leaves a stage's outcome and duration.
type StageSlot<T> = std::sync::Mutex<Option<(T, std::time::Duration)>>;

/// Runs `stage(k)` for every `k` of `order` and returns the outcomes and
/// their durations in strategy order (`k`). Every stage is claimed in turn,
/// in `order` (longest first, by the last call's durations), by whichever
/// thread is free: the calling thread and, when given, `helpers`' threads.
/// A helper the system has not scheduled yet leaves its share to the
/// calling thread. The outcomes do not depend on who ran what.
fn run_stages<T: Send>(
    order: &[usize],
    helpers: Option<&rayon::ThreadPool>,
    stage: impl Fn(usize) -> T + Sync,
) -> Result<(Vec<T>, Vec<std::time::Duration>)> {
    let n = order.len();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<StageSlot<T>> = (0..n).map(|_| std::sync::Mutex::new(None)).collect();
    let work = || {
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(&k) = order.get(i) else { break };
            let t0 = std::time::Instant::now();
            let r = stage(k);
            if let Some(Ok(mut slot)) = slots.get(k).map(|s| s.lock()) {
                *slot = Some((r, t0.elapsed()));
            }
        }
    };
    match helpers {
        Some(pool) => pool.in_place_scope(|scope| {
            for _ in 0..pool.current_num_threads().min(n.saturating_sub(1)) {
                scope.spawn(|_| work());
            }
            work();
        }),
        None => work(),
    }
    let mut outcomes = Vec::with_capacity(n);
    let mut durations = Vec::with_capacity(n);
    for slot in slots {
        let (r, t) = slot
            .into_inner()
            .ok()
            .flatten()
            .ok_or_else(|| AssistError::Setup {
                reason: "a strategy's stage did not finish".into(),
            })?;
        outcomes.push(r);
        durations.push(t);
    }
    Ok((outcomes, durations))
}

/// The order the strategies' stages are claimed in: longest first by the
/// last call's durations (a strategy without one, e.g. before the first
/// call, counts as free), ties in strategy order. Claimed in this order by
/// whichever thread is free, it is the greedy longest-processing-time
/// schedule: the longest stage starts at once.
fn stage_order(last: &[std::time::Duration], n: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(last.get(k).copied().unwrap_or_default()));
    order
}

/// The assistants' helper threads: one fewer than the machine's cores (the
/// calling thread is the other), made on first use and shared by every
/// assistant of the process; `None` on a machine of one core or if the
/// threads cannot be made (then the stages run in turn).
fn helper_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if cores < 2 {
            return None;
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(cores - 1)
            .thread_name(|i| format!("prefgrasp-assist-{i}"))
            .build()
            .ok()
    })
    .as_ref()
}

#[cfg(test)]
mod tests {
    use super::{Pacing, run_stages, stage_order};
    use std::time::Duration;

    #[test]
    fn pacing_backs_off_while_side_by_side_does_not_pay() {
        let mut p = Pacing::default();
        assert!(p.side_by_side());
        p.record(true);
        assert!(p.side_by_side());
        // a call that did not pay: 8 calls in turn, then side by side again
        p.record(false);
        for _ in 0..8 {
            assert!(!p.side_by_side());
            p.record_in_turn();
        }
        assert!(p.side_by_side());
        // again: 16, then 32 ... up to 1024
        p.record(false);
        let mut calls = 0;
        while !p.side_by_side() {
            p.record_in_turn();
            calls += 1;
        }
        assert_eq!(calls, 16);
        for _ in 0..20 {
            p.record(false);
            while !p.side_by_side() {
                p.record_in_turn();
            }
        }
        assert_eq!(p.backoff, 1024);
        // one call that pays resets the back-off
        p.record(true);
        p.record(false);
        assert_eq!(p.in_turn_for, 8);
    }

    #[test]
    fn stages_are_claimed_longest_first() {
        let ms = |v: &[u64]| {
            v.iter()
                .map(|&m| Duration::from_millis(m))
                .collect::<Vec<_>>()
        };
        assert_eq!(stage_order(&ms(&[3, 1, 2]), 3), vec![0, 2, 1]);
        assert_eq!(stage_order(&ms(&[2, 5, 1, 2]), 4), vec![1, 0, 3, 2]);
        // before the first call: strategy order
        assert_eq!(stage_order(&[], 3), vec![0, 1, 2]);
        // a strategy added since the last call counts as free
        assert_eq!(stage_order(&ms(&[1, 4]), 3), vec![1, 0, 2]);
    }

    /// The outcomes come back in strategy order, whatever the claiming
    /// order and whether helpers ran some of them; each stage runs once.
    #[test]
    fn stages_come_back_in_strategy_order() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool");
        let runs = std::sync::atomic::AtomicUsize::new(0);
        let stage = |k: usize| {
            runs.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            k * 10
        };
        for helpers in [None, Some(&pool)] {
            runs.store(0, std::sync::atomic::Ordering::Relaxed);
            let (out, durations) = run_stages(&[2, 0, 3, 1], helpers, stage).expect("stages");
            assert_eq!(out, vec![0, 10, 20, 30]);
            assert_eq!(durations.len(), 4);
            assert_eq!(runs.load(std::sync::atomic::Ordering::Relaxed), 4);
        }
    }
}
