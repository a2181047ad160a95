//! The interpretation layer: K proposals of one command -> a K x M feature
//! matrix in a fixed, named order (Sec. III, "an interpretation layer was
//! designed to convert the raw input data to preference-related features").

use std::sync::OnceLock;

use prefgrasp_kinematics::HandMapping;
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::features::{
    Feature, FingertipDistance, IntentError, JointDistance, KinematicDistance, VisionDistance,
};
use crate::input::{
    Environment, FeatureInput, Operator, PreparedHand, ProposedGrasp, check_robot_grasp,
};

/// The features of K proposals, row-major: row `k` = proposal `k`, column
/// `m` = feature `m` in [`FeatureMatrix::features`] order. Flattened, it is
/// the model crate's input (strategy-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureMatrix {
    /// Feature names, in column order.
    pub features: Vec<String>,
    /// Number of proposals (rows).
    pub proposals: usize,
    /// The values, `proposals x features.len()`, row-major.
    pub values: Vec<f64>,
}

impl FeatureMatrix {
    /// Number of features (columns).
    pub fn feature_count(&self) -> usize {
        self.features.len()
    }

    /// The value of feature `m` of proposal `k`.
    pub fn get(&self, k: usize, m: usize) -> Option<f64> {
        (k < self.proposals && m < self.features.len())
            .then(|| self.values[k * self.features.len() + m])
    }

    /// The features of proposal `k`.
    pub fn row(&self, k: usize) -> Option<&[f64]> {
        let m = self.features.len();
        (k < self.proposals).then(|| &self.values[k * m..(k + 1) * m])
    }

    /// The flattened values (strategy-major), the preference model's input.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }
}

/// The interpretation layer: a configurable, ordered feature set over a
/// fixed environment (task models, object).
///
/// The same features in the same order for any robot hand: that is what
/// lets a model learned on one hand be transferred to another.
#[derive(Debug)]
pub struct InterpretationLayer {
    environment: Environment,
    features: Vec<Box<dyn Feature>>,
}

impl InterpretationLayer {
    /// A layer with the given features, in that order.
    ///
    /// # Errors
    /// [`FeatureError::EmptyFeatureSet`], [`FeatureError::DuplicateFeature`].
    pub fn new(environment: Environment, features: Vec<Box<dyn Feature>>) -> Result<Self> {
        if features.is_empty() {
            return Err(FeatureError::EmptyFeatureSet);
        }
        let mut layer = Self {
            environment,
            features: Vec::with_capacity(features.len()),
        };
        for f in features {
            layer.push(f)?;
        }
        Ok(layer)
    }

    /// The five features of Table I (O1-O5), O5 at `image_side` x
    /// `image_side` pixels.
    ///
    /// # Errors
    /// As [`InterpretationLayer::new`] and [`VisionDistance::with_size`].
    pub fn standard(environment: Environment, image_side: usize) -> Result<Self> {
        Self::new(environment, standard_features(image_side)?)
    }

    /// Adds a feature at the end.
    ///
    /// # Errors
    /// [`FeatureError::DuplicateFeature`]; the layer is unchanged on error.
    pub fn push(&mut self, feature: Box<dyn Feature>) -> Result<()> {
        if self.features.iter().any(|f| f.name() == feature.name()) {
            return Err(FeatureError::DuplicateFeature {
                name: feature.name().to_owned(),
            });
        }
        self.features.push(feature);
        Ok(())
    }

    /// The feature names, in column order.
    pub fn names(&self) -> Vec<String> {
        self.features.iter().map(|f| f.name().to_owned()).collect()
    }

    /// Number of features `M`.
    pub fn len(&self) -> usize {
        self.features.len()
    }

    /// Always false: a layer has at least one feature.
    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    /// The environment.
    pub fn environment(&self) -> &Environment {
        &self.environment
    }

