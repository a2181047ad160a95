//! A grasp sampler for any (hand, object): candidate palm poses around the
//! object, each executed as a grasping hand does ([`GraspExecution`]) and
//! kept when the executed grasp holds the object (the analytic wrench
//! resistance of [`crate::hold`]).
//!
//! # Candidates
//! Candidate `i` of a seed is drawn from its own random stream (seeded by
//! the seed and `i`), so a candidate does not depend on the others, on the
//! thread that runs it, or on the budget:
//!
//! 1. an outward direction `u`, uniform on the sphere, and a lateral offset
//!    uniform in the square of side `2 · lateral · ρ` across `u` (`ρ` the
//!    object's bounding radius, `c` its centre);
//! 2. the ray from `c + (ρ + 5 cm) u + offset` along `-u`; a ray that misses
//!    the object is drawn again (step 1), and the candidate is *missed* when
//!    8 rays miss; otherwise the first hit `p`
//!    and the object's outward normal `n` there ([`ObjectRef::surface_point`]);
//! 3. the palm direction: `-n` tilted by an angle uniform in
//!    `[0, tilt]` toward a uniform azimuth; the palm centre stands
//!    `standoff` (uniform in its range) behind `p` along the palm direction;
//! 4. the roll about the palm direction, uniform: the palm's forward axis;
//! 5. every finger's preshape closure uniform in `preshape`.
//!
//! The attributes and forward axis are realised on the hand
//! ([`Hand::configuration_from_attributes`], closures clamped to the finger
//! limits) and executed: back off until the open hand is clear, approach to
//! contact, close every finger to contact (issue 30). A candidate whose
//! execution fails (the palm cannot clear within its back-off) is *failed*,
//! not an error. A candidate whose planned hand reaches under
//! [`SamplerSettings::floor`] (the table) is not executed, and an executed
//! grasp with a hand shape under it is rejected too (both *under the
//! floor*). An executed grasp with fewer than two contact points
//! cannot resist opposite weights and is not tested further; the others get
//! the six-direction wrench resistance, and the grasp is *held* when every
//! direction resists the object's weight.
//!
//! # Budget and threads
//! Candidates run in rounds of [`SamplerSettings::batch`] on a thread pool
//! of [`SamplerSettings::threads`] (0: every core). The sampler stops after
//! the round in which [`SamplerSettings::target`] grasps have held, or when
//! [`SamplerSettings::candidates`] are spent, and keeps the first `target`
//! held grasps in candidate order: the result is the same for any number of
//! threads.

use prefgrasp_geometry::{HandShapes, ObjectRef, PlacedShape, PosedHand, Primitive};
use prefgrasp_kinematics::{GraspAttributes, Hand, HandConfiguration, LimitMode, Vector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::execute::{ExecutedGrasp, GraspExecution, GraspSettings};
use crate::hold::{ResistanceSettings, WrenchResistance};
use crate::mass::ObjectMass;

/// How far outside the bounding sphere the candidate rays start (m).
const RAY_START: f64 = 0.05;

/// Rays drawn per candidate before it counts as missed.
const RAY_TRIES: usize = 8;

/// Settings of the grasp sampler.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerSettings {
    /// The seed of the candidates.
    pub seed: u64,
    /// The largest number of candidates tried (the budget, `>= 1`).
    pub candidates: usize,
    /// Stop once this many grasps hold (0: spend the whole budget).
    pub target: usize,
    /// Candidates per round (`>= 1`): the granularity of the stop.
    pub batch: usize,
    /// Threads (0: every core).
    pub threads: usize,
    /// The lateral offset of the candidate rays, as a share of the object's
    /// bounding radius (finite, `>= 0`).
    pub lateral: f64,
    /// The range of the palm centre's distance behind the surface point
    /// along the palm direction (m, finite, `0 <= min <= max`).
    pub standoff: [f64; 2],
    /// The largest angle between the palm direction and the inward surface
    /// normal (rad, in `[0, π/2]`).
    pub tilt: f64,
    /// The range of the preshape closures (in `[0, 1]`, `min <= max`).
    pub preshape: [f64; 2],
    /// The height of a support plane the object stands on (object frame z,
    /// m; `None`: no support): a candidate whose planned hand, or whose
    /// executed grasp, has a shape below it is rejected (*under the
    /// floor*), as a table stops a real hand.
    #[serde(default)]
    pub floor: Option<f64>,
    /// How each candidate is executed.
    pub grasp: GraspSettings,
    /// The holding test.
    pub resistance: ResistanceSettings,
}

