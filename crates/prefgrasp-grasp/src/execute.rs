//! Executing a plan as a grasping hand does (DESIGN decision 9, third
//! wave; issue 30): the palm approaches the object to contact, every finger
//! closes toward its closed limit until its links touch, and a squeeze
//! target past contact is what a position-controlled hand is commanded.
//!
//! [`crate::settle()`] is the second wave's execution: the palm only ever
//! backs away and each finger stops at its *planned* closure, so a plan
//! that stands off the object executes as a hand whose fingers curl in
//! air. This module follows GraspIt!'s `findInitialContact` and
//! `Hand::autoGrasp` instead.
//!
//! # The execution model
//!
//! The plan's finger closures are the **preshape**, not the stop.
//!
//! 1. **Open out** ([`GraspApproach::OpenOut`], the default). A finger
//!    whose preshape reaches into the object at the planned palm pose opens
//!    toward open, to the most closed clear one of
//!    [`GraspSettings::open_samples`] poses between the preshape and open
//!    (found by bisection on the samples), so that a finger merely curled
//!    into the object does not hold the palm off it. With
//!    [`GraspApproach::Preshape`] the preshape is kept as planned
//!    (GraspIt!'s literal approach).
//! 2. **Approach to contact** ([`GraspExecution::approach`]). If the hand
//!    in its approach preshape intersects the object at the planned palm
//!    pose, the palm backs off along its normal until the hand is clear
//!    (to within the tolerance); otherwise it advances along its normal
//!    until the palm or a finger link first touches, at most
//!    [`GraspSettings::max_advance`] beyond the plan. The advance is
//!    conservative: a translation by `t` moves every point by exactly `t`,
//!    so from a certified clearance `d` a step of `d + tol / 2` overlaps by
//!    at most `tol / 2`; the first contact is then bracketed between the
//!    last clearance's reach (certified clear) and the overlapping step,
//!    and bisected.
//! 3. **Close to contact** ([`GraspExecution::close`]). Each finger's
//!    driven joints move from the approach preshape along the straight line
//!    in joint space to the finger's closed limit (for the description's
//!    linear closure coupling, exactly the coupling), by conservative
//!    advancement with a speed bound through the chain for each shape (as
//!    in [`crate::settle()`]; a step is the smallest over the shapes of
//!    clearance over speed, so a slow link near the object does not limit
//!    the step by a fast one's speed), and stop when a link of the finger
//!    touches. With
//!    [`GraspSettings::breakaway`] (the default, the Barrett hand's
//!    clutch), a contact stops only the driven joints that place the
//!    touching link (its chain); the driven joints distal to it keep closing
//!    until their links touch or reach the limit. A `<mimic>` follower
//!    follows its leader (the URDF's coupling is rigid in the model: it
//!    breaks away only where its leader does). Fingers do not collide with
//!    each other (not modelled).
//! 4. **Squeeze** ([`ExecutedGrasp::squeeze_target`]). The kinematic grasp
//!    (no penetration deeper than half the tolerance, at most 0.05 mm by
//!    default) is what features and pictures use; the squeeze target, each
//!    driven joint of a touching finger moved [`GraspSettings::squeeze`]
//!    further toward its closed limit (clamped into the joint limits), is
//!    what a position-controlled hand is commanded to hold the object with
//!    and what the physics hold test drives its motors to.
//!
//! The result is reported as a [`SettleReport`], as [`crate::settle()`]'s,
//! with two readings that differ: [`SettleReport::palm_retreat`] is
//! negative when the palm advanced past the plan, and
//! [`FingerSettle::progress`] is the share of the way from the preshape to
//! the closed limit that the finger closed.

use prefgrasp_geometry::contact_patches;
use prefgrasp_geometry::queries::{contacts_within, hand_cup_contacts};
use prefgrasp_geometry::{Clearance, HandShapes, ObjectRef, PosedHand};
use prefgrasp_kinematics::{Hand, HandConfiguration, Vector};
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::hold::{
    JointLever, ResistanceSettings, WrenchResistance, joint_levers, posed_wrench_resistance,
    posed_wrench_resistance_if_held,
};
use crate::mass::ObjectMass;
use crate::placement::{
    FkBuffers, Gap, Parts, advance_to_contact, check_plan, joint_values, parts, place,
    place_subset, sweep_speed_bound, translated,
};
use crate::quality::ContactPoint;
use crate::settle::{FingerContact, FingerSettle, SettleReport};

