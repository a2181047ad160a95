//! Built-in task data for the cup: seeded, reproducible distributions of
//! good robot grasps and of operator (human) grasps per task.
//!
//! The paper's data is not public; these distributions stand in for it and
//! also drive the simulated study. All positions are in the object frame
//! (cup at the origin, z up, handle along [`Cup::handle_azimuth`]); the palm
//! direction points out of the palm toward the object. Angles are radians,
//! lengths metres; `N(m, s)` is a normal draw, closures are clamped to
//! `[0, 1]`. `h` is the cup height, `ψ` the handle azimuth.
//!
//! **Robot grasps** (what the robot knows to be good; the standoff is the
//! palm centre's distance outside the body surface, 2.5 cm):
//!
//! | task | grasp |
//! |---|---|
//! | Use | side grasp of the body 90° from the handle (azimuth `N(ψ - π/2, 0.3)`), low on the body (`z ~ N(0.4h, 0.08h)`) so the rim stays free for drinking and the handle stays free; palm horizontal (`tilt ~ N(0, 0.1)`); closures `N(0.75, 0.05)` (wrapped) |
//! | Move | any stable grasp: 70 % top grasp (palm down over the opening, centre `N(0, 0.008)` in x, y, 3 cm above the rim), 30 % side grasp at any azimuth at mid height; closures `N(0.6, 0.06)` / `N(0.7, 0.06)` |
//! | HandOver | side grasp opposite the handle (azimuth `N(ψ + π, 0.25)`), so the handle is free and points away from the robot toward the receiver; high on the body (`z ~ N(0.7h, 0.08h)`), palm tilted down (`N(0.3, 0.1)`); light closures `N(0.55, 0.05)` |
//!
//! **Human grasps** (operator habits, standoff 2 cm):
//!
//! | task | habit (share) | grasp |
//! |---|---|---|
//! | Use | `handle` (0.6) | through the handle (azimuth `N(ψ, 0.1)`, at the handle's height and reach); thumb 0.5, index and middle 0.85 |
//! | Use | `body` (0.4) | side grasp of the body, azimuth `N(ψ - π/2, 0.4)`, mid height; closures 0.7 |
//! | Move | `top` (0.5) | top grasp over the opening; closures 0.6 |
//! | Move | `side` (0.5) | side grasp at any azimuth, mid height; closures 0.7 |
//! | HandOver | `rim` (0.6) | pinch of the rim from above on the side opposite the handle, palm tilted toward the cup; thumb 0.45, index 0.5, middle 0.35 |
//! | HandOver | `body` (0.4) | side grasp opposite the handle, high; closures 0.6 |
//!
//! Every closure gets `N(0, 0.05)` noise, every position `N(0, 0.005)`.

use std::f64::consts::PI;
use std::sync::Arc;

use prefgrasp_geometry::Cup;
use prefgrasp_kinematics::builtin::BuiltinHand;
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};
use rand::rngs::StdRng;
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result};
use crate::gaussian::{Attr, GaussianParams, GaussianTaskModel, TaskSamples};
use crate::kl::{MimicWeightParams, MimicWeights};
use crate::roll::RollLibrary;
use crate::solver::SqpSettings;
use crate::strategy::{
    DEFAULT_PLATEAU_TOLERANCE, HybridStrategy, IntentStrategy, MimicStrategy, Strategy,
};
use crate::task::TaskSet;

/// Index of Use in [`TaskSet::cup`].
pub const USE_TASK: usize = 0;
/// Index of Move in [`TaskSet::cup`].
pub const MOVE_TASK: usize = 1;
/// Index of HandOver in [`TaskSet::cup`].
pub const HAND_OVER_TASK: usize = 2;

fn normal<R: Rng + ?Sized>(rng: &mut R, mean: f64, std: f64) -> f64 {
    // std > 0 always here; fall back to the mean otherwise.
    Normal::new(mean, std).map_or(mean, |n| n.sample(rng))
}

/// The task data of one cup.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CupTaskData {
    /// The cup.
    pub cup: Cup,
    /// Robot palm standoff outside the body surface (m).
    pub robot_standoff: f64,
    /// Human palm standoff outside the body surface (m).
    pub human_standoff: f64,
}

