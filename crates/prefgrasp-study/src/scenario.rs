//! The operator commands of the simulated study and what the strategies
//! propose for them on each robot hand, with the preference features.
//!
//! This part is deterministic physics and optimisation, no evaluator is
//! involved: `per_task` commands per task are drawn from the control crate's
//! human grasp distributions (with their habit modes, e.g. handle vs. body
//! for Use), the intent is inferred (eq. 5), the three strategies (C1, C2,
//! C3) propose a grasp for every robot hand, every proposal is settled on
//! the cup (the grasp the robot executes, with its quality; DESIGN decision
//! 9) and the interpretation layer computes O1-O5 on the grasp
//! [`ExecutionSettings::features_on`] names (the executed one by default).

use prefgrasp_control::cup::{
    CupModels, CupTaskData, HAND_OVER_TASK, HumanCommand, MOVE_TASK, TaskGrounding, USE_TASK,
};
use prefgrasp_control::intent::IntentModel;
use prefgrasp_features::{
    CommandStage, Environment, ExecuteWhen, ExecutionSettings, InterpretationLayer, Operator,
    PreparedHand,
};
use prefgrasp_geometry::Cup;
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::{Hand, WorkspaceBox, builtin};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::trial::{ATTRIBUTES, ExecutedGrasp, Proposal};

/// The task names of the study's trial files, by control-crate task index
/// (`USE_TASK`, `MOVE_TASK`, `HAND_OVER_TASK`).
pub const TASK_NAMES: [&str; 3] = ["use", "move", "hand_over"];

/// The paper's display names of the tasks, by control-crate task index.
pub const TASK_TITLES: [&str; 3] = ["Use", "Move", "Hand Over"];

/// The display name of a task (`"hand_over"` -> `"Hand Over"`).
pub fn task_title(task: &str) -> String {
    match task {
        "hand_over" => "Hand Over".into(),
        "move" => "Move".into(),
        "use" => "Use".into(),
        other => other.to_owned(),
    }
}

/// The display name of a hand (`"three_finger"` -> `"3-Finger"`).
pub fn hand_title(hand: &str) -> String {
    match hand {
        "three_finger" => "3-Finger".into(),
        "two_finger" => "2-Finger".into(),
        other => other.to_owned(),
    }
}

/// The hand name of the built-in 3-finger robot hand in trial files.
pub const THREE_FINGER: &str = "three_finger";
/// The hand name of the built-in 2-finger robot hand in trial files.
pub const TWO_FINGER: &str = "two_finger";

/// The control-crate index of a study task name (`"use"` -> `USE_TASK`).
pub fn task_index(name: &str) -> Option<usize> {
    match name {
        "use" => Some(USE_TASK),
        "move" => Some(MOVE_TASK),
        "hand_over" => Some(HAND_OVER_TASK),
        _ => None,
    }
}

/// One operator command of the study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandInfo {
    /// Control-crate task index.
    pub task: usize,
    /// Index of the command within its task (the trial's `command`).
    pub index: u32,
    /// The habit mode the operator's grasp came from.
    pub habit: String,
    /// The operator's grasp attributes `H`.
    pub attributes: [f64; ATTRIBUTES],
    /// The inferred intent `T` (eq. 5).
    pub intent: Vec<f64>,
}

/// What the strategies proposed for one command on one hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandProposals {
    /// The hand's name (`"three_finger"`, `"two_finger"`).
    pub hand: String,
    /// Index into [`Scenario::commands`].
    pub command: usize,
    /// One proposal per strategy, in [`Scenario::strategies`] order, with
    /// its raw (unnormalised) features.
    pub proposals: Vec<Proposal>,
}

/// Commands, proposals and features of the study, before any evaluator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// The task names, in task-index order: the built-in cup's study names
    /// ([`TASK_NAMES`]) for its scenarios, the task models' names for
    /// [`Scenario::generate_on`]'s.
    #[serde(default = "cup_task_names")]
    pub tasks: Vec<String>,
    /// Strategy names (C1, C2, C3: `intent`, `mimic`, `hybrid`).
    pub strategies: Vec<String>,
    /// Feature names (O1-O5).
    pub features: Vec<String>,
    /// The commands, task by task (Use, Move, HandOver).
    pub commands: Vec<CommandInfo>,
    /// For each hand in turn, every command's proposals.
    pub proposals: Vec<HandProposals>,
}

fn cup_task_names() -> Vec<String> {
    TASK_NAMES.map(str::to_owned).to_vec()
}

/// The built-in robot hands of the study, 3-finger first.
///
/// # Errors
/// Kinematics errors loading the built-in models (none in practice).
pub fn builtin_robot_hands() -> Result<Vec<(String, Hand)>> {
    Ok(vec![
        (THREE_FINGER.to_owned(), builtin::three_finger()?),
        (TWO_FINGER.to_owned(), builtin::two_finger()?),
    ])
}

