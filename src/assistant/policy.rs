//! Choosing the strategy to execute from the ranking: [`Policy`] and the
//! paper's two schemes (Sec. VIII.1).

use serde::{Deserialize, Serialize};

use crate::control::prelude::{Proposal, TaskDistribution};
use crate::features::ExecutedProposal;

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
    /// model's probability of the most likely intended task at the grasp
    /// the features see (the executed grasp by default,
    /// [`crate::features::ExecutionSettings::features_on`]).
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
    /// The proposals as the robot executes them, in strategy order; empty
    /// when nothing was executed (a model of planned-grasp features).
    pub executed: &'a [ExecutedProposal],
}

/// Chooses the strategy to execute from the predicted ranking (Sec. VIII.1).
///
/// A stateless policy implements [`Policy::choose`] only. A policy with
/// state across control cycles (e.g. [`Hysteresis`]) also implements
/// [`Policy::decide`], which the [`Assistant`](super::Assistant) calls once
/// per cycle, and [`Policy::reset`].
pub trait Policy: Send + Sync + std::fmt::Debug {
    /// A short name.
    fn name(&self) -> &str;
    /// The index of the strategy to execute.
    fn choose(&self, input: &PolicyInput<'_>) -> usize;
    /// One cycle's decision, which may advance the policy's state. The
    /// default follows [`Policy::choose`] and never holds.
    fn decide(&mut self, input: &PolicyInput<'_>) -> Decision {
        Decision::follow(self.choose(input))
    }
    /// Forgets any state across cycles (the default has none).
    fn reset(&mut self) {}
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

/// The most preferred proposal among those whose executed grasp is in
/// force closure ([`ExecutedProposal::quality`]); the most preferred one
/// when none is, or when nothing was executed. The assistant's default
/// (issue 31): the paper's "most preferred" ([`MostPreferred`]) executes a
/// grasp that holds nothing whenever the operators prefer one, e.g. the
/// 2-finger hand's mimic proposal, in force closure on about a quarter of
/// commands; this policy keeps the operators' order among the grasps that
/// can hold. Force closure is the cheap verdict already computed each
/// cycle (the six-direction wrench resistance costs up to six cone
/// programs per proposal); docs/results.md measures how often the chosen
/// grasp holds by the analytic and the simulated verdicts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MostPreferredHolding;

impl Policy for MostPreferredHolding {
    fn name(&self) -> &str {
        "most_preferred_holding"
    }
    fn choose(&self, input: &PolicyInput<'_>) -> usize {
        let closed = |i: usize| {
            input
                .executed
                .get(i)
                .is_some_and(|e| e.quality.force_closure)
        };
        input
            .ranking
            .iter()
            .enumerate()
            .filter(|&(i, _)| closed(i))
            .min_by_key(|(_, r)| r.rank)
            .map(|(i, _)| i)
            .unwrap_or_else(|| MostPreferred.choose(input))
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

/// What a [`Policy`] decided for one cycle ([`Policy::decide`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Decision {
    /// Index of the strategy to execute.
    pub chosen: usize,
    /// The strategy the model currently prefers (the wrapped policy's
    /// choice) when the executed one is held against it; `None` when the
    /// executed strategy is the current choice.
    pub held_against: Option<usize>,
}

impl Decision {
    /// A decision that follows the current choice.
    pub fn follow(chosen: usize) -> Self {
        Self {
            chosen,
            held_against: None,
        }
    }
}

/// Settings of a [`Hysteresis`] policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HysteresisConfig {
    /// The score margin (model output units, i.e. ranks) by which the
    /// challenger must beat the executed strategy in a cycle for the cycle
    /// to count (default 0.1).
    pub margin: f64,
    /// How many consecutive counting cycles the same challenger needs
    /// before the executed strategy changes (default 10, 50 ms at 200 Hz).
    pub cycles: u32,
}

impl Default for HysteresisConfig {
    fn default() -> Self {
        Self {
            margin: 0.1,
            cycles: 10,
        }
    }
}

/// Steady decisions for a streaming control loop: wraps any [`Policy`] and
/// changes the executed strategy only when the wrapped policy has preferred
/// another strategy, by a score margin above [`HysteresisConfig::margin`]
/// over the executed one, for [`HysteresisConfig::cycles`] consecutive
/// cycles. A change of challenger, or a cycle in which the margin is not
/// met, restarts the count.
///
/// The state advances in [`Policy::decide`] (what the [`Assistant`](super::Assistant)
/// calls); [`Policy::choose`], which cannot change state, answers what the
/// next `decide` would execute if the challenger did not reach its count.
/// [`Policy::reset`] (called by [`Assistant::reset`](super::Assistant::reset))
/// forgets the executed strategy: the next decision follows the wrapped
/// policy.
#[derive(Debug)]
pub struct Hysteresis<P> {
    inner: P,
    config: HysteresisConfig,
    name: String,
    current: Option<usize>,
    challenger: Option<(usize, u32)>,
}

impl<P: Policy> Hysteresis<P> {
    /// Wraps `inner`.
    ///
    /// # Errors
    /// [`AssistError::Setup`](super::AssistError::Setup) naming the field for
    /// a margin that is negative or not finite, or `cycles == 0`.
    pub fn new(inner: P, config: HysteresisConfig) -> super::Result<Self> {
        if !(config.margin.is_finite() && config.margin >= 0.0) {
            return Err(super::AssistError::Setup {
                reason: format!(
                    "hysteresis margin: {} is not a finite number >= 0",
                    config.margin
                ),
            });
        }
        if config.cycles == 0 {
            return Err(super::AssistError::Setup {
                reason: "hysteresis cycles: must be at least 1".into(),
            });
        }
        let name = format!("hysteresis({})", inner.name());
        Ok(Self {
            inner,
            config,
            name,
            current: None,
            challenger: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &HysteresisConfig {
        &self.config
    }

    /// The wrapped policy.
    pub fn inner(&self) -> &P {
        &self.inner
    }

    /// The strategy being executed, if any decision was made since the last reset.
    pub fn current(&self) -> Option<usize> {
        self.current
    }
}

impl<P: Policy> Policy for Hysteresis<P> {
    fn name(&self) -> &str {
        &self.name
    }

    fn choose(&self, input: &PolicyInput<'_>) -> usize {
        match self.current {
            Some(c) if c < input.ranking.len() => c,
            _ => self.inner.choose(input),
        }
    }

    fn decide(&mut self, input: &PolicyInput<'_>) -> Decision {
        let n = input.ranking.len();
        let want = self.inner.choose(input);
        let current = match self.current {
            Some(c) if c < n => c,
            _ => {
                self.current = Some(want);
                self.challenger = None;
                return Decision::follow(want);
            }
        };
        if want == current || want >= n {
            self.challenger = None;
            return Decision::follow(current);
        }
        let margin = input.ranking[current].score - input.ranking[want].score;
        // NaN-explicit: a NaN margin never counts.
        let counts = margin > self.config.margin;
        let count = match (self.challenger, counts) {
            (_, false) => 0,
            (Some((c, k)), true) if c == want => k.saturating_add(1),
            (_, true) => 1,
        };
        if count >= self.config.cycles {
            self.current = Some(want);
            self.challenger = None;
            return Decision::follow(want);
        }
        self.challenger = (count > 0).then_some((want, count));
        Decision {
            chosen: current,
            held_against: Some(want),
        }
    }

    fn reset(&mut self) {
        self.current = None;
        self.challenger = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::prelude::TaskDistribution;

    fn ranking(scores: &[f64]) -> Vec<RankedStrategy> {
        let ranks = crate::model::predicted_ranks(scores);
        scores
            .iter()
            .zip(ranks)
            .enumerate()
            .map(|(k, (&score, rank))| RankedStrategy {
                strategy: format!("s{k}"),
                score,
                rank,
                task_success: 0.5,
            })
            .collect()
    }

    fn step<P: Policy>(p: &mut P, scores: &[f64]) -> Decision {
        let r = ranking(scores);
        let intent = TaskDistribution::uniform(3).expect("intent");
        p.decide(&PolicyInput {
            ranking: &r,
            proposals: &[],
            intent: &intent,
            executed: &[],
        })
    }

    #[test]
    fn hysteresis_switches_after_the_count_of_clear_cycles() {
        let config = HysteresisConfig {
            margin: 0.2,
            cycles: 3,
        };
        let mut h = Hysteresis::new(MostPreferred, config).expect("hysteresis");
        // First cycle: follows the inner choice (strategy 0).
        assert_eq!(step(&mut h, &[1.0, 2.0, 3.0]), Decision::follow(0));
        // Strategy 1 preferred by 0.1 < 0.2: held, and the count stays 0.
        let held = Decision {
            chosen: 0,
            held_against: Some(1),
        };
        assert_eq!(step(&mut h, &[1.6, 1.5, 3.0]), held);
        // By 0.5 for two cycles: still held (needs 3).
        assert_eq!(step(&mut h, &[2.0, 1.5, 3.0]), held);
        assert_eq!(step(&mut h, &[2.0, 1.5, 3.0]), held);
        // A cycle below the margin restarts the count.
        assert_eq!(step(&mut h, &[1.6, 1.5, 3.0]), held);
        assert_eq!(step(&mut h, &[2.0, 1.5, 3.0]), held);
        assert_eq!(step(&mut h, &[2.0, 1.5, 3.0]), held);
        // Third consecutive clear cycle: switch.
        assert_eq!(step(&mut h, &[2.0, 1.5, 3.0]), Decision::follow(1));
        assert_eq!(h.current(), Some(1));
        // A different challenger restarts the count.
        let held2 = |c| Decision {
            chosen: 1,
            held_against: Some(c),
        };
        assert_eq!(step(&mut h, &[1.0, 2.0, 3.0]), held2(0));
        assert_eq!(step(&mut h, &[3.0, 2.0, 1.0]), held2(2));
        assert_eq!(step(&mut h, &[1.0, 2.0, 3.0]), held2(0));
        // Back to the executed one: follows, count cleared.
        assert_eq!(step(&mut h, &[2.0, 1.0, 3.0]), Decision::follow(1));
        // Reset: the next decision follows the inner policy at once.
        h.reset();
        assert_eq!(step(&mut h, &[3.0, 2.0, 1.0]), Decision::follow(2));
    }

    #[test]
    fn hysteresis_of_one_cycle_and_zero_margin_is_the_inner_policy() {
        let config = HysteresisConfig {
            margin: 0.0,
            cycles: 1,
        };
        let mut h = Hysteresis::new(MostPreferred, config).expect("hysteresis");
        for scores in [
            [1.0, 2.0, 3.0],
            [2.0, 1.0, 3.0],
            [3.0, 2.0, 1.0],
            [1.0, 3.0, 2.0],
        ] {
            let inner = MostPreferred.choose(&PolicyInput {
                ranking: &ranking(&scores),
                proposals: &[],
                intent: &TaskDistribution::uniform(3).expect("intent"),
                executed: &[],
            });
            assert_eq!(step(&mut h, &scores), Decision::follow(inner));
        }
    }

    #[test]
    fn hysteresis_settings_are_checked_and_named() {
        let bad = |margin, cycles| {
            Hysteresis::new(MostPreferred, HysteresisConfig { margin, cycles })
                .expect_err("bad")
                .to_string()
        };
        assert!(bad(-0.1, 3).contains("margin"));
        assert!(bad(f64::NAN, 3).contains("margin"));
        assert!(bad(0.1, 0).contains("cycles"));
        let h = Hysteresis::new(AvoidLeastPreferred, HysteresisConfig::default()).expect("ok");
        assert_eq!(h.name(), "hysteresis(avoid_least_preferred)");
    }

    #[test]
    fn a_nan_score_never_counts_toward_a_switch() {
        let config = HysteresisConfig {
            margin: 0.1,
            cycles: 1,
        };
        let mut h = Hysteresis::new(MostPreferred, config).expect("hysteresis");
        assert_eq!(step(&mut h, &[1.0, 2.0]), Decision::follow(0));
        // NaN sorts last in the ranking, so the inner choice is 1; the
        // margin NaN - 2.0 is NaN: held.
        assert_eq!(
            step(&mut h, &[f64::NAN, 2.0]),
            Decision {
                chosen: 0,
                held_against: Some(1)
            }
        );
    }
}
