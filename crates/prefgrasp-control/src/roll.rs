//! The roll of a task-pursuing plan (issue 31).
//!
//! The grasp attributes of eq. 6-14 fix the palm direction, the palm centre
//! and the closures, and leave the roll about the palm direction free: the
//! configuration turns the palm's forward axis toward a hint (the
//! operator's, so far). For a strategy that pursues the task (C1, C3) the
//! operator's roll can be one no grasp of the hand holds with: a gripper
//! closing along the cup's axis instead of across it. A [`RollLibrary`]
//! holds the forward axes of known holding grasps (a hand's grounded
//! grasps, [`crate::cup::GroundedGrasps::rolls`]); the plan takes the forward axis
//! of the nearest of them in attribute space (attributes scaled by
//! [`ROLL_SCALE`]), of its [`RollLibrary::NEAREST`] nearest the one closest
//! to the operator's. The mimic strategy C2 keeps the operator's roll: it
//! follows the operator.

use prefgrasp_kinematics::Vector;
use prefgrasp_kinematics::attributes::ATTRIBUTE_COUNT;

use crate::error::{ControlError, Result};
use crate::gaussian::{Attr, TaskSamples};

/// The scale of each attribute in the nearest-grasp search (the grounded
/// modes' too): palm direction 0.25 (about 14°), palm centre 2 cm, closures
/// 0.2.
pub const ROLL_SCALE: [f64; ATTRIBUTE_COUNT] = [0.25, 0.25, 0.25, 0.02, 0.02, 0.02, 0.2, 0.2, 0.2];