impl Scenario {
    /// Draws `per_task` commands per task from `seed`, runs the three
    /// built-in strategies on each hand of `hands` over that hand's task
    /// models ([`TaskGrounding::Grounded`]), executes every proposal on the
    /// cup with the default [`ExecutionSettings`] and computes O1-O5 on the
    /// executed grasps (O5 at `image_side` x `image_side` pixels).
    /// `on_command` is called after each (hand, command) with the number
    /// done and the total.
    ///
    /// # Errors
    /// Control, features, geometry (settling) and kinematics errors (none in
    /// practice for the built-in models).
    pub fn generate(
        per_task: usize,
        seed: u64,
        image_side: usize,
        hands: Vec<(String, Hand)>,
        on_command: impl FnMut(usize, usize),
    ) -> Result<Self> {
        Self::generate_grounded(
            TaskGrounding::default(),
            &ExecutionSettings::default(),
            per_task,
            seed,
            image_side,
            hands,
            on_command,
        )
    }

    /// The task models of a hand: a built-in robot hand's by `grounding`
    /// ([`CupModels::for_builtin_hand`]), any other hand's the hand-written
    /// [`CupModels::builtin`].
    ///
    /// # Errors
    /// As [`CupModels::for_builtin_hand`].
    pub fn hand_models(hand: &Hand, grounding: TaskGrounding) -> Result<CupModels> {
        Ok(match BuiltinHand::of_name(hand.name()) {
            Some(which) => CupModels::for_builtin_hand(which, grounding)?,
            None => CupModels::builtin()?,
        })
    }

    /// [`Scenario::generate`] with the task models of `grounding` and the
    /// execution settings `execution`: each hand's own task models
    /// ([`Scenario::hand_models`]) for its strategies and its features' task
    /// success (O1) and mimic weights (O2). The commands and the intent
    /// model are the same for every hand.
    ///
    /// # Errors
    /// As [`Scenario::generate_executed`].
    pub fn generate_grounded(
        grounding: TaskGrounding,
        execution: &ExecutionSettings,
        per_task: usize,
        seed: u64,
        image_side: usize,
        hands: Vec<(String, Hand)>,
        mut on_command: impl FnMut(usize, usize),
    ) -> Result<Self> {
        execution.validate()?;
        let human = PreparedHand::new(builtin::human()?)?;
        let raw = CupTaskData::default().commands(&human.hand, per_task, seed)?;
        let total = hands.len() * raw.len();
        let mut merged: Option<Self> = None;
        for (h, (name, hand)) in hands.into_iter().enumerate() {
            let models = Self::hand_models(&hand, grounding)?;
            let offset = h * raw.len();
            let one = Self::generate_on(
                &models,
                Environment::from_models(&models, &Cup::default())?,
                &human,
                &raw,
                &models.strategies(),
                execution,
                image_side,
                vec![(name, hand)],
                |done, _| on_command(offset + done, total),
            )?;
            match &mut merged {
                None => merged = Some(one),
                Some(m) => m.proposals.extend(one.proposals),
            }
        }
        let mut scenario = match merged {
            Some(s) => s,
            None => {
                let written = CupModels::builtin()?;
                Self::generate_on(
                    &written,
                    Environment::builtin()?,
                    &human,
                    &raw,
                    &written.strategies(),
                    execution,
                    image_side,
                    Vec::new(),
                    |_, _| {},
                )?
            }
        };
        // the study's (and its trial files') names of the cup's tasks
        scenario.tasks = cup_task_names();
        Ok(scenario)
    }

    /// The scenario of the hand-written task models ([`CupModels::builtin`],
    /// [`TaskGrounding::Written`]) with the given strategies for every hand
    /// (e.g. the built-in three and a user strategy after them).
    ///
    /// # Errors
    /// As [`Scenario::generate`].
    pub fn generate_with(
        strategies: &[Box<dyn prefgrasp_control::prelude::Strategy + Send + Sync>],
        per_task: usize,
        seed: u64,
        image_side: usize,
        hands: Vec<(String, Hand)>,
        on_command: impl FnMut(usize, usize),
    ) -> Result<Self> {
        Self::generate_executed(
            strategies,
            &ExecutionSettings::default(),
            per_task,
            seed,
            image_side,
            hands,
            on_command,
        )
    }

    /// [`Scenario::generate_with`] with the given execution settings
    /// (settling, grasp quality, and which grasp the features see:
    /// [`prefgrasp_features::FeatureGrasp::Planned`] gives the paper's
    /// literal planned-grasp features).
    ///
    /// # Errors
    /// As [`Scenario::generate`], and the features crate's error for invalid
    /// settings.
    pub fn generate_executed(
        strategies: &[Box<dyn prefgrasp_control::prelude::Strategy + Send + Sync>],
        execution: &ExecutionSettings,
        per_task: usize,
        seed: u64,
        image_side: usize,
        hands: Vec<(String, Hand)>,
        on_command: impl FnMut(usize, usize),
    ) -> Result<Self> {
        execution.validate()?;
        let models = CupModels::builtin()?;
        let human = PreparedHand::new(builtin::human()?)?;
        let raw = CupTaskData::default().commands(&human.hand, per_task, seed)?;
        let mut scenario = Self::generate_on(
            &models,
            Environment::builtin()?,
            &human,
            &raw,
            strategies,
            execution,
            image_side,
            hands,
            on_command,
        )?;
        // the study's (and its trial files') names of the cup's tasks
        scenario.tasks = cup_task_names();
        Ok(scenario)
    }

