//! Released mimic joints (issue 35): the second jaw of a parallel gripper
//! driven on its own, its linkage re-attached to it.

#![allow(clippy::unwrap_used)]

use prefgrasp_kinematics::{Error, Hand, HandModel, LimitMode, Pose, Vector};

/// A gripper with a leader jaw `jaw_a` and a follower jaw `jaw_b`
/// (`q_b = 2 q_a + 0.1`); `pad_b` rides on `jaw_b` and `link_b` is a
/// side link of the base (a closed linkage's other bar), both following
/// `jaw_a` too; `other` follows `jaw_a` on the first jaw's side.
const GRIPPER: &str = r#"<robot name="gripper">
  <link name="base"/>
  <link name="a"/><link name="b"/><link name="pad_b"/><link name="link_b"/><link name="other"/>
  <joint name="jaw_a" type="revolute">
    <parent link="base"/><child link="a"/>
    <origin xyz="0 0.03 0.05"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="jaw_b" type="revolute">
    <parent link="base"/><child link="b"/>
    <origin xyz="0 -0.03 0.05"/><axis xyz="-1 0 0"/>
    <limit lower="-1" upper="3" effort="1" velocity="1"/>
    <mimic joint="jaw_a" multiplier="2" offset="0.1"/>
  </joint>
  <joint name="pad_b_joint" type="revolute">
    <parent link="b"/><child link="pad_b"/>
    <origin xyz="0 0 0.04"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="jaw_a" multiplier="-1" offset="0.3"/>
  </joint>
  <joint name="link_b_joint" type="prismatic">
    <parent link="base"/><child link="link_b"/>
    <origin xyz="0 -0.01 0.02"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="jaw_a" multiplier="0.5"/>
  </joint>
  <joint name="other_joint" type="revolute">
    <parent link="a"/><child link="other"/>
    <origin xyz="0 0 0.04"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="jaw_a" multiplier="1"/>
  </joint>
</robot>"#;

fn released() -> HandModel {
    HandModel::from_urdf_str(GRIPPER)
        .unwrap()
        .with_released_mimic("jaw_b", &["pad_b_joint", "link_b_joint"])
        .unwrap()
}

