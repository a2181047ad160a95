//! Tasks as predicates on an executed grasp (issue 31): what a grasp must
//! leave free, touch, or how the palm must stand for a task, so that task
//! models are fitted on grasps the hand can take and that serve the task
//! rather than on hand-written distributions.
//!
//! # The vocabulary
//! A [`TaskPredicates`] file (TOML or JSON, docs/data-format.md) names
//! regions of the object frame and, per task, rules over them:
//!
//! * `keep_out`: no collision shape of the hand comes within `margin` of
//!   the region (e.g. the cup's opening for *Use*, the bottle's neck for
//!   *pour*);
//! * `contact_in`: at least one contact point of the executed grasp lies in
//!   the region (e.g. a hand on the handle);
//! * `palm_angle`: the angle between the palm direction (out of the palm,
//!   toward the object) and an object axis lies in `[min_deg, max_deg]`;
//! * `palm_position`: the palm centre's coordinate along an object axis
//!   (through the object frame's origin) lies in `[min, max]`.
//!
//! A task without rules takes any holding grasp (the cup's *Move*).
//! Regions are spheres, boxes (turned by `yaw` about the object's z axis)
//! and cylinders (a base point, an axis, a radius and a length).
//!
//! # The cup's tasks
//! [`TaskPredicates::cup`] writes the built-in mug's tasks in this
//! vocabulary (handle along `ψ`, opening at the top):
//!
//! | task | rules |
//! |---|---|
//! | Use | the opening uncovered (keep out of the cylinder of the inner radius from the rim up 6 cm) and the handle free to hold (keep out of the handle's box grown by 1.2 cm, and by 4 cm more outward: the room a hand needs to take it) |
//! | Move | none: any holding grasp |
//! | Hand Over | the handle free, and the palm centre on the side away from the handle (at most `-r/2` along the handle's direction), so the handle points from the robot toward the receiver |

use std::collections::BTreeMap;
use std::path::Path;

use prefgrasp_geometry::{Cup, PlacedShape, PosedHand, Primitive};
use prefgrasp_kinematics::{Pose, Vector};
use serde::{Deserialize, Serialize};

use crate::error::{GraspError, Result};
use crate::quality::ContactPoint;

/// A region of the object frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// A ball.
    Sphere {
        /// Centre.
        centre: [f64; 3],
        /// Radius (positive).
        radius: f64,
    },
    /// A box, turned by `yaw` (rad) about the object's z axis.
    Box {
        /// Centre.
        centre: [f64; 3],
        /// Half side lengths along the box's own x, y, z (positive).
        half_extents: [f64; 3],
        /// Turn about z (rad; default 0).
        #[serde(default)]
        yaw: f64,
    },
    /// A solid cylinder from `base` along `axis` for `length`.
    Cylinder {
        /// The centre of one end face.
        base: [f64; 3],
        /// The direction from `base` to the other end (any length but 0).
        axis: [f64; 3],
        /// Radius (positive).
        radius: f64,
        /// Length (positive).
        length: f64,
    },
}

fn v(a: [f64; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

fn bad(field: &'static str, reason: String) -> GraspError {
    GraspError::InvalidSetting { field, reason }
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

impl Region {
    fn validate(&self, name: &str) -> Result<()> {
        let finite = |a: &[f64; 3]| a.iter().all(|x| x.is_finite());
        let ok = match self {
            Region::Sphere { centre, radius } => finite(centre) && positive(*radius),
            Region::Box {
                centre,
                half_extents,
                yaw,
            } => finite(centre) && half_extents.iter().all(|h| positive(*h)) && yaw.is_finite(),
            Region::Cylinder {
                base,
                axis,
                radius,
                length,
            } => {
                finite(base)
                    && finite(axis)
                    && v(*axis).length() > 1e-12
                    && positive(*radius)
                    && positive(*length)
            }
        };
        if ok {
            Ok(())
        } else {
            Err(bad(
                "predicates.regions",
                format!(
                    "region `{name}` needs finite values, positive sizes and a non-zero axis: {self:?}"
                ),
            ))
        }
    }

    /// The region as a placed primitive (object frame).
    pub fn placed(&self) -> PlacedShape {
        match *self {
            Region::Sphere { centre, radius } => PlacedShape::new(
                Pose::from_translation(v(centre)),
                Primitive::Sphere { radius },
                None,
            ),
            Region::Box {
                centre,
                half_extents,
                yaw,
            } => PlacedShape::new(
                Pose::from_parts(
                    v(centre),
                    prefgrasp_kinematics::Rotation::from_rotation_z(yaw),
                ),
                Primitive::Box {
                    half_extents: v(half_extents),
                },
                None,
            ),
            Region::Cylinder {
                base,
                axis,
                radius,
                length,
            } => {
                let a = v(axis).normalize();
                PlacedShape::new(
                    Pose::from_parts(
                        v(base) + a * (0.5 * length),
                        prefgrasp_kinematics::Rotation::from_rotation_arc(Vector::Z, a),
                    ),
                    Primitive::Cylinder {
                        radius,
                        half_length: 0.5 * length,
                    },
                    None,
                )
            }
        }
    }

    /// Whether a point lies in the region (or on its surface).
    pub fn contains(&self, p: Vector) -> bool {
        self.placed().signed_distance(p) <= 0.0
    }
}

/// The palm direction's angle to an object axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PalmAngle {
    /// The object axis (any length but 0).
    pub axis: [f64; 3],
    /// The smallest angle allowed (degrees, default 0).
    #[serde(default)]
    pub min_deg: f64,
    /// The largest angle allowed (degrees, default 180).
    #[serde(default = "straight")]
    pub max_deg: f64,
}

fn straight() -> f64 {
    180.0
}

/// The palm centre's coordinate along an object axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PalmPosition {
    /// The object axis (any length but 0; made unit).
    pub axis: [f64; 3],
    /// The smallest coordinate allowed (m; default none).
    #[serde(default)]
    pub min: Option<f64>,
    /// The largest coordinate allowed (m; default none).
    #[serde(default)]
    pub max: Option<f64>,
}

/// One task's rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskRule {
    /// The task's name.
    pub name: String,
    /// Regions no hand shape may come within the margin of.
    #[serde(default)]
    pub keep_out: Vec<String>,
    /// Regions that must each hold at least one contact point.
    #[serde(default)]
    pub contact_in: Vec<String>,
    /// Palm direction rules.
    #[serde(default)]
    pub palm_angle: Vec<PalmAngle>,
    /// Palm centre rules.
    #[serde(default)]
    pub palm_position: Vec<PalmPosition>,
}