    /// The scenario of any object and task models: the operator commands
    /// `raw` (each with its task index into `models`' task set), the given
    /// strategies on each hand of `hands`, every proposal executed on
    /// `environment`'s object with `execution`, O1-O5 at `image_side`
    /// pixels. [`Scenario::generate_executed`] is this on the built-in cup
    /// with commands drawn from its task data; a lab's object comes with
    /// its own models ([`prefgrasp_control::samples::GraspSamples::fit`])
    /// and commands (e.g. its operators' recorded grasps realised on the
    /// human hand: `examples/custom_object.rs`).
    ///
    /// # Errors
    /// [`crate::StudyError::InvalidConfig`] for a command whose task is not
    /// one of the models'; as [`Scenario::generate_executed`].
    #[allow(clippy::too_many_arguments)]
    pub fn generate_on(
        models: &CupModels,
        environment: Environment,
        human: &PreparedHand,
        raw: &[HumanCommand],
        strategies: &[Box<dyn prefgrasp_control::prelude::Strategy + Send + Sync>],
        execution: &ExecutionSettings,
        image_side: usize,
        hands: Vec<(String, Hand)>,
        mut on_command: impl FnMut(usize, usize),
    ) -> Result<Self> {
        execution.validate()?;
        let tasks: Vec<String> = models.intent.tasks().names().to_vec();
        if let Some(c) = raw.iter().find(|c| c.task >= tasks.len()) {
            return Err(crate::StudyError::InvalidConfig {
                field: "commands".into(),
                reason: format!(
                    "a command of task #{} where the models have {} tasks",
                    c.task,
                    tasks.len()
                ),
            });
        }
        let layer = InterpretationLayer::standard(environment, image_side)?;
        let mut commands = Vec::with_capacity(raw.len());
        let mut intents = Vec::with_capacity(raw.len());
        let mut counters = vec![0u32; tasks.len()];
        for c in raw {
            let intent = models.intent.infer(&c.attributes)?;
            let index = counters[c.task];
            counters[c.task] += 1;
            commands.push(CommandInfo {
                task: c.task,
                index,
                habit: c.habit.to_owned(),
                attributes: *c.attributes.as_array(),
                intent: intent.probabilities().to_vec(),
            });
            intents.push(intent);
        }
        let total = hands.len() * raw.len();
        let mut done = 0;
        let mut proposals = Vec::with_capacity(total);
        let mut strategy_names = Vec::new();
        for (name, hand) in hands {
            let robot = PreparedHand::new(hand)?;
            let bounds = robot.hand.attribute_bounds(&WorkspaceBox::default())?;
            for (ci, (c, intent)) in raw.iter().zip(&intents).enumerate() {
                let operator = Operator::new(human, &c.configuration, intent)?;
                // every strategy's stage, cold: its proposal, executed on
                // the object (DESIGN decision 9; the trials record the
                // executed grasp whichever grasp the features see)
                let stages = CommandStage::new(
                    &operator, intent, &robot, &bounds, &layer, execution, c.forward,
                )
                .execute(ExecuteWhen::Always);
                let outcomes = strategies
                    .iter()
                    .enumerate()
                    .map(|(k, s)| stages.run(s.as_ref(), k, None, None))
                    .collect::<std::result::Result<Vec<_>, _>>()?;
                if strategy_names.is_empty() {
                    strategy_names = outcomes
                        .iter()
                        .map(|o| o.proposal.strategy.clone())
                        .collect();
                }
                let proposals_k = outcomes
                    .into_iter()
                    .map(|o| Proposal {
                        attributes: *o.proposal.attributes.as_array(),
                        joints: o.proposal.configuration.joints,
                        features: o.row,
                        executed: o.executed.as_ref().map(|(e, _)| ExecutedGrasp::from(e)),
                    })
                    .collect();
                proposals.push(HandProposals {
                    hand: name.clone(),
                    command: ci,
                    proposals: proposals_k,
                });
                done += 1;
                on_command(done, total);
            }
        }
        Ok(Self {
            tasks,
            strategies: strategy_names,
            features: layer.names(),
            commands,
            proposals,
        })
    }

    /// The hand names, in the order they were generated.
    pub fn hands(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for p in &self.proposals {
            if !out.contains(&p.hand) {
                out.push(p.hand.clone());
            }
        }
        out
    }
}
