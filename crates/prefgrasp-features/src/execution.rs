//! The stage between the strategies and the features: every proposal is
//! executed on the object (the grasp the robot actually reaches) and its
//! quality measured (DESIGN decision 9).
//!
//! A strategy plans a grasp in attribute space; nothing in the programs of
//! eq. 9, 11 and 14 keeps the hand out of the cup or puts its fingers on
//! it. [`ExecutedProposal`] keeps the plan, the executed configuration and
//! attributes, the execution's report, the squeeze target and the grasp
//! quality; the features are computed on the executed grasp unless
//! [`FeatureGrasp::Planned`] asks for the paper's literal planned-grasp
//! features.
//!
//! The execution is [`ExecutionMethod::Grasp`] by default (third wave,
//! issue 30: approach to contact, close every finger to contact, squeeze;
//! [`prefgrasp_grasp::execute_grasp`]); the second wave's
//! [`ExecutionMethod::Settle`] (back the palm off, stop each finger at its
//! planned closure) stays for comparison.

use prefgrasp_control::feasible::project;
use prefgrasp_control::prelude::Proposal;
use prefgrasp_grasp::{
    GraspExecution, GraspQuality, GraspSettings, QualitySettings, SettleMemory, SettleReport,
    SettleSettings, object_grasp_quality, settle_remembering,
};
use prefgrasp_kinematics::{GraspAttributes, HandConfiguration, LimitMode, WorkspaceBox};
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

/// How a plan is executed on the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExecutionMethod {
    /// Approach to contact, close every finger to contact, squeeze
    /// ([`prefgrasp_grasp::execute_grasp`]; issue 30).
    #[default]
    Grasp,
    /// The second wave's settling: the palm backs off until clear, each
    /// finger stops at its planned closure ([`prefgrasp_grasp::settle()`]).
    Settle,
}

impl ExecutionMethod {
    /// `"grasp"` or `"settle"` (as in files and messages).
    pub fn name(self) -> &'static str {
        match self {
            ExecutionMethod::Grasp => "grasp",
            ExecutionMethod::Settle => "settle",
        }
    }

    /// What a settings file written before the method existed meant:
    /// settling (so an older model file keeps computing its features as it
    /// was trained).
    fn before_it_existed() -> Self {
        ExecutionMethod::Settle
    }
}

/// How proposals are executed and which grasp features see.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExecutionSettings {
    /// How plans are executed (absent in a file written before issue 30:
    /// [`ExecutionMethod::Settle`], what such a file meant).
    #[serde(default = "ExecutionMethod::before_it_existed")]
    pub method: ExecutionMethod,
    /// The grasping execution ([`ExecutionMethod::Grasp`]).
    #[serde(default = "quiet_grasp")]
    pub grasp: GraspSettings,
    /// Settling ([`ExecutionMethod::Settle`]).
    pub settle: SettleSettings,
    /// Grasp quality.
    pub quality: QualitySettings,
    /// Which grasp the features are computed on.
    pub features_on: FeatureGrasp,
}

/// [`GraspSettings::default`] without measuring the plan's penetration.
fn quiet_grasp() -> GraspSettings {
    GraspSettings {
        measure_plan: false,
        ..GraspSettings::default()
    }
}

impl Default for ExecutionSettings {
    /// The grasping execution, [`GraspSettings::default`] and
    /// [`SettleSettings::default`] without measuring the plan's penetration
    /// (a diagnostic about as costly as the execution; turn
    /// `grasp.measure_plan` or `settle.measure_plan` on to report it),
    /// [`QualitySettings::default`], features on the executed grasp.
    fn default() -> Self {
        Self {
            method: ExecutionMethod::Grasp,
            grasp: quiet_grasp(),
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
        self.grasp.validate()?;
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
    /// closures reduced to contact), brought into the hand's attribute
    /// bounds of the default workspace as a plan could ask for them
    /// ([`prefgrasp_control::feasible::project`]: a finger stopped at
    /// contact more open than its closure 0 reads as closure 0).
    pub attributes: GraspAttributes,
    /// The configuration the hand reaches.
    pub configuration: HandConfiguration,
    /// The joint-space target past contact a position-controlled hand is
    /// commanded to hold the object with (one value per joint of the
    /// configuration; [`ExecutionMethod::Settle`] and files written before
    /// issue 30: the configuration's joints, no squeeze).
    #[serde(default)]
    pub squeeze_target: Vec<f64>,
    /// What the execution did (palm retreat, per-finger contact, depth).
    pub settle: SettleReport,
    /// Force closure and ε of the executed contacts.
    pub quality: GraspQuality,
}

impl ExecutedProposal {
    /// Executes a proposal of `robot` on the environment's object and
    /// measures the executed grasp's quality.
    ///
    /// # Errors
    /// The errors of [`prefgrasp_grasp::execute_grasp`] or [`settle()`](prefgrasp_grasp::settle())
    /// and [`object_grasp_quality`], and the kinematics errors of the
    /// executed attributes.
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
    /// ([`prefgrasp_grasp::settle_warm`]; `None` settles cold; the grasping
    /// execution starts its back-off search at the previous retreat).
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
    /// is not changed. The grasping execution takes the memory's palm
    /// retreat as the start of its back-off search
    /// ([`GraspExecution::retreat_hint`]: the same tolerance of contact,
    /// fewer queries, not the same point to the bit) and returns its own.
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
        let (configuration, squeeze_target, report, memory) = match settings.method {
            ExecutionMethod::Settle => {
                let (s, memory) = settle_remembering(
                    &robot.hand,
                    &robot.shapes,
                    &environment.object,
                    &planned.configuration,
                    &settings.settle,
                    memory,
                )?;
                let squeeze = s.configuration.joints.clone();
                (s.configuration, squeeze, s.report, memory)
            }
            ExecutionMethod::Grasp => {
                let g = GraspExecution::new(
                    &robot.hand,
                    &robot.shapes,
                    (&environment.object).into(),
                    &planned.configuration,
                    &settings.grasp,
                )?
                .retreat_hint(memory.and_then(SettleMemory::palm_retreat))
                .run()?;
                let memory = SettleMemory::from(&g.report);
                (g.configuration, g.squeeze_target, g.report, memory)
            }
        };
        let quality =
            object_grasp_quality(&environment.object, &report.contacts, &settings.quality)?;
        // as a plan can ask for them (the task models are fitted on such
        // attributes, `crate::grounded`): a finger stopped at contact may be
        // more open than its closure 0, and the posterior of eq. 6 outside
        // the fitted closures is not the task's (issue 31: a Use grasp
        // executed to closures -0.06 read as Hand Over)
        let raw = robot
            .hand
            .attributes_with(&configuration, LimitMode::Clamp)?;
        let bounds = robot.hand.attribute_bounds(&WorkspaceBox::default())?;
        let attributes = GraspAttributes::from_array_normalised(project(raw.as_array(), &bounds))?;
        Ok((
            Self {
                planned,
                attributes,
                configuration,
                squeeze_target,
                settle: report,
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
