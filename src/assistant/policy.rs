//! Choosing the strategy to execute from the ranking: [`Policy`] and the
//! paper's two schemes (Sec. VIII.1).

use serde::{Deserialize, Serialize};

use crate::control::prelude::{Proposal, TaskDistribution};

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