/// How the approach treats a preshape that reaches into the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspApproach {
    /// A finger whose preshape reaches into the object at the planned palm
    /// pose opens out of it first (the most closed clear pose toward open).
    #[default]
    OpenOut,
    /// The preshape as planned: the palm backs off until the whole hand in
    /// its preshape is clear (GraspIt!'s `findInitialContact`).
    Preshape,
    /// Every finger fully open for the approach (each driven joint at its
    /// limit on the opening side), whatever the plan: the hand closes from
    /// open and the planned closures shape nothing.
    Open,
}

/// Settings of [`execute_grasp`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSettings {
    /// Contact tolerance (m): a link touches when its clearance is below
    /// half of it; no link ends deeper in the object than half of it.
    pub tolerance: f64,
    /// How far the palm may back off along its normal (m).
    pub max_back_off: f64,
    /// How far the palm may advance past the planned pose (m).
    pub max_advance: f64,
    /// The most advancement steps of one sweep (the approach, or one
    /// finger's closing between two contacts).
    pub max_steps: usize,
    /// How the approach treats a preshape that reaches into the object.
    pub approach: GraspApproach,
    /// Poses tried, from the preshape toward open, for a finger that
    /// reaches into the object ([`GraspApproach::OpenOut`]; at least 1).
    pub open_samples: usize,
    /// Whether a contact stops only the joints that place the touching
    /// link, the distal ones closing on (the Barrett hand's breakaway).
    pub breakaway: bool,
    /// How far the squeeze target moves each driven joint of a touching
    /// finger past its contact value, toward its closed limit (rad for a
    /// revolute joint, m for a prismatic one; clamped to the limits).
    pub squeeze: f64,
    /// Whether to measure the planned hand's penetration
    /// ([`SettleReport::planned_penetration`]).
    pub measure_plan: bool,
    /// The most points of each contact's patch in
    /// [`SettleReport::contacts`] (at least 1): 1 gives one point per
    /// touching shape and part (the deepest), more spreads a line or face
    /// contact over the points that span it
    /// ([`prefgrasp_geometry::contact_patches`]), the points of one patch
    /// sharing one force budget in the hold test. A parallel gripper's flat
    /// pads need it: two single points cannot resist a turn about the line
    /// between them.
    #[serde(default = "one_patch_point")]
    pub patch_points: usize,
}

fn one_patch_point() -> usize {
    1
}

impl Default for GraspSettings {
    /// 0.1 mm tolerance, 0.3 m of back-off, 5 cm of advance past the plan,
    /// 200 steps a sweep, fingers opened out of the object, 16 open-out
    /// poses, breakaway on, a squeeze of 0.15 rad (about 9°) past contact,
    /// the plan's penetration measured, one point per contact.
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            max_back_off: 0.3,
            max_advance: 0.05,
            max_steps: 200,
            approach: GraspApproach::OpenOut,
            open_samples: 16,
            breakaway: true,
            squeeze: 0.15,
            measure_plan: true,
            patch_points: 1,
        }
    }
}

impl GraspSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad =
            |field: &'static str, reason: String| GraspError::InvalidSetting { field, reason };
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(bad(
                "grasp.tolerance",
                format!("{} must be finite and positive", self.tolerance),
            ));
        }
        for (field, v) in [
            ("grasp.max_back_off", self.max_back_off),
            ("grasp.max_advance", self.max_advance),
            ("grasp.squeeze", self.squeeze),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("{v} must be finite and non-negative")));
            }
        }
        if self.max_steps == 0 {
            return Err(bad("grasp.max_steps", "must be at least 1".into()));
        }
        if self.open_samples == 0 {
            return Err(bad("grasp.open_samples", "must be at least 1".into()));
        }
        if self.patch_points == 0 {
            return Err(bad("grasp.patch_points", "must be at least 1".into()));
        }
        Ok(())
    }
}

/// A plan executed by [`execute_grasp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecutedGrasp {
    /// The kinematic grasp: the configuration at contact.
    pub configuration: HandConfiguration,
    /// The joint-space target past contact a position-controlled hand is
    /// commanded to (one value per entry of the configuration's joints).
    pub squeeze_target: Vec<f64>,
    /// Each finger's closure when the approach began (the preshape, opened
    /// out of the object where [`GraspApproach::OpenOut`] had to).
    pub preshape: Vec<f64>,
    /// What the execution did.
    pub report: SettleReport,
}

impl ExecutedGrasp {
    /// The levers of `hand`'s joints on the executed contacts
    /// ([`crate::hold::joint_levers`] at the executed configuration).
    ///
    /// # Errors
    /// The kinematics errors of a configuration that is not `hand`'s; as
    /// [`crate::hold::joint_levers`].
    pub fn joint_levers(&self, hand: &Hand) -> Result<Vec<JointLever>> {
        joint_levers(&hand.model, &self.configuration, &self.report.contacts)
    }