/// The tasks of an object as predicates on executed grasps (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskPredicates {
    /// How far a hand shape must stay from a keep-out region (m, finite,
    /// `>= 0`; default 0).
    #[serde(default)]
    pub margin: f64,
    /// The named regions.
    #[serde(default)]
    pub regions: BTreeMap<String, Region>,
    /// The tasks, in the order of the task models.
    pub tasks: Vec<TaskRule>,
}

/// What one task's rules say about one grasp.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PredicateVerdict {
    /// Whether every rule holds.
    pub satisfied: bool,
    /// The rules that do not, as `keep_out opening`, `palm_angle 0`, ...
    pub failed: Vec<String>,
}

impl TaskPredicates {
    /// The built-in mug's tasks Use, Move, Hand Over (module docs).
    pub fn cup(cup: &Cup) -> Self {
        let dir = cup.handle_direction();
        let grow = 0.012;
        let mut regions = BTreeMap::new();
        regions.insert(
            "opening".to_owned(),
            Region::Cylinder {
                base: [0.0, 0.0, cup.height],
                axis: [0.0, 0.0, 1.0],
                radius: cup.radius - cup.wall,
                length: 0.06,
            },
        );
        // the handle and the room a hand needs to take it: grown by `grow`
        // all round and by `reach_in` more outward, where the fingers come
        // from
        let reach_in = 0.04;
        let c = dir * (cup.radius + 0.5 * (cup.handle_reach + reach_in));
        regions.insert(
            "handle".to_owned(),
            Region::Box {
                centre: [c.x, c.y, cup.handle_height],
                half_extents: [
                    0.5 * (cup.handle_reach + reach_in) + grow,
                    cup.handle_thickness + grow,
                    0.5 * cup.handle_span + grow,
                ],
                yaw: cup.handle_azimuth,
            },
        );
        let rule = |name: &str, keep_out: &[&str]| TaskRule {
            name: name.to_owned(),
            keep_out: keep_out.iter().map(|s| (*s).to_owned()).collect(),
            contact_in: Vec::new(),
            palm_angle: Vec::new(),
            palm_position: Vec::new(),
        };
        let mut hand_over = rule("HandOver", &["handle"]);
        hand_over.palm_position.push(PalmPosition {
            axis: [dir.x, dir.y, dir.z],
            min: None,
            max: Some(-0.5 * cup.radius),
        });
        Self {
            margin: 0.0,
            regions,
            tasks: vec![
                rule("Use", &["opening", "handle"]),
                rule("Move", &[]),
                hand_over,
            ],
        }
    }

