//! Grasp sample files (issue 19): the cup's generators written as a file
//! fit the same models as the generators; hand-worked means; every
//! malformed input named with its place and field.

use prefgrasp_control::prelude::*;
use prefgrasp_control::samples::MIN_SAMPLES;

const HEADER: &str = "source,task,palm_direction_x,palm_direction_y,palm_direction_z,palm_centre_x,palm_centre_y,palm_centre_z,closure_thumb,closure_index,closure_middle";

/// Two tasks, three grasps of each source per task; the means are
/// worked by hand below.
fn small_csv() -> String {
    format!(
        "{HEADER}
robot,pour,1,0,0,-0.06,0,0.04,0.7,0.7,0.7
robot,pour,1,0,0,-0.07,0,0.05,0.8,0.8,0.8
robot,pour,0,1,0,-0.08,0,0.06,0.9,0.9,0.9
operator,pour,1,0,0,-0.05,0.01,0.04,0.6,0.6,0.6
operator,pour,1,0,0,-0.05,0.02,0.04,0.6,0.6,0.6
operator,pour,1,0,0,-0.05,0.03,0.04,0.6,0.6,0.6
robot,stack,0,0,-1,0,0,0.13,0.5,0.5,0.5
robot,stack,0,0,-1,0.01,0,0.13,0.5,0.5,0.5
robot,stack,0,0,-1,0.02,0,0.13,0.5,0.5,0.5
operator,stack,0,0,-1,0,0,0.12,0.4,0.4,0.4
operator,stack,0,0,-1,0,0.01,0.12,0.4,0.4,0.4
operator,stack,0,0,-1,0,0.02,0.12,0.4,0.4,0.4
"
    )
}

fn sample_error(r: Result<GraspSamples>) -> (String, String) {
    match r {
        Err(ControlError::SampleFile { at, field, .. }) => (at, field),
        other => panic!("expected a SampleFile error, got {other:?}"),
    }
}

#[test]
fn a_small_file_fits_its_hand_worked_means() {
    let s = GraspSamples::from_csv(&small_csv(), None).expect("valid file");
    assert_eq!(s.tasks().names(), ["pour", "stack"]);
    assert_eq!(s.robot.samples(0).len(), 3);
    assert_eq!(s.operator.samples(1).len(), 3);
    let m = s.fit(&GaussianParams::default()).expect("fit");
    // robot pour: palm direction mean (2/3, 1/3, 0), centre (-0.07, 0, 0.05),
    // closures 0.8
    let r = m.robot.means()[0];
    let want = [2.0 / 3.0, 1.0 / 3.0, 0.0, -0.07, 0.0, 0.05, 0.8, 0.8, 0.8];
    for (a, b) in r.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{r:?}");
    }
    // operator stack: centre (0, 0.01, 0.12), closures 0.4
    let o = m.intent.means()[1];
    let want = [0.0, 0.0, -1.0, 0.0, 0.01, 0.12, 0.4, 0.4, 0.4];
    for (a, b) in o.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{o:?}");
    }
    // the operator's pour centre y varies by 0.01 steps: unbiased variance
    // of (0.01, 0.02, 0.03) is 1e-4 (plus the ridge)
    let ridge = GaussianParams::default().ridge;
    let var_y = m.intent.covariances()[0][4][4];
    assert!((var_y - (1e-4 + ridge)).abs() < 1e-12, "{var_y}");
    // a given task order is followed
    let order = TaskSet::new(["stack", "pour"]).expect("tasks");
    let s2 = GraspSamples::from_csv(&small_csv(), Some(&order)).expect("valid file");
    assert_eq!(s2.robot.samples(0), s.robot.samples(1));
}