    /// The wrench resistance of the executed contacts
    /// ([`crate::hold::posed_wrench_resistance`] at the executed
    /// configuration): `hand`'s joint loads bounded when `settings` set a
    /// joint limit ([`ResistanceSettings::limits_joints`]).
    ///
    /// # Errors
    /// As [`crate::hold::posed_wrench_resistance`].
    pub fn wrench_resistance<'a>(
        &self,
        hand: &Hand,
        object: impl Into<ObjectRef<'a>>,
        mass: &ObjectMass,
        settings: &ResistanceSettings,
    ) -> Result<WrenchResistance> {
        posed_wrench_resistance(
            object,
            &hand.model,
            &self.configuration,
            &self.report.contacts,
            mass,
            settings,
        )
    }

    /// [`ExecutedGrasp::wrench_resistance`] when the contacts hold the
    /// object, `None` as soon as one direction does not
    /// ([`crate::hold::posed_wrench_resistance_if_held`]).
    ///
    /// # Errors
    /// As [`ExecutedGrasp::wrench_resistance`].
    pub fn wrench_resistance_if_held<'a>(
        &self,
        hand: &Hand,
        object: impl Into<ObjectRef<'a>>,
        mass: &ObjectMass,
        settings: &ResistanceSettings,
    ) -> Result<Option<WrenchResistance>> {
        posed_wrench_resistance_if_held(
            object,
            &hand.model,
            &self.configuration,
            &self.report.contacts,
            mass,
            settings,
        )
    }
}

/// Executes a planned configuration of `hand` on the object as a grasping
/// hand does (see the module docs).
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings; the geometry
/// crate's errors for a non-finite or non-unit base pose; the kinematics
/// errors of a configuration of the wrong length or with non-finite
/// joints; [`GraspError::NoShapes`] for a hand without collision shapes (or
/// shapes of another hand); [`GraspError::PalmCannotClear`] when the hand
/// is still inside the object after backing off
/// [`GraspSettings::max_back_off`].
pub fn execute_grasp<'a>(
    hand: &Hand,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    planned: &HandConfiguration,
    settings: &GraspSettings,
) -> Result<ExecutedGrasp> {
    GraspExecution::new(hand, shapes, object.into(), planned, settings)?.run()
}

/// Clearances above this are returned as cheap lower bounds (m): the
/// advancement steps they give are long enough.
const EXACT_BELOW: f64 = 0.01;

/// One execution of a plan, phase by phase: [`GraspExecution::open_out`],
/// [`GraspExecution::approach`], [`GraspExecution::close`] and
/// [`GraspExecution::finish`] ([`GraspExecution::run`] calls them in turn).
pub struct GraspExecution<'a> {
    hand: &'a Hand,
    shapes: &'a HandShapes,
    object: ObjectRef<'a>,
    oracle: Clearance<'a>,
    settings: GraspSettings,
    parts: Parts,
    owner: Vec<Option<usize>>,
    planned: HandConfiguration,
    /// The palm normal (object frame): the approach direction.
    normal: Vector,
    /// The configuration so far.
    current: HandConfiguration,
    /// Each finger's closure when the approach began.
    preshape: Vec<f64>,
    /// The palm's offset from the plan along `-normal` (m; negative:
    /// advanced).
    retreat: f64,
    /// Per finger: whether a link touched, and the steps taken.
    touched: Vec<bool>,
    steps: Vec<usize>,
    fk: FkBuffers,
    /// Where the back-off starts its search ([`GraspExecution::retreat_hint`]).
    retreat_hint: Option<f64>,
}

impl std::fmt::Debug for GraspExecution<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraspExecution")
            .field("retreat", &self.retreat)
            .field("preshape", &self.preshape)
            .field("touched", &self.touched)
            .finish_non_exhaustive()
    }
}

impl<'a> GraspExecution<'a> {
    /// Checks the inputs and prepares an execution of `planned`.
    ///
    /// # Errors
    /// As [`execute_grasp`].
    pub fn new(
        hand: &'a Hand,
        shapes: &'a HandShapes,
        object: ObjectRef<'a>,
        planned: &HandConfiguration,
        settings: &GraspSettings,
    ) -> Result<Self> {
        settings.validate()?;
        check_plan(hand, shapes, planned)?;
        let owner = hand.joint_owners();
        let parts = parts(hand, shapes, &owner);
        let poses = hand.link_poses(planned, prefgrasp_kinematics::LimitMode::Clamp)?;
        // the palm frame's z is the palm direction (docs/frames.md)
        let normal = hand.palm_pose(&poses).rotation * Vector::Z;
        let preshape = hand
            .fingers
            .iter()
            .map(|f| f.closure(&planned.joints))
            .collect();
        let n = hand.fingers.len();
        Ok(Self {
            hand,
            shapes,
            object,
            oracle: Clearance::new(object),
            settings: *settings,
            parts,
            owner,
            planned: planned.clone(),
            normal,
            current: planned.clone(),
            preshape,
            retreat: 0.0,
            touched: vec![false; n],
            steps: vec![0; n],
            fk: FkBuffers::new(),
            retreat_hint: None,
        })
    }

