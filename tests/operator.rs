//! Per-operator adaptation through the public API: feedback, queries,
//! operator profiles, named errors, and the hysteresis flag in the output.

use prefgrasp::control::prelude::{CupTaskData, SeedableRng, TaskDistribution};
use prefgrasp::control::rand::rngs::StdRng;
use prefgrasp::features::FeatureGrasp;
use prefgrasp::kinematics::builtin;
use prefgrasp::model::ModelError;
use prefgrasp::model::adapt::QueryRule;
use prefgrasp::{
    AssistError, Assistant, Command, Hysteresis, HysteresisConfig, MostPreferred, OperatorProfile,
};

fn commands(n: usize, seed: u64) -> Vec<Command> {
    let human = builtin::human().expect("human");
    let data = CupTaskData::default();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            Command::new(
                data.sample_command(&human, i % 3, &mut rng)
                    .expect("command")
                    .configuration,
            )
        })
        .collect()
}

fn three_finger() -> Assistant {
    Assistant::builder(builtin::three_finger().expect("hand"))
        .build()
        .expect("assistant")
}

#[test]
fn an_operator_with_a_fixed_taste_is_learned_on_commands_they_never_ranked() {
    let mut a = three_finger();
    assert_eq!(a.strategy_names(), ["intent", "mimic", "hybrid"]);
    // This operator always wants mimic first, then intent, then hybrid,
    // whatever the command.
    let taste = [2, 1, 3];
    let cmds = commands(40, 5);
    let agreement = |a: &mut Assistant, cmds: &[Command]| {
        cmds.iter()
            .filter(|c| {
                let out = a.assist(c).expect("assist");
                out.ranking.iter().map(|r| r.rank).eq(taste)
            })
            .count()
    };
    let before = agreement(&mut a, &cmds[30..]);
    for c in &cmds[..20] {
        let out = a.assist(c).expect("assist");
        a.feedback(out.id, &taste).expect("feedback");
    }
    assert_eq!(a.adapter().len(), 20);
    let after = agreement(&mut a, &cmds[30..]);
    // The population model rarely orders the strategies this way; the
    // adapted one does on (nearly) every unseen command.
    assert!(
        before <= 5,
        "population agrees with the taste on {before} of 10"
    );
    // 9 or 10 on the settled grasps' features, 8 on the grasping
    // execution's (issue 30), 7 with the grounded task models (issue 31:
    // the intent and hybrid proposals now often coincide, which the
    // features cannot tell apart)
    assert!(
        after >= 7 && after > before,
        "adapted agrees with the taste on {after} of 10 (population {before})"
    );
    // Clearing the operator gives the population model back exactly.
    a.clear_operator();
    let out = a.assist(&cmds[30]).expect("assist");
    let population = a.model().model.rank(out.features.as_slice()).expect("rank");
    for (r, o) in out.ranking.iter().zip(&population.outputs) {
        assert_eq!(r.score, *o);
    }
}

#[test]
fn bad_feedback_is_named_and_changes_nothing() {
    let mut a = three_finger();
    let cmds = commands(3, 7);
    let out = a.assist(&cmds[0]).expect("assist");
    a.feedback(out.id, &[1, 2, 3]).expect("first ranking");
    let out = a.assist(&cmds[1]).expect("assist");
    let before = a.adapter().clone();
    // Not a permutation, wrong length.
    assert!(matches!(
        a.feedback(out.id, &[1, 1, 2]),
        Err(AssistError::Model(ModelError::NotAPermutation { .. }))
    ));
    assert!(matches!(
        a.feedback(out.id, &[1, 2]),
        Err(AssistError::Model(ModelError::RankLength { .. }))
    ));
    // A command the assistant did not see.
    assert!(matches!(
        a.feedback(out.id + 1000, &[1, 2, 3]),
        Err(AssistError::UnknownCommand { .. })
    ));
    // NaN features of "any command".
    let mut features = out.features.clone();
    features.values[4] = f64::NAN;
    assert!(matches!(
        a.feedback_features(&features, &out.intent, &[3, 2, 1]),
        Err(AssistError::Model(ModelError::NonFiniteFeature {
            index: 4,
            ..
        }))
    ));
    // An intent of another number of tasks.
    let two = TaskDistribution::uniform(2).expect("intent");
    assert!(
        a.feedback_features(&out.features, &two, &[3, 2, 1])
            .is_err()
    );
    assert_eq!(a.adapter(), &before);
    // The failed calls did not use the command up; a ranking consumes it.
    a.feedback(out.id, &[3, 2, 1]).expect("good ranking");
    assert!(matches!(
        a.feedback(out.id, &[3, 2, 1]),
        Err(AssistError::UnknownCommand { .. })
    ));
}

