//! The hands shipped with the crate, written for prefgrasp and embedded in
//! the binary: a human right hand (thumb, index, middle), a 3-finger robot
//! hand and a 2-finger robot hand that shares every parameter of the
//! 3-finger hand except the number of fingers (as the paper's hands do).
//!
//! The URDF and description texts are public ([`HUMAN_URDF`], ...) so a user
//! can write them to disk, study them or derive their own hand from them.

use crate::error::Result;
use crate::hand::Hand;

/// URDF of the built-in human right hand.
pub const HUMAN_URDF: &str = include_str!("../models/human_right.urdf");
/// Description (TOML) of the built-in human right hand.
pub const HUMAN_DESCRIPTION: &str = include_str!("../models/human_right.toml");
/// URDF of the built-in 3-finger robot hand.
pub const THREE_FINGER_URDF: &str = include_str!("../models/prefgrasp_3f.urdf");
/// Description (TOML) of the built-in 3-finger robot hand.
pub const THREE_FINGER_DESCRIPTION: &str = include_str!("../models/prefgrasp_3f.toml");
/// URDF of the built-in 2-finger robot hand.
pub const TWO_FINGER_URDF: &str = include_str!("../models/prefgrasp_2f.urdf");
/// Description (TOML) of the built-in 2-finger robot hand.
pub const TWO_FINGER_DESCRIPTION: &str = include_str!("../models/prefgrasp_2f.toml");

/// The built-in hands by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BuiltinHand {
    /// The human right hand.
    Human,
    /// The 3-finger robot hand.
    ThreeFinger,
    /// The 2-finger robot hand.
    TwoFinger,
}

impl BuiltinHand {
    /// Every built-in hand.
    pub const ALL: [BuiltinHand; 3] = [
        BuiltinHand::Human,
        BuiltinHand::ThreeFinger,
        BuiltinHand::TwoFinger,
    ];

    /// The robot hands.
    pub const ROBOTS: [BuiltinHand; 2] = [BuiltinHand::ThreeFinger, BuiltinHand::TwoFinger];

    /// The URDF and description texts.
    pub fn sources(self) -> (&'static str, &'static str) {
        match self {
            BuiltinHand::Human => (HUMAN_URDF, HUMAN_DESCRIPTION),
            BuiltinHand::ThreeFinger => (THREE_FINGER_URDF, THREE_FINGER_DESCRIPTION),
            BuiltinHand::TwoFinger => (TWO_FINGER_URDF, TWO_FINGER_DESCRIPTION),
        }
    }

    /// A short identifier (`human`, `three_finger`, `two_finger`).
    pub fn id(self) -> &'static str {
        match self {
            BuiltinHand::Human => "human",
            BuiltinHand::ThreeFinger => "three_finger",
            BuiltinHand::TwoFinger => "two_finger",
        }
    }

    /// The built-in hand of this name ([`Hand::name`]), if any.
    pub fn of_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|h| h.load().is_ok_and(|hand| hand.name() == name))
    }

    /// Loads the hand.
    ///
    /// # Errors
    /// None in practice: the shipped files are tested; the `Result` is the
    /// loader's.
    pub fn load(self) -> Result<Hand> {
        let (urdf, desc) = self.sources();
        Hand::from_strs(urdf, desc)
    }
}

/// The built-in human right hand.
///
/// # Errors
/// See [`BuiltinHand::load`].
pub fn human() -> Result<Hand> {
    BuiltinHand::Human.load()
}

/// The built-in 3-finger robot hand.
///
/// # Errors
/// See [`BuiltinHand::load`].
pub fn three_finger() -> Result<Hand> {
    BuiltinHand::ThreeFinger.load()
}

/// The built-in 2-finger robot hand.
///
/// # Errors
/// See [`BuiltinHand::load`].
pub fn two_finger() -> Result<Hand> {
    BuiltinHand::TwoFinger.load()
}
