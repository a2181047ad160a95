//! The `Feature` trait and the five features of Table I.

use prefgrasp_geometry::{Camera, PixelLabel, PosedHand, RenderSettings, Renderer, Scene};
use prefgrasp_kinematics::{ATTRIBUTE_COUNT, FingerRole, Hand, LinkPoses, Vector};
use serde::{Deserialize, Serialize};

use crate::error::{FeatureError, Result};
use crate::input::{FeatureInput, PreparedHand};

/// One preference-related feature: a quantity a person may use to judge a
/// proposed grasp. Implement it to add your own; the built-in features are
/// ordinary implementations.
pub trait Feature: Send + Sync + std::fmt::Debug {
    /// The feature's name (unique within a feature set).
    fn name(&self) -> &str;

    /// The feature's value for one proposal.
    ///
    /// # Errors
    /// Implementation-specific; the built-in features fail on mismatched
    /// inputs and geometry errors.
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64>;
}

/// O1, intent error (Table I; the objective of eq. 9):
/// `1/2 sum_i (P_i(R) - T_i)^2`, with `P(R)` the robot task model's
/// posterior of the proposed attributes and `T` the operator's intent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntentError;

impl Feature for IntentError {
    fn name(&self) -> &str {
        "o1_intent_error"
    }
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64> {
        let p = input
            .environment
            .task_model
            .posterior(input.grasp.attributes.as_slice())?;
        let t = input.operator.intent.probabilities();
        if p.len() != t.len() {
            return Err(FeatureError::Mismatch {
                reason: format!(
                    "the intent has {} tasks, the robot task model {}",
                    t.len(),
                    p.len()
                ),
            });
        }
        Ok(0.5 * p.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum::<f64>())
    }
}

/// O2, kinematic distance weighted by the KL divergences (Table I, eq. 12):
/// `sum_a (1 / lambda_a) (R_a - H_a)^2` over the nine grasp attributes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct KinematicDistance;

impl Feature for KinematicDistance {
    fn name(&self) -> &str {
        "o2_kinematic_distance"
    }
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64> {
        let (r, h) = (
            input.grasp.attributes.as_slice(),
            input.operator.attributes.as_slice(),
        );
        let lambda = &input.environment.weights.lambda;
        Ok((0..ATTRIBUTE_COUNT)
            .map(|a| (r[a] - h[a]).powi(2) / lambda[a])
            .sum())
    }
}

/// O3, joint-wise distance (Table I): `sum_i (rho_i - phi_i)^2` over the
/// joint pairs of the human-to-robot joint mapping
/// ([`HandMapping`](prefgrasp_kinematics::HandMapping)).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointDistance {
    /// Compare closure-normalised joint values (`(q - open) / (closed -
    /// open)`) instead of radians, so hands with different joint ranges
    /// share one scale. Default false: raw joint values, as in Table I.
    pub normalised: bool,
}

impl Feature for JointDistance {
    fn name(&self) -> &str {
        "o3_joint_distance"
    }
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64> {
        let pairs = input.mapping.joint_values(
            &input.operator.hand.hand,
            &input.operator.configuration.joints,
            &input.robot.hand,
            &input.grasp.configuration.joints,
            self.normalised,
        )?;
        Ok(pairs.iter().map(|(h, r)| (r - h) * (r - h)).sum())
    }
}

/// The frame fingertips are compared in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum TipFrame {
    /// The object frame (default): where the fingertips are on and around
    /// the cup, which is what the operator watches and what decides the
    /// contacts; the two hands are already posed in it.
    #[default]
    Object,
    /// Each hand's palm frame: the hand's shape alone, independent of where
    /// the palm is (O2 already measures the palm placement).
    Palm,
}

/// O4, fingertip-wise distance (Table I): `sum_r |X_r - Y_r|^2` over the
/// finger roles thumb, index and middle, with `X_r` the robot's and `Y_r`
/// the human's fingertip of role `r` (the mean tip of the fingers serving
/// it — the finger mapping; a 2-finger gripper's opposing finger serves
/// index and middle).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FingertipDistance {
    /// The frame of comparison.
    pub frame: TipFrame,
}

fn role_tips(hand: &Hand, poses: &LinkPoses, frame: TipFrame) -> [Vector; 3] {
    let tips = hand.fingertips_from_poses(poses);
    let palm = hand.palm_pose(poses);
    let mut out = [Vector::ZERO; 3];
    for (slot, role) in FingerRole::ATTRIBUTE_ROLES.iter().enumerate() {
        let mut n = 0.0;
        for (f, t) in hand.fingers.iter().zip(&tips) {
            if f.serves(*role) {
                out[slot] += *t;
                n += 1.0;
            }
        }
        out[slot] /= n;
        if frame == TipFrame::Palm {
            out[slot] = palm.inverse_transform_point(out[slot]);
        }
    }
    out
}

impl Feature for FingertipDistance {
    fn name(&self) -> &str {
        "o4_fingertip_distance"
    }
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64> {
        let human = input.memo.get_or_init(|| {
            role_tips(&input.operator.hand.hand, &input.operator.poses, self.frame)
                .iter()
                .flat_map(|v| v.to_array())
                .collect()
        });
        let robot = role_tips(&input.robot.hand, input.robot_poses, self.frame);
        Ok(robot
            .iter()
            .enumerate()
            .map(|(i, r)| (*r - Vector::from_slice(&human[3 * i..3 * i + 3])).length_squared())
            .sum())
    }
}

