//! Trial files: exact JSON and CSV round trips, errors with line and field.

use prefgrasp_study::{
    ExecutedGrasp, Proposal, SourceKind, StudyError, TrialRecord, TrialSet, TrialSource,
};

fn set() -> TrialSet {
    let mut s = TrialSet::new(
        TrialSource {
            kind: SourceKind::Simulated,
            description: "test; seed 7".into(),
        },
        vec!["intent".into(), "mimic".into(), "hybrid".into()],
        vec!["o1".into(), "o2".into()],
    )
    .expect("set");
    for t in 0..4u32 {
        let proposals = (0..3)
            .map(|k| Proposal {
                attributes: [
                    0.0,
                    -0.6,
                    0.8,
                    0.1 / 3.0,
                    1e-7 * k as f64,
                    0.06,
                    0.5,
                    0.25 + t as f64,
                    -0.0,
                ],
                joints: vec![0.1 * k as f64, std::f64::consts::PI, 1e300],
                features: vec![1.0 / (1 + t + k) as f64, -2.5e-12],
                executed: None,
            })
            .collect();
        s.push(TrialRecord {
            subject: t % 2,
            task: if t < 2 {
                "use".into()
            } else {
                "hand_over".into()
            },
            command: t,
            hand: "three_finger".into(),
            proposals,
            rank: [[1, 2, 3], [3, 1, 2], [2, 3, 1], [1, 3, 2]][t as usize].to_vec(),
        })
        .expect("push");
    }
    s
}

#[test]
fn json_round_trip_is_exact() {
    let s = set();
    let back = TrialSet::from_json(&s.to_json().expect("json")).expect("parse");
    assert_eq!(back, s);
}

#[test]
fn csv_round_trip_is_exact() {
    let s = set();
    let text = s.to_csv();
    assert!(text.starts_with("# prefgrasp trials v1; source=simulated; test; seed 7\n"));
    let back = TrialSet::from_csv(&text).expect("parse");
    assert_eq!(back, s);
    // bit-exact, including -0.0 and tiny values
    assert_eq!(
        back.trials[0].proposals[0].attributes[8].to_bits(),
        (-0.0f64).to_bits()
    );
}

#[test]
fn csv_rows_of_a_trial_may_come_in_any_order() {
    let s = set();
    let text = s.to_csv();
    let mut lines: Vec<&str> = text.lines().collect();
    // swap the rows of strategies mimic and hybrid of the second trial (lines 6 and 7, 1-based)
    lines.swap(5, 6);
    let back = TrialSet::from_csv(&(lines.join("\n") + "\n")).expect("parse");
    assert_eq!(back, s);
}

#[test]
fn to_dataset_flattens_strategy_major_with_group_keys() {
    let s = set();
    let d = s.to_dataset(|t| t.task == "use").expect("dataset");
    assert_eq!((d.len(), d.strategies(), d.features()), (2, 3, 2));
    assert_eq!(s.tasks(), vec!["hand_over".to_string(), "use".to_string()]);
    let f = d.example_features(1).expect("example");
    assert_eq!(f[0], s.trials[1].proposals[0].features[0]);
    assert_eq!(f[2], s.trials[1].proposals[1].features[0]);
    assert_eq!(d.rank(1).expect("rank"), &[3, 1, 2]);
    assert_eq!(d.group(1).expect("group").task, 1);
}

fn csv_error(edit: impl FnOnce(&mut Vec<String>)) -> StudyError {
    let mut lines: Vec<String> = set().to_csv().lines().map(String::from).collect();
    edit(&mut lines);
    TrialSet::from_csv(&(lines.join("\n") + "\n")).expect_err("should be rejected")
}

fn assert_bad(err: StudyError, location: &str, field: &str) {
    match &err {
        StudyError::BadTrial {
            location: l,
            field: f,
            ..
        } => {
            assert_eq!(l, location, "{err}");
            assert!(f.contains(field), "{err}");
        }
        other => panic!("expected BadTrial at {location}/{field}, got {other:?}"),
    }
}

#[test]
fn bad_csv_files_name_the_line_and_field() {
    // line 4 = the second data row
    assert_bad(
        csv_error(|l| l[3] = l[3].replacen(",0.0,", ",zero,", 1)),
        "line 4",
        "palm_direction_x",
    );
    assert_bad(
        csv_error(|l| l[2] = l[2].replacen("three_finger,intent,1,", "three_finger,intent,9,", 1)),
        "line 3",
        "rank",
    );
    assert_bad(
        csv_error(|l| l[7] = l[7].replace(",hybrid,", ",other,")),
        "line 8",
        "strategy",
    );
    assert_bad(
        csv_error(|l| l[1] = l[1].replace("f:o2", "o2")),
        "line 2",
        "o2",
    );
    assert_bad(
        csv_error(|l| l[0] = "# something else".into()),
        "line 1",
        "comment",
    );
    assert_bad(
        csv_error(|l| l[0] = l[0].replace("v1", "v9")),
        "line 1",
        "version",
    );
    assert_bad(
        csv_error(|l| l[3] = l[3].replace(" 3.141592653589793", " pi")),
        "line 4",
        "joints",
    );
    assert_bad(csv_error(|l| l.truncate(2)), "line 3", "record");
    // a trial missing one strategy row: the next trial's rows start early
    let err = csv_error(|l| {
        l.remove(4);
    });
    assert!(matches!(err, StudyError::BadTrial { .. }), "{err}");
    // a non-finite feature
    assert_bad(
        csv_error(|l| l[2] = l[2].replacen(",-2.5e-12", ",NaN", 1)),
        "line 3",
        "o2",
    );
}

