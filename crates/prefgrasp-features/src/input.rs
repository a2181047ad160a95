//! What features are computed from: the operator's command, the robot
//! hand and one proposed grasp, the object and the task models.

use std::sync::OnceLock;

use prefgrasp_control::prelude::{
    CupModels, GaussianTaskModel, MimicWeights, Proposal, TaskDistribution, TaskGrounding,
};
use prefgrasp_geometry::{Cup, CupGeometry, GraspObject, HandShapes, ShapeSettings};
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::{
    GraspAttributes, Hand, HandConfiguration, HandMapping, LimitMode, LinkPoses,
};

use crate::error::{FeatureError, Result};

/// A hand with its collision shapes, built once and reused for every
/// command (the shapes are what the renderer draws).
#[derive(Debug, Clone)]
pub struct PreparedHand {
    /// The hand.
    pub hand: Hand,
    /// Its collision primitives.
    pub shapes: HandShapes,
}

impl PreparedHand {
    /// Prepares a hand with the default shape settings.
    ///
    /// # Errors
    /// The geometry errors of [`HandShapes::new`].
    pub fn new(hand: Hand) -> Result<Self> {
        let shapes = HandShapes::new(&hand, &ShapeSettings::default())?;
        Ok(Self { hand, shapes })
    }
}

/// The task models and the object: what stays the same from command to
/// command.
#[derive(Debug, Clone)]
pub struct Environment {
    /// The robot task model `M_r` (eq. 6-8), for O1.
    pub task_model: GaussianTaskModel,
    /// `λ_a` (eq. 12), for O2.
    pub weights: MimicWeights,
    /// The object grasped: the built-in cup or a closed mesh.
    pub object: GraspObject,
}

impl Environment {
    /// The environment of the built-in cup tasks: the fitted models of
    /// [`CupModels::builtin`] (the hand-written distributions) and the
    /// default cup. A built-in robot hand's own (grounded) environment is
    /// [`Environment::for_builtin_hand`].
    ///
    /// # Errors
    /// The control and geometry errors of building them.
    pub fn builtin() -> Result<Self> {
        let models = CupModels::builtin()?;
        Self::from_models(&models, &Cup::default())
    }

    /// The environment of a built-in robot hand on the default cup: its task
    /// models by `grounding` ([`CupModels::for_builtin_hand`]; the
    /// assistant's default for that hand is [`TaskGrounding::Grounded`]).
    ///
    /// # Errors
    /// As [`CupModels::for_builtin_hand`].
    pub fn for_builtin_hand(hand: BuiltinHand, grounding: TaskGrounding) -> Result<Self> {
        let models = CupModels::for_builtin_hand(hand, grounding)?;
        Self::from_models(&models, &Cup::default())
    }

    /// The environment of fitted cup models and a cup.
    ///
    /// # Errors
    /// [`FeatureError::Kinematics`] for an invalid cup.
    pub fn from_models(models: &CupModels, cup: &Cup) -> Result<Self> {
        Ok(Self::new(models, CupGeometry::new(cup)?.into()))
    }

    /// The environment of fitted task models (the cup's, or a lab's own
    /// from [`prefgrasp_control::samples::GraspSamples::fit`]) and any
    /// object.
    pub fn new(models: &CupModels, object: GraspObject) -> Self {
        Self {
            task_model: models.robot.clone(),
            weights: models.weights,
            object,
        }
    }
}

/// The operator's command: the human hand's configuration, its grasp
/// attributes `H` and the intent `T`.
#[derive(Debug, Clone)]
pub struct Operator<'a> {
    /// The human hand.
    pub hand: &'a PreparedHand,
    /// Its configuration (joints clamped into the human model's limits).
    pub configuration: HandConfiguration,
    /// Its link poses (object frame).
    pub poses: LinkPoses,
    /// `H`.
    pub attributes: GraspAttributes,
    /// `T` (eq. 5).
    pub intent: &'a TaskDistribution,
}

impl<'a> Operator<'a> {
    /// The command of a human hand configuration. Joint values outside the
    /// human model's limits are clamped (glove data routinely leaves them);
    /// NaN or a wrong length is an error.
    ///
    /// # Errors
    /// [`FeatureError::Kinematics`] for a configuration that does not fit the
    /// hand or is not finite.
    pub fn new(
        hand: &'a PreparedHand,
        configuration: &HandConfiguration,
        intent: &'a TaskDistribution,
    ) -> Result<Self> {
        hand.hand.check_configuration(configuration)?;
        let poses = hand.hand.link_poses(configuration, LimitMode::Clamp)?;
        let mut configuration = configuration.clone();
        for c in &poses.clamped {
            configuration.joints[c.index] = c.applied;
        }
        let attributes = hand
            .hand
            .attributes_with(&configuration, LimitMode::Strict)?;
        Ok(Self {
            hand,
            configuration,
            poses,
            attributes,
            intent,
        })
    }
}

/// One proposed robot grasp.
#[derive(Debug, Clone, Copy)]
pub struct ProposedGrasp<'a> {
    /// Its attributes `R`.
    pub attributes: &'a GraspAttributes,
    /// The robot configuration realising them.
    pub configuration: &'a HandConfiguration,
}

impl<'a> From<&'a Proposal> for ProposedGrasp<'a> {
    fn from(p: &'a Proposal) -> Self {
        Self {
            attributes: &p.attributes,
            configuration: &p.configuration,
        }
    }
}

/// Everything one feature sees for one proposal.
#[derive(Debug)]
pub struct FeatureInput<'a> {
    /// The operator's command.
    pub operator: &'a Operator<'a>,
    /// The robot hand.
    pub robot: &'a PreparedHand,
    /// The proposed grasp.
    pub grasp: ProposedGrasp<'a>,
    /// The robot's link poses for the grasp (object frame).
    pub robot_poses: &'a LinkPoses,
    /// The finger and joint mapping from the human hand to the robot hand.
    pub mapping: &'a HandMapping,
    /// Task models and object.
    pub environment: &'a Environment,
    /// A per-command memo of this feature: values computed from the command
    /// alone (e.g. the operator's rendered image), kept across the proposals
    /// of one command. Shared by the rows of a command, which may be
    /// computed on different threads
    /// ([`InterpretationLayer::compute_row`](crate::InterpretationLayer::compute_row)).
    pub memo: &'a OnceLock<Vec<f64>>,
}

pub(crate) fn check_robot_grasp(
    robot: &PreparedHand,
    grasp: &ProposedGrasp<'_>,
    index: usize,
) -> Result<LinkPoses> {
    if grasp.configuration.joints.len() != robot.hand.model.dof() {
        return Err(FeatureError::Mismatch {
            reason: format!(
                "proposal {index} has {} joint values, the robot hand `{}` has {}",
                grasp.configuration.joints.len(),
                robot.hand.name(),
                robot.hand.model.dof()
            ),
        });
    }
    Ok(robot
        .hand
        .link_poses(grasp.configuration, LimitMode::Clamp)?)
}
