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
//!    the object. And a grasp serves several tasks (*Move* takes any
//!    holding grasp): tasks fitted on the same grasps get the same model,
//!    and the intent strategy (eq. 9) cannot tell them apart. So each task
//!    keeps its **most specific** grasps, those serving the fewest tasks
//!    (the next fewest added while fewer than
//!    [`GroundedSettings::min_samples`] are kept), and of them its densest
//!    mode: the grasp with the
//!    most neighbours within [`GroundedSettings::mode_radius`] (attributes
//!    scaled by [`ROLL_SCALE`](prefgrasp_control::roll::ROLL_SCALE)) seeds a flat-kernel mean shift of that
//!    radius; the grasps within it are the task's samples. The other modes
//!    are reported ([`GroundedTask::held`] against
//!    [`GroundedTask::mode`]).
//! 4. The samples are the *executed* attributes, brought into the hand's
//!    attribute bounds (a finger may stop at contact more open than its
//!    closure 0; a plan cannot ask for that) (palm at contact, closures
//!    at contact): executing such a grasp as a plan reaches it again, so a
//!    plan at the model's mode is a grasp that held, and the features'
//!    task success of an executed grasp is measured on the same kind of
//!    grasp the model was fitted on.

use prefgrasp_control::prelude::{
    CupModels, GaussianParams, GaussianTaskModel, MimicWeightParams, MimicWeights, TaskSamples,
    TaskSet,
};
use prefgrasp_geometry::{GraspObject, PosedHand};
use prefgrasp_grasp::{
    GraspExecution, GraspSettings, ObjectMass, PhysicsObject, PhysicsSettings, ResistanceSettings,
    SampledGrasp, SamplerSettings, TaskPredicates, physics_hold, sample_grasps,
};
use std::sync::Arc;

use prefgrasp_control::feasible::project;
use prefgrasp_control::roll::RollLibrary;
use prefgrasp_kinematics::attributes::ATTRIBUTE_COUNT;
use prefgrasp_kinematics::{GraspAttributes, LimitMode, Vector, WorkspaceBox};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::execution::ExecutionSettings;
use crate::input::PreparedHand;

/// Settings of the grounded task models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundedSettings {
    /// The grasp sampler (its `floor` is set to the object's lowest point
    /// when `None`).
    pub sampler: SamplerSettings,
    /// The radius of a task's mode in scaled attributes ([`prefgrasp_control::roll::ROLL_SCALE`];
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
    /// per task, [`GaussianParams::default`] with the ridge
    /// [`GROUNDED_RIDGE`].
    fn default() -> Self {
        Self {
            sampler: SamplerSettings {
                target: 1_500,
                candidates: 200_000,
                ..SamplerSettings::default()
            },
            mode_radius: 1.5,
            min_samples: 10,
            params: GaussianParams::default().ridge(GROUNDED_RIDGE),
        }
    }
}

impl GroundedSettings {
    /// These settings with the sampler stopping at `target` held grasps,
    /// its budget raised to 200 candidates per grasp asked where that is
    /// more (the examples' `--target N`).
    pub fn with_target(mut self, target: usize) -> Self {
        self.sampler.target = target;
        self.sampler.candidates = self.sampler.candidates.max(200 * target);
        self
    }
}

