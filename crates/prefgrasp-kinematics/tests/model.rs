//! URDF loading, validation and forward kinematics on small hand-worked chains.

use std::f64::consts::{FRAC_PI_2, PI};

use approx::assert_abs_diff_eq;
use prefgrasp_kinematics::model::{HandModel, JointKind, rotation_from_rpy};
use prefgrasp_kinematics::{Error, LimitMode, Pose, Vector};

/// A planar two-link arm: base -(rev z, at x=0)-> l1 -(rev z, at x=1)-> l2
/// -(fixed, x=0.5)-> tip, plus a prismatic slider and a mimic joint.
const CHAIN: &str = r#"
<robot name="chain">
  <link name="base"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="tip"/>
  <link name="slider"/>
  <link name="follower"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="fixed_tip" type="fixed">
    <parent link="l2"/><child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="follow" type="revolute">
    <parent link="slider"/><child link="follower"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="-2" offset="0.25"/>
  </joint>
</robot>
"#;

fn chain() -> HandModel {
    HandModel::from_urdf_str(CHAIN).expect("chain loads")
}

fn pos(model: &HandModel, poses: &[Pose], link: &str) -> Vector {
    poses[model.link_index(link).expect("link")].translation
}

#[test]
fn structure_and_joint_order() {
    let m = chain();
    assert_eq!(m.name(), "chain");
    assert_eq!(m.links()[m.root()].name, "base");
    // independent joints in URDF order; the mimic joint and the fixed one excluded
    assert_eq!(m.joint_names(), vec!["j1", "j2", "slide"]);
    assert_eq!(m.dof(), 3);
    assert_eq!(m.movable_joints().len(), 4);
    let j1 = &m.joints()[m.joint_index("j1").unwrap()];
    assert_abs_diff_eq!(j1.axis.z, 1.0, epsilon = 1e-15); // normalised from (0, 0, 2)
    assert_eq!(
        m.joints()[m.joint_index("fixed_tip").unwrap()].kind,
        JointKind::Fixed
    );
    let tip = m.link_index("tip").unwrap();
    let names: Vec<&str> = m
        .chain_to(tip)
        .iter()
        .map(|&j| m.joints()[j].name.as_str())
        .collect();
    assert_eq!(names, vec!["j1", "j2", "fixed_tip"]);
}

#[test]
fn planar_arm_matches_hand_worked_positions() {
    let m = chain();
    let (a, b) = (0.3_f64, -0.7_f64);
    let fk = m.fk(&[a, b, 0.2], LimitMode::Strict).unwrap();
    // tip = (cos a + 0.5 cos(a+b), sin a + 0.5 sin(a+b), 0)
    let tip = pos(&m, &fk.poses, "tip");
    assert_abs_diff_eq!(tip.x, a.cos() + 0.5 * (a + b).cos(), epsilon = 1e-12);
    assert_abs_diff_eq!(tip.y, a.sin() + 0.5 * (a + b).sin(), epsilon = 1e-12);
    assert_abs_diff_eq!(tip.z, 0.0, epsilon = 1e-12);
    // slider moves along -y by 0.2 from (0, 0, 1)
    let s = pos(&m, &fk.poses, "slider");
    assert_abs_diff_eq!(s.y, -0.2, epsilon = 1e-12);
    assert_abs_diff_eq!(s.z, 1.0, epsilon = 1e-12);
    // tip orientation is a rotation of a + b about z
    let r = fk.poses[m.link_index("tip").unwrap()].rotation;
    let x = r * Vector::X;
    assert_abs_diff_eq!(x.x, (a + b).cos(), epsilon = 1e-12);
    assert_abs_diff_eq!(x.y, (a + b).sin(), epsilon = 1e-12);
}

#[test]
fn mimic_joint_follows_its_leader() {
    let m = chain();
    let q = m
        .configuration_by_name([("j1", 0.5), ("slide", 0.0)])
        .unwrap();
    let (values, _) = m.joint_values(&q, LimitMode::Strict).unwrap();
    let f = m.joint_index("follow").unwrap();
    assert_abs_diff_eq!(values[f], -2.0 * 0.5 + 0.25, epsilon = 1e-15);
    let fk = m.fk(&q, LimitMode::Strict).unwrap();
    let r = fk.poses[m.link_index("follower").unwrap()].rotation;
    let y = r * Vector::Y; // rotation of -0.75 about x
    assert_abs_diff_eq!(y.y, (-0.75_f64).cos(), epsilon = 1e-12);
    assert_abs_diff_eq!(y.z, (-0.75_f64).sin(), epsilon = 1e-12);
    // setting a mimic joint by name is an error that names its leader
    let err = m.configuration_by_name([("follow", 0.1)]).unwrap_err();
    assert!(
        matches!(err, Error::MimicJointSet { ref leader, .. } if leader == "j1"),
        "{err}"
    );
}