impl Default for CupTaskData {
    fn default() -> Self {
        Self {
            cup: Cup::default(),
            robot_standoff: 0.025,
            human_standoff: 0.02,
        }
    }
}

/// A sampled grasp before it is turned into attributes.
struct Draft {
    dir: Vector,
    centre: Vector,
    closures: [f64; 3],
    forward: Vector,
}

impl Draft {
    fn attributes(&self) -> Result<GraspAttributes> {
        let c = self.closures.map(|v| v.clamp(0.0, 1.0));
        Ok(GraspAttributes::new(self.dir.normalize(), self.centre, c)?)
    }
}

/// An operator command sampled from the human task distributions.
#[derive(Debug, Clone, PartialEq)]
pub struct HumanCommand {
    /// The task the operator means (index into [`TaskSet::cup`]).
    pub task: usize,
    /// The habit mode it came from (`handle`, `body`, `top`, ...).
    pub habit: &'static str,
    /// The operator's grasp attributes `H` (of `configuration`).
    pub attributes: GraspAttributes,
    /// The operator's palm forward direction (the forward hint to pass on).
    pub forward: Vector,
    /// A configuration of the human hand realising the grasp.
    pub configuration: HandConfiguration,
}

impl HumanCommand {
    /// The command of grasp attributes `attributes` realised on the human
    /// hand `hand`: [`Hand::configuration_from_attributes`] with the palm's
    /// forward axis `forward` (closures clamped to the finger limits), the
    /// command's attributes and forward axis read back from the
    /// configuration.
    ///
    /// # Errors
    /// Kinematics errors (a zero or non-finite `forward`, one parallel to
    /// the palm direction).
    pub fn realise(
        hand: &Hand,
        task: usize,
        habit: &'static str,
        attributes: &GraspAttributes,
        forward: Vector,
    ) -> Result<Self> {
        let configuration =
            hand.configuration_from_attributes(attributes, forward, LimitMode::Clamp)?;
        Ok(Self {
            task,
            habit,
            attributes: hand.attributes_with(&configuration, LimitMode::Clamp)?,
            forward: hand.palm_forward(&configuration)?,
            configuration,
        })
    }
}

impl CupTaskData {
    /// The tasks: Use, Move, HandOver.
    pub fn tasks(&self) -> TaskSet {
        TaskSet::cup()
    }

