//! Settling a planned grasp on the object: the configuration a
//! position-controlled hand reaches when it executes the plan.
//!
//! # The execution model
//!
//! 1. **Approach.** The palm comes in along its normal and stops at the
//!    planned pose, or where it first touches the object: if the planned
//!    palm (the shapes no finger moves) intersects the object, it retreats
//!    along its normal until it is clear (within
//!    [`SettleSettings::tolerance`]). With [`Approach::OpenHand`] the whole
//!    open hand (fingers at the open end of their closure ranges) is kept
//!    clear instead: the literal approach of a hand whose open fingers point
//!    at the object, which for the built-in hands (straight 13.5 cm
//!    fingers) stops the palm about 10 cm short of side grasps.
//! 2. **Closing.** Each finger then closes from open toward its planned
//!    joint values along the straight line in joint space between them
//!    (for a plan made from closures, exactly the hand description's
//!    coupling: every closure-driven joint moves in proportion, and joints
//!    that follow others through `<mimic>` follow them through forward
//!    kinematics) and stops at its first contact with the object. The
//!    sweep is conservative advancement: from a clearance `d`, the finger
//!    advances by `(d + tol) / L`, where `L` bounds the speed of every
//!    point of the finger's shapes along the path (a triangle-inequality
//!    bound over the chain, exact for rigid links), so no point moves by
//!    more than `d + tol`: a step that ends overlapping brackets the first
//!    contact, which bisection then finds, and a contact the sweep passes
//!    over is never deeper than `tol / 2`; it stops when the clearance is
//!    below the tolerance. The clearances are certified lower bounds:
//!    separations to within 5 µm (the crate's own GJK with a duality-gap
//!    stop, no penetration depths) near the object and cheap bounds away
//!    from it. A finger that is inside
//!    the object already when open (its open pose points into the object)
//!    instead opens out of it from the plan: the most closed pose on the
//!    path, scanning from the plan toward open in
//!    [`SettleSettings::open_samples`] steps, that is clear, from which it
//!    closes to first contact as above. If no pose on its path is clear, the
//!    palm retreats further along its normal (to a quarter of the
//!    tolerance) until every finger
//!    has one; [`GraspError::FingerStartsInside`] if none has within
//!    [`SettleSettings::max_retreat`]. Fingers do not collide with each
//!    other (not modelled).
//!
//! The result keeps every finger's contact (link, point, normal), the
//! closure reached and planned, the palm's retreat, and the executed
//! hand's largest penetration (0 up to round-off; against the decomposed
//! wall of [`prefgrasp_geometry::hand_cup_contacts`], at most [`prefgrasp_geometry::CupGeometry::wall_error`],
//! under 0.05 mm for the default cup).

//!
//! # In a control loop
//!
//! Consecutive cycles settle nearby plans. [`settle_warm`] starts the
//! retreat search at the previous settle's retreat; [`settle_remembering`]
//! also carries the open-out scan's certified answers over (a
//! [`SettleMemory`]: each scan pose's answers hold under any motion of the
//! pose shorter than their certificates, and the next settle bounds how far
//! each pose moved). Both return what a settle from the same hint returns,
//! to the bit; the memory saves about half of the scan's geometric queries
//! at 1 mm and 0.01 rad of motion per cycle (`tests/settle_reference.rs`).

use prefgrasp_kinematics::model::JointKind;
use prefgrasp_kinematics::{Hand, HandConfiguration, Vector};
use serde::{Deserialize, Serialize};

mod phases;

use phases::settle_from;

use crate::error::{GraspError, Result};
use crate::quality::ContactPoint;
use prefgrasp_geometry::ObjectRef;
use prefgrasp_geometry::{HandShapes, PlacedShape};

/// What the approach keeps clear of the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Approach {
    /// The palm's shapes (those no finger moves); fingers inside the object
    /// when open open out of it from the plan.
    #[default]
    Palm,
    /// The palm and the open fingers (the hand as it approaches with
    /// straight fingers).
    OpenHand,
}

