//! `prefgrasp.Assistant`, its input (`Command`) and output (`Assistance`):
//! the whole online decision (strategies, execution on the cup, features,
//! ranking, policy) in one call that releases the GIL.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use prefgrasp::control::prelude::{
    CupTaskData, HAND_OVER_TASK, MOVE_TASK, SeedableRng, SqpSettings, TaskDistribution, USE_TASK,
};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::kinematics::{HandConfiguration, Vector, builtin};
use prefgrasp::{Assistance, Assistant, Command};
use pyo3::prelude::*;

use crate::arrays;
use crate::data::PyAssistantModel;
use crate::errors::{Result, detached_rs, value_error};
use crate::hand::PyHand;

/// The task names and their indices in the intent.
pub const TASKS: [(&str, usize); 3] = [
    ("use", USE_TASK),
    ("move", MOVE_TASK),
    ("hand_over", HAND_OVER_TASK),
];

fn intent(obj: Option<&Bound<'_, PyAny>>) -> Result<Option<TaskDistribution>> {
    match obj {
        Some(o) if !o.is_none() => {
            let p = arrays::vector(o, "intent", Some(3))?;
            Ok(Some(TaskDistribution::new(p)?))
        }
        _ => Ok(None),
    }
}

/// The operator's command: the human hand's wrist pose (4x4, object frame)
/// and joint array, and optionally an intent (probabilities of Use, Move,
/// Hand Over) that overrides the intent model.
#[pyclass(name = "Command", module = "prefgrasp", frozen)]
#[derive(Clone)]
pub struct PyCommand {
    /// The Rust command.
    pub inner: Command,
}

#[pymethods]
impl PyCommand {
    #[new]
    #[pyo3(signature = (wrist_pose, joints, *, intent=None))]
    fn new(
        wrist_pose: &Bound<'_, PyAny>,
        joints: &Bound<'_, PyAny>,
        intent: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let base = arrays::pose(wrist_pose, "wrist_pose")?;
        let joints = arrays::vector(joints, "joints", None)?;
        Ok(Self {
            inner: Command {
                configuration: HandConfiguration { base, joints },
                intent: self::intent(intent)?,
            },
        })
    }

    /// The wrist pose, `(4, 4)`.
    #[getter]
    fn wrist_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::pose_array(py, &self.inner.configuration.base)
    }

    /// The human hand's joint array.
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::vec_array(py, &self.inner.configuration.joints)
    }

    fn __repr__(&self) -> String {
        let t = self.inner.configuration.base.translation;
        format!(
            "Command(wrist at [{:.3}, {:.3}, {:.3}] m, {} joints{})",
            t.x,
            t.y,
            t.z,
            self.inner.configuration.joints.len(),
            if self.inner.intent.is_some() {
                ", intent given"
            } else {
                ""
            }
        )
    }
}

/// A simulated operator command from the built-in cup task data: the
/// human hand grasping the cup for `task` (`"use"`, `"move"` or
/// `"hand_over"`), drawn with `seed` (as the Rust examples draw them).
#[pyfunction]
#[pyo3(signature = (task="use", seed=7))]
pub fn sample_command(py: Python<'_>, task: &str, seed: u64) -> Result<PyCommand> {
    let t = TASKS
        .iter()
        .find(|(n, _)| *n == task)
        .map(|&(_, i)| i)
        .ok_or_else(|| {
            value_error(format!(
                "task: `{task}` is not a task; the tasks are {:?}",
                TASKS.map(|(n, _)| n)
            ))
        })?;
    detached_rs(py, move || -> prefgrasp::assistant::Result<PyCommand> {
        let human = builtin::human()?;
        let sample =
            CupTaskData::default().sample_command(&human, t, &mut StdRng::seed_from_u64(seed))?;
        Ok(PyCommand {
            inner: Command::new(sample.configuration),
        })
    })
}

/// Preference-aware assistance for one robot hand. `model` defaults to
/// the model shipped for a built-in hand; `human` to the built-in human
/// hand; `parallel` to running the strategies side by side where the
/// machine has more than one core; `max_runs` (SQP runs per search) to
/// the solver's default (no budget).
#[pyclass(name = "Assistant", module = "prefgrasp")]
pub struct PyAssistant {
    inner: Assistant,
    robot: Arc<prefgrasp::kinematics::Hand>,
    human: Arc<prefgrasp::kinematics::Hand>,
}