    /// The habit modes of the human grasps of `task`, with their shares.
    pub fn habits(task: usize) -> &'static [(&'static str, f64)] {
        match task {
            USE_TASK => &[("handle", 0.6), ("body", 0.4)],
            MOVE_TASK => &[("top", 0.5), ("side", 0.5)],
            HAND_OVER_TASK => &[("rim", 0.6), ("body", 0.4)],
            _ => &[],
        }
    }

    fn check_task(task: usize) -> Result<()> {
        if task > HAND_OVER_TASK {
            return Err(ControlError::UnknownTask {
                task: format!("#{task}"),
            });
        }
        Ok(())
    }

    /// A side grasp at azimuth `phi`, height `z`, radial distance `r`, palm
    /// tilted down by `tilt`.
    fn side<R: Rng + ?Sized>(&self, phi: f64, z: f64, r: f64, tilt: f64, rng: &mut R) -> Draft {
        let (s, c) = phi.sin_cos();
        let centre = Vector::new(
            r * c + normal(rng, 0.0, 0.005),
            r * s + normal(rng, 0.0, 0.005),
            z + normal(rng, 0.0, 0.005),
        );
        let dir = Vector::new(-c * tilt.cos(), -s * tilt.cos(), -tilt.sin());
        Draft {
            dir,
            centre,
            closures: [0.0; 3],
            forward: Vector::new(-s, c, 0.0),
        }
    }

    fn top<R: Rng + ?Sized>(&self, rng: &mut R, standoff: f64) -> Draft {
        let centre = Vector::new(
            normal(rng, 0.0, 0.008),
            normal(rng, 0.0, 0.008),
            self.cup.height + standoff + normal(rng, 0.0, 0.004),
        );
        let dir = Vector::new(normal(rng, 0.0, 0.1), normal(rng, 0.0, 0.1), -1.0);
        let yaw = rng.random_range(-PI..PI);
        Draft {
            dir,
            centre,
            closures: [0.0; 3],
            forward: Vector::new(yaw.cos(), yaw.sin(), 0.0),
        }
    }

    fn closures<R: Rng + ?Sized>(rng: &mut R, m: [f64; 3], s: f64) -> [f64; 3] {
        m.map(|v| normal(rng, v, s))
    }

    /// One good robot grasp for `task`.
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`].
    pub fn sample_robot<R: Rng + ?Sized>(
        &self,
        task: usize,
        rng: &mut R,
    ) -> Result<GraspAttributes> {
        Self::check_task(task)?;
        let cup = &self.cup;
        let (h, psi) = (cup.height, cup.handle_azimuth);
        let r = cup.radius + self.robot_standoff;
        let mut d = match task {
            USE_TASK => {
                let phi = normal(rng, psi - PI / 2.0, 0.3);
                let z = normal(rng, 0.4 * h, 0.08 * h);
                let tilt = normal(rng, 0.0, 0.1);
                let mut d = self.side(phi, z, normal(rng, r, 0.004), tilt, rng);
                d.closures = Self::closures(rng, [0.75; 3], 0.05);
                d
            }
            MOVE_TASK => {
                if rng.random::<f64>() < 0.7 {
                    let mut d = self.top(rng, 0.03);
                    d.closures = Self::closures(rng, [0.6; 3], 0.06);
                    d
                } else {
                    let phi = rng.random_range(-PI..PI);
                    let z = normal(rng, 0.5 * h, 0.1 * h);
                    let mut d =
                        self.side(phi, z, normal(rng, r, 0.004), normal(rng, 0.0, 0.1), rng);
                    d.closures = Self::closures(rng, [0.7; 3], 0.06);
                    d
                }
            }
            _ => {
                let phi = normal(rng, psi + PI, 0.25);
                let z = normal(rng, 0.7 * h, 0.08 * h);
                let tilt = normal(rng, 0.3, 0.1);
                let mut d = self.side(phi, z, normal(rng, r, 0.004), tilt, rng);
                d.closures = Self::closures(rng, [0.55; 3], 0.05);
                d
            }
        };
        d.dir = d.dir.normalize();
        d.attributes()
    }

    fn draft_human<R: Rng + ?Sized>(
        &self,
        task: usize,
        rng: &mut R,
    ) -> Result<(Draft, &'static str)> {
        Self::check_task(task)?;
        let cup = &self.cup;
        let (h, psi) = (cup.height, cup.handle_azimuth);
        let r = cup.radius + self.human_standoff;
        let habits = Self::habits(task);
        let first = rng.random::<f64>() < habits[0].1;
        let habit = if first { habits[0].0 } else { habits[1].0 };
        let d = match (task, first) {
            (USE_TASK, true) => {
                let phi = normal(rng, psi, 0.1);
                let mut d = self.side(
                    phi,
                    cup.handle_height,
                    r + cup.handle_reach,
                    normal(rng, 0.0, 0.1),
                    rng,
                );
                d.closures = Self::closures(rng, [0.5, 0.85, 0.85], 0.05);
                d
            }
            (USE_TASK, false) => {
                let phi = normal(rng, psi - PI / 2.0, 0.4);
                let mut d = self.side(
                    phi,
                    normal(rng, 0.5 * h, 0.1 * h),
                    r,
                    normal(rng, 0.0, 0.1),
                    rng,
                );
                d.closures = Self::closures(rng, [0.7; 3], 0.05);
                d
            }
            (MOVE_TASK, true) => {
                let mut d = self.top(rng, 0.025);
                d.closures = Self::closures(rng, [0.6; 3], 0.05);
                d
            }
            (MOVE_TASK, false) => {
                let phi = rng.random_range(-PI..PI);
                let mut d = self.side(
                    phi,
                    normal(rng, 0.5 * h, 0.1 * h),
                    r,
                    normal(rng, 0.0, 0.1),
                    rng,
                );
                d.closures = Self::closures(rng, [0.7; 3], 0.05);
                d
            }
            (_, true) => {
                let phi = normal(rng, psi + PI, 0.2);
                let (s, c) = phi.sin_cos();
                let rr = 0.5 * cup.radius;
                let centre = Vector::new(
                    rr * c + normal(rng, 0.0, 0.005),
                    rr * s + normal(rng, 0.0, 0.005),
                    h + 0.04 + normal(rng, 0.0, 0.005),
                );
                let dir = Vector::new(-0.4 * c, -0.4 * s, -1.0).normalize();
                Draft {
                    dir,
                    centre,
                    closures: Self::closures(rng, [0.45, 0.5, 0.35], 0.05),
                    forward: Vector::new(-s, c, 0.0),
                }
            }
            (_, false) => {
                let phi = normal(rng, psi + PI, 0.3);
                let mut d = self.side(
                    phi,
                    normal(rng, 0.65 * h, 0.08 * h),
                    r,
                    normal(rng, 0.2, 0.1),
                    rng,
                );
                d.closures = Self::closures(rng, [0.6; 3], 0.05);
                d
            }
        };
        Ok((d, habit))
    }

    /// One operator grasp for `task` and its habit mode (attributes only).
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`].
    pub fn sample_human<R: Rng + ?Sized>(
        &self,
        task: usize,
        rng: &mut R,
    ) -> Result<(GraspAttributes, &'static str)> {
        let (d, habit) = self.draft_human(task, rng)?;
        Ok((d.attributes()?, habit))
    }

    /// An operator command for `task` realised on the human hand `hand`
    /// (the built-in human hand, or another hand of the operator): the
    /// sampled attributes are turned into a configuration with
    /// [`Hand::configuration_from_attributes`] (closures clamped to the
    /// finger limits) and the command's attributes are read back from it.
    ///
    /// # Errors
    /// [`ControlError::UnknownTask`], kinematics errors.
    pub fn sample_command<R: Rng + ?Sized>(
        &self,
        hand: &Hand,
        task: usize,
        rng: &mut R,
    ) -> Result<HumanCommand> {
        let (d, habit) = self.draft_human(task, rng)?;
        HumanCommand::realise(hand, task, habit, &d.attributes()?, d.forward)
    }

    /// `per_task` commands of each task from a seed, in task order.
    ///
    /// # Errors
    /// As [`CupTaskData::sample_command`].
    pub fn commands(&self, hand: &Hand, per_task: usize, seed: u64) -> Result<Vec<HumanCommand>> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut out = Vec::with_capacity(3 * per_task);
        for task in [USE_TASK, MOVE_TASK, HAND_OVER_TASK] {
            for _ in 0..per_task {
                out.push(self.sample_command(hand, task, &mut rng)?);
            }
        }
        Ok(out)
    }

    /// `per_task` robot grasps of each task from a seed.
    ///
    /// # Errors
    /// None in practice (the `Result` is the attributes' constructor's).
    pub fn robot_samples(&self, per_task: usize, seed: u64) -> Result<TaskSamples> {
        self.samples(per_task, seed, |task, rng| self.sample_robot(task, rng))
    }

    /// `per_task` operator grasps of each task from a seed (attributes
    /// only; no hand needed).
    ///
    /// # Errors
    /// None in practice.
    pub fn human_samples(&self, per_task: usize, seed: u64) -> Result<TaskSamples> {
        self.samples(per_task, seed, |task, rng| {
            Ok(self.sample_human(task, rng)?.0)
        })
    }

    /// `per_task` grasps of each task, in task order, from one seeded stream.
    fn samples(
        &self,
        per_task: usize,
        seed: u64,
        mut draw: impl FnMut(usize, &mut StdRng) -> Result<GraspAttributes>,
    ) -> Result<TaskSamples> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut s = TaskSamples::new(self.tasks());
        for task in [USE_TASK, MOVE_TASK, HAND_OVER_TASK] {
            for _ in 0..per_task {
                s.push_attributes(task, &draw(task, &mut rng)?)?;
            }
        }
        Ok(s)
    }
}

