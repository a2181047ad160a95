//! Inputs the fuzz targets (`fuzz/`, targets `trial_csv`, `trial_json`,
//! `study_config`) found to break the trial and config loaders; each must
//! now load and round-trip, or be a named error.

use prefgrasp_study::TrialSet;

const HEADER: &str = "# prefgrasp trials v1; source=lab; pilot, 2 evaluators
subject,task,command,hand,strategy,rank,palm_direction_x,palm_direction_y,palm_direction_z,palm_centre_x,palm_centre_y,palm_centre_z,closure_thumb,closure_index,closure_middle,joints,f:o1_intent_error,f:o2_kinematic_distance
";

/// A quoted task holding quotes (`"""use"""`, the task `"use"`) was written
/// back unquoted and read back as `use`: `to_csv` now quotes such cells.
#[test]
fn a_task_with_quotes_survives_the_csv_round_trip() {
    let text = format!(
        "{HEADER}0,\"\"\"use\"\"\",4,three_finger,intent,2,0.0,-1.0,0.0,0.0,0.09,0.06,0.5,0.4,0.4,0.55 0.6,0.012,1.7
0,\"\"\"use\"\"\",4,three_finger,mimic,1,0.0,-0.9,0.43589,0.01,0.1,0.08,0.7,0.6,0.6,0.77 0.84,0.2,0.0
"
    );
    let set = TrialSet::from_csv(&text).expect("loads");
    assert_eq!(set.trials[0].task, "\"use\"");
    let again = TrialSet::from_csv(&set.to_csv()).expect("reads back");
    assert_eq!(again, set);
}

/// A task with a line break inside quotes, the same.
#[test]
fn a_task_with_a_line_break_survives_the_csv_round_trip() {
    let text = format!(
        "{HEADER}0,\"a\nb\",4,three_finger,intent,2,0.0,-1.0,0.0,0.0,0.09,0.06,0.5,0.4,0.4,0.55,0.012,1.7
0,\"a\nb\",4,three_finger,mimic,1,0.0,-0.9,0.43589,0.01,0.1,0.08,0.7,0.6,0.6,0.77,0.2,0.0
"
    );
    let set = TrialSet::from_csv(&text).expect("loads");
    assert_eq!(set.trials[0].task, "a\nb");
    assert_eq!(TrialSet::from_csv(&set.to_csv()).expect("reads back"), set);
    // And from JSON, through CSV.
    let json = TrialSet::from_json(&set.to_json().expect("json")).expect("json reads");
    assert_eq!(TrialSet::from_csv(&json.to_csv()).expect("csv reads"), set);
}