    /// Starts the approach's back-off search (a plan whose hand intersects
    /// the object) at `retreat` (m, e.g. the same strategy's retreat in the
    /// previous control cycle) instead of at the plan: the boundary between
    /// overlapping and clear retreats is bracketed around it by steps
    /// doubling from the tolerance, then bisected as from the plan. The
    /// palm ends within the same tolerance of contact as without the hint,
    /// with fewer queries when the boundary moved little, though not at the
    /// same point to the bit (and where the clear retreats are not one
    /// interval, at the boundary next to the hint). A hint that is not
    /// positive, or not below [`GraspSettings::max_back_off`], is ignored.
    pub fn retreat_hint(mut self, retreat: Option<f64>) -> Self {
        self.retreat_hint = retreat.filter(|r| r.is_finite());
        self
    }

    /// Runs every phase in turn.
    ///
    /// # Errors
    /// As [`execute_grasp`].
    pub fn run(mut self) -> Result<ExecutedGrasp> {
        match self.settings.approach {
            GraspApproach::OpenOut => self.open_out()?,
            GraspApproach::Open => self.open_fully(),
            GraspApproach::Preshape => {}
        }
        self.approach()?;
        self.close()?;
        self.finish()
    }

    /// The configuration so far.
    pub fn configuration(&self) -> &HandConfiguration {
        &self.current
    }

    /// The palm's offset from the plan along its normal so far (m,
    /// positive when it backed off).
    pub fn retreat(&self) -> f64 {
        self.retreat
    }

    /// The current configuration with the palm moved by `-normal * r` from
    /// the plan.
    fn at_retreat(&self, r: f64) -> HandConfiguration {
        let mut c = self.current.clone();
        c.base.translation = self.planned.base.translation - self.normal * r;
        c
    }

    /// The smallest clearance of shapes `idx` of `config` (a certified
    /// lower bound, exact to the oracle's gap below [`EXACT_BELOW`]).
    fn clearance_of(
        &self,
        config: &HandConfiguration,
        idx: &[usize],
        joints: &[usize],
    ) -> Result<f64> {
        let placed = place_subset(self.hand, self.shapes, config, idx, joints, &self.fk)?;
        let local: Vec<usize> = (0..placed.len()).collect();
        Ok(self.oracle.group(&placed, &local, EXACT_BELOW)?)
    }

    /// The gap of shapes `idx` of `config` moving at most `speeds[k]` (m per
    /// unit of the sweep's parameter) each: the smallest clearance, and the
    /// clear reach `min_k d_k / speeds[k]` (a shape far away but fast can
    /// bound the step less than a slow one near the object). A shape's
    /// clearance is computed exactly only where it could give the smallest
    /// reach or touch; elsewhere a certified lower bound serves.
    fn sweep_gap(
        &self,
        config: &HandConfiguration,
        idx: &[usize],
        joints: &[usize],
        speeds: &[f64],
    ) -> Result<Gap> {
        let placed = place_subset(self.hand, self.shapes, config, idx, joints, &self.fk)?;
        let touch = self.settings.tolerance;
        let mut gap = Gap {
            min: f64::INFINITY,
            reach: f64::INFINITY,
        };
        for (p, &v) in placed.iter().zip(speeds) {
            // a bound above `enough` neither touches nor shortens the reach
            let enough = if v > 0.0 {
                (gap.reach * v).max(touch)
            } else {
                touch
            };
            let cut = enough.min(EXACT_BELOW);
            let d = self.oracle.shape_until(p, cut, enough)?;
            if d <= 0.0 {
                return Ok(Gap {
                    min: 0.0,
                    reach: 0.0,
                });
            }
            gap.min = gap.min.min(d);
            if v > 0.0 {
                gap.reach = gap.reach.min(d / v);
            }
        }
        Ok(gap)
    }