impl Default for SamplerSettings {
    /// Seed 0, 40 000 candidates, stop at 1 000 held grasps, rounds of 512
    /// on every core, lateral offsets up to 0.6 ρ, standoffs 0-3 cm, tilts
    /// up to 0.15 rad (8.6°), preshapes 0-0.6, no floor, [`GraspSettings::default`]
    /// without measuring the plan's penetration,
    /// [`ResistanceSettings::default`].
    fn default() -> Self {
        Self {
            seed: 0,
            candidates: 40_000,
            target: 1_000,
            batch: 512,
            threads: 0,
            lateral: 0.6,
            standoff: [0.0, 0.03],
            tilt: 0.15,
            preshape: [0.0, 0.6],
            floor: None,
            grasp: GraspSettings {
                measure_plan: false,
                ..GraspSettings::default()
            },
            resistance: ResistanceSettings::default(),
        }
    }
}

fn invalid(field: &'static str, reason: String) -> GraspError {
    GraspError::InvalidSetting { field, reason }
}

impl SamplerSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.candidates == 0 {
            return Err(invalid("sampler.candidates", "must be at least 1".into()));
        }
        if self.batch == 0 {
            return Err(invalid("sampler.batch", "must be at least 1".into()));
        }
        if !(self.lateral.is_finite() && self.lateral >= 0.0) {
            return Err(invalid(
                "sampler.lateral",
                format!("{} must be finite and non-negative", self.lateral),
            ));
        }
        let [s0, s1] = self.standoff;
        if !(s0.is_finite() && s1.is_finite() && 0.0 <= s0 && s0 <= s1) {
            return Err(invalid(
                "sampler.standoff",
                format!("[{s0}, {s1}] must be finite with 0 <= min <= max"),
            ));
        }
        if !(0.0..=std::f64::consts::FRAC_PI_2).contains(&self.tilt) {
            return Err(invalid(
                "sampler.tilt",
                format!("{} must be in [0, π/2]", self.tilt),
            ));
        }
        let [p0, p1] = self.preshape;
        if !(0.0 <= p0 && p0 <= p1 && p1 <= 1.0) {
            return Err(invalid(
                "sampler.preshape",
                format!("[{p0}, {p1}] must lie in [0, 1] with min <= max"),
            ));
        }
        if self.floor.is_some_and(|f| !f.is_finite()) {
            return Err(invalid(
                "sampler.floor",
                format!("{:?} must be finite", self.floor),
            ));
        }
        self.grasp.validate()?;
        self.resistance.validate()?;
        Ok(())
    }
}

/// One candidate: the planned grasp before it is executed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The candidate's index in its seed's sequence.
    pub index: usize,
    /// The planned attributes (palm direction, palm centre, preshape).
    pub attributes: GraspAttributes,
    /// The palm's forward axis (the roll), unit, orthogonal to the palm
    /// direction.
    pub forward: Vector,
    /// The surface point the palm faces (object frame).
    pub surface_point: Vector,
}

/// A unit vector orthogonal to unit `n`, and a third completing the frame.
fn tangents(n: Vector) -> (Vector, Vector) {
    let a = if n.x.abs() < 0.9 {
        Vector::X
    } else {
        Vector::Y
    };
    let t1 = n.cross(a).normalize();
    (t1, n.cross(t1))
}

/// The random stream of candidate `index` of `seed` (splitmix64 of both).
fn stream(seed: u64, index: usize) -> StdRng {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    StdRng::seed_from_u64(z ^ (z >> 31))
}

fn range(rng: &mut StdRng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// Candidate `index` of the settings' seed on `object` (module docs), with
/// `fingers` preshape closures drawn (the attributes hold three; the rest
/// stay 0); `None` when its ray misses the object.
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings.
pub fn candidate<'a>(
    object: impl Into<ObjectRef<'a>>,
    settings: &SamplerSettings,
    fingers: usize,
    index: usize,
) -> Result<Option<Candidate>> {
    settings.validate()?;
    Ok(draw(object.into(), settings, fingers, index))
}