impl PyAssistant {
    /// The Rust assistant.
    pub fn inner(&self) -> &Assistant {
        &self.inner
    }
}

#[pymethods]
impl PyAssistant {
    #[new]
    #[pyo3(signature = (hand, model=None, *, human=None, parallel=None, max_runs=None))]
    fn new(
        py: Python<'_>,
        hand: &PyHand,
        model: Option<&PyAssistantModel>,
        human: Option<&PyHand>,
        parallel: Option<bool>,
        max_runs: Option<usize>,
    ) -> Result<Self> {
        if max_runs == Some(0) {
            return Err(value_error("max_runs: at least 1 SQP run per search"));
        }
        let robot = Hand::clone(&hand.inner);
        let model = model.map(|m| m.inner.clone());
        let human_hand = human.map(|h| Hand::clone(&h.inner));
        let inner = detached_rs(py, move || {
            let mut b = Assistant::builder(robot);
            if let Some(m) = model {
                b = b.model(m);
            }
            if let Some(h) = human_hand {
                b = b.human(h);
            }
            if let Some(p) = parallel {
                b = b.parallel(p);
            }
            if let Some(n) = max_runs {
                b = b.search_settings(SqpSettings::default().max_runs(Some(n)));
            }
            b.build()
        })?;
        let robot = Arc::new(inner.robot().clone());
        let human = Arc::new(inner.human().clone());
        Ok(Self {
            inner,
            robot,
            human,
        })
    }

    /// Assists one command: either a `Command`, or a wrist pose (4x4) and a
    /// joint array of the human hand (with an optional `intent`). Returns
    /// the `Assistance`: the ranking, the chosen strategy, the executed
    /// configuration, its contacts and the confidence. Releases the GIL.
    #[pyo3(signature = (wrist_pose, joints=None, *, intent=None))]
    fn assist(
        &mut self,
        py: Python<'_>,
        wrist_pose: &Bound<'_, PyAny>,
        joints: Option<&Bound<'_, PyAny>>,
        intent: Option<&Bound<'_, PyAny>>,
    ) -> Result<PyAssistance> {
        let command = if let Ok(c) = wrist_pose.cast::<PyCommand>() {
            if joints.is_some() || intent.is_some_and(|i| !i.is_none()) {
                return Err(value_error(
                    "joints: give either a Command or a wrist pose and joints, not both",
                ));
            }
            c.get().inner.clone()
        } else {
            let joints = joints.ok_or_else(|| {
                value_error("joints: missing (a joint array of the human hand, shape (dof,))")
            })?;
            let configuration = self.human_configuration(wrist_pose, joints)?;
            Command {
                configuration,
                intent: self::intent(intent)?,
            }
        };
        let assistant = &mut self.inner;
        let (out, command) = detached_rs(py, move || {
            assistant.assist(&command).map(|out| (out, command))
        })?;
        Ok(PyAssistance {
            inner: out,
            command,
            robot: Arc::clone(&self.robot),
            human: Arc::clone(&self.human),
        })
    }

    /// The operator's ranking of an assisted command (`id` from its
    /// `Assistance`): `ranks[k]` is strategy k's rank, 1 = most preferred,
    /// a permutation of 1..=K. Adapts the model to this operator.
    fn feedback(&mut self, py: Python<'_>, id: u64, ranks: Vec<u32>) -> Result<()> {
        let assistant = &mut self.inner;
        detached_rs(py, move || assistant.feedback(id, &ranks))
    }

    /// Forgets the warm starts and the policy's state (the next call
    /// behaves as the first).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The strategies' names, in strategy order.
    #[getter]
    fn strategies(&self) -> Vec<String> {
        self.inner.strategy_names()
    }

    /// The robot hand.
    #[getter]
    fn robot(&self) -> PyHand {
        PyHand {
            inner: Arc::clone(&self.robot),
        }
    }

    /// The human hand.
    #[getter]
    fn human(&self) -> PyHand {
        PyHand {
            inner: Arc::clone(&self.human),
        }
    }

    /// The assistant's model.
    #[getter]
    fn model(&self) -> PyAssistantModel {
        PyAssistantModel {
            inner: self.inner.model().clone(),
            test_metrics: None,
        }
    }

