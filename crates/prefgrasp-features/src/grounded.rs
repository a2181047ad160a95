//! Task models grounded in grasps the hand can take (issue 31): the robot
//! task model `M_r` (eq. 6-8) fitted on the hand's own sampled holding
//! grasps, labelled by task predicates, instead of on hand-written
//! distributions.
//!
//! 1. [`prefgrasp_grasp::sample_grasps`] samples holding grasps of the hand
//!    on the object (executed to contact, the six-direction wrench
//!    resistance; the object standing on a table at its lowest point).
//! 2. Each held grasp is labelled with the tasks whose predicates it
//!    satisfies ([`TaskPredicates`]; a grasp may serve several).
//! 3. Eq. 7 fits **one** Gaussian per task (DESIGN decision 2), and a
//!    task's grasps are usually several modes (side grasps all around the
//!    body, top grasps): a Gaussian over all of them puts its mean inside
//!    the object. So each task keeps its densest mode: the grasp with the
//!    most neighbours within [`GroundedSettings::mode_radius`] (attributes
//!    scaled by [`MODE_SCALE`]) seeds a flat-kernel mean shift of that
//!    radius; the grasps within it are the task's samples. The other modes
//!    are reported ([`GroundedTask::held`] against
//!    [`GroundedTask::mode`]).
//! 4. The samples are the *executed* attributes (palm at contact, closures
//!    at contact): executing such a grasp as a plan reaches it again, so a
//!    plan at the model's mode is a grasp that held, and the features'
//!    task success of an executed grasp is measured on the same kind of
//!    grasp the model was fitted on.

use prefgrasp_control::prelude::{
    CupModels, GaussianParams, GaussianTaskModel, MimicWeightParams, MimicWeights, TaskSamples,
    TaskSet,
};
use prefgrasp_geometry::{GraspObject, PosedHand};
use prefgrasp_grasp::{ObjectMass, SampledGrasp, SamplerSettings, TaskPredicates, sample_grasps};
use prefgrasp_kinematics::LimitMode;
use prefgrasp_kinematics::attributes::ATTRIBUTE_COUNT;
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::input::PreparedHand;

/// The scale of each attribute in the mode search: palm direction 0.25
/// (about 14°), palm centre 2 cm, closures 0.2.
pub const MODE_SCALE: [f64; ATTRIBUTE_COUNT] = [0.25, 0.25, 0.25, 0.02, 0.02, 0.02, 0.2, 0.2, 0.2];

/// Settings of the grounded task models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundedSettings {
    /// The grasp sampler (its `floor` is set to the object's lowest point
    /// when `None`).
    pub sampler: SamplerSettings,
    /// The radius of a task's mode in scaled attributes ([`MODE_SCALE`];
    /// finite, positive).
    pub mode_radius: f64,
    /// The fewest grasps a task's mode must hold (`>= 2`).
    pub min_samples: usize,
    /// The Gaussian fit (eq. 7-8).
    pub params: GaussianParams,
}

impl Default for GroundedSettings {
    /// [`SamplerSettings::default`] with a target of 1 500 held grasps and a
    /// budget of 200 000 candidates, mode radius 1.5, at least 10 grasps
    /// per task, [`GaussianParams::default`].
    fn default() -> Self {
        Self {
            sampler: SamplerSettings {
                target: 1_500,
                candidates: 200_000,
                ..SamplerSettings::default()
            },
            mode_radius: 1.5,
            min_samples: 10,
            params: GaussianParams::default(),
        }
    }
}

/// One task's grounded samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundedTask {
    /// The task's name.
    pub name: String,
    /// Held grasps that satisfy the task's predicates.
    pub held: usize,
    /// Of them, the grasps of the densest mode (the task's samples).
    pub mode: usize,
}

/// Grounded task models of one hand on one object.
#[derive(Debug, Clone)]
pub struct GroundedTasks {
    /// The held grasps, in candidate order.
    pub grasps: Vec<SampledGrasp>,
    /// Per held grasp, the tasks whose predicates it satisfies.
    pub labels: Vec<Vec<bool>>,
    /// The samples each task model was fitted on (executed attributes).
    pub samples: TaskSamples,
    /// Per task, the indices into `grasps` of its samples, in the order of
    /// `samples`.
    pub members: Vec<Vec<usize>>,
    /// Per task, the counts.
    pub tasks: Vec<GroundedTask>,
    /// `M_r` fitted on `samples` (eq. 6-8).
    pub model: GaussianTaskModel,
    /// Candidates the sampler tried.
    pub candidates: usize,
}