fn draw(
    object: ObjectRef<'_>,
    settings: &SamplerSettings,
    fingers: usize,
    index: usize,
) -> Option<Candidate> {
    let mut rng = stream(settings.seed, index);
    let (centre, radius) = object.bounding_sphere();
    let l = settings.lateral * radius;
    let hit = (0..RAY_TRIES).find_map(|_| {
        // uniform on the sphere: z uniform in [-1, 1], azimuth uniform
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let rxy = (1.0 - z * z).max(0.0).sqrt();
        let u = Vector::new(rxy * phi.cos(), rxy * phi.sin(), z);
        let (t1, t2) = tangents(u);
        let (a, b) = if l > 0.0 {
            (rng.random_range(-l..l), rng.random_range(-l..l))
        } else {
            (0.0, 0.0)
        };
        let origin = centre + u * (radius + RAY_START) + t1 * a + t2 * b;
        object.cast(origin, -u).map(|t| origin - u * t)
    })?;
    let normal = object.surface_point(hit).normal;
    if !normal.is_finite() || normal == Vector::ZERO {
        return None;
    }
    let inward = -normal.normalize();
    // tilt the palm direction off the inward normal
    let tilt = if settings.tilt > 0.0 {
        rng.random_range(0.0..settings.tilt)
    } else {
        0.0
    };
    let azimuth: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let (n1, n2) = tangents(inward);
    let dir =
        (inward * tilt.cos() + (n1 * azimuth.cos() + n2 * azimuth.sin()) * tilt.sin()).normalize();
    let standoff = range(&mut rng, settings.standoff);
    let palm_centre = hit - dir * standoff;
    let roll: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let (f1, f2) = tangents(dir);
    let forward = f1 * roll.cos() + f2 * roll.sin();
    let mut closures = [0.0; 3];
    for c in closures.iter_mut().take(fingers.min(3)) {
        *c = range(&mut rng, settings.preshape);
    }
    let attributes = GraspAttributes::new(dir, palm_centre, closures).ok()?;
    Some(Candidate {
        index,
        attributes,
        forward,
        surface_point: hit,
    })
}

/// A grasp the sampler kept: its candidate, the plan realised on the hand,
/// the execution and its holding test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledGrasp {
    /// The candidate.
    pub candidate: Candidate,
    /// The candidate realised on the hand (the plan executed).
    pub planned: HandConfiguration,
    /// The executed grasp.
    pub executed: ExecutedGrasp,
    /// The executed grasp's attributes (palm moved to contact, closures at
    /// contact).
    pub attributes: GraspAttributes,
    /// The executed grasp's wrench resistance (it holds).
    pub resistance: WrenchResistance,
}

/// What happened to one candidate.
enum Outcome {
    Missed,
    Failed(String),
    Loose,
    UnderFloor,
    Dropped,
    Held(Box<SampledGrasp>),
}

/// What the sampler found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledGrasps {
    /// The held grasps, in candidate order (at most the target).
    pub grasps: Vec<SampledGrasp>,
    /// Candidates tried (the rounds run).
    pub candidates: usize,
    /// Candidates whose ray missed the object.
    pub missed: usize,
    /// Candidates whose execution failed (the palm could not clear).
    pub failed: usize,
    /// Candidates whose planned hand, or executed grasp, has a shape under
    /// the floor.
    pub under_floor: usize,
    /// Executed grasps with fewer than two contact points.
    pub loose: usize,
    /// Executed grasps that were tested and did not hold.
    pub dropped: usize,
    /// Grasps that held (over all rounds run; `grasps` keeps the first
    /// `target`).
    pub held: usize,
    /// The first failed execution's error, if any (to tell a real fault
    /// from a pose that cannot clear).
    pub first_failure: Option<String>,
}

impl SampledGrasps {
    /// The share of candidates tried whose executed grasp held.
    pub fn hold_share(&self) -> f64 {
        if self.candidates == 0 {
            0.0
        } else {
            self.held as f64 / self.candidates as f64
        }
    }
}