/// The ridge of the grounded task models' covariances (eq. 7; a standard
/// deviation floor of about 1 cm, 0.6° and 0.01 of closure): sampled grasps
/// of one mode can vary in almost nothing along some directions (the
/// 2-finger hand's one opposing finger gives its index and middle closures
/// the same value), and an ellipsoid that thin leaves the support's search
/// almost no room.
pub const GROUNDED_RIDGE: f64 = 1e-6;

/// Which robot task models the built-in hands use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskGrounding {
    /// `M_r` fitted on the hand's own sampled holding grasps, labelled by
    /// the cup's task predicates (issue 31; [`GroundedGrasps`]).
    #[default]
    Grounded,
    /// The hand-written distributions of [`CupTaskData`] (the study before
    /// issue 31).
    Written,
}

impl TaskGrounding {
    /// `"grounded"` or `"written"`.
    pub fn name(self) -> &'static str {
        match self {
            TaskGrounding::Grounded => "grounded",
            TaskGrounding::Written => "written",
        }
    }
}

/// A robot hand's grounded grasps on the built-in cup: the executed
/// attributes of its sampled holding grasps per task (the densest mode of
/// those that satisfy the task's predicates), the palm's forward axis of
/// each, and how they were found. Written by `examples/ground_task_models.rs`
/// (`prefgrasp_features::GroundedTasks`), shipped in `data/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundedGrasps {
    /// The hand's name.
    pub hand: String,
    /// What was sampled, and how (seed, budget, predicates).
    pub note: String,
    /// Candidates tried.
    pub candidates: usize,
    /// Grasps that held.
    pub held: usize,
    /// Per task, held grasps that satisfy its predicates.
    pub task_held: Vec<usize>,
    /// The executed attributes per task (the models' samples).
    pub samples: TaskSamples,
    /// Per task and sample, the palm's forward axis (object frame).
    pub forwards: Vec<Vec<[f64; 3]>>,
    /// Per task, the index (into the task's samples) of its anchor, where
    /// C1's plateau pull heads ([`RollLibrary::with_anchors_at`]): the
    /// sample nearest the task's mean that also held in the physics hold
    /// test. Empty (files without it): each task's medoid
    /// ([`RollLibrary::with_anchors`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub anchors: Vec<usize>,
}

