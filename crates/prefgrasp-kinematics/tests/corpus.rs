//! Forward kinematics against pinocchio on a corpus of real hand URDFs.
//!
//! The corpus is not part of the project: these tests are `#[ignore]`d and
//! read it from the folder named by `PREFGRASP_URDF_CORPUS` (`.ci/run` sets it
//! to `../shared/urdf`). Each `reference-fk/NAME.json` holds world-from-link
//! poses computed by pinocchio for an `independent` configuration (every
//! movable joint set) and, for files with `<mimic>`, a `mimic_applied` one.

use std::collections::BTreeMap;
use std::path::PathBuf;

use prefgrasp_kinematics::model::HandModel;
use prefgrasp_kinematics::{Error, LimitMode};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    urdf: String,
    independent: Case,
    mimic_applied: Option<Case>,
}

#[derive(Deserialize)]
struct Case {
    q_by_joint: BTreeMap<String, f64>,
    link_poses: BTreeMap<String, [[f64; 4]; 4]>,
}

fn corpus() -> PathBuf {
    let dir = std::env::var("PREFGRASP_URDF_CORPUS")
        .expect("set PREFGRASP_URDF_CORPUS to the URDF corpus folder (../shared/urdf)");
    PathBuf::from(dir)
}

fn references() -> Vec<(PathBuf, Reference)> {
    let dir = corpus().join("reference-fk");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("reference-fk folder") {
        let path = entry.expect("dir entry").path();
        if path.extension().is_some_and(|e| e == "json") {
            let text = std::fs::read_to_string(&path).expect("read reference");
            let r: Reference = serde_json::from_str(&text).expect("parse reference");
            out.push((path, r));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(
        out.len() >= 12,
        "expected the 12 reference files, found {}",
        out.len()
    );
    out
}

/// Largest absolute difference between our pose and pinocchio's 4x4.
fn max_error(
    model: &HandModel,
    poses: &[prefgrasp_kinematics::parry3d_f64::math::Pose],
    reference: &BTreeMap<String, [[f64; 4]; 4]>,
) -> (f64, String) {
    let mut worst = (0.0_f64, String::new());
    assert_eq!(
        reference.len(),
        model.links().len(),
        "link count differs from the reference"
    );
    for (name, m) in reference {
        let i = model
            .link_index(name)
            .expect("reference link exists in the model");
        let ours = poses[i].to_mat4().to_cols_array_2d(); // column-major: ours[col][row]
        for (r, row) in m.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let e = (ours[c][r] - v).abs();
                if e > worst.0 {
                    worst = (e, name.clone());
                }
            }
        }
    }
    worst
}

#[test]
#[ignore = "needs PREFGRASP_URDF_CORPUS"]
fn fk_matches_pinocchio_on_every_link_independent() {
    for (path, r) in references() {
        let model = HandModel::from_urdf_file(corpus().join(&r.urdf))
            .unwrap_or_else(|e| panic!("{}: {e}", r.urdf));
        let values: Vec<f64> = model
            .movable_joints()
            .iter()
            .map(|&j| {
                let name = &model.joints()[j].name;
                *r.independent
                    .q_by_joint
                    .get(name)
                    .unwrap_or_else(|| panic!("{}: no value for {name}", path.display()))
            })
            .collect();
        assert_eq!(
            values.len(),
            r.independent.q_by_joint.len(),
            "{}: movable joint count",
            r.urdf
        );
        let fk = model.fk_all_joints(&values).expect("fk");
        let (err, link) = max_error(&model, &fk.poses, &r.independent.link_poses);
        println!("{:32} independent   max error {err:.3e} ({link})", r.urdf);
        assert!(err <= 1e-9, "{}: link {link} differs by {err:e}", r.urdf);
    }
}

#[test]
#[ignore = "needs PREFGRASP_URDF_CORPUS"]
fn fk_matches_pinocchio_on_every_link_mimic_applied() {
    let mut cases = 0;
    for (_, r) in references() {
        let Some(case) = &r.mimic_applied else {
            continue;
        };
        cases += 1;
        let model = HandModel::from_urdf_file(corpus().join(&r.urdf)).expect("load");
        // Give only the independent joints; mimic joints must follow.
        let given: Vec<(&str, f64)> = model
            .joint_names()
            .into_iter()
            .map(|n| {
                (
                    n,
                    *case.q_by_joint.get(n).expect("value for independent joint"),
                )
            })
            .collect();
        let q = model.configuration_by_name(given).expect("configuration");
        let fk = model.fk(&q, LimitMode::Strict).expect("fk");
        let (err, link) = max_error(&model, &fk.poses, &case.link_poses);
        println!("{:32} mimic_applied max error {err:.3e} ({link})", r.urdf);
        assert!(err <= 1e-9, "{}: link {link} differs by {err:e}", r.urdf);
        // The mimic joints' values are the reference's.
        let (values, _) = model.joint_values(&q, LimitMode::Strict).expect("values");
        for (name, v) in &case.q_by_joint {
            let j = model.joint_index(name).expect("joint");
            assert!(
                (values[j] - v).abs() < 1e-12,
                "{}: joint {name} = {} not {v}",
                r.urdf,
                values[j]
            );
        }
    }
    assert!(
        cases >= 5,
        "expected the corpus's mimic cases, found {cases}"
    );
}

