//! The stage between the strategies and the features: every proposal is
//! settled on the object (the grasp the robot actually reaches) and its
//! quality measured (DESIGN decision 9).
//!
//! A strategy plans a grasp in attribute space; nothing in the programs of
//! eq. 9, 11 and 14 keeps the hand out of the cup. [`ExecutedProposal`]
//! keeps the plan, the executed configuration and attributes, the settle
//! report and the grasp quality; the features are computed on the executed
//! grasp unless [`FeatureGrasp::Planned`] asks for the paper's literal
//! planned-grasp features.

use prefgrasp_control::prelude::Proposal;
use prefgrasp_grasp::{
    GraspQuality, QualitySettings, SettleMemory, SettleReport, SettleSettings,
    object_grasp_quality, settle_remembering,
};
use prefgrasp_kinematics::{GraspAttributes, HandConfiguration, LimitMode};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::input::{Environment, PreparedHand, ProposedGrasp};

/// Which grasp the features are computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureGrasp {
    /// The executed grasp: the plan settled on the object.
    #[default]
    Executed,
    /// The planned grasp, as the paper computes features (the hand may pass
    /// through the object).
    Planned,
}

impl FeatureGrasp {
    /// `"executed"` or `"planned"` (as in files and messages).
    pub fn name(self) -> &'static str {
        match self {
            FeatureGrasp::Executed => "executed",
            FeatureGrasp::Planned => "planned",
        }
    }
}

/// How proposals are executed and which grasp features see.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExecutionSettings {
    /// Settling.
    pub settle: SettleSettings,
    /// Grasp quality.
    pub quality: QualitySettings,
    /// Which grasp the features are computed on.
    pub features_on: FeatureGrasp,
}

impl Default for ExecutionSettings {
    /// [`SettleSettings::default`] without measuring the plan's penetration
    /// (a diagnostic about as costly as settling; turn
    /// `settle.measure_plan` on to report it), [`QualitySettings::default`],
    /// features on the executed grasp.
    fn default() -> Self {
        Self {
            settle: SettleSettings {
                measure_plan: false,
                ..SettleSettings::default()
            },
            quality: QualitySettings::default(),
            features_on: FeatureGrasp::Executed,
        }
    }
}

impl ExecutionSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// The grasp crate's [`prefgrasp_grasp::GraspError::InvalidSetting`].
    pub fn validate(&self) -> Result<()> {
        self.settle.validate()?;
        self.quality.validate()?;
        Ok(())
    }
}

/// A proposal and its execution: planned and executed grasp, how settling
/// went, and the executed grasp's quality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecutedProposal {
    /// The strategy's proposal (planned attributes and configuration, solve
    /// report).
    pub planned: Proposal,
    /// The attributes of the executed grasp (palm moved by the retreat,
    /// closures reduced to contact).
    pub attributes: GraspAttributes,
    /// The configuration the hand reaches.
    pub configuration: HandConfiguration,
    /// What settling did.
    pub settle: SettleReport,
    /// Force closure and ε of the executed contacts.
    pub quality: GraspQuality,
}

impl ExecutedProposal {
    /// Settles a proposal of `robot` on the environment's object and measures
    /// the executed grasp's quality.
    ///
    /// # Errors
    /// The geometry errors of [`settle()`](prefgrasp_grasp::settle()) and [`object_grasp_quality`], and the
    /// kinematics errors of the executed attributes.
    pub fn execute(
        planned: Proposal,
        robot: &PreparedHand,
        environment: &Environment,
        settings: &ExecutionSettings,
    ) -> Result<Self> {
        Self::execute_near(planned, robot, environment, settings, None)
    }

    /// [`ExecutedProposal::execute`] warm-started from the settle of a
    /// nearby plan, e.g. the same strategy's in the previous control cycle
    /// ([`prefgrasp_grasp::settle_warm`]; `None` settles cold).
    ///
    /// # Errors
    /// As [`ExecutedProposal::execute`].
    pub fn execute_near(
        planned: Proposal,
        robot: &PreparedHand,
        environment: &Environment,
        settings: &ExecutionSettings,
        previous: Option<&SettleReport>,
    ) -> Result<Self> {
        let memory = previous.map(SettleMemory::from);
        Ok(Self::execute_remembering(planned, robot, environment, settings, memory.as_ref())?.0)
    }

    /// [`ExecutedProposal::execute_near`] from the memory of the same
    /// strategy's previous settle ([`settle_remembering`]: the same
    /// result as from its report, with the open-out scan's certified
    /// answers reused), returning the memory for the next cycle. `memory`
    /// is not changed.
    ///
    /// # Errors
    /// As [`ExecutedProposal::execute`].
    pub fn execute_remembering(
        planned: Proposal,
        robot: &PreparedHand,
        environment: &Environment,
        settings: &ExecutionSettings,
        memory: Option<&SettleMemory>,
    ) -> Result<(Self, SettleMemory)> {
        let (s, memory) = settle_remembering(
            &robot.hand,
            &robot.shapes,
            &environment.object,
            &planned.configuration,
            &settings.settle,
            memory,
        )?;
        let quality =
            object_grasp_quality(&environment.object, &s.report.contacts, &settings.quality)?;
        let attributes = robot
            .hand
            .attributes_with(&s.configuration, LimitMode::Clamp)?;
        Ok((
            Self {
                planned,
                attributes,
                configuration: s.configuration,
                settle: s.report,
                quality,
            },
            memory,
        ))
    }

    /// The strategy's name.
    pub fn strategy(&self) -> &str {
        &self.planned.strategy
    }

    /// The grasp features are computed on.
    pub fn feature_grasp(&self, on: FeatureGrasp) -> ProposedGrasp<'_> {
        match on {
            FeatureGrasp::Executed => ProposedGrasp {
                attributes: &self.attributes,
                configuration: &self.configuration,
            },
            FeatureGrasp::Planned => ProposedGrasp::from(&self.planned),
        }
    }
}