    /// The `K x M` feature matrix of the proposals for one command.
    ///
    /// # Errors
    /// [`FeatureError::Mismatch`] for a proposal configuration of another
    /// hand or no proposals, [`FeatureError::NonFinite`] naming the feature
    /// and proposal, and the features' own errors.
    pub fn compute(
        &self,
        operator: &Operator<'_>,
        robot: &PreparedHand,
        grasps: &[ProposedGrasp<'_>],
    ) -> Result<FeatureMatrix> {
        if grasps.is_empty() {
            return Err(FeatureError::Mismatch {
                reason: "no proposals to compute features of".into(),
            });
        }
        let memo = self.memo(operator, robot);
        let mut values = Vec::with_capacity(grasps.len() * self.features.len());
        for (k, grasp) in grasps.iter().enumerate() {
            values.extend(self.compute_row(operator, robot, &memo, grasp, k)?);
        }
        Ok(FeatureMatrix {
            features: self.names(),
            proposals: grasps.len(),
            values,
        })
    }

    /// What one command's rows share: the hand mapping and each feature's
    /// memo, for [`InterpretationLayer::compute_row`].
    pub fn memo(&self, operator: &Operator<'_>, robot: &PreparedHand) -> CommandMemo {
        CommandMemo {
            mapping: HandMapping::between(&operator.hand.hand, &robot.hand),
            memos: (0..self.features.len()).map(|_| OnceLock::new()).collect(),
        }
    }

    /// The features of proposal `k` of a command (row `k` of
    /// [`InterpretationLayer::compute`], the same values to the bit): the
    /// rows of one command may be computed on different threads, sharing
    /// `memo` (made by [`InterpretationLayer::memo`] for this operator and
    /// robot; a memo made for another command gives that command's
    /// memoised values).
    ///
    /// # Errors
    /// As [`InterpretationLayer::compute`]; [`FeatureError::Mismatch`] for a
    /// memo of another layer.
    pub fn compute_row(
        &self,
        operator: &Operator<'_>,
        robot: &PreparedHand,
        shared: &CommandMemo,
        grasp: &ProposedGrasp<'_>,
        k: usize,
    ) -> Result<Vec<f64>> {
        if shared.memos.len() != self.features.len() {
            return Err(FeatureError::Mismatch {
                reason: format!(
                    "a memo of {} features for a layer of {}",
                    shared.memos.len(),
                    self.features.len()
                ),
            });
        }
        let poses = check_robot_grasp(robot, grasp, k)?;
        let mut row = Vec::with_capacity(self.features.len());
        for (feature, memo) in self.features.iter().zip(&shared.memos) {
            let input = FeatureInput {
                operator,
                robot,
                grasp: *grasp,
                robot_poses: &poses,
                mapping: &shared.mapping,
                environment: &self.environment,
                memo,
            };
            let v = feature.compute(&input)?;
            if !v.is_finite() {
                return Err(FeatureError::NonFinite {
                    feature: feature.name().to_owned(),
                    proposal: k,
                    value: v,
                });
            }
            row.push(v);
        }
        Ok(row)
    }
}

/// What the rows of one command's feature matrix share
/// ([`InterpretationLayer::memo`]): the finger and joint mapping from the
/// operator's hand to the robot's and each feature's per-command memo.
#[derive(Debug)]
pub struct CommandMemo {
    mapping: HandMapping,
    memos: Vec<OnceLock<Vec<f64>>>,
}

/// O1-O5 with O5 at `image_side` x `image_side` pixels, in that order.
///
/// # Errors
/// As [`VisionDistance::with_size`].
pub fn standard_features(image_side: usize) -> Result<Vec<Box<dyn Feature>>> {
    Ok(vec![
        Box::new(IntentError),
        Box::new(KinematicDistance),
        Box::new(JointDistance::default()),
        Box::new(FingertipDistance::default()),
        Box::new(VisionDistance::with_size(image_side)?),
    ])
}
