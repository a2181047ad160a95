//! One strategy's stage for one command: propose, execute on the object,
//! compute the features and the task success of the grasp the model ranks
//! (DESIGN decision 9). The assistant (per control cycle, warm-started) and
//! the study's scenario (cold, every command once) both run it, so a
//! strategy's proposal, execution and features are computed in one place.
//!
//! A [`CommandStage`] holds what a command's strategies share (the operator,
//! the intent, the robot, the layer and the features' memo); its
//! [`CommandStage::run`] is one strategy's stage. The stages of one command
//! share nothing mutable: they may run on different threads, with the same
//! results to the bit as in turn.

use prefgrasp_control::prelude::{Proposal, Strategy, StrategyInput, TaskDistribution};
use prefgrasp_grasp::SettleMemory;
use prefgrasp_kinematics::{AttributeBounds, GraspAttributes, Vector};

use crate::error::Result;
use crate::execution::{ExecutedProposal, ExecutionSettings, FeatureGrasp};
use crate::input::{Operator, PreparedHand, ProposedGrasp};
use crate::layer::{CommandMemo, InterpretationLayer};

/// When a stage executes its proposal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExecuteWhen {
    /// Only when the features are computed on the executed grasp
    /// ([`FeatureGrasp::Executed`]); a planned-features model executes
    /// nothing (the assistant's fast mode).
    Ranked,
    /// Always, whichever grasp the features see: the study records the
    /// executed grasp of every proposal in its trials.
    Always,
}

/// What one command's stages share: the operator (with the intent), the
/// robot, its attribute bounds, the layer with its memo for this command,
/// the execution settings and the operator's palm direction (the search's
/// forward hint).
pub struct CommandStage<'a> {
    operator: &'a Operator<'a>,
    intent: &'a TaskDistribution,
    robot: &'a PreparedHand,
    bounds: &'a AttributeBounds,
    layer: &'a InterpretationLayer,
    execution: &'a ExecutionSettings,
    forward: Vector,
    memo: CommandMemo,
    execute: ExecuteWhen,
}

/// One strategy's stage outcome.
#[derive(Debug, Clone)]
pub struct StageOutcome {
    /// The strategy's proposal (the planned grasp).
    pub proposal: Proposal,
    /// The proposal as the robot executes it, with the memory of its
    /// settle for the same strategy's next stage; `None` when the stage
    /// executed nothing ([`ExecuteWhen::Ranked`] with planned features).
    pub executed: Option<(ExecutedProposal, SettleMemory)>,
    /// The features (one row of the layer's matrix, O1-O5 for the
    /// standard layer) of the grasp the model ranks.
    pub row: Vec<f64>,
    /// The object's task model's posterior of the intent's most likely
    /// task at that grasp (the task success, eq. 6).
    pub success: f64,
}

impl<'a> CommandStage<'a> {
    /// The stages of `operator`'s command with intent `intent` on `robot`
    /// (its attributes bounded by `bounds`), features by `layer`, executions
    /// by `execution`, the search hinted with the operator's palm direction
    /// `forward`; [`ExecuteWhen::Ranked`] unless [`CommandStage::execute`]
    /// says otherwise.
    pub fn new(
        operator: &'a Operator<'a>,
        intent: &'a TaskDistribution,
        robot: &'a PreparedHand,
        bounds: &'a AttributeBounds,
        layer: &'a InterpretationLayer,
        execution: &'a ExecutionSettings,
        forward: Vector,
    ) -> Self {
        Self {
            memo: layer.memo(operator, robot),
            operator,
            intent,
            robot,
            bounds,
            layer,
            execution,
            forward,
            execute: ExecuteWhen::Ranked,
        }
    }

    /// Sets when the stages execute their proposals.
    pub fn execute(mut self, when: ExecuteWhen) -> Self {
        self.execute = when;
        self
    }

    /// Strategy `k`'s stage: its proposal (warm-started from `warm`, e.g.
    /// its last grasp), the proposal executed on the layer's object (from
    /// `memory`, the same strategy's last settle; `None` settles cold), the
    /// features of the grasp [`ExecutionSettings::features_on`] names and
    /// its task success.
    ///
    /// # Errors
    /// The strategy's [`prefgrasp_control::ControlError`] (as
    /// [`crate::FeatureError::Control`]), the execution's and the features'
    /// errors.
    pub fn run(
        &self,
        strategy: &(dyn Strategy + Send + Sync),
        k: usize,
        warm: Option<&GraspAttributes>,
        memory: Option<&SettleMemory>,
    ) -> Result<StageOutcome> {
        self.run_reusing(strategy, k, warm, memory, None)
    }

    /// [`CommandStage::run`] that reuses `last`, the same strategy's
    /// executed proposal of the previous cycle (with `memory` the memory
    /// its execution returned), when the new plan is exactly `last`'s: the
    /// same hand configuration to the bit (palm pose and joints) on the
    /// same object with the same settings executes to the same grasp, so
    /// it is not executed again. The reused execution carries the new
    /// proposal as its plan. In a stream the intent strategy's plan is its
    /// task's anchor for cycle after cycle (C1's plateau pull, issue 31),
    /// so most of its executions are reused (issue 30's budget).
    ///
    /// `last` must come from this stage's robot, object and execution
    /// settings (the facade's assistant keeps one per strategy and forgets
    /// them when it is reset); a plan that differs in any bit is executed.
    ///
    /// # Errors
    /// As [`CommandStage::run`].
    pub fn run_reusing(
        &self,
        strategy: &(dyn Strategy + Send + Sync),
        k: usize,
        warm: Option<&GraspAttributes>,
        memory: Option<&SettleMemory>,
        last: Option<&ExecutedProposal>,
    ) -> Result<StageOutcome> {
        let mut input = StrategyInput::new(
            &self.operator.attributes,
            self.intent,
            &self.robot.hand,
            self.bounds,
        )
        .forward_hint(self.forward);
        if let Some(w) = warm {
            input = input.warm_start(w);
        }
        let proposal = strategy.propose(&input)?;
        let on = self.execution.features_on;
        let executed = if on != FeatureGrasp::Executed && self.execute != ExecuteWhen::Always {
            None
        } else if let Some(last) =
            last.filter(|l| l.planned.configuration == proposal.configuration)
        {
            let memory = memory
                .cloned()
                .unwrap_or_else(|| SettleMemory::from(&last.settle));
            Some((
                ExecutedProposal {
                    planned: proposal.clone(),
                    ..last.clone()
                },
                memory,
            ))
        } else {
            Some(ExecutedProposal::execute_remembering(
                proposal.clone(),
                self.robot,
                self.layer.environment(),
                self.execution,
                memory,
            )?)
        };
        let grasp = match &executed {
            Some((e, _)) => e.feature_grasp(on),
            None => ProposedGrasp::from(&proposal),
        };
        let row = self
            .layer
            .compute_row(self.operator, self.robot, &self.memo, &grasp, k)?;
        let success = self
            .layer
            .environment()
            .task_model
            .posterior(grasp.attributes.as_slice())?
            .get(self.intent.most_likely())
            .copied()
            .unwrap_or(0.0);
        Ok(StageOutcome {
            proposal,
            executed,
            row,
            success,
        })
    }
}