#[test]
fn profiles_round_trip_and_refuse_another_hand_or_features() {
    let mut a = three_finger();
    for (i, c) in commands(6, 11).iter().enumerate() {
        let out = a.assist(c).expect("assist");
        let rank = if i % 2 == 0 { [3, 1, 2] } else { [2, 3, 1] };
        a.feedback(out.id, &rank).expect("feedback");
    }
    let profile = a.operator_profile("operator 7");
    let dir = std::env::temp_dir().join(format!("prefgrasp-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("op7.json");
    profile.save(&path).expect("save");
    let loaded = OperatorProfile::load(&path).expect("load");
    assert_eq!(loaded, profile);

    // A fresh assistant with the profile ranks like the adapted one.
    let mut b = three_finger();
    b.load_operator_profile(&loaded).expect("profile");
    let probe = &commands(1, 99)[0];
    a.reset(); // same (cold) warm starts for both
    let (oa, ob) = (a.assist(probe).expect("a"), b.assist(probe).expect("b"));
    for (x, y) in oa.ranking.iter().zip(&ob.ranking) {
        assert!(
            (x.score - y.score).abs() < 1e-12,
            "{} vs {}",
            x.score,
            y.score
        );
    }

    // Another hand.
    let mut two = Assistant::builder(builtin::two_finger().expect("hand"))
        .build()
        .expect("assistant");
    assert!(matches!(
        two.load_operator_profile(&profile),
        Err(AssistError::ProfileMismatch { what: "hand", .. })
    ));
    // Another feature set.
    let mut other = profile.clone();
    other.features[4] = "o5_image_64".into();
    let before = b.adapter().clone();
    assert!(matches!(
        b.load_operator_profile(&other),
        Err(AssistError::ProfileMismatch {
            what: "features",
            ..
        })
    ));
    assert_eq!(b.adapter(), &before);
    // Ranked on other grasps (planned, not executed features): a profile
    // file written before the field loads as planned and is refused here.
    assert_eq!(profile.features_on, FeatureGrasp::Executed);
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    old.as_object_mut().expect("object").remove("features_on");
    let old_path = dir.join("op7-old.json");
    std::fs::write(&old_path, old.to_string()).expect("write");
    let old = OperatorProfile::load(&old_path).expect("an old profile loads");
    assert_eq!(old.features_on, FeatureGrasp::Planned);
    assert!(matches!(
        b.load_operator_profile(&old),
        Err(AssistError::ProfileMismatch {
            what: "features_on",
            ..
        })
    ));
    assert_eq!(b.adapter(), &before);

    // Truncated, corrupted, another version.
    let text = std::fs::read_to_string(&path).expect("read");
    for bad in [
        text[..text.len() / 2].to_owned(),
        text.replacen("\"format_version\": 1", "\"format_version\": 2", 1),
        text.replacen(
            "\"rank\": [\n        3,\n        1,\n        2\n      ]",
            "\"rank\": [3, 3, 2]",
            1,
        ),
    ] {
        assert_ne!(bad, text, "the corruption must change the file");
        std::fs::write(&path, &bad).expect("write");
        assert!(matches!(
            OperatorProfile::load(&path),
            Err(AssistError::ProfileFile { .. })
        ));
    }
    assert!(matches!(
        OperatorProfile::load(dir.join("missing.json")),
        Err(AssistError::ProfileFile { .. })
    ));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn queries_name_a_remembered_unranked_command() {
    let mut a = three_finger();
    assert_eq!(a.choose_query(QueryRule::Uncertainty).expect("q"), None);
    let ids: Vec<u64> = commands(5, 3)
        .iter()
        .map(|c| a.assist(c).expect("assist").id)
        .collect();
    for rule in [
        QueryRule::Uncertainty,
        QueryRule::Information,
        QueryRule::SmallestMargin,
    ] {
        let q = a.choose_query(rule).expect("query").expect("some");
        assert!(ids.contains(&q));
    }
    let q = a
        .choose_query(QueryRule::Uncertainty)
        .expect("q")
        .expect("some");
    a.feedback(q, &[1, 2, 3]).expect("feedback");
    for _ in 0..4 {
        let next = a
            .choose_query(QueryRule::Uncertainty)
            .expect("q")
            .expect("some");
        assert_ne!(next, q);
        a.feedback(next, &[1, 2, 3]).expect("feedback");
    }
    assert_eq!(a.choose_query(QueryRule::Uncertainty).expect("q"), None);
}

#[test]
fn the_output_says_when_hysteresis_holds_against_the_top_choice() {
    // A hysteresis that never switches: it holds the first decision.
    let never = HysteresisConfig {
        margin: 0.0,
        cycles: u32::MAX,
    };
    let mut a = Assistant::builder(builtin::three_finger().expect("hand"))
        .policy(Box::new(
            Hysteresis::new(MostPreferred, never).expect("policy"),
        ))
        .build()
        .expect("assistant");
    let cmds = commands(12, 21);
    let out = a.assist(&cmds[0]).expect("assist");
    let first = out.chosen;
    assert_eq!(out.held_against, None);
    let top = |o: &prefgrasp::Assistance| o.ranking.iter().position(|r| r.rank == 1).expect("top");
    assert_eq!(top(&out), first);
    let mut held = 0;
    for c in &cmds[1..] {
        let out = a.assist(c).expect("assist");
        assert_eq!(out.chosen, first);
        let t = top(&out);
        if t == first {
            assert_eq!(out.held_against, None);
        } else {
            // The ranking still reports the model's own order; the output
            // names the top choice it holds against.
            assert_eq!(out.held_against, Some(t));
            held += 1;
        }
    }
    assert!(held > 0, "some command must prefer another strategy");
    // After a reset (the operator let go) it follows the model again.
    a.reset();
    let out = a.assist(&cmds[1]).expect("assist");
    assert_eq!((out.chosen, out.held_against), (top(&out), None));
}
