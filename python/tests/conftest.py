"""Shared fixtures: the Rust reference (python/examples/reference.rs), built
once per session with the wheel's profile, and small simulated trials."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

import prefgrasp

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def reference_bin() -> pathlib.Path:
    """The reference example's binary: $PREFGRASP_REFERENCE, or built by
    cargo with the `wheel` profile (the one `pip install ./python` uses,
    so its dependencies are already built)."""
    given = os.environ.get("PREFGRASP_REFERENCE")
    if given:
        return pathlib.Path(given)
    subprocess.run(
        ["cargo", "build", "--quiet", "--profile", "wheel", "-p", "prefgrasp-py", "--example", "reference"],
        cwd=REPO / "python",
        check=True,
    )
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "python" / "target"))
    return target / "wheel" / "examples" / "reference"


@pytest.fixture(scope="session")
def reference(reference_bin):
    """Calls the Rust reference with one request; returns its JSON answer."""

    def call(request: dict):
        out = subprocess.run(
            [str(reference_bin)],
            input=json.dumps(request),
            capture_output=True,
            text=True,
            check=True,
        )
        return json.loads(out.stdout)

    return call


@pytest.fixture(scope="session")
def small_trials() -> prefgrasp.TrialSet:
    """A small SIMULATED study (3 commands per task, 7 evaluators: 21
    trials per task and hand, the experiments' minimum is 20)."""
    return prefgrasp.simulate_trials(commands_per_task=3, evaluators=7)


@pytest.fixture(scope="session")
def small_trials_file(small_trials, tmp_path_factory) -> pathlib.Path:
    path = tmp_path_factory.mktemp("trials") / "trials.json"
    small_trials.save(path)
    return path