/// Settings of [`settle`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettleSettings {
    /// Contact tolerance (m): a finger stops when its clearance is below
    /// it, and the palm retreats until its clearance is within it.
    pub tolerance: f64,
    /// The largest palm retreat tried (m).
    pub max_retreat: f64,
    /// The most advancement steps per finger (the sweep stops there and
    /// reports the clearance reached).
    pub max_steps: usize,
    /// What the approach keeps clear.
    pub approach: Approach,
    /// Poses tried, from the plan toward open, for a finger that is inside
    /// the object when open (at least 1).
    pub open_samples: usize,
    /// Whether to measure the planned hand's penetration
    /// ([`SettleReport::planned_penetration`]; a contact query with
    /// penetration depths, about as costly as the settling itself).
    #[serde(default = "yes")]
    pub measure_plan: bool,
}

fn yes() -> bool {
    true
}

impl Default for SettleSettings {
    /// 0.1 mm tolerance, at most 0.3 m of retreat, 200 steps, the palm
    /// kept clear, 16 poses to open out of the object, the plan's
    /// penetration measured.
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            max_retreat: 0.3,
            max_steps: 200,
            approach: Approach::Palm,
            open_samples: 16,
            measure_plan: true,
        }
    }
}

impl SettleSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "settle.tolerance",
                reason: format!("{} must be finite and positive", self.tolerance),
            });
        }
        if !(self.max_retreat.is_finite() && self.max_retreat >= 0.0) {
            return Err(GraspError::InvalidSetting {
                field: "settle.max_retreat",
                reason: format!("{} must be finite and non-negative", self.max_retreat),
            });
        }
        if self.max_steps == 0 {
            return Err(GraspError::InvalidSetting {
                field: "settle.max_steps",
                reason: "must be at least 1".into(),
            });
        }
        if self.open_samples == 0 {
            return Err(GraspError::InvalidSetting {
                field: "settle.open_samples",
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Where a finger touches the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerContact {
    /// The hand link touching (index into the model's links).
    pub link: usize,
    /// The contact point on the object (object frame).
    pub point: Vector,
    /// The object's unit surface normal there, out of the object.
    pub normal: Vector,
    /// The signed distance between finger and object (m; within the
    /// tolerance of 0).
    pub distance: f64,
}

/// How one finger settled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSettle {
    /// The finger's contact, `None` if it reached its planned closure
    /// without touching.
    pub contact: Option<FingerContact>,
    /// The finger's closure in the plan ([`prefgrasp_kinematics::Finger::closure`]).
    pub planned_closure: f64,
    /// The closure it reached.
    pub closure: f64,
    /// The share of the way from open to the plan that it closed, in `[0, 1]`.
    pub progress: f64,
    /// Advancement steps taken.
    pub steps: usize,
}

/// What settling did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleReport {
    /// One entry per finger, in finger order.
    pub fingers: Vec<FingerSettle>,
    /// How far the palm retreated along its normal (m, `>= 0`).
    pub palm_retreat: f64,
    /// The largest penetration of the executed hand into the object (m).
    pub max_penetration: f64,
    /// The largest penetration of the planned hand (m), for comparison;
    /// `None` unless [`SettleSettings::measure_plan`].
    pub planned_penetration: Option<f64>,
    /// Every contact of the executed hand (fingers and palm) within the
    /// tolerance: what the grasp quality is computed from.
    pub contacts: Vec<ContactPoint>,
}

impl SettleReport {
    /// The number of fingers in contact.
    pub fn fingers_in_contact(&self) -> usize {
        self.fingers.iter().filter(|f| f.contact.is_some()).count()
    }

    /// The mean closure given up to contact (planned minus reached).
    pub fn mean_closure_given_up(&self) -> f64 {
        if self.fingers.is_empty() {
            return 0.0;
        }
        self.fingers
            .iter()
            .map(|f| f.planned_closure - f.closure)
            .sum::<f64>()
            / self.fingers.len() as f64
    }
}

/// The executed configuration and what settling did.
#[derive(Debug, Clone, PartialEq)]
pub struct SettledGrasp {
    /// The configuration the hand reaches.
    pub configuration: HandConfiguration,
    /// The report.
    pub report: SettleReport,
}

/// Clearances above this are returned as cheap lower bounds (m): the
/// advancement steps they give are long enough.
const EXACT_BELOW: f64 = 0.01;

/// The clearance a scan pose is certified to (m): a pose clear by this
/// much is clear for every retreat within it.
const CERTIFY: f64 = 2e-3;

/// Taken off a certified clearance before it is trusted at other
/// retreats (m): twice the oracle's convergence gap, so that an answer
/// reused is the one a fresh query would give.
const CLEAR_MARGIN: f64 = 1e-5;

/// What one query told of a scan pose: at retreat `r` (the pose translated
/// by `-normal r`), clear or not, and the same answer for every pose
/// within `radius` of it.
#[derive(Debug, Clone, Copy)]
struct Cert {
    /// The retreat it was asked at, this settle.
    r: f64,
    /// The palm normal times `r` (the translation, up to sign).
    t: Vector,
    clear: bool,
    /// For a certificate of this settle: the answer holds at every retreat
    /// within it of `r`. For one carried from an earlier settle: at every
    /// translation within it of `t` (the pose's own motion since then
    /// already taken off).
    radius: f64,
    /// Carried from an earlier settle (of a nearby plan).
    carried: bool,
}

impl Cert {
    /// The answer at retreat `r` along `normal`, if this certifies it.
    fn answer(&self, normal: Vector, r: f64) -> Option<bool> {
        let covered = if self.carried {
            (normal * r - self.t).length() < self.radius
        } else {
            r == self.r || (r - self.r).abs() < self.radius
        };
        covered.then_some(self.clear)
    }
}

/// The most certificates a scan pose carries to the next settle.
const CARRIED: usize = 6;

/// What a settle learnt that the settle of a nearby plan (the same
/// strategy's in the next control cycle) reuses: the palm's retreat (the
/// hint of [`settle_warm`]) and, for every pose of the open-out scan that
/// it tested, where that pose was and which answers it certified.
///
/// Separations and overlaps are 1-Lipschitz under rigid motion: a scan
/// pose certified clear by a separation `d` (or overlapping with a probe
/// ball `ρ` deep) stays so under any motion that moves no point of it by
/// `d` (or `ρ`) or more. The next settle bounds how far each of its scan
/// poses moved from the remembered one — first in joint space, before
/// placing the pose (the chain's link lengths times each configuration
/// value's change, plus the base's translation and its rotation's chord
/// `2 |q₁ ∓ q₀|` times the finger's reach), then, if that certifies
/// nothing, from the placed shapes (each bounding sphere's centre
/// displacement plus its radius times its rotation's chord) — and reuses
/// every remembered answer still certified; a pose answered from memory
/// keeps the remembered pose as its reference.
/// The answers reused are the ones a fresh query would give, so a settle
/// from a memory returns exactly what [`settle_warm`] from the same
/// previous report returns, with fewer geometric queries.
///
/// A memory belongs to one hand, shape set, object and scan setting
/// ([`SettleSettings::open_samples`]); a memory of other scan settings or
/// another hand's fingers is ignored (the retreat hint is still used), but
/// one of another *object* is not detected: keep one memory per object.
#[derive(Debug, Clone, Default)]
pub struct SettleMemory {
    retreat: Option<f64>,
    scan: Option<ScanMemory>,
    queries: usize,
}

#[derive(Debug, Clone)]
struct ScanMemory {
    open_samples: usize,
    /// Per finger, per slot (`open_samples` is the open pose).
    /// (shared: a pose answered from memory carries its slot on as is)
    slots: Vec<Vec<Option<std::sync::Arc<SlotMemory>>>>,
}

#[derive(Debug, Clone)]
struct SlotMemory {
    /// The pose's shapes at no retreat.
    shapes: Vec<PlacedShape>,
    /// The base and the values of the configuration's entries in
    /// [`Reach::dofs`] (in that order) that placed them: [`Reach::moved`]
    /// bounds the motion from them without forward kinematics.
    base: prefgrasp_kinematics::Pose,
    dofs: Vec<f64>,
    certs: Vec<Cert>,
}

/// How far a finger's shapes can move per unit of each independent joint
/// and of the base's rotation, whatever the configuration (chain lengths of
/// the hand's description): a bound on a scan pose's motion between two
/// cycles without placing it.
struct Reach {
    /// `(dof, m per unit)`: the joints a configuration value drives
    /// (`<mimic>` followers with their multipliers) move no point of the
    /// finger's shapes by more than this times its change. A revolute
    /// joint's share is the point's distance from the joint's frame,
    /// through the chain's link offsets; a prismatic joint's is 1.
    dofs: Vec<(usize, f64)>,
    /// The farthest the finger's shapes reach from the base's origin (m).
    from_base: f64,
}

impl Reach {
    /// The reach of finger shapes `idx`.
    fn of(hand: &Hand, shapes: &HandShapes, idx: &[usize]) -> Self {
        let joints = hand.model.joints();
        let mut per_joint = vec![0.0_f64; joints.len()];
        let mut from_base = 0.0_f64;
        for &si in idx {
            let s = &shapes.shapes[si];
            // distance from the current frame to any point of the shape
            let mut acc = s.origin.translation.length() + s.primitive.bounding_radius();
            for &j in hand.model.chain_to(s.link).iter().rev() {
                let joint = &joints[j];
                let (per_unit, travel) = match joint.kind {
                    JointKind::Prismatic => {
                        (1.0, joint.limits.lower.abs().max(joint.limits.upper.abs()))
                    }
                    JointKind::Fixed => (0.0, 0.0),
                    JointKind::Revolute | JointKind::Continuous => (acc, 0.0),
                    // a kind of joint this bound does not know: no bound
                    _ => (f64::INFINITY, f64::INFINITY),
                };
                per_joint[j] = per_joint[j].max(per_unit);
                acc += joint.origin.translation.length() + travel;
            }
            from_base = from_base.max(acc);
        }
        let mut per_dof = vec![0.0_f64; hand.model.dof_limits().len()];
        for (j, r) in per_joint.into_iter().enumerate() {
            if r > 0.0
                && let Some((d, m, _)) = hand.model.drive_of_joint(j)
                && m != 0.0
            {
                per_dof[d] += m.abs() * r;
            }
        }
        Self {
            dofs: per_dof
                .into_iter()
                .enumerate()
                .filter(|&(_, r)| r > 0.0)
                .collect(),
            from_base,
        }
    }

    /// A bound on how far any point of the finger's shapes moves from the
    /// hand at (`b0`, `v0`: the values of [`Reach::dofs`], in order) to the
    /// hand at base `b1` with configuration values `v1(dof)` (m): the base's
    /// translation, its rotation's chord `2 |q₁ ∓ q₀|` times the reach from
    /// the base, and each configuration value's change times its reach (the
    /// triangle inequality along the straight line between the two; forward
    /// kinematics' clamping into the limits moves a joint no further).
    fn moved(
        &self,
        b0: &prefgrasp_kinematics::Pose,
        v0: &[f64],
        b1: &prefgrasp_kinematics::Pose,
        v1: impl Fn(usize) -> f64,
    ) -> f64 {
        if v0.len() != self.dofs.len() {
            return f64::INFINITY;
        }
        let (qa, qb) = (b0.rotation, b1.rotation);
        let dq = if qa.dot(qb) >= 0.0 { qb - qa } else { qb + qa };
        // a term whose change is 0 adds 0, even with an unbounded reach
        let term = |change: f64, reach: f64| if change == 0.0 { 0.0 } else { change * reach };
        let mut d =
            (b1.translation - b0.translation).length() + term(2.0 * dq.length(), self.from_base);
        for (&(k, r), &old) in self.dofs.iter().zip(v0) {
            d += term((v1(k) - old).abs(), r);
        }
        // round-off of the poses and of this bound
        d + 1e-9
    }
}

impl SettleMemory {
    /// An empty memory (the first settle is cold).
    pub fn new() -> Self {
        Self::default()
    }

    /// The palm retreat of the settle that wrote it (m), if it retreated.
    pub fn palm_retreat(&self) -> Option<f64> {
        self.retreat
    }

    /// The geometric pose queries (overlap or separation of one scan pose)
    /// the settle that wrote it made in its open-out scan: the answers it
    /// could not reuse.
    pub fn scan_queries(&self) -> usize {
        self.queries
    }
}

impl From<&SettleReport> for SettleMemory {
    /// The retreat hint of a report, without scan certificates (what
    /// [`settle_warm`] uses).
    fn from(report: &SettleReport) -> Self {
        Self {
            retreat: Some(report.palm_retreat),
            scan: None,
            queries: 0,
        }
    }
}

/// A bound on how far any point of the shapes `new` moved from `old` (m):
/// per shape, its bounding sphere's centre displacement plus the sphere's
/// radius times the rotation's chord `‖R₁ − R₀‖ = 2 sin(θ/2) ≤ 2 |q₁ ∓ q₀|`.
fn displacement(old: &[PlacedShape], new: &[PlacedShape]) -> f64 {
    if old.len() != new.len() {
        return f64::INFINITY;
    }
    old.iter()
        .zip(new)
        .map(|(a, b)| {
            if a.primitive != b.primitive || a.link != b.link {
                return f64::INFINITY;
            }
            let (qa, qb) = (a.pose.rotation, b.pose.rotation);
            let dq = if qa.dot(qb) >= 0.0 { qb - qa } else { qb + qa };
            (b.centre - a.centre).length() + 2.0 * dq.length() * a.radius.max(b.radius)
        })
        .fold(0.0, f64::max)
        // round-off of the poses and of this bound
        + 1e-9
}

/// Settles a planned configuration of `hand` on the object (see the module
/// docs for the execution model).
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings;
/// the geometry crate's pose error ([`GraspError::Geometry`]) for a non-finite or non-unit base pose;
/// the kinematics errors of a configuration of the wrong length or with
/// non-finite joints; [`GraspError::NoShapes`] for a hand without
/// collision shapes or shapes of another hand;
/// [`GraspError::PalmCannotClear`] when the retreat needed exceeds
/// [`SettleSettings::max_retreat`]; [`GraspError::FingerStartsInside`]
/// for a finger inside the object when open that cannot open out of it
/// (inside at every pose tried between open and the plan).
pub fn settle<'a>(
    hand: &Hand,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    planned: &HandConfiguration,
    settings: &SettleSettings,
) -> Result<SettledGrasp> {
    settle_warm(hand, shapes, object, planned, settings, None)
}

