//! One operator's adaptation of an [`Assistant`]: their rankings as
//! feedback, the choice of the next command to ask about, and operator
//! profile files.
//!
//! The adaptation is the model crate's [`OperatorAdapter`]: a Bayesian
//! linear correction of the population model's outputs, per task through
//! the inferred intent, with a prior centred on "no correction" (see
//! [`crate::model::adapt`]). The network itself is never changed, so the
//! population model is one [`Assistant::clear_operator`] away.

use std::collections::VecDeque;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{AssistError, Assistant, Result};
use crate::control::prelude::TaskDistribution;
use crate::features::{FeatureGrasp, FeatureMatrix};
use crate::model::adapt::{AdaptConfig, Observation, OperatorAdapter, QueryRule};
use crate::model::{PreferenceModel, Ranking, predicted_ranks};

/// The format version of [`OperatorProfile`] files.
pub const OPERATOR_PROFILE_VERSION: u32 = 1;

/// How many assisted commands an assistant remembers for feedback.
pub const RECENT_COMMANDS: usize = 256;

/// One operator's rankings for one assistant (hand, strategies, features,
/// tasks), as saved in a versioned JSON file. Loading it into an assistant
/// refits the adaptation against the assistant's model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorProfile {
    /// [`OPERATOR_PROFILE_VERSION`].
    pub format_version: u32,
    /// Who the operator is (free text).
    pub operator: String,
    /// The robot hand's name.
    pub hand: String,
    /// The strategy names, in output order.
    pub strategies: Vec<String>,
    /// The feature names, in input order.
    pub features: Vec<String>,
    /// The grasps the ranked features were computed on (the model's
    /// [`super::AssistantModel::features_on`]); profiles written before the
    /// execution stage load as planned, what they were ranked on.
    #[serde(default = "planned")]
    pub features_on: FeatureGrasp,
    /// The task names of the intent (the adaptation's context), in order.
    pub tasks: Vec<String>,
    /// The provenance of the population model the rankings adapted.
    pub model_provenance: String,
    /// The adaptation's settings.
    pub adapt: AdaptConfig,
    /// The operator's rankings, oldest first.
    pub rankings: Vec<Observation>,
}

fn planned() -> FeatureGrasp {
    FeatureGrasp::Planned
}

fn file_error(reason: impl Into<String>) -> AssistError {
    AssistError::ProfileFile {
        reason: reason.into(),
    }
}

impl OperatorProfile {
    /// Parses a profile file (JSON) and checks it on its own: the version,
    /// the settings, and that every ranking has `K x M` finite features, a
    /// context of one finite value per task and a rank that is a permutation.
    ///
    /// # Errors
    /// [`AssistError::ProfileFile`] for malformed or truncated JSON, another
    /// version, or a bad ranking (naming which).
    pub fn from_json(text: &str) -> Result<Self> {
        let p: Self = serde_json::from_str(text).map_err(|e| file_error(e.to_string()))?;
        if p.format_version != OPERATOR_PROFILE_VERSION {
            return Err(file_error(format!(
                "version {} is not the supported {OPERATOR_PROFILE_VERSION}",
                p.format_version
            )));
        }
        p.adapt
            .validate()
            .map_err(|e| file_error(format!("adapt: {e}")))?;
        let (k, m, c) = (p.strategies.len(), p.features.len(), p.tasks.len());
        for (i, o) in p.rankings.iter().enumerate() {
            let bad = |why: String| file_error(format!("ranking {i}: {why}"));
            if o.features.len() != k * m {
                return Err(bad(format!(
                    "{} feature values, {k} strategies x {m} features need {}",
                    o.features.len(),
                    k * m
                )));
            }
            if o.context.len() != c {
                return Err(bad(format!(
                    "{} context values for {c} tasks",
                    o.context.len()
                )));
            }
            if o.features.iter().chain(&o.context).any(|v| !v.is_finite()) {
                return Err(bad("a value is not finite".into()));
            }
            let mut seen = vec![false; k];
            let perm = o.rank.len() == k
                && o.rank.iter().all(|&r| {
                    (r as usize)
                        .checked_sub(1)
                        .and_then(|j| seen.get_mut(j))
                        .is_some_and(|s| !std::mem::replace(s, true))
                });
            if !perm {
                return Err(bad(format!(
                    "rank {:?} is not a permutation of 1..={k}",
                    o.rank
                )));
            }
        }
        Ok(p)
    }