/// Settings of the vision-based feature O5.
#[derive(Debug, Clone, PartialEq)]
pub struct VisionSettings {
    /// Image size and intrinsics (default 32 x 32, 60° field of view).
    pub render: RenderSettings,
    /// The camera both hands are seen from (default: 0.7 m from the cup,
    /// from the front right and above, looking at its middle).
    pub camera: Camera,
    /// The value of a pixel that does not see the hand (m; default 1.5, past
    /// anything in the default view), so silhouette differences count.
    pub background_depth: f64,
    /// Whether the cup is rendered too (it hides parts of the hands behind
    /// it; its pixels count as background). Default true.
    pub include_cup: bool,
    /// Per-pixel weights `psi_i` (row-major, `width * height`, positive);
    /// `None` = all 1.
    pub pixel_weights: Option<Vec<f64>>,
}

impl VisionSettings {
    /// The defaults at a given square image size.
    ///
    /// # Errors
    /// [`FeatureError::Kinematics`] for a zero size.
    pub fn with_size(side: usize) -> Result<Self> {
        Ok(Self {
            render: RenderSettings::with_fov(side, side, std::f64::consts::FRAC_PI_3)?,
            camera: Camera::look_at(
                Vector::new(0.45, -0.45, 0.32),
                Vector::new(0.0, 0.0, 0.06),
                Vector::Z,
            )?,
            background_depth: 1.5,
            include_cup: true,
            pixel_weights: None,
        })
    }
}

/// O5, vision-based distance (Table I): the operator's and the robot's hand
/// rendered as depth images from the same camera, `(1/N) sum_i (1/psi_i)
/// (I_R,i - I_H,i)^2`, where a pixel's value is the hand's depth, or the
/// background depth where the hand is not seen. **Reading:** the sum of
/// Table I is divided by the pixel count `N` so the value does not grow with
/// the image size.
#[derive(Debug, Clone)]
pub struct VisionDistance {
    settings: VisionSettings,
    renderer: Renderer,
}

impl VisionDistance {
    /// The feature with its settings.
    ///
    /// # Errors
    /// [`FeatureError::InvalidSetting`] for a non-finite or non-positive
    /// background depth or pixel weights of the wrong length or sign;
    /// [`FeatureError::Kinematics`] for invalid render settings.
    pub fn new(settings: VisionSettings) -> Result<Self> {
        let renderer = Renderer::new(settings.render)?;
        if !(settings.background_depth.is_finite() && settings.background_depth > 0.0) {
            return Err(FeatureError::InvalidSetting {
                field: "background_depth",
                reason: format!("{} must be finite and positive", settings.background_depth),
            });
        }
        if let Some(w) = &settings.pixel_weights {
            let n = settings.render.width * settings.render.height;
            if w.len() != n || w.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(FeatureError::InvalidSetting {
                    field: "pixel_weights",
                    reason: format!("need {n} finite positive weights, got {}", w.len()),
                });
            }
        }
        Ok(Self { settings, renderer })
    }

    /// The default feature at a square image size (32 or 64 are typical).
    ///
    /// # Errors
    /// As [`VisionDistance::new`].
    pub fn with_size(side: usize) -> Result<Self> {
        Self::new(VisionSettings::with_size(side)?)
    }

    /// The settings.
    pub fn settings(&self) -> &VisionSettings {
        &self.settings
    }

    /// The processed image `I` of a posed hand: depth where the hand is seen,
    /// the background depth elsewhere.
    ///
    /// # Errors
    /// Geometry errors of the scene and the renderer.
    pub fn image(
        &self,
        hand: &PreparedHand,
        poses: &LinkPoses,
        environment: &crate::input::Environment,
    ) -> Result<Vec<f64>> {
        let posed = PosedHand::new(&hand.hand, &hand.shapes, poses)?;
        let mut scene = Scene::new();
        scene.add_hand(&posed)?;
        if self.settings.include_cup {
            scene.add_object(&environment.object);
        }
        let img = self.renderer.render(&scene, &self.settings.camera)?;
        Ok(img
            .depth
            .iter()
            .zip(&img.labels)
            .map(|(d, l)| {
                if *l == PixelLabel::Hand {
                    *d
                } else {
                    self.settings.background_depth
                }
            })
            .collect())
    }
}

impl Feature for VisionDistance {
    fn name(&self) -> &str {
        "o5_vision_distance"
    }
    fn compute(&self, input: &FeatureInput<'_>) -> Result<f64> {
        let human = match input.memo.get() {
            Some(v) => v,
            None => {
                let img = self.image(
                    input.operator.hand,
                    &input.operator.poses,
                    input.environment,
                )?;
                input.memo.get_or_init(|| img)
            }
        };
        let robot = self.image(input.robot, input.robot_poses, input.environment)?;
        let n = robot.len() as f64;
        let sum: f64 = match &self.settings.pixel_weights {
            None => robot
                .iter()
                .zip(human)
                .map(|(r, h)| (r - h) * (r - h))
                .sum(),
            Some(w) => robot
                .iter()
                .zip(human)
                .zip(w)
                .map(|((r, h), psi)| (r - h) * (r - h) / psi)
                .sum(),
        };
        Ok(sum / n)
    }
}