/// One task's grounded samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundedTask {
    /// The task's name.
    pub name: String,
    /// Held grasps that satisfy the task's predicates.
    pub held: usize,
    /// Of them, the most specific ones (serving the fewest tasks, module
    /// docs).
    pub specific: usize,
    /// Of those, the grasps of the densest mode (the task's samples).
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
    /// Per task, the palm's forward axis of each sample (the roll,
    /// [`prefgrasp_control::roll`]).
    pub forwards: Vec<Vec<Vector>>,
    /// Per task, the counts.
    pub tasks: Vec<GroundedTask>,
    /// `M_r` fitted on `samples` (eq. 6-8).
    pub model: GaussianTaskModel,
    /// Candidates the sampler tried.
    pub candidates: usize,
    /// How the sampler executed its candidates and judged them (its
    /// [`SamplerSettings::grasp`] and [`SamplerSettings::resistance`]):
    /// [`GroundedTasks::physics_anchors`] executes and judges the same way.
    pub judged_by: (GraspSettings, ResistanceSettings),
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
        // the samples as the strategies can plan them: inside the hand's
        // attribute bounds (an executed finger may stop more open than its
        // closure 0)
        let bounds = robot.hand.attribute_bounds(&WorkspaceBox::default())?;
        let task_set = TaskSet::new(predicates.task_names())?;
        let mut samples = TaskSamples::new(task_set);
        let mut tasks = Vec::new();
        let mut all_members = Vec::new();
        for (t, rule) in predicates.tasks.iter().enumerate() {
            let served: Vec<usize> = (0..run.grasps.len()).filter(|&i| labels[i][t]).collect();
            let index = most_specific(&served, &labels, settings.min_samples);
            let members: Vec<[f64; ATTRIBUTE_COUNT]> = index
                .iter()
                .map(|&i| project(run.grasps[i].attributes.as_array(), &bounds))
                .collect();
            let mode = densest_mode(&members, settings.mode_radius);
            if mode.len() < settings.min_samples {
                return Err(FeatureError::Grounding {
                    reason: format!(
                        "task `{}`: {} of {} held grasps satisfy its predicates and {} form its densest mode, \
                         fewer than {} (candidates {}; raise the sampler's target or budget)",
                        rule.name,
                        served.len(),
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
                held: served.len(),
                specific: members.len(),
                mode: mode.len(),
            });
        }
        let model = settings.params.fit(&samples)?;
        let forwards = all_members
            .iter()
            .map(|m: &Vec<usize>| {
                m.iter()
                    .map(|&i| {
                        robot
                            .hand
                            .palm_forward(&run.grasps[i].executed.configuration)
                    })
                    .collect::<std::result::Result<Vec<_>, _>>()
            })
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok(Self {
            grasps: run.grasps,
            labels,
            samples,
            members: all_members,
            forwards,
            tasks,
            model,
            candidates: run.candidates,
            judged_by: (settings.sampler.grasp, settings.sampler.resistance),
        })
    }

    /// Per task, the anchor C1's plateau pull heads for
    /// ([`RollLibrary::with_anchors_at`]): of the task's samples, nearest
    /// the task's mean first ([`RollLibrary::nearest_the_mean`]), the first
    /// of at most `tries` that holds by both verdicts, the analytic wrench
    /// resistance and the physics hold test ([`physics_hold`]: squeezed,
    /// then the weight along each of the six directions), when executed
    /// **as C1 proposes it**: the sample's
    /// attributes as a plan, with its own roll, executed by the default
    /// grasping execution ([`ExecutionSettings::default`]) with the
    /// sampler's contact patches and force budget
    /// ([`GroundedTasks::judged_by`]). `None` for a
    /// task none of whose `tries` nearest held.
    ///
    /// Why: the sampler keeps grasps by the analytic verdict, which has no
    /// joint torques and no dynamics, and a sample's attributes executed as
    /// a plan need not reach the sample's grasp again (the sample began at
    /// a preshape and a standoff; the plan starts at contact). On the
    /// 2-finger hand the medoid of a task held as sampled and turned out
    /// of the fingers as C1 executed it (issue 31), and C1 proposes its
    /// anchor for every command of the task.
    ///
    /// # Errors
    /// The execution's and the physics test's errors (a scene they cannot
    /// build).
    pub fn physics_anchors(
        &self,
        robot: &PreparedHand,
        object: &GraspObject,
        physics: &PhysicsObject,
        settings: &PhysicsSettings,
        tries: usize,
    ) -> Result<Vec<Option<usize>>> {
        let mut execution = ExecutionSettings::default();
        execution.grasp.patch_points = self.judged_by.0.patch_points;
        let mut anchors = Vec::with_capacity(self.members.len());
        for t in 0..self.members.len() {
            let mut found = None;
            for j in RollLibrary::nearest_the_mean(self.samples.samples(t))
                .into_iter()
                .take(tries)
            {
                let attributes =
                    GraspAttributes::from_array_normalised(self.samples.samples(t)[j])?;
                let planned = robot.hand.configuration_from_attributes(
                    &attributes,
                    self.forwards[t][j],
                    LimitMode::Clamp,
                )?;
                let e = GraspExecution::new(
                    &robot.hand,
                    &robot.shapes,
                    object.into(),
                    &planned,
                    &execution.grasp,
                )?
                .run()?;
                let analytic = e.wrench_resistance_if_held(
                    &robot.hand,
                    object,
                    physics.mass(),
                    &self.judged_by.1,
                )?;
                if analytic.is_none() {
                    continue;
                }
                let h = physics_hold(
                    &robot.hand.model,
                    &robot.shapes,
                    physics,
                    &e.configuration,
                    &e.squeeze_target,
                    settings,
                )?;
                if h.holds() {
                    found = Some(j);
                    break;
                }
            }
            anchors.push(found);
        }
        Ok(anchors)
    }

    /// The cup models with this task model as `M_r`, `operator` (e.g. the
    /// built-in one's) as the intent model `M`, the mimic weights
    /// (eq. 12-13) from both sample pools, and the samples' rolls for C1
    /// and C3.
    ///
    /// # Errors
    /// The mimic weights' errors.
    pub fn models(&self, operator: &TaskSamples, intent: &GaussianTaskModel) -> Result<CupModels> {
        self.models_with_anchors(operator, intent, None)
    }

    /// [`GroundedTasks::models`] with each task's anchor (C1's pull) at
    /// `anchors[t]`, an index into the task's samples, e.g. from
    /// [`GroundedTasks::physics_anchors`]; `None` takes each task's sample
    /// nearest its mean ([`RollLibrary::nearest_the_mean`]), as
    /// [`GroundedTasks::models`] does.
    ///
    /// # Errors
    /// The mimic weights' errors; [`FeatureError::Grounding`] for an anchor
    /// index outside its task's samples or a count unlike the tasks'.
    pub fn models_with_anchors(
        &self,
        operator: &TaskSamples,
        intent: &GaussianTaskModel,
        anchors: Option<&[usize]>,
    ) -> Result<CupModels> {
        let per_task: Vec<&[[f64; ATTRIBUTE_COUNT]]> = (0..self.samples.tasks().len())
            .map(|t| self.samples.samples(t))
            .collect();
        let mut rolls = RollLibrary::of_tasks(
            &self.samples,
            self.forwards.iter().flatten().copied().collect(),
        )?;
        if let Some(index) = anchors {
            if index.len() != per_task.len()
                || index.iter().zip(&per_task).any(|(&i, t)| i >= t.len())
            {
                return Err(FeatureError::Grounding {
                    reason: format!(
                        "anchors {index:?} do not index the tasks' samples (counts {:?})",
                        per_task.iter().map(|t| t.len()).collect::<Vec<_>>()
                    ),
                });
            }
            rolls = rolls.with_anchors_at(&per_task, index);
        }
        Ok(CupModels {
            robot: self.model.clone(),
            intent: intent.clone(),
            weights: MimicWeights::from_samples(
                &self.samples,
                operator,
                MimicWeightParams::default(),
            )?,
            rolls: Some(Arc::new(rolls)),
        })
    }
}

/// Of the grasps `served` (indices into `labels`), those serving the fewest
/// tasks, with the next fewest added while fewer than `min` are kept.
fn most_specific(served: &[usize], labels: &[Vec<bool>], min: usize) -> Vec<usize> {
    let count = |i: usize| labels[i].iter().filter(|&&l| l).count();
    let Some(fewest) = served.iter().map(|&i| count(i)).min() else {
        return Vec::new();
    };
    let most = labels.first().map_or(0, Vec::len);
    let mut k = fewest;
    loop {
        let kept: Vec<usize> = served.iter().copied().filter(|&i| count(i) <= k).collect();
        if kept.len() >= min || k >= most {
            return kept;
        }
        k += 1;
    }
}

/// The object's lowest point (object frame z): where it stands.
pub fn lowest_point(object: &GraspObject) -> f64 {
    match object {
        GraspObject::Cup(_) => 0.0,
        GraspObject::Mesh(m) => m.mesh().aabb().0.z,
    }
}

use prefgrasp_control::cup::GROUNDED_RIDGE;
use prefgrasp_control::roll::scaled_distance;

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
    let mut members = within(&points[seed]);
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
        members = next;
    }
    members
}