#[test]
fn the_cup_as_a_file_fits_the_cup_models() {
    let data = CupTaskData::default();
    let samples = GraspSamples::from_cup(&data, 60, 7).expect("cup samples");
    let direct = CupModels::fit(&data, 60, 7, &GaussianParams::default()).expect("fit");
    for text in [
        samples.to_csv().expect("csv"),
        samples.to_json().expect("json"),
    ] {
        let read = if text.starts_with('{') {
            GraspSamples::from_json(&text, None)
        } else {
            GraspSamples::from_csv(&text, None)
        }
        .expect("round trip");
        assert_eq!(read, samples);
        let m = read.fit(&GaussianParams::default()).expect("fit");
        assert_eq!(m.robot.means(), direct.robot.means());
        assert_eq!(m.intent.covariances(), direct.intent.covariances());
        assert_eq!(m.robot.priors(), direct.robot.priors());
        assert_eq!(m.weights, direct.weights);
    }
    // and a file on disk, chosen by its extension
    let dir = std::env::temp_dir().join(format!("prefgrasp-samples-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("cup.CSV");
    std::fs::write(&path, samples.to_csv().expect("csv")).expect("write");
    assert_eq!(GraspSamples::load(&path, None).expect("load"), samples);
    let bad = dir.join("cup.txt");
    std::fs::write(&bad, samples.to_csv().expect("csv")).expect("write");
    assert_eq!(sample_error(GraspSamples::load(&bad, None)).1, "extension");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_csv_is_named_by_line_and_field() {
    let good = small_csv();
    let lines: Vec<&str> = good.lines().collect();
    let with = |k: usize, row: &str| {
        let mut l = lines.clone();
        l[k] = row;
        l.join("\n")
    };
    // wrong column count on line 3
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(2, "robot,pour,1,0,0,-0.07,0,0.05,0.8,0.8"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 3", "columns"));
    // NaN in the index closure on line 4
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(3, "robot,pour,0,1,0,-0.08,0,0.06,0.9,NaN,0.9"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 4", "closure_index"));
    // not a number
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(5, "operator,pour,1,0,0,-0.05,zero,0.04,0.6,0.6,0.6"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 6", "palm_centre_y"));
    // a palm direction that is not unit
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(1, "robot,pour,1,1,0,-0.06,0,0.04,0.7,0.7,0.7"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 2", "palm_direction"));
    // an unknown source
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(1, "human,pour,1,0,0,-0.06,0,0.04,0.7,0.7,0.7"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 2", "source"));
    // a task the caller's task set does not have
    let tasks = TaskSet::new(["pour"]).expect("tasks");
    let (at, field) = sample_error(GraspSamples::from_csv(&good, Some(&tasks)));
    assert_eq!((at.as_str(), field.as_str()), ("line 8", "task"));
    // a wrong header, an empty file, a header alone
    let (at, field) = sample_error(GraspSamples::from_csv(&with(0, "source,task,x"), None));
    assert_eq!((at.as_str(), field.as_str()), ("line 1", "header"));
    assert_eq!(sample_error(GraspSamples::from_csv("", None)).1, "header");
    assert_eq!(
        sample_error(GraspSamples::from_csv(HEADER, None)).1,
        "samples"
    );
    // task names: CSV fields are read trimmed (quoted or not), control
    // characters are refused
    let trimmed = GraspSamples::from_csv(
        &with(1, "robot,\"pour \",1,0,0,-0.06,0,0.04,0.7,0.7,0.7"),
        None,
    )
    .expect("trimmed");
    assert_eq!(trimmed.tasks().names(), ["pour", "stack"]);
    let (at, field) = sample_error(GraspSamples::from_csv(
        &with(1, "robot,\"po\tur\",1,0,0,-0.06,0,0.04,0.7,0.7,0.7"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("line 2", "task"));
    // a task name CSV must quote comes back through the writer
    let quoted = with(
        1,
        "robot,\"pour, \"\"hot\"\"\",1,0,0,-0.06,0,0.04,0.7,0.7,0.7",
    )
    .replacen(
        "robot,pour,1,0,0,-0.07",
        "robot,\"pour, \"\"hot\"\"\",1,0,0,-0.07",
        1,
    );
    let s = GraspSamples::from_csv(&quoted, None).expect("quoted task");
    assert!(s.tasks().names().iter().any(|n| n == "pour, \"hot\""));
    let again = GraspSamples::from_csv(&s.to_csv().expect("csv"), None).expect("reads back");
    assert_eq!(again, s);
    // binary bytes read as text: no panic, a named error
    let junk = String::from_utf8_lossy(&[0xff, 0x00, 0x13, 0x88, b',', 0x01]).into_owned();
    assert_eq!(
        sample_error(GraspSamples::from_csv(&junk, None)).1,
        "header"
    );
}

#[test]
fn too_few_samples_name_the_task_and_source() {
    // drop two of the operator's stack grasps (lines 12-13)
    let csv = small_csv();
    let text: Vec<&str> = csv.lines().take(11).collect();
    let s = GraspSamples::from_csv(&text.join("\n"), None).expect("readable");
    assert_eq!(s.operator.samples(1).len(), 1);
    match s.fit(&GaussianParams::default()) {
        Err(ControlError::SampleFile { field, reason, .. }) => {
            assert_eq!(field, "task `stack` (operator)");
            assert!(
                reason.contains(&format!("at least {MIN_SAMPLES}")),
                "{reason}"
            );
        }
        other => panic!("expected a SampleFile error, got {other:?}"),
    }
    // a task of the caller's set without any sample
    let tasks = TaskSet::new(["pour", "stack", "wipe"]).expect("tasks");
    let s = GraspSamples::from_csv(&small_csv(), Some(&tasks)).expect("readable");
    match s.fit(&GaussianParams::default()) {
        Err(ControlError::SampleFile { field, .. }) => assert_eq!(field, "task `wipe` (robot)"),
        other => panic!("expected a SampleFile error, got {other:?}"),
    }
}

#[test]
fn malformed_json_is_named_by_sample_and_field() {
    let one = |source: &str, task: &str, attrs: &str| {
        format!(
            r#"{{"version": 1, "samples": [
  {{"source": "robot", "task": "pour", "attributes": [1, 0, 0, -0.06, 0, 0.04, 0.7, 0.7, 0.7]}},
  {{"source": "{source}", "task": "{task}", "attributes": [{attrs}]}}
]}}"#
        )
    };
    let ok = one(
        "operator",
        "pour",
        "1, 0, 0, -0.05, 0.01, 0.04, 0.6, 0.6, 0.6",
    );
    let s = GraspSamples::from_json(&ok, None).expect("valid");
    assert_eq!(s.operator.samples(0).len(), 1);
    let (at, field) = sample_error(GraspSamples::from_json(
        &one("operator", "pour", "1, 0, 0, -0.05, 0.01, 0.04, 0.6, 0.6"),
        None,
    ));
    assert_eq!((at.as_str(), field.as_str()), ("samples[1]", "attributes"));
    let (at, field) = sample_error(GraspSamples::from_json(
        &one(
            "operator",
            "pour",
            "0, 0, 0, -0.05, 0.01, 0.04, 0.6, 0.6, 0.6",
        ),
        None,
    ));
    assert_eq!(
        (at.as_str(), field.as_str()),
        ("samples[1]", "palm_direction")
    );
    for task in ["", "pour ", "po\\nur"] {
        let (at, field) = sample_error(GraspSamples::from_json(
            &one(
                "operator",
                task,
                "1, 0, 0, -0.05, 0.01, 0.04, 0.6, 0.6, 0.6",
            ),
            None,
        ));
        assert_eq!(
            (at.as_str(), field.as_str()),
            ("samples[1]", "task"),
            "{task:?}"
        );
    }
    // an unknown source, an unknown field, a wrong version, truncated text
    assert_eq!(
        sample_error(GraspSamples::from_json(
            &one("human", "pour", "1, 0, 0, -0.05, 0.01, 0.04, 0.6, 0.6, 0.6"),
            None
        ))
        .1,
        "json"
    );
    let extra = ok.replace(r#""version": 1"#, r#""version": 1, "units": "mm""#);
    assert_eq!(
        sample_error(GraspSamples::from_json(&extra, None)).1,
        "json"
    );
    let v2 = ok.replace(r#""version": 1"#, r#""version": 2"#);
    assert_eq!(
        sample_error(GraspSamples::from_json(&v2, None)).1,
        "version"
    );
    let (at, field) = sample_error(GraspSamples::from_json(&ok[..ok.len() / 2], None));
    assert_eq!(field, "json");
    assert!(at.starts_with("line "), "{at}");
}

/// The fuzz target `grasp_samples` found a file whose tasks came back in
/// another order once written: a task seen first in an operator row, after
/// the robot rows of an earlier task and before those of a later one. The
/// writers go task by task now; both forms read back as the file read.
#[test]
fn written_files_keep_the_order_of_the_tasks() {
    let text = format!(
        "{HEADER}
robot,use,1,0,0,-0.06,0,0.04,0.7,0.7,0.7
operator,hand_over,0,0,-1,0,0,0.12,0.4,0.4,0.4
robot,use!,0,1,0,-0.08,0,0.06,0.9,0.9,0.9
robot,hand_over,0,0,-1,0.01,0,0.13,0.5,0.5,0.5
operator,use,1,0,0,-0.05,0.01,0.04,0.6,0.6,0.6
"
    );
    let samples = GraspSamples::from_csv(&text, None).expect("loads");
    assert_eq!(samples.tasks().names(), ["use", "hand_over", "use!"]);
    let csv = GraspSamples::from_csv(&samples.to_csv().expect("csv"), None).expect("reads back");
    assert_eq!(csv, samples);
    let json =
        GraspSamples::from_json(&samples.to_json().expect("json"), None).expect("reads back");
    assert_eq!(json, samples);
    // the rows go task by task: the operator's `use` grasp comes before
    // any `hand_over` row
    let written = samples.to_csv().expect("csv");
    let tasks: Vec<&str> = written
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).expect("task column"))
        .collect();
    assert_eq!(tasks, ["use", "use", "hand_over", "hand_over", "use!"]);
}