impl GroundedTasks {
    /// Samples `robot`'s holding grasps on `object` (mass properties
    /// `mass`), labels them by `predicates` and fits the task model (module
    /// docs).
    ///
    /// # Errors
    /// [`FeatureError::Grounding`] when a task has fewer than
    /// [`GroundedSettings::min_samples`] grasps (with the counts); the
    /// sampler's and the fit's errors.
    pub fn sample(
        robot: &PreparedHand,
        object: &GraspObject,
        mass: &ObjectMass,
        predicates: &TaskPredicates,
        settings: &GroundedSettings,
    ) -> Result<Self> {
        predicates.validate()?;
        if !(settings.mode_radius.is_finite() && settings.mode_radius > 0.0)
            || settings.min_samples < 2
        {
            return Err(FeatureError::Grounding {
                reason: format!(
                    "mode_radius {} must be finite and positive, min_samples {} at least 2",
                    settings.mode_radius, settings.min_samples
                ),
            });
        }
        let mut sampler = settings.sampler;
        if sampler.floor.is_none() {
            sampler.floor = Some(lowest_point(object));
        }
        let run = sample_grasps(&robot.hand, &robot.shapes, object, mass, &sampler)?;
        let labels = run
            .grasps
            .iter()
            .map(|g| {
                let posed = PosedHand::from_configuration(
                    &robot.hand,
                    &robot.shapes,
                    &g.executed.configuration,
                    LimitMode::Clamp,
                )?;
                Ok(predicates.tasks_served(&posed, &g.executed.report.contacts)?)
            })
            .collect::<Result<Vec<_>>>()?;
        let task_set = TaskSet::new(predicates.task_names())?;
        let mut samples = TaskSamples::new(task_set);
        let mut tasks = Vec::new();
        let mut all_members = Vec::new();
        for (t, rule) in predicates.tasks.iter().enumerate() {
            let index: Vec<usize> = (0..run.grasps.len()).filter(|&i| labels[i][t]).collect();
            let members: Vec<[f64; ATTRIBUTE_COUNT]> = index
                .iter()
                .map(|&i| *run.grasps[i].attributes.as_array())
                .collect();
            let mode = densest_mode(&members, settings.mode_radius);
            if mode.len() < settings.min_samples {
                return Err(FeatureError::Grounding {
                    reason: format!(
                        "task `{}`: {} of {} held grasps satisfy its predicates and {} form its densest mode, \
                         fewer than {} (candidates {}; raise the sampler's target or budget)",
                        rule.name,
                        members.len(),
                        run.grasps.len(),
                        mode.len(),
                        settings.min_samples,
                        run.candidates
                    ),
                });
            }
            for &i in &mode {
                samples.push(t, &members[i])?;
            }
            all_members.push(mode.iter().map(|&i| index[i]).collect());
            tasks.push(GroundedTask {
                name: rule.name.clone(),
                held: members.len(),
                mode: mode.len(),
            });
        }
        let model = settings.params.fit(&samples)?;
        Ok(Self {
            grasps: run.grasps,
            labels,
            samples,
            members: all_members,
            tasks,
            model,
            candidates: run.candidates,
        })
    }

    /// The cup models with this task model as `M_r`, `operator` (e.g. the
    /// built-in one's) as the intent model `M`, and the mimic weights
    /// (eq. 12-13) from both sample pools.
    ///
    /// # Errors
    /// The mimic weights' errors.
    pub fn models(&self, operator: &TaskSamples, intent: &GaussianTaskModel) -> Result<CupModels> {
        Ok(CupModels {
            robot: self.model.clone(),
            intent: intent.clone(),
            weights: MimicWeights::from_samples(
                &self.samples,
                operator,
                MimicWeightParams::default(),
            )?,
        })
    }
}

/// The object's lowest point (object frame z): where it stands.
pub fn lowest_point(object: &GraspObject) -> f64 {
    match object {
        GraspObject::Cup(_) => 0.0,
        GraspObject::Mesh(m) => m.mesh().aabb().0.z,
    }
}

fn scaled_distance(a: &[f64; ATTRIBUTE_COUNT], b: &[f64; ATTRIBUTE_COUNT]) -> f64 {
    a.iter()
        .zip(b)
        .zip(&MODE_SCALE)
        .map(|((x, y), s)| ((x - y) / s).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The indices of the densest mode of `points` (module docs, step 3): the
/// point with the most neighbours within `radius` (ties to the first)
/// seeds a flat-kernel mean shift of that radius (at most 20 steps); the
/// points within the radius of its end.
pub fn densest_mode(points: &[[f64; ATTRIBUTE_COUNT]], radius: f64) -> Vec<usize> {
    if points.is_empty() {
        return Vec::new();
    }
    let within = |c: &[f64; ATTRIBUTE_COUNT]| -> Vec<usize> {
        (0..points.len())
            .filter(|&j| scaled_distance(c, &points[j]) <= radius)
            .collect()
    };
    let mut seed = 0;
    let mut best = 0;
    for (i, p) in points.iter().enumerate() {
        let n = points
            .iter()
            .filter(|q| scaled_distance(p, q) <= radius)
            .count();
        if n > best {
            best = n;
            seed = i;
        }
    }
    let mut centre = points[seed];
    let mut members = within(&centre);
    for _ in 0..20 {
        let mut mean = [0.0; ATTRIBUTE_COUNT];
        for &j in &members {
            for (m, x) in mean.iter_mut().zip(&points[j]) {
                *m += x / members.len() as f64;
            }
        }
        let next = within(&mean);
        if next.is_empty() || next == members {
            break;
        }
        centre = mean;
        members = next;
    }
    let _ = centre;
    members
}