    /// Finger `fi`'s open pose: each driven joint at its limit on the
    /// opening side (the lower limit of a joint that closes upward), which
    /// may lie off the description's closure coupling (the Barrett and the
    /// built-in hands spread their proximal joints outward past the
    /// coupling's open end).
    fn open_pose(&self, fi: usize) -> Vec<(usize, f64)> {
        let limits = self.hand.model.dof_limits();
        self.hand.fingers[fi]
            .joints
            .iter()
            .map(|j| {
                let lim = limits[j.dof];
                let v = if j.closed >= j.open {
                    lim.lower
                } else {
                    lim.upper
                };
                (j.dof, v)
            })
            .collect()
    }

    /// Opens every finger fully ([`GraspApproach::Open`]): each driven
    /// joint to its limit on the opening side.
    pub fn open_fully(&mut self) {
        for fi in 0..self.hand.fingers.len() {
            for (dof, v) in self.open_pose(fi) {
                self.current.joints[dof] = v;
            }
            self.preshape[fi] = self.hand.fingers[fi].closure(&self.current.joints);
        }
    }

    /// Opens each finger whose preshape reaches into the object at the
    /// planned palm pose toward its open pose (each driven joint at its
    /// opening limit, as [`GraspApproach::Open`]), along the straight line in
    /// joint space, to a clear one of the [`GraspSettings::open_samples`]
    /// poses `k / n` of the way next to one that reaches in, found by
    /// bisection on `k` (`log2 n` queries; the most closed clear pose when
    /// the clear poses are those nearer open than some pose, as for a
    /// finger that leaves the object once on its way open). The open pose
    /// itself when it is not clear: the approach then backs the palm off.
    ///
    /// # Errors
    /// The kinematics and geometry errors of placing the hand.
    pub fn open_out(&mut self) -> Result<()> {
        let n = self.settings.open_samples;
        for fi in 0..self.hand.fingers.len() {
            let idx = self.parts.finger_shapes[fi].clone();
            if idx.is_empty() {
                continue;
            }
            let joints = self.parts.finger_joints[fi].clone();
            if self.clearance_of(&self.current, &idx, &joints)? > 0.0 {
                continue;
            }
            let open = self.open_pose(fi);
            let from: Vec<f64> = open.iter().map(|&(d, _)| self.current.joints[d]).collect();
            let at = |this: &Self, t: f64| {
                let mut cfg = this.current.clone();
                for (&(d, v), &q) in open.iter().zip(&from) {
                    cfg.joints[d] = q + t * (v - q);
                }
                cfg
            };
            // bisection on the samples k / n: the preshape (k = 0) reaches
            // in, and when the open pose (k = n) is clear, the clear sample
            // next to a reaching one is found in log2(n) queries
            let (mut reaching, mut clear) = (0_usize, n);
            if self.clearance_of(&at(self, 1.0), &idx, &joints)? > 0.0 {
                while clear - reaching > 1 {
                    let mid = (reaching + clear) / 2;
                    if self.clearance_of(&at(self, mid as f64 / n as f64), &idx, &joints)? > 0.0 {
                        clear = mid;
                    } else {
                        reaching = mid;
                    }
                }
            }
            self.current = at(self, clear as f64 / n as f64);
            self.preshape[fi] = self.hand.fingers[fi].closure(&self.current.joints);
        }
        Ok(())
    }