/// The grounded grasps of the built-in 3-finger hand on the cup.
pub const GROUNDED_THREE_FINGER: &str = include_str!("../data/grounded_three_finger.json");
/// The grounded grasps of the built-in 2-finger hand on the cup.
pub const GROUNDED_TWO_FINGER: &str = include_str!("../data/grounded_two_finger.json");

impl GroundedGrasps {
    /// The shipped grounded grasps of a built-in robot hand (`None` for the
    /// human hand).
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] for a corrupt file (none in practice).
    pub fn shipped(hand: BuiltinHand) -> Result<Option<Self>> {
        let text = match hand {
            BuiltinHand::ThreeFinger => GROUNDED_THREE_FINGER,
            BuiltinHand::TwoFinger => GROUNDED_TWO_FINGER,
            BuiltinHand::Human => return Ok(None),
        };
        Self::from_json(text).map(Some)
    }

    /// The roll library of these grasps (every task's), with each task's
    /// anchor ([`RollLibrary::with_anchors`]).
    ///
    /// # Errors
    /// As [`RollLibrary::new`].
    pub fn rolls(&self) -> Result<RollLibrary> {
        let forwards = self
            .forwards
            .iter()
            .flatten()
            .map(|f| Vector::new(f[0], f[1], f[2]))
            .collect();
        let library = RollLibrary::of_tasks(&self.samples, forwards)?;
        if self.anchors.is_empty() {
            return Ok(library);
        }
        let per_task: Vec<&[Attr]> = (0..self.samples.tasks().len())
            .map(|t| self.samples.samples(t))
            .collect();
        Ok(library.with_anchors_at(&per_task, &self.anchors))
    }

    /// Parses and checks a file: samples finite, one forward axis per
    /// sample.
    ///
    /// # Errors
    /// [`ControlError::SampleFile`] naming what is wrong.
    pub fn from_json(text: &str) -> Result<Self> {
        let g: Self = serde_json::from_str(text).map_err(|e| ControlError::SampleFile {
            at: "file".into(),
            field: "grounded".into(),
            reason: format!("not a grounded-grasps file: {e}"),
        })?;
        let tasks = g.samples.tasks().len();
        let counts_ok = g.forwards.len() == tasks
            && g.task_held.len() == tasks
            && (0..tasks).all(|t| g.forwards[t].len() == g.samples.samples(t).len())
            && (g.anchors.is_empty()
                || (g.anchors.len() == tasks
                    && (0..tasks).all(|t| g.anchors[t] < g.samples.samples(t).len())));
        let finite = g
            .forwards
            .iter()
            .flatten()
            .all(|f| f.iter().all(|x| x.is_finite()))
            && g.samples
                .iter()
                .all(|(_, a)| a.iter().all(|x| x.is_finite()));
        if !(counts_ok && finite) {
            return Err(ControlError::SampleFile {
                at: "file".into(),
                field: "grounded".into(),
                reason: "a grounded-grasps file needs one finite forward axis per finite sample, \
                         per-task counts for every task, and no anchors or one sample index \
                         per task"
                    .into(),
            });
        }
        Ok(g)
    }
}