/// The distance of two attribute vectors in [`ROLL_SCALE`] units.
pub fn scaled_distance(a: &Attr, b: &Attr) -> f64 {
    a.iter()
        .zip(b)
        .zip(&ROLL_SCALE)
        .map(|((x, y), s)| ((x - y) / s).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Forward axes of known holding grasps (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RollLibrary {
    attributes: Vec<Attr>,
    forwards: Vec<Vector>,
    /// Per task, the grasp nearest the task's mean (a grasp that held).
    anchors: Vec<Attr>,
}

impl RollLibrary {
    /// How many nearest grasps the roll is chosen among.
    pub const NEAREST: usize = 5;

    /// The scaled distance ([`scaled_distance`]) within which a plan *is*
    /// a grasp of the library (1 mm of palm centre, 0.01 of closure): it
    /// takes that grasp's own forward axis, the roll it held with.
    pub const SAME: f64 = 0.05;

    /// A library of grasps `attributes` with palm forward axes `forwards`
    /// (unit, one per grasp).
    ///
    /// # Errors
    /// [`ControlError::InvalidSetting`] (`rolls`) for different lengths, an
    /// empty library, or a non-finite or zero forward axis.
    pub fn new(attributes: Vec<Attr>, forwards: Vec<Vector>) -> Result<Self> {
        let bad = |reason: String| ControlError::InvalidSetting {
            field: "rolls",
            reason,
        };
        if attributes.len() != forwards.len() || attributes.is_empty() {
            return Err(bad(format!(
                "{} grasps and {} forward axes: one each, at least one",
                attributes.len(),
                forwards.len()
            )));
        }
        if attributes.iter().flatten().any(|x| !x.is_finite())
            || forwards.iter().any(|f| !f.is_finite() || f.length() < 1e-9)
        {
            return Err(bad("non-finite attributes or a zero forward axis".into()));
        }
        Ok(Self {
            attributes,
            forwards: forwards.into_iter().map(Vector::normalize).collect(),
            anchors: Vec::new(),
        })
    }

    /// The library of labelled samples `samples` with one forward axis per
    /// sample (in the order of [`TaskSamples::iter`]), each task's anchor
    /// set ([`RollLibrary::with_anchors`]).
    ///
    /// # Errors
    /// As [`RollLibrary::new`].
    pub fn of_tasks(samples: &TaskSamples, forwards: Vec<Vector>) -> Result<Self> {
        let attributes = samples.iter().map(|(_, a)| *a).collect();
        let per_task: Vec<&[Attr]> = (0..samples.tasks().len())
            .map(|t| samples.samples(t))
            .collect();
        Ok(Self::new(attributes, forwards)?.with_anchors(&per_task))
    }

    /// Sets each task's anchor: of `samples` (per task), the one nearest the
    /// task's mean in scaled attributes (its medoid: a grasp that held, where
    /// the mean of a mode need not be one). A task without samples gets
    /// none, and every later task none either.
    pub fn with_anchors(self, samples: &[&[Attr]]) -> Self {
        let first: Vec<usize> = samples
            .iter()
            .map_while(|task| Self::nearest_the_mean(task).first().copied())
            .collect();
        self.with_anchors_at(samples, &first)
    }

    /// Sets each task's anchor to `samples[t][index[t]]` (a grounding that
    /// chose its anchors, e.g. the first grasp by
    /// [`RollLibrary::nearest_the_mean`] that also held in a physics test).
    /// The anchors stop at the first task without an index in range.
    pub fn with_anchors_at(mut self, samples: &[&[Attr]], index: &[usize]) -> Self {
        self.anchors = samples
            .iter()
            .zip(index)
            .map_while(|(task, &i)| task.get(i).copied())
            .collect();
        self
    }

    /// The indices of `samples`, nearest the samples' mean first (scaled
    /// attributes, [`scaled_distance`]); empty for no samples.
    pub fn nearest_the_mean(samples: &[Attr]) -> Vec<usize> {
        if samples.is_empty() {
            return Vec::new();
        }
        let n = samples.len() as f64;
        let mut mean = [0.0; ATTRIBUTE_COUNT];
        for a in samples {
            for (m, x) in mean.iter_mut().zip(a) {
                *m += x / n;
            }
        }
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.sort_by(|&a, &b| {
            scaled_distance(&samples[a], &mean).total_cmp(&scaled_distance(&samples[b], &mean))
        });
        order
    }

    /// Task `task`'s anchor ([`RollLibrary::with_anchors`]), if set: where
    /// C1's plateau pull heads ([`crate::strategy::IntentStrategy::plateau_tolerance`]).
    pub fn anchor(&self, task: usize) -> Option<&Attr> {
        self.anchors.get(task)
    }

    /// The grasps in the library.
    pub fn len(&self) -> usize {
        self.attributes.len()
    }

    /// Whether the library is empty (never: [`RollLibrary::new`] refuses).
    pub fn is_empty(&self) -> bool {
        self.attributes.is_empty()
    }

    /// The forward axis for a plan of attributes `x`: of the
    /// [`RollLibrary::NEAREST`] grasps nearest `x`, the forward axis of the
    /// one whose axis is closest to `hint` (largest dot product; ties to
    /// the nearer grasp). A plan within [`RollLibrary::SAME`] of a grasp
    /// (C1 pulled to its anchor) takes that grasp's own axis: the grasp
    /// that held, not its attributes with a neighbour's roll.
    pub fn forward(&self, x: &Attr, hint: Vector) -> Vector {
        // the NEAREST grasps, nearest first, without allocating (the control
        // loop calls this for C1 and C3 every cycle)
        let mut near = [(f64::INFINITY, 0usize); Self::NEAREST];
        for (i, a) in self.attributes.iter().enumerate() {
            let d = scaled_distance(x, a);
            if d < near[Self::NEAREST - 1].0 {
                let mut k = Self::NEAREST - 1;
                while k > 0 && near[k - 1].0 > d {
                    near[k] = near[k - 1];
                    k -= 1;
                }
                near[k] = (d, i);
            }
        }
        let mut best = near[0].1;
        if near[0].0 <= Self::SAME {
            return self.forwards[best];
        }
        let mut best_dot = f64::NEG_INFINITY;
        for &(d, i) in &near {
            if d.is_finite() {
                let dot = self.forwards[i].dot(hint);
                if dot > best_dot {
                    best_dot = dot;
                    best = i;
                }
            }
        }
        self.forwards[best]
    }
}