    /// Checks the file: finite sizes, every region named by a rule exists,
    /// unit-able axes, angle and position ranges in order.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(bad(
                "predicates.margin",
                format!("{} must be finite and non-negative", self.margin),
            ));
        }
        if self.tasks.is_empty() {
            return Err(bad("predicates.tasks", "no task is defined".into()));
        }
        for (name, r) in &self.regions {
            r.validate(name)?;
        }
        for t in &self.tasks {
            for name in t.keep_out.iter().chain(&t.contact_in) {
                if !self.regions.contains_key(name) {
                    return Err(bad(
                        "predicates.tasks",
                        format!(
                            "task `{}` names the region `{name}`, which is not defined (regions: {:?})",
                            t.name,
                            self.regions.keys().collect::<Vec<_>>()
                        ),
                    ));
                }
            }
            for a in &t.palm_angle {
                let ok = v(a.axis).is_finite()
                    && v(a.axis).length() > 1e-12
                    && (0.0..=180.0).contains(&a.min_deg)
                    && (0.0..=180.0).contains(&a.max_deg)
                    && a.min_deg <= a.max_deg;
                if !ok {
                    return Err(bad(
                        "predicates.tasks.palm_angle",
                        format!(
                            "task `{}`: {a:?} needs a non-zero axis and 0 <= min_deg <= max_deg <= 180",
                            t.name
                        ),
                    ));
                }
            }
            for p in &t.palm_position {
                let finite = p.min.is_none_or(f64::is_finite) && p.max.is_none_or(f64::is_finite);
                let ordered = match (p.min, p.max) {
                    (Some(a), Some(b)) => a <= b,
                    _ => true,
                };
                if !(v(p.axis).is_finite() && v(p.axis).length() > 1e-12 && finite && ordered) {
                    return Err(bad(
                        "predicates.tasks.palm_position",
                        format!(
                            "task `{}`: {p:?} needs a non-zero axis and finite min <= max",
                            t.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Parses and checks a TOML file's text.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] (`predicates`) with the parser's
    /// message, or as [`TaskPredicates::validate`].
    pub fn from_toml(text: &str) -> Result<Self> {
        let p: Self = toml::from_str(text)
            .map_err(|e| bad("predicates", format!("not a predicates file: {e}")))?;
        p.validate()?;
        Ok(p)
    }

    /// Parses and checks a JSON file's text.
    ///
    /// # Errors
    /// As [`TaskPredicates::from_toml`].
    pub fn from_json(text: &str) -> Result<Self> {
        let p: Self = serde_json::from_str(text)
            .map_err(|e| bad("predicates", format!("not a predicates file: {e}")))?;
        p.validate()?;
        Ok(p)
    }

    /// Loads a `.toml` or `.json` file.
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] (`predicates.path`) for a file that
    /// cannot be read or has another extension; as
    /// [`TaskPredicates::from_toml`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad("predicates.path", format!("{}: {e}", path.display())))?;
        match path.extension().and_then(|e| e.to_str()) {
            Some("toml") => Self::from_toml(&text),
            Some("json") => Self::from_json(&text),
            _ => Err(bad(
                "predicates.path",
                format!(
                    "{}: a predicates file ends in .toml or .json",
                    path.display()
                ),
            )),
        }
    }

    /// The tasks' names, in order.
    pub fn task_names(&self) -> Vec<String> {
        self.tasks.iter().map(|t| t.name.clone()).collect()
    }

    /// Task `task`'s verdict on a grasp: the hand `hand` as executed and its
    /// contact points `contacts` (object frame). The file is assumed valid
    /// ([`TaskPredicates::validate`]; the constructors check it).
    ///
    /// # Errors
    /// [`GraspError::InvalidSetting`] for a task index out of range.
    pub fn verdict(
        &self,
        task: usize,
        hand: &PosedHand,
        contacts: &[ContactPoint],
    ) -> Result<PredicateVerdict> {
        let rule = self.tasks.get(task).ok_or_else(|| {
            bad(
                "predicates.task",
                format!("task #{task} of {} tasks", self.tasks.len()),
            )
        })?;
        let mut failed = Vec::new();
        for name in &rule.keep_out {
            if let Some(r) = self.regions.get(name) {
                let placed = r.placed();
                let enters = hand.shapes.iter().any(|s| {
                    // bounding spheres first
                    (s.centre - placed.centre).length() - s.radius - placed.radius <= self.margin
                        && s.distance_to(&placed) <= self.margin
                });
                if enters {
                    failed.push(format!("keep_out {name}"));
                }
            }
        }
        for name in &rule.contact_in {
            if let Some(r) = self.regions.get(name)
                && !{
                    let placed = r.placed();
                    contacts
                        .iter()
                        .any(|c| placed.signed_distance(c.point) <= 0.0)
                }
            {
                failed.push(format!("contact_in {name}"));
            }
        }
        let dir = hand.palm_direction();
        for (k, a) in rule.palm_angle.iter().enumerate() {
            let angle = dir
                .normalize()
                .dot(v(a.axis).normalize())
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            if !(a.min_deg..=a.max_deg).contains(&angle) {
                failed.push(format!("palm_angle {k}"));
            }
        }
        let centre = hand.palm.translation;
        for (k, p) in rule.palm_position.iter().enumerate() {
            let x = centre.dot(v(p.axis).normalize());
            if p.min.is_some_and(|m| x < m) || p.max.is_some_and(|m| x > m) {
                failed.push(format!("palm_position {k}"));
            }
        }
        Ok(PredicateVerdict {
            satisfied: failed.is_empty(),
            failed,
        })
    }

    /// Which tasks a grasp serves (one flag per task, in order).
    ///
    /// # Errors
    /// As [`TaskPredicates::verdict`].
    pub fn tasks_served(&self, hand: &PosedHand, contacts: &[ContactPoint]) -> Result<Vec<bool>> {
        (0..self.tasks.len())
            .map(|t| Ok(self.verdict(t, hand, contacts)?.satisfied))
            .collect()
    }
}