/// Samples holding grasps of `hand` (collision shapes `shapes`) on
/// `object` of mass properties `mass` (see the module docs).
///
/// # Errors
/// [`GraspError::InvalidSetting`] for invalid settings or mass;
/// [`GraspError::NoShapes`] for a hand without collision shapes (or shapes
/// of another hand); a thread pool that cannot start
/// ([`GraspError::InvalidSetting`] naming `sampler.threads`).
pub fn sample_grasps<'a>(
    hand: &Hand,
    shapes: &HandShapes,
    object: impl Into<ObjectRef<'a>>,
    mass: &ObjectMass,
    settings: &SamplerSettings,
) -> Result<SampledGrasps> {
    settings.validate()?;
    mass.validate()?;
    crate::placement::check_shapes(hand, shapes)?;
    let object = object.into();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| invalid("sampler.threads", e.to_string()))?;
    let fingers = hand.fingers.len();
    let mut out = SampledGrasps {
        grasps: Vec::new(),
        candidates: 0,
        missed: 0,
        failed: 0,
        under_floor: 0,
        loose: 0,
        dropped: 0,
        held: 0,
        first_failure: None,
    };
    let target = if settings.target == 0 {
        usize::MAX
    } else {
        settings.target
    };
    let mut start = 0;
    while start < settings.candidates && out.held < target {
        let end = (start + settings.batch).min(settings.candidates);
        let outcomes: Vec<Outcome> = pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| evaluate(hand, shapes, object, mass, settings, fingers, i))
                .collect()
        });
        out.candidates = end;
        for o in outcomes {
            match o {
                Outcome::Missed => out.missed += 1,
                Outcome::Failed(e) => {
                    out.failed += 1;
                    out.first_failure.get_or_insert(e);
                }
                Outcome::Loose => out.loose += 1,
                Outcome::UnderFloor => out.under_floor += 1,
                Outcome::Held(g) => {
                    out.held += 1;
                    if out.grasps.len() < target {
                        out.grasps.push(*g);
                    }
                }
                Outcome::Dropped => out.dropped += 1,
            }
        }
        start = end;
    }
    Ok(out)
}

/// Whether a hand shape reaches below the plane `z = floor`.
fn under(hand: &PosedHand, floor: f64) -> bool {
    hand.shapes.iter().any(|s| {
        s.centre.z - s.radius < floor && {
            // the shape's lowest point: its distance to a slab under the
            // floor is zero when it reaches below
            let slab = PlacedShape::new(
                prefgrasp_kinematics::Pose::from_translation(Vector::new(
                    s.centre.x,
                    s.centre.y,
                    floor - 1.0,
                )),
                Primitive::Box {
                    half_extents: Vector::new(1.0, 1.0, 1.0),
                },
                None,
            );
            s.distance_to(&slab) <= 0.0
        }
    })
}

fn evaluate(
    hand: &Hand,
    shapes: &HandShapes,
    object: ObjectRef<'_>,
    mass: &ObjectMass,
    settings: &SamplerSettings,
    fingers: usize,
    index: usize,
) -> Outcome {
    let Some(candidate) = draw(object, settings, fingers, index) else {
        return Outcome::Missed;
    };
    let run = || -> Result<Outcome> {
        let planned = hand.configuration_from_attributes(
            &candidate.attributes,
            candidate.forward,
            LimitMode::Clamp,
        )?;
        if let Some(floor) = settings.floor {
            // a plan whose hand reaches under the table is not executed: a
            // planner cannot put the hand there, and most candidates from
            // below are such plans (the execution costs far more than this)
            let posed = PosedHand::from_configuration(hand, shapes, &planned, LimitMode::Clamp)?;
            if under(&posed, floor) {
                return Ok(Outcome::UnderFloor);
            }
        }
        let executed =
            GraspExecution::new(hand, shapes, object, &planned, &settings.grasp)?.run()?;
        if let Some(floor) = settings.floor {
            let posed = PosedHand::from_configuration(
                hand,
                shapes,
                &executed.configuration,
                LimitMode::Clamp,
            )?;
            if under(&posed, floor) {
                return Ok(Outcome::UnderFloor);
            }
        }
        if executed.report.contacts.len() < 2 {
            return Ok(Outcome::Loose);
        }
        let Some(resistance) =
            executed.wrench_resistance_if_held(hand, object, mass, &settings.resistance)?
        else {
            return Ok(Outcome::Dropped);
        };
        let attributes = hand.attributes_with(&executed.configuration, LimitMode::Clamp)?;
        Ok(Outcome::Held(Box::new(SampledGrasp {
            candidate,
            planned,
            executed,
            attributes,
            resistance,
        })))
    };
    run().unwrap_or_else(|e| Outcome::Failed(e.to_string()))
}
