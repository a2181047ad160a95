//! Tasks as data, and task distributions `T` (eq. 5).
//!
//! A task is a name. The paper's three principal tasks for the cup are
//! [`USE`], [`MOVE`] and [`HAND_OVER`]; a user adds their own ("Pour") by
//! listing it in a [`TaskSet`] and giving samples for it.

use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};

/// The Use task: using or drinking from the cup.
pub const USE: &str = "Use";
/// The Move task: moving the cup to another place.
pub const MOVE: &str = "Move";
/// The Hand Over task: handing the cup to another person.
pub const HAND_OVER: &str = "HandOver";

/// An ordered list of task names (unique, non-empty).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<String>", into = "Vec<String>")]
pub struct TaskSet {
    names: Vec<String>,
}

impl TaskSet {
    /// A task list.
    ///
    /// # Errors
    /// [`ControlError::InvalidTasks`] for an empty list, an empty name or a
    /// repeated name.
    pub fn new<S: Into<String>>(names: impl IntoIterator<Item = S>) -> Result<Self> {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        if names.is_empty() {
            return Err(ControlError::InvalidTasks {
                reason: "no tasks".into(),
            });
        }
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(ControlError::InvalidTasks {
                    reason: format!("task {i} has an empty name"),
                });
            }
            if names[..i].contains(n) {
                return Err(ControlError::InvalidTasks {
                    reason: format!("task `{n}` is listed twice"),
                });
            }
        }
        Ok(Self { names })
    }

    /// The paper's three tasks for the cup: Use, Move, HandOver (in that
    /// order).
    pub fn cup() -> Self {
        Self {
            names: vec![USE.into(), MOVE.into(), HAND_OVER.into()],
        }
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always `false`: a task set has at least one task.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The name of task `i`.
    pub fn name(&self, i: usize) -> Option<&str> {
        self.names.get(i).map(String::as_str)
    }

    /// The index of a task.
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`].
    pub fn index(&self, name: &str) -> Result<usize> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| ControlError::UnknownTask {
                task: name.to_owned(),
            })
    }
}

impl TryFrom<Vec<String>> for TaskSet {
    type Error = ControlError;
    fn try_from(v: Vec<String>) -> Result<Self> {
        Self::new(v)
    }
}

impl From<TaskSet> for Vec<String> {
    fn from(t: TaskSet) -> Self {
        t.names
    }
}

/// Tolerance on `sum_b T_b = 1` accepted by [`TaskDistribution::new`].
pub const DISTRIBUTION_TOLERANCE: f64 = 1e-6;

/// A task distribution `T_b` (eq. 5): one probability per task of a
/// [`TaskSet`], in its order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
pub struct TaskDistribution {
    probabilities: Vec<f64>,
}

impl TaskDistribution {
    /// A distribution from probabilities (finite, non-negative, summing to
    /// one within [`DISTRIBUTION_TOLERANCE`]; renormalised unless they sum to one
    /// within 1e-12 already, so that loading a stored distribution is
    /// idempotent).
    ///
    /// # Errors
    /// [`ControlError::NonFinite`], [`ControlError::InvalidDistribution`].
    pub fn new(probabilities: Vec<f64>) -> Result<Self> {
        if probabilities.is_empty() {
            return Err(ControlError::InvalidDistribution {
                reason: "no probabilities".into(),
            });
        }
        for (index, &value) in probabilities.iter().enumerate() {
            if !value.is_finite() {
                return Err(ControlError::NonFinite {
                    what: "task distribution",
                    index,
                    value,
                });
            }
            if value < 0.0 {
                return Err(ControlError::InvalidDistribution {
                    reason: format!("probability {index} is negative ({value})"),
                });
            }
        }
        let s: f64 = probabilities.iter().sum();
        if (s - 1.0).abs() > DISTRIBUTION_TOLERANCE {
            return Err(ControlError::InvalidDistribution {
                reason: format!("probabilities sum to {s}, not 1"),
            });
        }
        // Already normalised up to rounding: kept as given, so a stored
        // distribution loads back unchanged (dividing by 1 ± 1 ulp again
        // would move it by an ulp).
        if (s - 1.0).abs() <= 1e-12 {
            return Ok(Self { probabilities });
        }
        Ok(Self {
            probabilities: probabilities.into_iter().map(|p| p / s).collect(),
        })
    }

    /// All mass on task `task` of `n` tasks (a UI button, a speech command).
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`] if `task >= n`.
    pub fn one_hot(n: usize, task: usize) -> Result<Self> {
        if task >= n {
            return Err(ControlError::UnknownTask {
                task: format!("#{task} of {n}"),
            });
        }
        let mut p = vec![0.0; n];
        p[task] = 1.0;
        Ok(Self { probabilities: p })
    }

    /// The uniform distribution over `n > 0` tasks.
    ///
    /// # Errors
    /// [`ControlError::InvalidDistribution`] for `n == 0`.
    pub fn uniform(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(ControlError::InvalidDistribution {
                reason: "no tasks".into(),
            });
        }
        Ok(Self {
            probabilities: vec![1.0 / n as f64; n],
        })
    }

    /// The probabilities.
    pub fn probabilities(&self) -> &[f64] {
        &self.probabilities
    }

    /// Number of tasks.
    pub fn len(&self) -> usize {
        self.probabilities.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        self.probabilities.is_empty()
    }

    /// The most probable task (the first on ties).
    pub fn most_likely(&self) -> usize {
        let mut best = 0;
        for (i, &p) in self.probabilities.iter().enumerate() {
            if p > self.probabilities[best] {
                best = i;
            }
        }
        best
    }
}

impl TryFrom<Vec<f64>> for TaskDistribution {
    type Error = ControlError;
    fn try_from(v: Vec<f64>) -> Result<Self> {
        Self::new(v)
    }
}

impl From<TaskDistribution> for Vec<f64> {
    fn from(t: TaskDistribution) -> Self {
        t.probabilities
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_sets_are_data() {
        let t = TaskSet::new(["Use", "Move", "HandOver", "Pour"]).unwrap();
        assert_eq!(t.len(), 4);
        assert_eq!(t.index("Pour").unwrap(), 3);
        assert!(t.index("Throw").is_err());
        assert!(TaskSet::new(["a", "a"]).is_err());
        assert!(TaskSet::new(Vec::<String>::new()).is_err());
        assert_eq!(TaskSet::cup().names(), ["Use", "Move", "HandOver"]);
    }

    #[test]
    fn distributions_are_checked() {
        assert!(TaskDistribution::new(vec![0.5, 0.6]).is_err());
        assert!(TaskDistribution::new(vec![1.5, -0.5]).is_err());
        assert!(TaskDistribution::new(vec![f64::NAN, 1.0]).is_err());
        let t = TaskDistribution::new(vec![0.2, 0.8]).unwrap();
        assert_eq!(t.most_likely(), 1);
        assert_eq!(
            TaskDistribution::one_hot(3, 2).unwrap().probabilities(),
            [0.0, 0.0, 1.0]
        );
        assert!(TaskDistribution::one_hot(3, 3).is_err());
        assert!(TaskDistribution::try_from(vec![0.7, 0.7]).is_err());
        assert_eq!(Vec::from(t), vec![0.2, 0.8]);
    }
}