fn max_pose_gap(a: &[Pose], b: &[Pose]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let dt = (p.translation - q.translation).length();
            let dr = [Vector::X, Vector::Y, Vector::Z]
                .iter()
                .map(|&e| (p.rotation * e - q.rotation * e).length())
                .fold(0.0, f64::max);
            dt.max(dr)
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_released_jaw_becomes_an_independent_joint_in_urdf_order() {
    let coupled = HandModel::from_urdf_str(GRIPPER).unwrap();
    assert_eq!(coupled.joint_names(), vec!["jaw_a"]);
    let m = released();
    assert_eq!(m.joint_names(), vec!["jaw_a", "jaw_b"]);
    let b = m.joint_index("jaw_b").unwrap();
    assert_eq!(m.dof_of_joint(b), Some(1));
    // the re-attached followers are driven by the released jaw:
    // q_pad = -1 q_a + 0.3 with q_a = (q_b - 0.1) / 2
    let (d, mul, off) = m
        .drive_of_joint(m.joint_index("pad_b_joint").unwrap())
        .unwrap();
    assert_eq!(d, 1);
    assert!((mul + 0.5).abs() < 1e-12 && (off - 0.35).abs() < 1e-12);
    let (d, mul, off) = m
        .drive_of_joint(m.joint_index("link_b_joint").unwrap())
        .unwrap();
    assert_eq!(d, 1);
    assert!((mul - 0.25).abs() < 1e-12 && (off + 0.025).abs() < 1e-12);
    // the first jaw's own follower stays with it
    let (d, _, _) = m
        .drive_of_joint(m.joint_index("other_joint").unwrap())
        .unwrap();
    assert_eq!(d, 0);
}

#[test]
fn the_released_model_moved_as_coupled_equals_the_urdfs_model() {
    let coupled = HandModel::from_urdf_str(GRIPPER).unwrap();
    let m = released();
    for qa in [-0.5, -0.2, 0.0, 0.35, 0.9] {
        let reference = coupled.fk(&[qa], LimitMode::Strict).unwrap();
        let ours = m.fk(&[qa, 2.0 * qa + 0.1], LimitMode::Strict).unwrap();
        let gap = max_pose_gap(&reference.poses, &ours.poses);
        assert!(gap < 1e-12, "q_a {qa}: gap {gap}");
    }
}

#[test]
fn a_released_jaw_moves_its_side_alone() {
    let coupled = HandModel::from_urdf_str(GRIPPER).unwrap();
    let m = released();
    let (qa, qb) = (0.4, -0.6);
    let ours = m.fk(&[qa, qb], LimitMode::Strict).unwrap();
    // the first jaw's side is where the coupled model puts it for q_a
    let reference = coupled.fk(&[qa], LimitMode::Strict).unwrap();
    for link in ["base", "a", "other"] {
        let l = m.link_index(link).unwrap();
        let gap = max_pose_gap(&reference.poses[l..=l], &ours.poses[l..=l]);
        assert!(gap < 1e-12, "{link}: {gap}");
    }
    // the second jaw's side is where the coupled model puts it for the
    // leader value that gives q_b: q_a' = (q_b - 0.1) / 2
    let other = coupled.fk(&[(qb - 0.1) / 2.0], LimitMode::Strict).unwrap();
    for link in ["b", "pad_b", "link_b"] {
        let l = m.link_index(link).unwrap();
        let gap = max_pose_gap(&other.poses[l..=l], &ours.poses[l..=l]);
        assert!(gap < 1e-12, "{link}: {gap}");
    }
    // and the released jaw keeps its own limits
    assert!(m.fk(&[qa, 3.5], LimitMode::Strict).is_err());
}

#[test]
fn releasing_what_cannot_be_released_is_a_named_error() {
    let m = HandModel::from_urdf_str(GRIPPER).unwrap();
    assert!(matches!(
        m.clone().with_released_mimic("jaw_a", &[]),
        Err(Error::InvalidMimic { joint, .. }) if joint == "jaw_a"
    ));
    assert!(matches!(
        m.clone().with_released_mimic("no_such_joint", &[]),
        Err(Error::UnknownJoint { .. })
    ));
    // a follower must follow the released joint's leader
    assert!(matches!(
        m.clone().with_released_mimic("jaw_b", &["jaw_a"]),
        Err(Error::InvalidMimic { joint, .. }) if joint == "jaw_a"
    ));
    assert!(matches!(
        m.with_released_mimic("jaw_b", &["jaw_b"]),
        Err(Error::InvalidMimic { joint, .. }) if joint == "jaw_b"
    ));
}

const DESCRIPTION: &str = r#"
name = "gripper"
[palm]
link = "base"
centre = [0.0, 0.0, 0.05]
normal = [0.0, 0.0, 1.0]
forward = [0.0, 1.0, 0.0]
RELEASE
[[fingers]]
name = "jaw_b"
roles = ["thumb"]
tip_link = "pad_b"
joints = [{ joint = "jaw_b", open = 0.0, closed = 1.0 }]
[[fingers]]
name = "jaw_a"
roles = ["index", "middle"]
tip_link = "a"
joints = [{ joint = "jaw_a", open = 0.0, closed = 0.5 }]
"#;

#[test]
fn a_description_drives_a_released_jaw_as_a_finger() {
    let with = DESCRIPTION.replace(
        "RELEASE",
        "[released_mimics]\njaw_b = [\"pad_b_joint\", \"link_b_joint\"]",
    );
    let hand = Hand::from_strs(GRIPPER, &with).unwrap();
    assert_eq!(hand.model.dof(), 2);
    // the two closures move the two jaws apart
    let q = hand.joints_from_closures([1.0, 0.0, 0.0]);
    assert_eq!(q, vec![0.0, 1.0]);
    let q = hand.joints_from_closures([0.0, 1.0, 1.0]);
    assert_eq!(q, vec![0.5, 0.0]);
    // the file round-trips with its release
    let text = hand.description.to_toml_string().unwrap();
    assert!(text.contains("released_mimics"));
    assert!(Hand::from_strs(GRIPPER, &text).is_ok());

    // without the release the follower cannot be listed
    let without = DESCRIPTION.replace("RELEASE", "");
    let err = Hand::from_strs(GRIPPER, &without).unwrap_err();
    assert!(err.to_string().contains("mimic"), "{err}");
    // a contact force must be positive
    let with_force = |f: &str| {
        DESCRIPTION.replace("RELEASE", "").replace(
            "name = \"gripper\"",
            &format!("name = \"gripper\"\ncontact_force = {f}"),
        )
    };
    let weak = with_force("-1.0");
    match Hand::from_strs(GRIPPER, &weak) {
        Err(Error::InvalidDescription { field, .. }) => assert_eq!(field, "contact_force"),
        other => panic!("expected a named description error, got {other:?}"),
    }
    let strong = with_force("70.0").replace(
        "[[fingers]]\nname = \"jaw_b\"",
        "[released_mimics]\njaw_b = []\n[[fingers]]\nname = \"jaw_b\"",
    );
    assert_eq!(
        Hand::from_strs(GRIPPER, &strong)
            .unwrap()
            .description
            .contact_force,
        Some(70.0)
    );
    // a release of a joint that is not a mimic joint names the field
    let wrong = DESCRIPTION.replace("RELEASE", "[released_mimics]\njaw_a = []");
    match Hand::from_strs(GRIPPER, &wrong) {
        Err(Error::InvalidDescription { field, .. }) => {
            assert_eq!(field, "released_mimics.jaw_a")
        }
        other => panic!("expected a named description error, got {other:?}"),
    }
}

/// A Franka-like gripper: two prismatic jaws on one base, along +y and -y,
/// the second following the first.
const PARALLEL: &str = r#"<robot name="parallel">
  <link name="hand"/><link name="left"/><link name="right"/><link name="tcp"/>
  <joint name="tcp_joint" type="fixed">
    <parent link="hand"/><child link="tcp"/><origin xyz="0 0 0.1"/>
  </joint>
  <joint name="j1" type="prismatic">
    <parent link="hand"/><child link="left"/>
    <origin xyz="0 0 0.058"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="hand"/><child link="right"/>
    <origin xyz="0 0 0.058"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="j1" multiplier="1" offset="0"/>
  </joint>
</robot>"#;

const PARALLEL_DESCRIPTION: &str = r#"
name = "parallel"
[palm]
link = "hand"
centre = [0.0, 0.0, 0.06]
normal = [0.0, 0.0, 1.0]
forward = [0.0, 1.0, 0.0]
[released_mimics]
j2 = []
[[fingers]]
name = "right"
roles = ["thumb"]
tip_link = "right"
joints = [{ joint = "j2", open = 0.04, closed = 0.0 }]
[[fingers]]
name = "left"
roles = ["index", "middle"]
tip_link = "left"
joints = [{ joint = "j1", open = 0.04, closed = 0.0 }]
"#;

#[test]
fn a_centring_close_is_the_coupled_gripper_with_the_hand_moved() {
    let hand = Hand::from_strs(PARALLEL, PARALLEL_DESCRIPTION).unwrap();
    let base = Pose::from_parts(
        Vector::new(0.1, -0.2, 0.3),
        prefgrasp_kinematics::Rotation::from_axis_angle(
            Vector::new(1.0, 2.0, 0.5).normalize(),
            0.7,
        ),
    );
    let config = prefgrasp_kinematics::HandConfiguration {
        base,
        joints: vec![0.031, 0.007],
    };
    let coupled = hand.coupled_equivalent(&config).unwrap();
    // the coupled gripper: both jaws at the mean opening
    assert!((coupled.joints[0] - 0.019).abs() < 1e-15);
    assert!((coupled.joints[1] - 0.019).abs() < 1e-15);
    // every link where the centring close had it
    let a = hand.link_poses(&config, LimitMode::Strict).unwrap();
    let b = hand.link_poses(&coupled, LimitMode::Strict).unwrap();
    for l in ["left", "right"] {
        let i = hand.model.link_index(l).unwrap();
        let gap = (a.poses[i].translation - b.poses[i].translation).length();
        assert!(gap < 1e-12, "{l}: {gap}");
    }
    // the hand moved by half the jaws' difference along its y axis
    let moved = coupled.base.translation - base.translation;
    assert!((moved - base.rotation * (Vector::Y * 0.012)).length() < 1e-12);
    // a coupled configuration is its own equivalent
    let again = hand.coupled_equivalent(&coupled).unwrap();
    assert!((again.base.translation - coupled.base.translation).length() < 1e-15);
    // a revolute linkage has none
    let revolute = DESCRIPTION.replace(
        "RELEASE",
        "[released_mimics]\njaw_b = [\"pad_b_joint\", \"link_b_joint\"]",
    );
    let gripper = Hand::from_strs(GRIPPER, &revolute).unwrap();
    let c = prefgrasp_kinematics::HandConfiguration {
        base: Pose::IDENTITY,
        joints: vec![0.1, 0.2],
    };
    assert!(matches!(
        gripper.coupled_equivalent(&c),
        Err(Error::InvalidMimic { joint, .. }) if joint == "jaw_b"
    ));
    // without a release the configuration is returned as it is
    let plain = prefgrasp_kinematics::builtin::two_finger().unwrap();
    let q = prefgrasp_kinematics::HandConfiguration {
        base,
        joints: plain.rest_configuration(),
    };
    assert_eq!(plain.coupled_equivalent(&q).unwrap(), q);
}