    /// The profile as JSON.
    ///
    /// # Errors
    /// [`AssistError::ProfileFile`] if serialisation fails.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| file_error(e.to_string()))
    }

    /// Reads a profile file.
    ///
    /// # Errors
    /// [`AssistError::ProfileFile`] for a file that cannot be read, and as
    /// [`OperatorProfile::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| file_error(format!("cannot read {}: {e}", path.display())))?;
        Self::from_json(&text)
    }

    /// Writes the profile file.
    ///
    /// # Errors
    /// [`AssistError::ProfileFile`] for a file that cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()?)
            .map_err(|e| file_error(format!("cannot write {}: {e}", path.display())))
    }
}

/// What the assistant remembers of a command it assisted.
#[derive(Debug, Clone)]
struct Seen {
    id: u64,
    features: Vec<f64>,
    context: Vec<f64>,
}

/// The per-operator state of an [`Assistant`].
#[derive(Debug, Clone)]
pub(crate) struct OperatorState {
    adapter: OperatorAdapter,
    recent: VecDeque<Seen>,
    next_id: u64,
}

impl OperatorState {
    /// No rankings, for a model and `tasks` intent values.
    pub(crate) fn new(model: &PreferenceModel, tasks: usize) -> Result<Self> {
        Ok(Self {
            adapter: OperatorAdapter::for_model(model, tasks, AdaptConfig::default())?,
            recent: VecDeque::with_capacity(RECENT_COMMANDS),
            next_id: 1,
        })
    }

    /// Adds the operator's correction to a ranking of the population model
    /// (nothing to do before the first ranking).
    pub(crate) fn adjust(
        &self,
        model: &PreferenceModel,
        features: &FeatureMatrix,
        intent: &TaskDistribution,
        ranking: &mut Ranking,
    ) -> Result<()> {
        if self.adapter.is_empty() {
            return Ok(());
        }
        self.adapter.adjust(
            model,
            features.as_slice(),
            intent.probabilities(),
            &mut ranking.outputs,
        )?;
        ranking.ranks = predicted_ranks(&ranking.outputs);
        Ok(())
    }

    /// Remembers an assisted command; returns its id.
    pub(crate) fn remember(&mut self, features: &FeatureMatrix, intent: &TaskDistribution) -> u64 {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        if self.recent.len() == RECENT_COMMANDS {
            self.recent.pop_front();
        }
        self.recent.push_back(Seen {
            id,
            features: features.as_slice().to_vec(),
            context: intent.probabilities().to_vec(),
        });
        id
    }
}

impl Assistant {
    /// The operator's ranking of the proposals of a command this assistant
    /// assisted ([`Assistance::id`](super::Assistance::id)): `rank[k]` is the
    /// rank the operator gives strategy `k` (1 = most preferred). The
    /// assistant adapts to the operator at once (well under a millisecond);
    /// the command is then forgotten (a second ranking of it is refused).
    ///
    /// # Errors
    /// [`AssistError::UnknownCommand`] for an id this assistant did not
    /// return or no longer remembers (it keeps the last
    /// [`RECENT_COMMANDS`]); a model error
    /// ([`crate::model::ModelError::NotAPermutation`],
    /// [`crate::model::ModelError::RankLength`]) for a rank that is not a
    /// permutation of the proposals. On error nothing changes.
    pub fn feedback(&mut self, id: u64, rank: &[u32]) -> Result<()> {
        let op = &mut self.operator;
        let pos = op
            .recent
            .iter()
            .position(|s| s.id == id)
            .ok_or(AssistError::UnknownCommand { id })?;
        let seen = &op.recent[pos];
        op.adapter
            .observe(&self.model.model, &seen.features, &seen.context, rank)?;
        op.recent.remove(pos);
        Ok(())
    }

    /// The operator's ranking of the proposals of any command, given by its
    /// raw feature matrix (as [`Assistance::features`](super::Assistance::features))
    /// and intent.
    ///
    /// # Errors
    /// [`AssistError::Setup`] for a matrix of other features than the
    /// model's; model errors for features that are not finite
    /// ([`crate::model::ModelError::NonFiniteFeature`]), of the wrong count,
    /// an intent of another number of tasks, or a rank that is not a
    /// permutation. On error nothing changes.
    pub fn feedback_features(
        &mut self,
        features: &FeatureMatrix,
        intent: &TaskDistribution,
        rank: &[u32],
    ) -> Result<()> {
        if features.features != self.model.features {
            return Err(AssistError::Setup {
                reason: format!(
                    "feedback features {:?}, the model takes {:?}",
                    features.features, self.model.features
                ),
            });
        }
        self.operator.adapter.observe(
            &self.model.model,
            features.as_slice(),
            intent.probabilities(),
            rank,
        )?;
        Ok(())
    }

