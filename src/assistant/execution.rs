//! Executing the assistant's proposals on the object: each planned grasp
//! settled the way a position-controlled hand executes it (the palm
//! stops clear of the cup, each finger stops at first contact), with its
//! grasp quality (issue 13).
//!
//! Execution is a stage on request, not part of [`Assistant::assist`]:
//! settling one proposal costs about 10 ms today (docs/benchmarks.md),
//! against the 0.5 ms a control cycle gives `assist`. A teleoperation stack
//! calls `assist` every cycle and [`Assistant::execute_chosen`] when it
//! commits to a grasp. The shipped models rank the planned grasps (the
//! paper's features), so the ranking does not depend on this stage.

use super::{Assistance, Assistant, Result};
use crate::features::{ExecutedProposal, ExecutionSettings};

impl Assistant {
    /// The chosen proposal of `out` as the robot executes it: settled on
    /// the cup (executed configuration and attributes, the settle report
    /// with every finger's contact) and the executed grasp's quality (force
    /// closure, Ferrari-Canny ε).
    ///
    /// # Errors
    /// [`super::AssistError::Geometry`] for invalid settings or a grasp that
    /// cannot be settled (the palm or a finger cannot clear the cup within
    /// `settle.max_retreat`); the kinematics errors of the executed grasp.
    pub fn execute_chosen(
        &self,
        out: &Assistance,
        settings: &ExecutionSettings,
    ) -> Result<ExecutedProposal> {
        settings.validate()?;
        Ok(ExecutedProposal::execute(
            out.grasp().clone(),
            &self.robot,
            self.layer.environment(),
            settings,
        )?)
    }

    /// Every proposal of `out` as the robot executes it, in strategy order
    /// (see [`Assistant::execute_chosen`]).
    ///
    /// # Errors
    /// As [`Assistant::execute_chosen`].
    pub fn execute_all(
        &self,
        out: &Assistance,
        settings: &ExecutionSettings,
    ) -> Result<Vec<ExecutedProposal>> {
        settings.validate()?;
        out.proposals
            .iter()
            .map(|p| {
                Ok(ExecutedProposal::execute(
                    p.clone(),
                    &self.robot,
                    self.layer.environment(),
                    settings,
                )?)
            })
            .collect()
    }
}
