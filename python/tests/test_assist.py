"""The assistant: equality with Rust, outputs, errors, the GIL, pictures."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

import prefgrasp

COMMANDS = [{"task": "use", "seed": 7}, {"task": "move", "seed": 3}, {"task": "hand_over", "seed": 5}]


@pytest.fixture(scope="module")
def three():
    return prefgrasp.Hand.builtin("three_finger")


@pytest.fixture(scope="module")
def first(three):
    a = prefgrasp.Assistant(three)
    return a, a.assist(prefgrasp.sample_command("use", seed=7))


@pytest.mark.parametrize("hand", ["three_finger", "two_finger"])
def test_assist_matches_rust_to_the_bit(reference, hand):
    want = reference({"assist": {"hand": hand, "commands": COMMANDS}})
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand))
    for w in want:
        pose = np.array(w["wrist_pose"]).reshape(4, 4)
        out = a.assist(pose, np.array(w["joints"]))
        assert out.strategies == w["strategies"]
        assert out.ranks.tolist() == w["ranks"]
        assert out.scores.tolist() == w["scores"]
        assert out.chosen == w["chosen"]
        assert out.joints.tolist() == w["executed_joints"]
        assert out.wrist_pose.reshape(-1).tolist() == w["executed_wrist_pose"]
        assert out.contact_points.tolist() == w["contact_points"]
        assert out.confidence == w["confidence"]


def test_command_and_arrays_give_the_same_assistance(three):
    s = prefgrasp.sample_command("move", seed=3)
    c = prefgrasp.Command(s.wrist_pose, s.joints)
    a, b = prefgrasp.Assistant(three), prefgrasp.Assistant(three)
    x = a.assist(c)
    y = b.assist(s.wrist_pose, s.joints)
    assert x.scores.tolist() == y.scores.tolist()
    assert np.array_equal(x.joints, y.joints)


def test_assistance_shapes_and_ranges(first, three):
    a, out = first
    k = len(a.strategies)
    assert a.strategies == ["C1", "C2", "C3"] or len(a.strategies) == 3
    assert sorted(out.ranks.tolist()) == list(range(1, k + 1))
    # the default policy: the most preferred proposal in force closure (the
    # most preferred one when none is)
    closed = [i for i in range(k) if out.force_closure[i]]
    best = min(closed or range(k), key=lambda i: out.ranks[i])
    assert out.chosen == best
    assert out.strategy == out.strategies[out.chosen]
    assert out.ranking[0][1] == 1
    assert out.force_closure.shape == (k,) and out.epsilon.shape == (k,)
    assert all((e > 0) == bool(c) for e, c in zip(out.epsilon, out.force_closure))
    assert 0 < out.confidence < 1
    assert out.intent.shape == (3,) and abs(out.intent.sum() - 1) < 1e-9
    assert out.joints.shape == (three.dof,)
    assert out.all_joints.shape == (k, three.dof)
    assert np.array_equal(out.all_joints[out.chosen], out.joints)
    assert out.wrist_pose.shape == (4, 4)
    pts, nrm = out.contact_points, out.contact_normals
    assert pts.ndim == 2 and pts.shape[1] == 3 and pts.shape == nrm.shape and len(pts) > 0
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1, atol=1e-9)
    assert out.features.shape == (k, len(a.model.features))
    assert "Assistance(" in repr(out) and out.strategy in repr(out)


def test_bad_commands_raise_value_errors(three):
    a = prefgrasp.Assistant(three)
    c = prefgrasp.sample_command("use")
    n = len(c.joints)
    with pytest.raises(ValueError, match=rf"joints: expected an array of shape \({n},\)"):
        a.assist(c.wrist_pose, c.joints[:-1])
    pose = c.wrist_pose.copy()
    pose[0, 3] = np.inf
    with pytest.raises(ValueError, match="wrist_pose: expected finite values"):
        a.assist(pose, c.joints)
    with pytest.raises(ValueError, match="joints: missing"):
        a.assist(c.wrist_pose)
    with pytest.raises(ValueError, match="wrist_pose: expected a float array"):
        a.assist(np.full((4, 4), "x"), c.joints)
    # The assistant is unchanged by the bad calls: it still matches a fresh one.
    assert a.assist(c).scores.tolist() == prefgrasp.Assistant(three).assist(c).scores.tolist()


def test_feedback_and_its_errors(three):
    a = prefgrasp.Assistant(three)
    out = a.assist(prefgrasp.sample_command("use"))
    with pytest.raises(prefgrasp.AssistantError, match="no assisted command with id 999"):
        a.feedback(999, [1, 2, 3])
    with pytest.raises(prefgrasp.PrefgraspError):
        a.feedback(out.id, [1, 1, 3])
    a.feedback(out.id, [3, 2, 1])
    with pytest.raises(prefgrasp.AssistantError):
        a.feedback(out.id, [3, 2, 1])  # already ranked


def test_setup_errors_are_assistant_errors():
    d = __import__("conftest").REPO / "examples" / "hands"
    four = prefgrasp.Hand.from_files(d / "four_finger.urdf", d / "four_finger.toml")
    with pytest.raises(prefgrasp.AssistantError, match="four_finger|shipped"):
        prefgrasp.Assistant(four)
    with pytest.raises(ValueError, match="max_runs"):
        prefgrasp.Assistant(prefgrasp.Hand.builtin("two_finger"), max_runs=0)


def test_given_intent_overrides_the_intent_model(three):
    c = prefgrasp.sample_command("use", seed=7)
    a = prefgrasp.Assistant(three)
    out = a.assist(c.wrist_pose, c.joints, intent=[0.0, 0.0, 1.0])
    assert out.intent.tolist() == [0.0, 0.0, 1.0]
    with pytest.raises(prefgrasp.ControlError):
        prefgrasp.Command(c.wrist_pose, c.joints, intent=[0.5, 0.6, 0.2])
    with pytest.raises(ValueError, match="task"):
        prefgrasp.sample_command("pour")


def test_assist_releases_the_gil(three):
    # With a huge switch interval a thread keeps the GIL until it blocks or
    # releases it. The main thread waits for the worker's start; it can only
    # run again before the worker's assist calls end if they release the GIL.
    a = prefgrasp.Assistant(three, parallel=False)
    c = prefgrasp.sample_command("use")
    started, done, seen = threading.Event(), [False], []

    def work():
        started.set()
        for _ in range(3):
            a.assist(c)
        done[0] = True

    old = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        t = threading.Thread(target=work)
        t.start()
        started.wait()
        seen.append(done[0])
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert seen == [False]
    assert done[0]


def test_render_grasps_returns_and_writes(first, tmp_path):
    _, out = first
    img = prefgrasp.render_grasps(out, width=96, height=72)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.shape[1] >= 4 * 96 and img.shape[0] >= 2 * 72
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10
    png = tmp_path / "g.png"
    again = prefgrasp.render_grasps(out, png, width=96, height=72)
    assert np.array_equal(again, img)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    glb = tmp_path / "g.glb"
    prefgrasp.render_grasps(out, glb, width=96, height=72)
    assert glb.read_bytes()[:4] == b"glTF"
    with pytest.raises(ValueError, match="path"):
        prefgrasp.render_grasps(out, tmp_path / "g.jpg")
    with pytest.raises(ValueError, match="width"):
        prefgrasp.render_grasps(out, width=0)