#[test]
fn rpy_convention_is_fixed_axis_xyz() {
    // URDF: R = Rz(yaw) Ry(pitch) Rx(roll); roll=pi/2 then yaw=pi/2 maps y -> x? Work it out:
    // Rx(pi/2) y = z; Rz(pi/2) z = z. And Rx(pi/2) z = -y; Rz(pi/2) (-y) = x.
    let r = rotation_from_rpy(FRAC_PI_2, 0.0, FRAC_PI_2);
    let a = r * Vector::Y;
    let b = r * Vector::Z;
    assert_abs_diff_eq!(a.z, 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(b.x, 1.0, epsilon = 1e-12);
}

#[test]
fn fk_in_world_composes_the_base_pose() {
    let m = chain();
    let base = Pose::from_parts(Vector::new(1.0, 2.0, 3.0), rotation_from_rpy(0.0, 0.0, PI));
    let local = m.fk(&[0.0, 0.0, 0.0], LimitMode::Strict).unwrap();
    let world = m
        .fk_in_world(&base, &[0.0, 0.0, 0.0], LimitMode::Strict)
        .unwrap();
    let t = m.link_index("tip").unwrap();
    let expect = base.transform_point(local.poses[t].translation);
    assert_abs_diff_eq!(world.poses[t].translation.x, expect.x, epsilon = 1e-12);
    assert_abs_diff_eq!(world.poses[t].translation.x, 1.0 - 1.5, epsilon = 1e-12);
    let bad = Pose::from_parts(Vector::new(f64::NAN, 0.0, 0.0), base.rotation);
    assert!(matches!(
        m.fk_in_world(&bad, &[0.0; 3], LimitMode::Strict),
        Err(Error::InvalidPose { .. })
    ));
}

#[test]
fn configuration_errors_are_errors_not_panics() {
    let m = chain();
    assert!(matches!(
        m.fk(&[0.0; 2], LimitMode::Strict),
        Err(Error::ConfigurationLength {
            expected: 3,
            got: 2
        })
    ));
    let err = m.fk(&[f64::NAN, 0.0, 0.0], LimitMode::Strict).unwrap_err();
    assert!(
        matches!(err, Error::NonFiniteJoint { ref joint, .. } if joint == "j1"),
        "{err}"
    );
    let err = m.fk(&[0.0, 0.0, 0.9], LimitMode::Strict).unwrap_err();
    assert!(
        matches!(err, Error::OutOfLimits { ref joint, upper, .. } if joint == "slide" && upper == 0.5),
        "{err}"
    );
    assert!(m.configuration_by_name([("nope", 1.0)]).is_err());
    assert!(matches!(
        m.configuration_by_name([("j1", 1.0), ("j1", 2.0)]),
        Err(Error::JointGivenTwice { .. })
    ));
    assert!(m.fk_all_joints(&[0.0; 3]).is_err());
}

#[test]
fn clamp_mode_clamps_and_reports() {
    let m = chain();
    let fk = m.fk(&[4.0, 10.0, -0.9], LimitMode::Clamp).unwrap();
    assert_eq!(
        fk.clamped.len(),
        2,
        "j1 and slide clamped, continuous j2 not"
    );
    assert_eq!(fk.clamped[0].joint, "j1");
    assert_eq!(fk.clamped[0].applied, 3.0);
    assert_eq!(fk.clamped[1].joint, "slide");
    assert_eq!(fk.clamped[1].applied, -0.5);
    let clamped_fk = m.fk(&[3.0, 10.0, -0.5], LimitMode::Strict).unwrap();
    assert_eq!(fk.poses, clamped_fk.poses);
}

fn replace(from: &str, to: &str) -> String {
    assert!(CHAIN.contains(from), "test bug: `{from}` not in CHAIN");
    CHAIN.replacen(from, to, 1)
}

#[test]
fn zero_axis_is_rejected() {
    let err =
        HandModel::from_urdf_str(&replace(r#"<axis xyz="0 0 2"/>"#, r#"<axis xyz="0 0 0"/>"#))
            .unwrap_err();
    assert!(
        matches!(err, Error::ZeroAxis { ref joint } if joint == "j1"),
        "{err}"
    );
}

#[test]
fn inverted_limits_are_rejected() {
    let err = HandModel::from_urdf_str(&replace(
        r#"lower="-0.5" upper="0.5""#,
        r#"lower="0.5" upper="-0.5""#,
    ))
    .unwrap_err();
    assert!(
        matches!(err, Error::JointLimitInverted { ref joint, lower, upper } if joint == "slide" && lower == 0.5 && upper == -0.5),
        "{err}"
    );
    assert!(err.to_string().contains("slide"));
}

#[test]
fn missing_links_are_rejected() {
    let err = HandModel::from_urdf_str(&replace(r#"<child link="l2"/>"#, r#"<child link="l9"/>"#))
        .unwrap_err();
    assert!(
        matches!(err, Error::MissingLink { ref joint, role: "child", ref link } if joint == "j2" && link == "l9"),
        "{err}"
    );
    let err = HandModel::from_urdf_str(&replace(
        r#"<parent link="l2"/>"#,
        r#"<parent link="nowhere"/>"#,
    ))
    .unwrap_err();
    assert!(
        matches!(err, Error::MissingLink { role: "parent", .. }),
        "{err}"
    );
}

#[test]
fn two_parents_are_rejected() {
    // make the slider's child l2, which is already j2's child
    let err = HandModel::from_urdf_str(&replace(
        r#"<child link="follower"/>"#,
        r#"<child link="l2"/>"#,
    ))
    .unwrap_err();
    assert!(
        matches!(err, Error::LinkWithTwoParents { ref link, .. } if link == "l2"),
        "{err}"
    );
}

#[test]
fn cycles_and_multiple_roots_are_rejected() {
    // base becomes the child of tip: every link has a parent -> cycle
    let cyc = replace(
        r#"<parent link="l2"/><child link="tip"/>"#,
        r#"<parent link="l2"/><child link="base"/>"#,
    );
    let err = HandModel::from_urdf_str(&cyc).unwrap_err();
    assert!(
        matches!(err, Error::Cycle { .. } | Error::LinkWithTwoParents { .. }),
        "{err}"
    );
    // A cycle off the root: l1 -> l2 -> l1 after detaching l1 from base.
    let cyc2 = replace(
        r#"<parent link="base"/><child link="l1"/>"#,
        r#"<parent link="tip"/><child link="l1"/>"#,
    );
    let err = HandModel::from_urdf_str(&cyc2).unwrap_err();
    assert!(matches!(err, Error::Cycle { .. }), "{err}");
    // a second root
    let two = replace(
        r#"<link name="follower"/>"#,
        r#"<link name="follower"/><link name="orphan"/>"#,
    );
    let err = HandModel::from_urdf_str(&two).unwrap_err();
    assert!(
        matches!(err, Error::MultipleRoots { count: 2, .. }),
        "{err}"
    );
}

#[test]
fn bad_mimic_is_rejected() {
    let err = HandModel::from_urdf_str(&replace(r#"<mimic joint="j1""#, r#"<mimic joint="ghost""#))
        .unwrap_err();
    assert!(
        matches!(err, Error::InvalidMimic { ref joint, ref leader, .. } if joint == "follow" && leader == "ghost"),
        "{err}"
    );
    let err = HandModel::from_urdf_str(&replace(
        r#"<mimic joint="j1""#,
        r#"<mimic joint="fixed_tip""#,
    ))
    .unwrap_err();
    assert!(matches!(err, Error::InvalidMimic { .. }), "{err}");
    let err =
        HandModel::from_urdf_str(&replace(r#"<mimic joint="j1""#, r#"<mimic joint="follow""#))
            .unwrap_err();
    assert!(matches!(err, Error::InvalidMimic { .. }), "{err}");
}

#[test]
fn mimic_defaults_are_one_and_zero() {
    let m = HandModel::from_urdf_str(&replace(
        r#"<mimic joint="j1" multiplier="-2" offset="0.25"/>"#,
        r#"<mimic joint="j1"/>"#,
    ))
    .unwrap();
    let (values, _) = m.joint_values(&[0.7, 0.0, 0.0], LimitMode::Strict).unwrap();
    assert_abs_diff_eq!(
        values[m.joint_index("follow").unwrap()],
        0.7,
        epsilon = 1e-15
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    let err = HandModel::from_urdf_str(&replace(
        r#"<origin xyz="1 0 0" rpy="0 0 0"/>"#,
        r#"<origin xyz="1 NaN 0" rpy="0 0 0"/>"#,
    ))
    .unwrap_err();
    assert!(
        matches!(err, Error::NonFiniteJointValue { ref joint, field: "origin.xyz", .. } if joint == "j2"),
        "{err}"
    );
    let err = HandModel::from_urdf_str(&replace(
        r#"<axis xyz="0 -1 0"/>"#,
        r#"<axis xyz="0 inf 0"/>"#,
    ))
    .unwrap_err();
    assert!(
        matches!(err, Error::NonFiniteJointValue { field: "axis", .. }),
        "{err}"
    );
    let err = HandModel::from_urdf_str(&replace(r#"lower="-0.5""#, r#"lower="NaN""#)).unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFiniteJointValue {
                field: "limit.lower",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn malformed_urdf_is_a_parse_error() {
    assert!(matches!(
        HandModel::from_urdf_str("<robot name='x'><link name="),
        Err(Error::UrdfParse { .. })
    ));
    assert!(matches!(
        HandModel::from_urdf_str("not xml at all"),
        Err(Error::UrdfParse { .. })
    ));
    assert!(matches!(
        HandModel::from_urdf_file("/nonexistent/hand.urdf"),
        Err(Error::Io { .. })
    ));
    let dup = replace(
        r#"<link name="l2"/>"#,
        r#"<link name="l2"/><link name="l2"/>"#,
    );
    assert!(matches!(
        HandModel::from_urdf_str(&dup),
        Err(Error::DuplicateLink { .. })
    ));
}