    /// Whether the strategies run side by side.
    #[getter]
    fn parallel(&self) -> bool {
        self.inner.is_parallel()
    }

    fn __repr__(&self) -> String {
        format!(
            "Assistant(robot='{}', strategies={:?}, model='{}')",
            self.robot.name(),
            self.inner.strategy_names(),
            self.inner.model().hand
        )
    }
}

use prefgrasp::kinematics::Hand;

impl PyAssistant {
    fn human_configuration(
        &self,
        wrist_pose: &Bound<'_, PyAny>,
        joints: &Bound<'_, PyAny>,
    ) -> Result<HandConfiguration> {
        let base = arrays::pose(wrist_pose, "wrist_pose")?;
        let joints = arrays::vector(joints, "joints", Some(self.human.model.dof()))?;
        Ok(HandConfiguration { base, joints })
    }
}

/// The outcome of one `Assistant.assist` call. The arrays are copies.
#[pyclass(name = "Assistance", module = "prefgrasp", frozen)]
pub struct PyAssistance {
    /// The Rust outcome.
    pub inner: Assistance,
    /// The command assisted.
    pub command: Command,
    /// The robot hand.
    pub robot: Arc<Hand>,
    /// The human hand.
    pub human: Arc<Hand>,
}

impl PyAssistance {
    /// The chosen grasp's configuration: as executed, or as planned when
    /// the assistant settles nothing (a planned-features model).
    fn chosen_configuration(&self) -> &HandConfiguration {
        match self.inner.executed_grasp() {
            Some(e) => &e.configuration,
            None => &self.inner.grasp().configuration,
        }
    }

    fn chosen_contacts(&self) -> (Vec<Vector>, Vec<Vector>) {
        self.inner.executed_grasp().map_or_else(
            || (Vec::new(), Vec::new()),
            |e| {
                (
                    e.settle.contacts.iter().map(|c| c.point).collect(),
                    e.settle.contacts.iter().map(|c| c.normal).collect(),
                )
            },
        )
    }
}

#[pymethods]
impl PyAssistance {
    /// This command's id for `Assistant.feedback`.
    #[getter]
    fn id(&self) -> u64 {
        self.inner.id
    }

    /// The index of the chosen strategy.
    #[getter]
    fn chosen(&self) -> usize {
        self.inner.chosen
    }

    /// The chosen strategy's name.
    #[getter]
    fn strategy(&self) -> String {
        self.inner.ranking[self.inner.chosen].strategy.clone()
    }

    /// The strategies' names, in strategy order.
    #[getter]
    fn strategies(&self) -> Vec<String> {
        self.inner
            .ranking
            .iter()
            .map(|r| r.strategy.clone())
            .collect()
    }

