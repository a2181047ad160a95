//! Intent models `M` (eq. 5): the operator's grasp `H` -> a task
//! distribution `T`.

use prefgrasp_kinematics::GraspAttributes;

use crate::error::Result;
use crate::gaussian::GaussianTaskModel;
use crate::task::{TaskDistribution, TaskSet};

/// An intent model: infers the task distribution `T_b = M(H)` (eq. 5) from
/// the operator's grasp attributes.
///
/// [`GaussianTaskModel`] implements it (the class model over human
/// attributes); [`FixedIntent`] returns a distribution given by the caller
/// (a UI button, a speech command).
pub trait IntentModel {
    /// The tasks of the distributions it returns.
    fn tasks(&self) -> &TaskSet;

    /// `T = M(H)`.
    ///
    /// # Errors
    /// Implementation-defined; the built-in models do not fail on valid
    /// attributes.
    fn infer(&self, human: &GraspAttributes) -> Result<TaskDistribution>;
}

impl IntentModel for GaussianTaskModel {
    fn tasks(&self) -> &TaskSet {
        GaussianTaskModel::tasks(self)
    }

    /// The posterior of the human class model at `H` (eq. 8 over human
    /// attributes).
    fn infer(&self, human: &GraspAttributes) -> Result<TaskDistribution> {
        self.posterior_distribution(human.as_slice())
    }
}

/// An intent given by the caller, whatever the grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedIntent {
    tasks: TaskSet,
    distribution: TaskDistribution,
}

impl FixedIntent {
    /// The intent `distribution` over `tasks`.
    ///
    /// # Errors
    /// [`crate::ControlError::InvalidDistribution`] if the lengths differ.
    pub fn new(tasks: TaskSet, distribution: TaskDistribution) -> Result<Self> {
        if tasks.len() != distribution.len() {
            return Err(crate::ControlError::InvalidDistribution {
                reason: format!(
                    "{} probabilities for {} tasks",
                    distribution.len(),
                    tasks.len()
                ),
            });
        }
        Ok(Self {
            tasks,
            distribution,
        })
    }

    /// The intent "task `name`, certainly".
    ///
    /// # Errors
    /// [`crate::ControlError::UnknownTask`].
    pub fn task(tasks: TaskSet, name: &str) -> Result<Self> {
        let i = tasks.index(name)?;
        let distribution = TaskDistribution::one_hot(tasks.len(), i)?;
        Ok(Self {
            tasks,
            distribution,
        })
    }
}

impl IntentModel for FixedIntent {
    fn tasks(&self) -> &TaskSet {
        &self.tasks
    }

    fn infer(&self, _human: &GraspAttributes) -> Result<TaskDistribution> {
        Ok(self.distribution.clone())
    }
}