#[test]
fn bad_json_files_fail_with_position_or_field() {
    let s = set();
    let text = s.to_json().expect("json");
    let truncated = &text[..text.len() / 2];
    assert!(
        matches!(TrialSet::from_json(truncated), Err(StudyError::Json { line, .. }) if line > 1)
    );
    let mut bad_rank = s.clone();
    bad_rank.trials[2].rank = vec![1, 1, 3];
    let err = TrialSet::from_json(&bad_rank.to_json().expect("json")).unwrap_err();
    assert_bad(err, "trial 2", "rank");
    let mut nan = s.clone();
    nan.trials[1].proposals[2].joints[0] = f64::NAN; // serde_json writes null
    assert!(TrialSet::from_json(&nan.to_json().expect("json")).is_err());
    let unknown = text.replacen(
        "\"format_version\"",
        "\"surprise\": 1, \"format_version\"",
        1,
    );
    assert!(matches!(
        TrialSet::from_json(&unknown),
        Err(StudyError::Json { .. })
    ));
}

#[test]
fn push_rejects_invalid_trials_and_keeps_the_set() {
    let mut s = set();
    let mut t = s.trials[0].clone();
    t.proposals.pop();
    assert_bad(s.push(t).unwrap_err(), "trial 4", "proposals");
    assert_eq!(s.trials.len(), 4);
    assert!(TrialSet::new(s.source.clone(), vec!["a".into()], vec!["x".into()]).is_err());
    assert!(
        TrialSet::new(
            s.source.clone(),
            vec!["a".into(), "a".into()],
            vec!["x".into()]
        )
        .is_err()
    );
    assert!(
        TrialSet::new(
            s.source.clone(),
            vec!["a".into(), "b,c".into()],
            vec!["x".into()]
        )
        .is_err()
    );
}

/// The examples in `docs/data-format.md` parse, and describe the same trials.
#[test]
fn documented_examples_parse() {
    let doc = include_str!("../../../docs/data-format.md");
    let block = |lang: &str| -> String {
        let start = doc.find(&format!("```{lang}\n")).expect("block") + lang.len() + 4;
        let end = start + doc[start..].find("```").expect("end of block");
        doc[start..end].to_string()
    };
    let json = TrialSet::from_json(&block("json")).expect("the JSON example parses");
    let csv = TrialSet::from_csv(&block("csv")).expect("the CSV example parses");
    assert_eq!(json.source.kind, SourceKind::Lab);
    assert_eq!(json.trials, csv.trials);
    assert_eq!(json.strategies, csv.strategies);
    assert_eq!(json.features, csv.features);
}

/// `set()` with the executed grasp of every proposal.
fn executed_set() -> TrialSet {
    let mut s = set();
    for (t, trial) in s.trials.iter_mut().enumerate() {
        for (k, p) in trial.proposals.iter_mut().enumerate() {
            let mut attributes = p.attributes;
            attributes[5] -= 0.003 * k as f64;
            p.executed = Some(ExecutedGrasp {
                attributes,
                joints: p.joints.iter().map(|q| q * 0.5).collect(),
                palm_retreat: 0.003 * k as f64,
                fingers_in_contact: (t + k) % 4,
                max_penetration: 1.5e-5,
                force_closure: k % 2 == 0,
                epsilon: 0.0125 / (1 + k) as f64,
            });
        }
    }
    s
}

#[test]
fn executed_grasps_round_trip_in_json_and_are_left_out_of_csv() {
    let s = executed_set();
    let text = s.to_json().expect("json");
    assert!(text.contains("\"executed\""));
    assert!(text.contains("\"fingers_in_contact\""));
    let back = TrialSet::from_json(&text).expect("parse");
    assert_eq!(back, s);
    // CSV carries the planned grasp and the features only
    let csv = TrialSet::from_csv(&s.to_csv()).expect("csv");
    assert_eq!(csv, set());
}

#[test]
fn a_trial_file_written_before_the_execution_stage_loads() {
    // A JSON trial file as `TrialSet::to_json` wrote it before proposals
    // carried their executed grasp: no `executed` field.
    let old = r#"{
  "format_version": 1,
  "source": { "kind": "simulated", "description": "before issue 13" },
  "strategies": ["intent", "mimic", "hybrid"],
  "features": ["o1", "o2"],
  "trials": [
    {
      "subject": 3,
      "task": "move",
      "command": 2,
      "hand": "two_finger",
      "proposals": [
        { "attributes": [0.0, -1.0, 0.0, 0.0, 0.09, 0.06, 0.5, 0.4, 0.4],
          "joints": [0.55, 0.6, 0.0, 0.44],
          "features": [0.012, 1.7] },
        { "attributes": [0.0, -0.9, 0.43589, 0.01, 0.1, 0.08, 0.7, 0.6, 0.6],
          "joints": [0.77, 0.84, 0.0, 0.66],
          "features": [0.2, 0.0] },
        { "attributes": [1.0, 0.0, 0.0, 0.01, 0.1, 0.08, 0.7, 0.6, 0.6],
          "joints": [0.7, 0.8, 0.1, 0.6],
          "features": [0.3, 0.1] }
      ],
      "rank": [2, 1, 3]
    }
  ]
}"#;
    let s = TrialSet::from_json(old).expect("an old trial file loads");
    assert_eq!(s.trials.len(), 1);
    assert!(s.trials[0].proposals.iter().all(|p| p.executed.is_none()));
    assert_eq!(s.trials[0].proposals[1].features, vec![0.2, 0.0]);
    // and writes back without the field
    assert!(!s.to_json().expect("json").contains("executed"));
}