    /// Each strategy's predicted rank (1 = most preferred), in strategy order.
    #[getter]
    fn ranks<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let r: Vec<i64> = self
            .inner
            .ranking
            .iter()
            .map(|r| i64::from(r.rank))
            .collect();
        PyArray1::from_vec(py, r)
    }

    /// Each strategy's score (the model's raw output; lower = preferred).
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s: Vec<f64> = self.inner.ranking.iter().map(|r| r.score).collect();
        PyArray1::from_vec(py, s)
    }

    /// Each strategy's task success (the robot task model's probability of
    /// the inferred task at its grasp).
    #[getter]
    fn task_success<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s: Vec<f64> = self.inner.ranking.iter().map(|r| r.task_success).collect();
        PyArray1::from_vec(py, s)
    }

    /// The ranking as `(strategy, rank, score)` tuples, best first.
    #[getter]
    fn ranking(&self) -> Vec<(String, u32, f64)> {
        let mut r: Vec<(String, u32, f64)> = self
            .inner
            .ranking
            .iter()
            .map(|r| (r.strategy.clone(), r.rank, r.score))
            .collect();
        r.sort_by_key(|x| x.1);
        r
    }

    /// The confidence that the chosen strategy is the operator's, in (0, 1).
    #[getter]
    fn confidence(&self) -> f64 {
        self.inner.confidence
    }

    /// The inferred intent: probabilities of Use, Move, Hand Over.
    #[getter]
    fn intent<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::vec_array(py, self.inner.intent.probabilities())
    }

    /// The chosen grasp's joint array as executed (approached and closed to
    /// contact on the cup).
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::vec_array(py, &self.chosen_configuration().joints)
    }

    /// The chosen grasp's wrist (root link) pose as executed, `(4, 4)`.
    #[getter]
    fn wrist_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::pose_array(py, &self.chosen_configuration().base)
    }

    /// The chosen grasp's joint array as planned (before execution).
    #[getter]
    fn planned_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::vec_array(py, &self.inner.grasp().configuration.joints)
    }

    /// Every strategy's executed joint array, `(K, dof)` (planned when
    /// nothing is executed).
    #[getter]
    fn all_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<Vec<f64>> = if self.inner.executed.is_empty() {
            self.inner
                .proposals
                .iter()
                .map(|p| p.configuration.joints.clone())
                .collect()
        } else {
            self.inner
                .executed
                .iter()
                .map(|e| e.configuration.joints.clone())
                .collect()
        };
        let n = self.robot.model.dof();
        let a = numpy::ndarray::Array2::from_shape_fn((rows.len(), n), |(i, j)| rows[i][j]);
        PyArray2::from_owned_array(py, a)
    }

    /// Per strategy, whether its executed grasp is in force closure (what
    /// the default policy chooses among: the most preferred proposal in
    /// force closure); all `False` when nothing is executed.
    #[getter]
    fn force_closure<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let n = self.inner.proposals.len();
        let v: Vec<bool> = (0..n)
            .map(|k| {
                self.inner
                    .executed
                    .get(k)
                    .is_some_and(|e| e.quality.force_closure)
            })
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// Per strategy, the Ferrari-Canny ε of its executed grasp's contacts
    /// (0 without force closure, and when nothing is executed).
    #[getter]
    fn epsilon<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let n = self.inner.proposals.len();
        let v: Vec<f64> = (0..n)
            .map(|k| {
                self.inner
                    .executed
                    .get(k)
                    .map_or(0.0, |e| e.quality.epsilon)
            })
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// The chosen grasp's contact points on the cup, `(k, 3)` (object frame).
    #[getter]
    fn contact_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::points_array(py, &self.chosen_contacts().0)
    }

    /// The cup's unit surface normals at those contacts, `(k, 3)`.
    #[getter]
    fn contact_normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::points_array(py, &self.chosen_contacts().1)
    }

    /// The raw feature matrix the model saw, `(K, M)`.
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let f = &self.inner.features;
        let m = f.features.len();
        let a = numpy::ndarray::Array2::from_shape_fn((f.proposals, m), |(i, j)| {
            f.row(i).map_or(f64::NAN, |r| r[j])
        });
        PyArray2::from_owned_array(py, a)
    }

    /// The strategy the policy holds against, if it holds (hysteresis).
    #[getter]
    fn held_against(&self) -> Option<usize> {
        self.inner.held_against
    }

    fn __repr__(&self) -> String {
        let ranking: Vec<String> = self
            .ranking()
            .into_iter()
            .map(|(s, r, score)| format!("{r}:{s}({score:.3})"))
            .collect();
        format!(
            "Assistance(id={}, strategy='{}', confidence={:.3}, ranking=[{}])",
            self.inner.id,
            self.strategy(),
            self.inner.confidence,
            ranking.join(", ")
        )
    }
}

/// A measurement hook for the binding's overhead (python/examples/
/// bench_overhead.py): times `calls` Rust `Assistant::assist` calls on
/// `command` inside this process, on this assistant, without going through
/// Python between them; returns each call's nanoseconds. Not part of the
/// API.
#[pyfunction]
pub fn _time_assist(
    py: Python<'_>,
    assistant: &mut PyAssistant,
    command: &PyCommand,
    calls: usize,
) -> Result<Vec<u64>> {
    let a = &mut assistant.inner;
    let c = &command.inner;
    detached_rs(py, move || -> prefgrasp::assistant::Result<Vec<u64>> {
        let mut ns = Vec::with_capacity(calls);
        for _ in 0..calls {
            let t = std::time::Instant::now();
            let r = a.assist(c)?;
            ns.push(u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX));
            std::hint::black_box(r);
        }
        Ok(ns)
    })
}
