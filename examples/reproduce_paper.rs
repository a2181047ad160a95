//! Reproduce the paper's experiments on the built-in **simulated** study (placeholder until issue 8).

use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let hand = prefgrasp::kinematics::builtin::three_finger()?;
    println!("prefgrasp reproduce_paper — placeholder");
    println!(
        "Loaded the built-in {}-finger robot hand ({} joints).",
        hand.fingers.len(),
        hand.model.joints().len()
    );
    println!(
        "When the study crate lands (issue 8), this example will run the whole method on the\n\
         built-in SIMULATED study: operator commands, the three strategies on the 3-finger and\n\
         2-finger hands, features, ranking data, training with the baseline and SMUPA/SMUPE/SMUWT,\n\
         transfer by direct/TrPW/TrNW/TrEW, refining, and a Table II / Fig. 4-7 style report.\n\
         The evaluators are simulated, not the paper's human subjects."
    );
    Ok(())
}