/// Forward kinematics of some links only (`joints_placing` +
/// `fk_links_into`, what settling uses for one finger): each link placed
/// alone is pinocchio's pose, and the same to the bit as the whole model's;
/// the links not asked for are left at the identity.
#[test]
#[ignore = "needs PREFGRASP_URDF_CORPUS"]
fn partial_fk_matches_pinocchio_link_by_link() {
    use prefgrasp_kinematics::LinkPoses;
    use prefgrasp_kinematics::parry3d_f64::math::Pose;
    let mut links_checked = 0;
    for (_, r) in references() {
        let Some(case) = &r.mimic_applied else {
            continue;
        };
        let model = HandModel::from_urdf_file(corpus().join(&r.urdf)).expect("load");
        let given: Vec<(&str, f64)> = model
            .joint_names()
            .into_iter()
            .map(|n| (n, case.q_by_joint[n]))
            .collect();
        let q = model.configuration_by_name(given).expect("configuration");
        let whole = model.fk(&q, LimitMode::Strict).expect("fk");
        let (mut out, mut scratch) = (
            LinkPoses {
                poses: Vec::new(),
                clamped: Vec::new(),
            },
            Vec::new(),
        );
        for (name, m) in &case.link_poses {
            let l = model.link_index(name).expect("link");
            let joints = model.joints_placing(&[l]);
            // one link's path from the root, root first
            assert_eq!(joints, model.chain_to(l), "{}: {name}", r.urdf);
            model
                .fk_links_into(
                    &Pose::IDENTITY,
                    &q,
                    LimitMode::Strict,
                    &joints,
                    &mut scratch,
                    &mut out,
                )
                .expect("partial fk");
            assert_eq!(
                out.poses[l], whole.poses[l],
                "{}: {name} not bitwise",
                r.urdf
            );
            let ours = out.poses[l].to_mat4().to_cols_array_2d();
            for (row, vals) in m.iter().enumerate() {
                for (col, v) in vals.iter().enumerate() {
                    assert!((ours[col][row] - v).abs() <= 1e-9, "{}: {name}", r.urdf);
                }
            }
            let placed: Vec<usize> = joints.iter().map(|&j| model.joints()[j].child).collect();
            for (k, p) in out.poses.iter().enumerate() {
                if k != model.root() && !placed.contains(&k) {
                    assert_eq!(*p, Pose::IDENTITY, "{}: link #{k} was placed", r.urdf);
                }
            }
            links_checked += 1;
        }
    }
    assert!(links_checked >= 20, "only {links_checked} links checked");
}

#[test]
#[ignore = "needs PREFGRASP_URDF_CORPUS"]
fn invalid_reflex_is_rejected_naming_a_link_with_two_parents() {
    let err = HandModel::from_urdf_file(corpus().join("reflex_takktile_xacro.urdf"))
        .expect_err("the ReFlex file is not a tree");
    match &err {
        Error::LinkWithTwoParents {
            link,
            first_joint,
            second_joint,
        } => {
            assert!(!link.is_empty() && first_joint != second_joint);
            let msg = err.to_string();
            assert!(
                msg.contains(link.as_str()) && msg.contains("two parents"),
                "{msg}"
            );
            println!("ReFlex rejected: {msg}");
        }
        other => panic!("expected LinkWithTwoParents, got {other:?}"),
    }
}

#[test]
#[ignore = "needs PREFGRASP_URDF_CORPUS"]
fn corpus_axes_are_normalised() {
    let model = HandModel::from_urdf_file(corpus().join("dclaw_3f.urdf")).expect("load dclaw");
    for j in model.joints() {
        if j.kind.is_movable() {
            assert!(
                (j.axis.length() - 1.0).abs() < 1e-15,
                "{} axis {:?}",
                j.name,
                j.axis
            );
        }
    }
}
