"""prefgrasp: preference-aware assistance for teleoperated robot hands.

Python bindings of the prefgrasp Rust crates (numpy in and out). Several
assistance strategies each propose a grasp for the operator's command; a
preference model trained on operators' rankings (stagewise model updating)
predicts which proposal the operator prefers; the knowledge is transferred
between hands.

    import prefgrasp
    hand = prefgrasp.Hand.builtin("three_finger")
    assistant = prefgrasp.Assistant(hand)
    out = assistant.assist(prefgrasp.sample_command("use", seed=7))
    print(out.ranking, out.strategy, out.confidence)

docs/python.md in the repository lists what is bound and what is not yet.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Dict, Optional, Union

from . import _prefgrasp
from ._prefgrasp import (
    AssistantError,
    Assistance,
    Assistant,
    AssistantModel,
    Command,
    ControlError,
    FeatureError,
    GeometryError,
    GraspError,
    Hand,
    KinematicsError,
    ModelError,
    PrefgraspError,
    StudyError,
    TransferError,
    TrialSet,
    VizError,
    refine,
    render_grasps,
    sample_command,
    transfer,
)

__version__: str = _prefgrasp.__version__

__all__ = [
    "__version__",
    "Assistance",
    "Assistant",
    "AssistantError",
    "AssistantModel",
    "Command",
    "ControlError",
    "FeatureError",
    "GeometryError",
    "GraspError",
    "Hand",
    "KinematicsError",
    "ModelError",
    "PrefgraspError",
    "StudyError",
    "TransferError",
    "TrialSet",
    "VizError",
    "refine",
    "render_grasps",
    "reproduce_paper",
    "sample_command",
    "simulate_trials",
    "transfer",
]


def simulate_trials(**config: Any) -> TrialSet:
    """The SIMULATED study's trials; keyword arguments override fields of the
    Rust ``SimulationConfig`` (e.g. ``commands_per_task=2``, ``seed=3``).
    Releases the GIL while simulating."""
    return TrialSet.simulate_json(_json.dumps(config) if config else None)


def reproduce_paper(
    *,
    quick: bool = False,
    trials: Optional[TrialSet] = None,
    out: Union[str, "_os.PathLike[str]", None] = None,
    **config: Any,
) -> Dict[str, Any]:
    """The paper's experiments end to end (Table II, Fig. 4-7).

    On ``trials`` (a lab's), or on the SIMULATED study. ``simulation={...}``
    and ``experiment={...}`` override fields of the Rust ``SimulationConfig``
    and ``ExperimentConfig`` (``quick=True`` starts from the quick
    experiment settings: one seed, short training). With ``out`` (a folder)
    the report, results.json and the SVG figures are written there.

    Returns a dict: ``tasks``, ``hands``, ``table`` (the Table II rows, each
    with ``label``, ``hand``, ``accuracy`` per task, ``average``,
    ``least_preferred`` and ``ceiling``, every figure a ``{"mean", "std"}``
    dict), ``table_text``, ``provenance``, ``seconds`` and ``written`` (the
    files written). Releases the GIL while running.
    """
    text = _prefgrasp.reproduce_paper_json(
        _json.dumps(config) if config else None,
        quick=quick,
        trials=trials,
        out=_os.fspath(out) if out is not None else None,
    )
    return _json.loads(text)
