"""Hands: loading, joints and limits, forward kinematics against Rust."""

from __future__ import annotations

import numpy as np
import pytest

import prefgrasp
from conftest import REPO

HANDS = ["three_finger", "two_finger", "human"]


def test_version_is_the_crates():
    cargo = (REPO / "Cargo.toml").read_text()
    assert f'version = "{prefgrasp.__version__}"' in cargo


@pytest.mark.parametrize("name", HANDS)
def test_builtin_joints_and_limits(name):
    hand = prefgrasp.Hand.builtin(name)
    assert hand.name
    assert len(hand.joint_names) == hand.dof > 0
    limits = hand.joint_limits
    assert limits.shape == (hand.dof, 2) and limits.dtype == np.float64
    assert np.all(limits[:, 0] <= limits[:, 1])
    n = hand.neutral()
    assert n.shape == (hand.dof,)
    assert np.all((n >= limits[:, 0]) & (n <= limits[:, 1]))
    assert name in repr(hand) or hand.name in repr(hand)


def test_unknown_builtin_is_a_value_error():
    with pytest.raises(ValueError, match="four_finger"):
        prefgrasp.Hand.builtin("four_finger")


def test_from_files_and_missing_file():
    d = REPO / "examples" / "hands"
    hand = prefgrasp.Hand.from_files(d / "four_finger.urdf", d / "four_finger.toml")
    assert len(hand.finger_names) == 4
    with pytest.raises(prefgrasp.KinematicsError, match="cannot read"):
        prefgrasp.Hand.from_files(d / "nope.urdf", d / "four_finger.toml")
    assert issubclass(prefgrasp.KinematicsError, prefgrasp.PrefgraspError)


@pytest.mark.parametrize("name", HANDS)
def test_fk_matches_rust_to_the_bit(reference, name):
    hand = prefgrasp.Hand.builtin(name)
    cases = reference({"fk": {"hand": name, "seed": 11, "n": 8}})
    assert len(cases) == 8
    for case in cases:
        poses = hand.fk(np.array(case["q"]))
        want = np.array(case["poses"]).reshape(-1, 4, 4)
        assert poses.shape == (len(hand.link_names), 4, 4)
        assert np.array_equal(poses, want)


def test_fk_poses_are_rigid_and_follow_the_base():
    hand = prefgrasp.Hand.builtin("three_finger")
    q = hand.joint_limits.mean(axis=1)
    poses = hand.fk(q)
    for p in poses:
        assert np.allclose(p[3], [0, 0, 0, 1])
        assert np.allclose(p[:3, :3].T @ p[:3, :3], np.eye(3), atol=1e-12)
    c, s = np.cos(0.3), np.sin(0.3)
    base = np.array([[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 0.05], [0, 0, 0, 1.0]])
    moved = hand.fk(q, base)
    assert np.allclose(moved, base @ poses, atol=1e-12)


def test_fingertips_move_with_the_joints():
    # A finite-difference check: a small joint step moves some fingertip
    # by about |J dq|, not at all for dq = 0.
    hand = prefgrasp.Hand.builtin("three_finger")
    q = hand.joint_limits.mean(axis=1)
    tips = hand.fingertips(q)
    assert tips.shape == (len(hand.finger_names), 3)
    assert np.array_equal(hand.fingertips(q.copy()), tips)
    dq = np.zeros_like(q)
    dq[-1] = 1e-6
    step = np.abs(hand.fingertips(q + dq) - tips).max()
    assert 0 < step < 1e-6


def test_fk_outside_limits_raises_or_clamps():
    hand = prefgrasp.Hand.builtin("three_finger")
    q = hand.joint_limits[:, 1] + 0.5
    with pytest.raises(prefgrasp.KinematicsError):
        hand.fk(q)
    clamped = hand.fk(q, clamp=True)
    assert np.array_equal(clamped, hand.fk(hand.joint_limits[:, 1]))


def test_fk_bad_arrays_name_the_argument_and_shape():
    hand = prefgrasp.Hand.builtin("two_finger")
    n = hand.dof
    with pytest.raises(ValueError, match=rf"q: expected an array of shape \({n},\), got shape \[{n + 1}\]"):
        hand.fk(np.zeros(n + 1))
    with pytest.raises(ValueError, match=r"q: expected an array of shape"):
        hand.fk(np.zeros((n, 1)))
    bad = np.zeros(n)
    bad[1] = np.nan
    with pytest.raises(ValueError, match=r"q: expected finite values .* element 1 .*is NaN"):
        hand.fk(bad)
    with pytest.raises(ValueError, match=r"q: expected a float array .* dtype"):
        hand.fk(np.zeros(n, dtype=complex))
    with pytest.raises(ValueError, match=r"q: expected a float array"):
        hand.fk(["a"] * n)
    with pytest.raises(ValueError, match=r"base: expected an array of shape \(4, 4\)"):
        hand.fk(np.zeros(n), np.eye(3))
    with pytest.raises(ValueError, match=r"base: the upper-left 3x3 block"):
        hand.fk(np.zeros(n), np.diag([2.0, 1, 1, 1]))


def test_fk_takes_lists_ints_and_strided_arrays():
    hand = prefgrasp.Hand.builtin("two_finger")
    q = hand.neutral()
    want = hand.fk(q)
    assert np.array_equal(hand.fk(list(q)), want)
    wide = np.zeros((hand.dof, 2))
    wide[:, 0] = q
    assert np.array_equal(hand.fk(wide[:, 0]), want)
    assert np.array_equal(hand.fk(np.zeros(hand.dof, dtype=np.int32), clamp=True), hand.fk(np.zeros(hand.dof), clamp=True))
