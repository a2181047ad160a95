//! A downstream crate using prefgrasp's facade as a user's crate would: the
//! built-in hands, the shipped models (embedded in the packaged crates) and
//! one call of the `Assistant`.

use prefgrasp::kinematics::{HandConfiguration, Pose, builtin};
use prefgrasp::{Assistance, Assistant, Command};

/// Builds the default assistant for the built-in 3-finger hand and serves
/// one half-closed command of the human hand at the object-frame origin.
///
/// # Errors
/// Any error of prefgrasp.
pub fn one_decision() -> Result<(Vec<String>, Assistance), Box<dyn std::error::Error>> {
    let mut assistant = Assistant::builder(builtin::three_finger()?).build()?;
    let human = builtin::human()?;
    let command = HandConfiguration {
        base: Pose::IDENTITY,
        joints: human.joints_from_closures([0.4; 3]),
    };
    let out = assistant.assist(&Command::new(command))?;
    Ok((assistant.strategy_names(), out))
}