/// [`settle()`] warm-started from the settle of a nearby plan (the previous
/// control cycle's, in a streaming loop; `None` settles cold). Where a finger that is inside the
/// object when open needs the palm to back off beyond the palm's own
/// retreat, the search for that retreat starts at `previous`'s palm
/// retreat and walks from it in steps of a quarter of the tolerance,
/// doubling, until it brackets the retreat, which halving then resolves:
/// about `2 log2(Δ / (tol / 4))` tests for a retreat that moved by `Δ`
/// instead of the cold search's bracket from the palm's retreat in 5 mm
/// steps and a dozen halvings. The result follows the same rules as a
/// cold [`settle()`] of `planned`: its retreat is within a quarter of the
/// tolerance of the cold one (both resolve the same threshold to that
/// precision), and the fingers close to first contact from it as they
/// would.
///
/// # Errors
/// As [`settle()`].
pub fn settle_warm<'a>(
    hand: &Hand,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    planned: &HandConfiguration,
    settings: &SettleSettings,
    previous: Option<&SettleReport>,
) -> Result<SettledGrasp> {
    let memory = previous.map(SettleMemory::from);
    settle_from(
        hand,
        shapes,
        object.into(),
        planned,
        settings,
        memory.as_ref(),
    )
    .map(|(g, _)| g)
}