/// The fitted models of the cup tasks: the robot task model `M_r`, the
/// intent model `M`, and the hybrid's weights `λ_a`, `γ`.
#[derive(Debug, Clone)]
pub struct CupModels {
    /// `M_r` (eq. 6-8), over robot grasps.
    pub robot: GaussianTaskModel,
    /// `M` (eq. 5), over operator grasps.
    pub intent: GaussianTaskModel,
    /// `λ_a` (eq. 12), `γ` (eq. 13).
    pub weights: MimicWeights,
    /// The rolls C1 and C3 give their plans ([`crate::roll`]): a grounded
    /// hand's holding grasps; `None`, the operator's roll.
    pub rolls: Option<Arc<RollLibrary>>,
}

impl CupModels {
    /// The default seed of [`CupModels::builtin`].
    pub const SEED: u64 = 2024;
    /// Samples per task of [`CupModels::builtin`].
    pub const SAMPLES_PER_TASK: usize = 200;

    /// Fits the models on `per_task` robot and human samples per task drawn
    /// from `seed` (robot from `seed`, human from `seed + 1`).
    ///
    /// # Errors
    /// Fitting errors (e.g. `per_task < 2`).
    pub fn fit(
        data: &CupTaskData,
        per_task: usize,
        seed: u64,
        params: &GaussianParams,
    ) -> Result<Self> {
        let robot_s = data.robot_samples(per_task, seed)?;
        let human_s = data.human_samples(per_task, seed.wrapping_add(1))?;
        Self::from_samples(&robot_s, &human_s, params)
    }

    /// `M_r` fitted on `robot` and `M` on `operator` (both with `params`),
    /// the mimic weights from both pools (default [`MimicWeightParams`]):
    /// the fit of [`CupModels::fit`] and of a lab's grasp sample file
    /// ([`crate::samples::GraspSamples::fit`]).
    ///
    /// # Errors
    /// Fitting errors (e.g. a task with fewer than 2 samples).
    pub fn from_samples(
        robot: &TaskSamples,
        operator: &TaskSamples,
        params: &GaussianParams,
    ) -> Result<Self> {
        Ok(Self {
            robot: params.fit(robot)?,
            intent: params.fit(operator)?,
            weights: MimicWeights::from_samples(robot, operator, MimicWeightParams::default())?,
            rolls: None,
        })
    }

    /// The models of the default cup, 200 samples per task, seed 2024,
    /// default Gaussian settings.
    ///
    /// # Errors
    /// None in practice.
    pub fn builtin() -> Result<Self> {
        Self::fit(
            &CupTaskData::default(),
            Self::SAMPLES_PER_TASK,
            Self::SEED,
            &GaussianParams::default(),
        )
    }

    /// The models of the default cup for a built-in robot hand: with
    /// [`TaskGrounding::Grounded`] (the default) `M_r` is fitted on the
    /// hand's own sampled holding grasps shipped in `data/` ([`GroundedGrasps`],
    /// issue 31) and the mimic weights on them and the operators' grasps;
    /// with [`TaskGrounding::Written`] (or for the human hand) the
    /// hand-written [`CupModels::builtin`]. The intent model `M` is the
    /// built-in one either way (the operators' grasps).
    ///
    /// # Errors
    /// A corrupt shipped file (none in practice: tested).
    pub fn for_builtin_hand(hand: BuiltinHand, grounding: TaskGrounding) -> Result<Self> {
        match (grounding, GroundedGrasps::shipped(hand)?) {
            (TaskGrounding::Grounded, Some(g)) => Ok(Self {
                rolls: Some(Arc::new(g.rolls()?)),
                ..Self::grounded_on(&g.samples)?
            }),
            _ => Self::builtin(),
        }
    }

