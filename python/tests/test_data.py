"""Trials, training (equal to Rust), model files, transfer, the study."""

from __future__ import annotations

import json

import numpy as np
import pytest

import prefgrasp


def test_trial_files_round_trip(small_trials, tmp_path):
    t = small_trials
    assert len(t) > 0 and set(t.hands) == {"three_finger", "two_finger"}
    assert len(t.strategies) == 3 and len(t.features) == 5
    for name in ("t.json", "t.csv"):
        p = tmp_path / name
        t.save(p)
        back = prefgrasp.TrialSet.load(p)
        assert len(back) == len(t) and back.strategies == t.strategies
    assert prefgrasp.TrialSet.from_json(t.to_json()).to_json() == t.to_json()
    assert "TrialSet(" in repr(t)


def test_trial_file_errors(tmp_path):
    with pytest.raises(prefgrasp.StudyError, match="No such file"):
        prefgrasp.TrialSet.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(prefgrasp.StudyError):
        prefgrasp.TrialSet.load(bad)
    with pytest.raises(ValueError, match="unknown setting `commands`"):
        prefgrasp.simulate_trials(commands=2)


def test_training_matches_rust_with_the_same_seed(reference, small_trials_file):
    trials = prefgrasp.TrialSet.load(small_trials_file)
    for seed in (1, 4):
        model = prefgrasp.AssistantModel.train(trials, "three_finger", seed=seed, provenance="reference")
        want = reference(
            {"train": {"trials": str(small_trials_file), "hand": "three_finger", "seed": seed, "provenance": "reference"}}
        )
        assert model.to_json() == want["model"]


def test_training_is_seeded_and_reports_metrics(small_trials):
    a = prefgrasp.AssistantModel.train(small_trials, "two_finger", seed=2)
    b = prefgrasp.AssistantModel.train(small_trials, "two_finger", seed=2)
    c = prefgrasp.AssistantModel.train(small_trials, "two_finger", seed=3)
    assert a == b and a != c
    m = a.test_metrics
    assert 0 <= m["accuracy"] <= 1 and m["examples"] > 0
    assert a.hand == "two_finger" and a.features_on == "executed"
    with pytest.raises(prefgrasp.AssistantError, match="no trials selected"):
        prefgrasp.AssistantModel.train(small_trials, "four_finger")
    with pytest.raises(ValueError, match="features_on"):
        prefgrasp.AssistantModel.train(small_trials, "two_finger", features_on="both")


def test_model_files_and_shipped_models(tmp_path):
    m = prefgrasp.AssistantModel.shipped("three_finger")
    assert m.hand == prefgrasp.Hand.builtin("three_finger").name and m.test_metrics is None
    p = tmp_path / "m.json"
    m.save(p)
    assert prefgrasp.AssistantModel.load(p) == m
    p.write_text(json.dumps({"format_version": 99}))
    with pytest.raises(prefgrasp.AssistantError, match="assistant model"):
        prefgrasp.AssistantModel.load(p)
    with pytest.raises(OSError):
        prefgrasp.AssistantModel.load(tmp_path / "missing.json")


def test_a_trained_model_drives_an_assistant(small_trials):
    model = prefgrasp.AssistantModel.train(small_trials, "two_finger", seed=1)
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin("two_finger"), model)
    out = a.assist(prefgrasp.sample_command("hand_over", seed=5))
    assert a.model == model and sorted(out.ranks.tolist()) == [1, 2, 3]


def test_transfer_methods():
    src = prefgrasp.AssistantModel.shipped("three_finger")
    direct = prefgrasp.transfer(src, "direct", hand="two_finger")
    assert direct.hand == "two_finger"
    w = lambda m: json.loads(m.to_json())["model"]  # noqa: E731
    assert w(direct) == w(src)
    trew = prefgrasp.transfer(src)  # the default: TrEW, alpha 0.1
    assert w(trew) != w(src)
    assert w(prefgrasp.transfer(src, "trew", alpha=0.0)) == w(src) or w(prefgrasp.transfer(src, "trew", alpha=0.0)) != w(trew)
    assert w(prefgrasp.transfer(src, "trnw")) != w(src)
    with pytest.raises(ValueError, match="method"):
        prefgrasp.transfer(src, "copy")


def test_refine_after_transfer(small_trials):
    src = prefgrasp.AssistantModel.shipped("three_finger")
    moved = prefgrasp.transfer(src, "trew", hand="two_finger")
    refined, curve = prefgrasp.refine(moved, small_trials, "two_finger", stages=2)
    assert len(curve) == 3 and all(0 <= x <= 1 for x in curve)
    assert refined.hand == "two_finger" and refined.test_metrics["accuracy"] == curve[-1]
    with pytest.raises(ValueError, match="hand: no trials"):
        prefgrasp.refine(moved, small_trials, "four_finger")


def test_reproduce_paper_small(small_trials, tmp_path):
    r = prefgrasp.reproduce_paper(
        trials=small_trials,
        out=tmp_path,
        experiment={"seeds": [0], "stages": 2, "iterations_per_stage": 20},
        quick=True,
    )
    assert r["tasks"] and len(r["table"]) > 0
    for row in r["table"]:
        assert len(row["ceiling"]) == len(r["tasks"])
        assert all(0 <= s["mean"] <= 1 for s in row["accuracy"])
    assert (tmp_path / "report.md").exists()
    assert any(p.endswith("report.md") for p in r["written"])
    with pytest.raises(ValueError, match="unknown part"):
        prefgrasp.reproduce_paper(trials=small_trials, nonsense={})