    /// Approach to contact along the palm normal: back off until the hand
    /// is clear if it intersects the object at the planned palm pose, else
    /// advance until a link first touches, at most
    /// [`GraspSettings::max_advance`] past the plan.
    ///
    /// # Errors
    /// [`GraspError::PalmCannotClear`] when the hand is still inside after
    /// [`GraspSettings::max_back_off`]; the errors of placing the hand.
    pub fn approach(&mut self) -> Result<()> {
        let tol = self.settings.tolerance;
        let h = 0.5 * tol;
        let all: Vec<usize> = (0..self.shapes.shapes.len()).collect();
        let (placed, _) = place(self.hand, self.shapes, &self.at_retreat(0.0))?;
        let clear = |r: f64| -> Result<f64> {
            let moved = translated(&placed, -self.normal * r);
            Ok(self.oracle.group(&moved, &all, EXACT_BELOW)?)
        };
        let d0 = clear(0.0)?;
        let r = if d0 > 0.0 {
            // advance: conservative steps of d + h toward the object (a
            // translation by t moves every point by exactly t: speed 1 in
            // the advance t = -r)
            let mut steps = 0;
            let reached = advance_to_contact(
                |t| clear(-t).map(|d| Gap { min: d, reach: d }),
                0.0,
                Gap { min: d0, reach: d0 },
                self.settings.max_advance,
                1.0,
                h,
                &mut steps,
                self.settings.max_steps,
            )?;
            -reached.s
        } else {
            // back off: doubling steps until clear, then bisect; a clear
            // retreat with clearance d clears the retreats down to r - d
            // (1-Lipschitz in a translation), so the clear end leaps there.
            // (Leaping the overlapping end by the shapes' certified overlap
            // radius cut the queries by a sixth but cost more than it saved.)
            let max = self.settings.max_back_off;
            let short = |x: f64| x * (1.0 - 1e-9);
            let (mut over_r, mut step) = (0.0_f64, tol);
            let mut clear_r = None;
            // a hint (the previous cycle's retreat): bracket the boundary
            // around it, stepping away from it by doubling steps
            if let Some(hint) = self.retreat_hint.filter(|&r| r > 0.0 && r < max) {
                let d = clear(hint)?;
                if d > 0.0 {
                    let mut c = if hint - short(d) > 0.0 {
                        hint - short(d)
                    } else {
                        hint
                    };
                    loop {
                        let probe = c - step;
                        if probe <= 0.0 {
                            break;
                        }
                        let dp = clear(probe)?;
                        if dp <= 0.0 {
                            over_r = probe;
                            break;
                        }
                        c = if probe - short(dp) > over_r {
                            probe - short(dp)
                        } else {
                            probe
                        };
                        step *= 2.0;
                    }
                    clear_r = Some(c);
                } else {
                    over_r = hint;
                }
                step = tol;
            }
            while clear_r.is_none() && over_r < max {
                let next = (over_r + step).min(max);
                let d = clear(next)?;
                if d > 0.0 {
                    let reach = next - short(d);
                    clear_r = Some(if reach > over_r { reach } else { next });
                    break;
                }
                over_r = next;
                step *= 2.0;
            }
            let Some(mut clear_r) = clear_r else {
                let posed = PosedHand {
                    shapes: translated(&placed, -self.normal * max),
                    palm: prefgrasp_kinematics::Pose::IDENTITY,
                    fingertips: Vec::new(),
                };
                let depth = hand_cup_contacts(self.object, &posed, 0.0)?.max_penetration;
                return Err(GraspError::PalmCannotClear {
                    retreat: max,
                    depth,
                });
            };
            while clear_r - over_r > 0.25 * tol {
                let mid = 0.5 * (clear_r + over_r);
                let d = clear(mid)?;
                if d > 0.0 {
                    let reach = mid - short(d);
                    clear_r = if reach > over_r { reach } else { mid };
                } else {
                    over_r = mid;
                }
            }
            clear_r
        };
        self.retreat = r;
        self.current = self.at_retreat(r);
        Ok(())
    }

    /// Closes every finger from its approach preshape toward its closed
    /// limit until its links touch (with breakaway, until every driven
    /// joint is stopped by a touching link it places or reaches the limit).
    ///
    /// # Errors
    /// The errors of placing the hand.
    pub fn close(&mut self) -> Result<()> {
        for fi in 0..self.hand.fingers.len() {
            self.close_finger(fi)?;
        }
        Ok(())
    }

    /// The driven joints of finger `fi` (indices into its `joints`) that
    /// place link `link`: those driving a joint of the link's chain.
    fn drivers_of(&self, fi: usize, link: usize) -> Vec<usize> {
        let chain = self.hand.model.chain_to(link);
        let f = &self.hand.fingers[fi];
        (0..f.joints.len())
            .filter(|&k| {
                chain.iter().any(|&j| {
                    self.hand
                        .model
                        .drive_of_joint(j)
                        .is_some_and(|(d, m, _)| d == f.joints[k].dof && m != 0.0)
                })
            })
            .collect()
    }