/// [`settle_warm`] from a [`SettleMemory`] (`None` settles cold), returning
/// the settle and its memory for the next one: the retreat hint of
/// [`settle_warm`] and the certified answers of the open-out scan. The
/// settle is the one [`settle_warm`] returns from the report that wrote
/// the memory (the same configuration and report, to the bit); only the
/// number of geometric queries differs ([`SettleMemory::scan_queries`]).
/// `memory` is not changed (on error nothing is lost).
///
/// # Errors
/// As [`settle()`].
pub fn settle_remembering<'a>(
    hand: &Hand,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    planned: &HandConfiguration,
    settings: &SettleSettings,
    memory: Option<&SettleMemory>,
) -> Result<(SettledGrasp, SettleMemory)> {
    settle_from(hand, shapes, object.into(), planned, settings, memory)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::placement::parts;
    use prefgrasp_geometry::Primitive;
    use prefgrasp_kinematics::{Pose, Rotation};
    use proptest::prelude::*;

    fn pose(t: [f64; 3], axis: [f64; 3], angle: f64) -> Pose {
        let axis = Vector::from_array(axis).normalize_or(Vector::Z);
        Pose::from_parts(
            Vector::from_array(t),
            Rotation::from_axis_angle(axis, angle),
        )
    }

    proptest! {
        /// Every point of a shape (sampled in its bounding ball, which
        /// contains it) moves by at most the bound, for small and large
        /// rigid motions; and the bound is not loose by more than the
        /// sphere's diameter plus the centre's motion.
        #[test]
        fn displacement_bounds_every_point(
            t0 in prop::array::uniform3(-0.1..0.1f64),
            t1 in prop::array::uniform3(-0.1..0.1f64),
            a0 in prop::array::uniform3(-1.0..1.0f64),
            a1 in prop::array::uniform3(-1.0..1.0f64),
            ang0 in -3.1..3.1f64,
            ang1 in -3.1..3.1f64,
            small in any::<bool>(),
            u in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 40),
        ) {
            let prims = [
                Primitive::Capsule { radius: 0.01, half_length: 0.02 },
                Primitive::Box { half_extents: Vector::new(0.01, 0.02, 0.005) },
                Primitive::Cylinder { radius: 0.008, half_length: 0.015 },
                Primitive::Sphere { radius: 0.01 },
            ];
            let p0 = pose(t0, a0, ang0);
            // a small motion (a control cycle's) or an arbitrary one
            let p1 = if small {
                Pose::from_parts(
                    p0.translation + Vector::from_array(t1) * 1e-2,
                    Rotation::from_axis_angle(
                        Vector::from_array(a1).normalize_or(Vector::X),
                        ang1 * 1e-2,
                    ) * p0.rotation,
                )
            } else {
                pose(t1, a1, ang1)
            };
            let old: Vec<PlacedShape> = prims.iter().map(|&p| PlacedShape::new(p0, p, Some(3))).collect();
            let new: Vec<PlacedShape> = prims.iter().map(|&p| PlacedShape::new(p1, p, Some(3))).collect();
            let bound = displacement(&old, &new);
            let mut worst = 0.0_f64;
            for (s, n) in old.iter().zip(&new) {
                for v in &u {
                    let local = Vector::from_array(*v).clamp_length_max(1.0) * s.radius;
                    let moved = (n.pose.transform_point(local) - s.pose.transform_point(local)).length();
                    worst = worst.max(moved);
                    prop_assert!(moved <= bound, "{moved} > {bound}");
                }
            }
            let centre = (p1.translation - p0.translation).length();
            // the chord is at most 2 |q1 - q0| <= 2 sqrt 2; the capsule reaches 3 cm
            prop_assert!(bound <= centre + 2.0 * std::f64::consts::SQRT_2 * 0.03 + 1e-9);
            prop_assert!(bound >= worst);
        }
    }

    proptest! {
        /// The joint-space bound of a scan pose's motion ([`Reach::moved`])
        /// holds for every point of every finger shape of the built-in
        /// hands (sampled in their bounding balls, placed by forward
        /// kinematics) between two configurations a control cycle apart
        /// or far apart, joints clamped into their limits included.
        #[test]
        fn reach_bounds_every_point_of_a_finger(
            which in 0..2usize,
            t0 in prop::array::uniform3(-0.1..0.1f64),
            t1 in prop::array::uniform3(-0.1..0.1f64),
            a0 in prop::array::uniform3(-1.0..1.0f64),
            a1 in prop::array::uniform3(-1.0..1.0f64),
            ang0 in -3.1..3.1f64,
            ang1 in -3.1..3.1f64,
            q0 in prop::collection::vec(-0.3..1.9f64, 16),
            dq in prop::collection::vec(-1.0..1.0f64, 16),
            small in any::<bool>(),
            u in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 12),
        ) {
            let hand = if which == 0 {
                prefgrasp_kinematics::builtin::three_finger()
            } else {
                prefgrasp_kinematics::builtin::two_finger()
            }
            .unwrap();
            let shapes = HandShapes::new(&hand, &prefgrasp_geometry::ShapeSettings::default()).unwrap();
            let owner = hand.joint_owners();
            let parts = parts(&hand, &shapes, &owner);
            let m = hand.model.dof_limits().len();
            let scale = if small { 1e-2 } else { 1.0 };
            let c0 = HandConfiguration { base: pose(t0, a0, ang0), joints: q0[..m].to_vec() };
            let c1 = HandConfiguration {
                base: if small {
                    Pose::from_parts(
                        c0.base.translation + Vector::from_array(t1) * scale,
                        Rotation::from_axis_angle(
                            Vector::from_array(a1).normalize_or(Vector::X),
                            ang1 * scale,
                        ) * c0.base.rotation,
                    )
                } else {
                    pose(t1, a1, ang1)
                },
                joints: (0..m).map(|k| q0[k] + dq[k] * scale).collect(),
            };
            // the motion, the base's rotation alone, the joints alone
            let turned = HandConfiguration {
                base: Pose::from_parts(c0.base.translation, c1.base.rotation),
                joints: c0.joints.clone(),
            };
            let bent = HandConfiguration { base: c0.base, joints: c1.joints.clone() };
            for c1 in [c1, turned, bent] {
            let p0 = hand.link_poses(&c0, prefgrasp_kinematics::LimitMode::Clamp).unwrap();
            let p1 = hand.link_poses(&c1, prefgrasp_kinematics::LimitMode::Clamp).unwrap();
            for idx in &parts.finger_shapes {
                let reach = Reach::of(&hand, &shapes, idx);
                let v0: Vec<f64> = reach.dofs.iter().map(|&(d, _)| c0.joints[d]).collect();
                let bound = reach.moved(&c0.base, &v0, &c1.base, |d| c1.joints[d]);
                for &si in idx {
                    let sh = &shapes.shapes[si];
                    let (w0, w1) = (p0.poses[sh.link] * sh.origin, p1.poses[sh.link] * sh.origin);
                    let r = sh.primitive.bounding_radius();
                    for v in &u {
                        let local = Vector::from_array(*v).clamp_length_max(1.0) * r;
                        let moved = (w1.transform_point(local) - w0.transform_point(local)).length();
                        prop_assert!(moved <= bound, "{moved} > {bound}");
                    }
                }
                // the same configuration: no motion
                let same = reach.moved(&c0.base, &v0, &c0.base, |d| c0.joints[d]);
                prop_assert!(same <= 1e-9 + 1e-15);
            }
            }
        }
    }

    #[test]
    fn displacement_of_other_shapes_is_infinite() {
        let p = Pose::IDENTITY;
        let a = [PlacedShape::new(
            p,
            Primitive::Sphere { radius: 0.01 },
            Some(1),
        )];
        let b = [PlacedShape::new(
            p,
            Primitive::Sphere { radius: 0.02 },
            Some(1),
        )];
        let c = [PlacedShape::new(
            p,
            Primitive::Sphere { radius: 0.01 },
            Some(2),
        )];
        assert_eq!(displacement(&a, &b), f64::INFINITY);
        assert_eq!(displacement(&a, &c), f64::INFINITY);
        assert_eq!(displacement(&a, &a[..0]), f64::INFINITY);
        assert!(displacement(&a, &a) <= 1e-9);
    }
}