    /// Of the remembered commands not yet ranked, the id of the one whose
    /// ranking should teach the adaptation most under `rule` (`None` if
    /// there is none).
    ///
    /// # Errors
    /// Model errors (none for commands this assistant computed).
    pub fn choose_query(&self, rule: QueryRule) -> Result<Option<u64>> {
        let op = &self.operator;
        let pick = op.adapter.choose_query(
            &self.model.model,
            op.recent
                .iter()
                .map(|s| (s.features.as_slice(), s.context.as_slice())),
            rule,
        )?;
        Ok(pick.and_then(|i| op.recent.get(i)).map(|s| s.id))
    }

    /// The operator adaptation (its rankings, its residual weights).
    pub fn adapter(&self) -> &OperatorAdapter {
        &self.operator.adapter
    }

    /// Changes the adaptation's settings and refits the kept rankings.
    ///
    /// # Errors
    /// [`crate::model::ModelError::InvalidConfig`] naming the field; on
    /// error nothing changes.
    pub fn set_adapt_config(&mut self, config: AdaptConfig) -> Result<()> {
        let a = &self.operator.adapter;
        let fresh = OperatorAdapter::from_observations(
            &self.model.model,
            a.contexts(),
            config,
            a.observations().to_vec(),
        )?;
        self.operator.adapter = fresh;
        Ok(())
    }

    /// Forgets the operator: back to the population model (the remembered
    /// commands stay available for feedback).
    pub fn clear_operator(&mut self) {
        self.operator.adapter.clear();
    }

    /// The task names of the intent, the adaptation's context.
    fn task_names(&self) -> Vec<String> {
        self.layer.environment().task_model.tasks().names().to_vec()
    }

    /// The operator's profile: their rankings and the settings, with what
    /// they are for (hand, strategies, features, tasks).
    pub fn operator_profile(&self, operator: impl Into<String>) -> OperatorProfile {
        let a = &self.operator.adapter;
        OperatorProfile {
            format_version: OPERATOR_PROFILE_VERSION,
            operator: operator.into(),
            hand: self.robot.hand.name().to_owned(),
            strategies: self.model.strategies.clone(),
            features: self.model.features.clone(),
            features_on: self.model.features_on,
            tasks: self.task_names(),
            model_provenance: self.model.provenance.clone(),
            adapt: *a.config(),
            rankings: a.observations().to_vec(),
        }
    }

    /// Adapts the assistant to the operator of `profile` (replacing the
    /// current adaptation): the rankings are refitted against this
    /// assistant's model.
    ///
    /// # Errors
    /// [`AssistError::ProfileMismatch`] for a profile of another hand,
    /// strategies, features, feature grasps (planned vs executed) or tasks; [`AssistError::ProfileFile`] for a bad
    /// ranking or setting in it. On error nothing changes.
    pub fn load_operator_profile(&mut self, profile: &OperatorProfile) -> Result<()> {
        let mismatch = |what: &'static str, p: String, a: String| {
            Err(AssistError::ProfileMismatch {
                what,
                profile: p,
                assistant: a,
            })
        };
        if profile.format_version != OPERATOR_PROFILE_VERSION {
            return Err(file_error(format!(
                "version {} is not the supported {OPERATOR_PROFILE_VERSION}",
                profile.format_version
            )));
        }
        if profile.hand != self.robot.hand.name() {
            return mismatch(
                "hand",
                profile.hand.clone(),
                self.robot.hand.name().to_owned(),
            );
        }
        if profile.strategies != self.model.strategies {
            return mismatch(
                "strategies",
                format!("{:?}", profile.strategies),
                format!("{:?}", self.model.strategies),
            );
        }
        if profile.features != self.model.features {
            return mismatch(
                "features",
                format!("{:?}", profile.features),
                format!("{:?}", self.model.features),
            );
        }
        if profile.features_on != self.model.features_on {
            return mismatch(
                "features_on",
                format!("{:?}", profile.features_on),
                format!("{:?}", self.model.features_on),
            );
        }
        let tasks = self.task_names();
        if profile.tasks != tasks {
            return mismatch(
                "tasks",
                format!("{:?}", profile.tasks),
                format!("{tasks:?}"),
            );
        }
        let fresh = OperatorAdapter::from_observations(
            &self.model.model,
            tasks.len(),
            profile.adapt,
            profile.rankings.clone(),
        )
        .map_err(|e| file_error(e.to_string()))?;
        self.operator.adapter = fresh;
        Ok(())
    }
}