    /// `M_r` fitted on `robot` (a hand's grounded grasps, default Gaussian
    /// settings with the ridge [`GROUNDED_RIDGE`]), the built-in intent
    /// model `M`, the mimic weights from
    /// `robot` and the built-in operator grasps.
    ///
    /// # Errors
    /// Fitting errors (a task with fewer than 2 samples, other tasks than
    /// the cup's).
    pub fn grounded_on(robot: &TaskSamples) -> Result<Self> {
        let data = CupTaskData::default();
        let human = data.human_samples(Self::SAMPLES_PER_TASK, Self::SEED.wrapping_add(1))?;
        if robot.tasks() != human.tasks() {
            return Err(ControlError::InvalidTasks {
                reason: format!(
                    "grounded grasps of tasks {:?}, the cup's are {:?}",
                    robot.tasks().names(),
                    human.tasks().names()
                ),
            });
        }
        let written = GaussianParams::default();
        Ok(Self {
            robot: written.clone().ridge(GROUNDED_RIDGE).fit(robot)?,
            intent: written.fit(&human)?,
            weights: MimicWeights::from_samples(robot, &human, MimicWeightParams::default())?,
            rolls: None,
        })
    }

    /// The paper's three strategies, in order C1 (intent), C2 (mimic), C3
    /// (hybrid), with default settings.
    pub fn strategies(&self) -> Vec<Box<dyn Strategy + Send + Sync>> {
        self.strategies_with(SqpSettings::default())
    }

    /// [`CupModels::strategies`] with the solver settings of C1 and C3 set
    /// to `settings` (e.g. a run budget, [`SqpSettings::max_runs`], for a
    /// control loop).
    pub fn strategies_with(&self, settings: SqpSettings) -> Vec<Box<dyn Strategy + Send + Sync>> {
        let mut intent = IntentStrategy::new(self.robot.clone());
        intent.settings = settings;
        intent.rolls.clone_from(&self.rolls);
        if self.rolls.is_some() {
            // grounded models: C1 heads for a grasp that held on its plateau
            intent.plateau_tolerance = Some(DEFAULT_PLATEAU_TOLERANCE);
        }
        let mut hybrid = HybridStrategy::new(self.robot.clone(), self.weights);
        hybrid.settings = settings;
        hybrid.rolls.clone_from(&self.rolls);
        vec![
            Box::new(intent),
            Box::new(MimicStrategy::new()),
            Box::new(hybrid),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prefgrasp_kinematics::builtin;

    #[test]
    fn data_is_seeded_and_tasks_are_separable() {
        let d = CupTaskData::default();
        assert_eq!(
            d.robot_samples(5, 7).unwrap(),
            d.robot_samples(5, 7).unwrap()
        );
        assert_ne!(
            d.robot_samples(5, 7).unwrap(),
            d.robot_samples(5, 8).unwrap()
        );
        let m = CupModels::builtin().unwrap();
        // Held-out samples are mostly classified as their own task.
        let test_r = d.robot_samples(50, 99).unwrap();
        let test_h = d.human_samples(50, 98).unwrap();
        for (model, test) in [(&m.robot, &test_r), (&m.intent, &test_h)] {
            let mut right = 0;
            for (b, x) in test.iter() {
                let p = model.posterior(x).unwrap();
                let best = (0..3).max_by(|&i, &j| p[i].total_cmp(&p[j])).unwrap();
                right += usize::from(best == b);
            }
            assert!(right >= 135, "{right}/150");
        }
        assert!(m.weights.gamma > 0.0 && m.weights.lambda.iter().all(|l| *l > 0.0));
    }

    #[test]
    fn commands_realise_their_attributes_on_the_human_hand() {
        let d = CupTaskData::default();
        let hand = builtin::human().unwrap();
        let cmds = d.commands(&hand, 6, 3).unwrap();
        assert_eq!(cmds.len(), 18);
        for c in &cmds {
            let a = hand
                .attributes_with(&c.configuration, LimitMode::Clamp)
                .unwrap();
            assert_eq!(a, c.attributes);
            assert!(
                CupTaskData::habits(c.task)
                    .iter()
                    .any(|(h, _)| *h == c.habit)
            );
        }
        assert!(d.sample_robot(3, &mut StdRng::seed_from_u64(0)).is_err());
    }
}