    /// One finger's closing with breakaway.
    fn close_finger(&mut self, fi: usize) -> Result<()> {
        let f = &self.hand.fingers[fi];
        let idx = self.parts.finger_shapes[fi].clone();
        if idx.is_empty() || f.joints.is_empty() {
            return Ok(());
        }
        let c_max = f.closure_limits.1;
        let closed: Vec<f64> = f.joints.iter().map(|j| j.value(c_max)).collect();
        let mut moving: Vec<usize> = (0..f.joints.len())
            .filter(|&k| self.current.joints[f.joints[k].dof] != closed[k])
            .collect();
        let tol = self.settings.tolerance;
        let h = 0.5 * tol;
        while !moving.is_empty() {
            // the finger's shapes that a moving joint places
            let moving_dofs: Vec<usize> = moving.iter().map(|&k| f.joints[k].dof).collect();
            let moved_by = |joint: usize| {
                self.hand
                    .model
                    .drive_of_joint(joint)
                    .is_some_and(|(d, m, _)| m != 0.0 && moving_dofs.contains(&d))
            };
            let sweep: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|&si| {
                    self.hand
                        .model
                        .chain_to(self.shapes.shapes[si].link)
                        .iter()
                        .any(|&j| moved_by(j))
                })
                .collect();
            if sweep.is_empty() {
                break;
            }
            let start = self.current.clone();
            let mut target = start.clone();
            for &k in &moving {
                target.joints[f.joints[k].dof] = closed[k];
            }
            let config_at = |s: f64| {
                let mut c = start.clone();
                for &k in &moving {
                    let d = f.joints[k].dof;
                    c.joints[d] = start.joints[d] + s * (target.joints[d] - start.joints[d]);
                }
                c
            };
            // speed bound: per shape, the sum over the joints of its chain
            // that move of |Δq| times the reach from that joint to the
            // shape (prismatic: |Δq|), through the chain's link offsets
            let v0 = joint_values(self.hand, &start.joints);
            let v1 = joint_values(self.hand, &target.joints);
            let poses = self
                .hand
                .link_poses(&start, prefgrasp_kinematics::LimitMode::Clamp)?;
            let placed = self.shapes.place(&poses)?;
            let mut speed = 0.0_f64;
            let mut speeds = Vec::with_capacity(sweep.len());
            for &si in &sweep {
                let bound = sweep_speed_bound(
                    self.hand,
                    self.shapes,
                    &poses,
                    &placed[si],
                    si,
                    &self.owner,
                    fi,
                    (&v0, &v1),
                );
                speed = speed.max(bound);
                speeds.push(bound);
            }
            let joints = self.hand.model.joints_placing(
                &sweep
                    .iter()
                    .map(|&si| self.shapes.shapes[si].link)
                    .collect::<Vec<_>>(),
            );
            let mut steps = self.steps[fi];
            let gap_at = |s: f64| self.sweep_gap(&config_at(s), &sweep, &joints, &speeds);
            let g = gap_at(0.0)?;
            let (s, touching) = if speed > 0.0 {
                let reached = advance_to_contact(
                    gap_at,
                    0.0,
                    g,
                    1.0,
                    speed,
                    h,
                    &mut steps,
                    self.settings.max_steps,
                )?;
                (reached.s, reached.touching)
            } else {
                (1.0, g.min <= h)
            };
            self.steps[fi] = steps;
            self.current = config_at(s);
            if !touching {
                // reached the limit (or the step budget) without touching
                break;
            }
            self.touched[fi] = true;
            if !self.settings.breakaway {
                break;
            }
            // the touching links stop the driven joints that place them
            let sweep_placed = place_subset(
                self.hand,
                self.shapes,
                &self.current,
                &sweep,
                &joints,
                &self.fk,
            )?;
            let mut stopped = Vec::new();
            for (p, &si) in sweep_placed.iter().zip(&sweep) {
                if self.oracle.shape(p, EXACT_BELOW)? <= h {
                    stopped.extend(self.drivers_of(fi, self.shapes.shapes[si].link));
                }
            }
            let before = moving.len();
            moving.retain(|k| !stopped.contains(k));
            if moving.len() == before {
                // a touching shape no moving joint places (not expected):
                // stop rather than loop
                break;
            }
        }
        Ok(())
    }

    /// The contacts of `config` within the tolerance, by the final contact
    /// query (the one the report gives).
    fn measure(&self, config: &HandConfiguration) -> Result<prefgrasp_geometry::ContactReport> {
        let poses = self
            .hand
            .link_poses(config, prefgrasp_kinematics::LimitMode::Clamp)?;
        let posed = PosedHand::new(self.hand, self.shapes, &poses)?;
        Ok(contacts_within(
            self.object,
            &posed,
            self.settings.tolerance,
            false,
            Some(&self.oracle),
        )?)
    }

    /// The last word on penetration is the final contact query's: where it
    /// finds a link deeper than half the tolerance although the clearance
    /// oracle certified every step clear (seen once in 80 000 soak calls: a
    /// proximal link along the rim, 0.71 mm), the palm backs off further
    /// along its normal, the fingers as they are, to the smallest extra
    /// retreat (doubling from the tolerance, then bisection to a quarter of
    /// it) at which the query finds none deeper. Returns the query's report
    /// at the configuration kept.
    fn back_off_to_the_measured_bound(&mut self) -> Result<prefgrasp_geometry::ContactReport> {
        let tol = self.settings.tolerance;
        let base = self.retreat;
        let ok = |this: &Self, extra: f64| -> Result<(bool, prefgrasp_geometry::ContactReport)> {
            let r = this.measure(&this.at_retreat(base + extra))?;
            Ok((r.max_penetration <= 0.5 * tol, r))
        };
        let (mut bad, mut good) = (0.0_f64, tol);
        let mut found = None;
        while base + good <= self.settings.max_back_off {
            let (fine, r) = ok(self, good)?;
            if fine {
                found = Some(r);
                break;
            }
            bad = good;
            good *= 2.0;
        }
        let Some(mut report) = found else {
            let depth = self.measure(&self.current)?.max_penetration;
            return Err(GraspError::PalmCannotClear {
                retreat: self.settings.max_back_off,
                depth,
            });
        };
        while good - bad > 0.25 * tol {
            let mid = 0.5 * (bad + good);
            let (fine, r) = ok(self, mid)?;
            if fine {
                good = mid;
                report = r;
            } else {
                bad = mid;
            }
        }
        self.retreat = base + good;
        self.current = self.at_retreat(self.retreat);
        Ok(report)
    }

    /// The squeeze target and the report of the configuration reached.
    ///
    /// # Errors
    /// The errors of the contact queries.
    pub fn finish(mut self) -> Result<ExecutedGrasp> {
        let hand = self.hand;
        let tol = self.settings.tolerance;
        let mut report = self.measure(&self.current)?;
        if report.max_penetration > 0.5 * tol {
            report = self.back_off_to_the_measured_bound()?;
        }
        let mut squeeze = self.current.joints.clone();
        let limits = hand.model.dof_limits();
        for (fi, f) in hand.fingers.iter().enumerate() {
            if !self.touched[fi] {
                continue;
            }
            for j in &f.joints {
                let dir = (j.closed - j.open).signum();
                let lim = limits[j.dof];
                squeeze[j.dof] = (self.current.joints[j.dof] + dir * self.settings.squeeze)
                    .clamp(lim.lower, lim.upper);
            }
        }
        let planned_penetration = if self.settings.measure_plan {
            let poses = hand.link_poses(&self.planned, prefgrasp_kinematics::LimitMode::Clamp)?;
            let planned_posed = PosedHand::new(hand, self.shapes, &poses)?;
            Some(hand_cup_contacts(self.object, &planned_posed, 0.0)?.max_penetration)
        } else {
            None
        };
        let fingers = hand
            .fingers
            .iter()
            .enumerate()
            .map(|(fi, f)| {
                let idx = &self.parts.finger_shapes[fi];
                let contact = report
                    .contacts
                    .iter()
                    .filter(|c| idx.contains(&c.shape) && c.distance <= tol)
                    .min_by(|a, b| a.distance.total_cmp(&b.distance))
                    .map(|c| FingerContact {
                        link: c.link.unwrap_or(f.tip_link),
                        point: c.cup_point,
                        normal: c.normal,
                        distance: c.distance,
                    });
                let closure = f.closure(&self.current.joints);
                let span = f.closure_limits.1 - self.preshape[fi];
                FingerSettle {
                    contact,
                    planned_closure: f.closure(&self.planned.joints),
                    closure,
                    progress: if span > 0.0 {
                        ((closure - self.preshape[fi]) / span).clamp(0.0, 1.0)
                    } else {
                        1.0
                    },
                    steps: self.steps[fi],
                }
            })
            .collect();
        let touching: Vec<_> = report
            .contacts
            .iter()
            .filter(|c| c.distance <= tol)
            .copied()
            .collect();
        let contacts = if self.settings.patch_points > 1 {
            let poses = hand.link_poses(&self.current, prefgrasp_kinematics::LimitMode::Clamp)?;
            let posed = PosedHand::new(hand, self.shapes, &poses)?;
            let patches = contact_patches(
                self.object,
                &posed,
                &touching,
                tol,
                self.settings.patch_points,
            )?;
            let mut out = Vec::new();
            // one patch per touching contact, in order
            for ((k, patch), c) in (0u32..).zip(patches).zip(&touching) {
                out.extend(patch.into_iter().map(|p| ContactPoint {
                    point: p.point,
                    normal: p.normal,
                    patch: Some(k),
                    link: c.link,
                }));
            }
            out
        } else {
            touching
                .iter()
                .map(|c| ContactPoint {
                    point: c.cup_point,
                    normal: c.normal,
                    patch: None,
                    link: c.link,
                })
                .collect()
        };
        Ok(ExecutedGrasp {
            configuration: self.current,
            squeeze_target: squeeze,
            preshape: self.preshape,
            report: SettleReport {
                fingers,
                palm_retreat: self.retreat,
                max_penetration: report.max_penetration,
                planned_penetration,
                contacts,
            },
        })
    }
}
