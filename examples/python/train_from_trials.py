"""Train an assistant model on a trial file, save it, and use it.

    .venv/bin/python examples/python/train_from_trials.py [TRIALS.json|.csv] [HAND]

Without a file, a small SIMULATED study is made and written first (a lab
would pass its own trials, docs/data-format.md). HAND defaults to the
first hand in the file; a built-in robot hand is needed to drive an
assistant afterwards.
"""

import pathlib
import sys

import prefgrasp

folder = pathlib.Path("target/train-py")
folder.mkdir(parents=True, exist_ok=True)
if len(sys.argv) > 1:
    path = pathlib.Path(sys.argv[1])
else:
    path = folder / "trials.json"
    prefgrasp.simulate_trials(commands_per_task=6).save(path)
    print(f"wrote a small SIMULATED study to {path}")

trials = prefgrasp.TrialSet.load(path)
hand = sys.argv[2] if len(sys.argv) > 2 else trials.hands[0]
print(f"{len(trials)} trials ({trials.source}); hands {trials.hands}; training for {hand}")

# The paper's protocol with the Rust defaults (SMUWT, 70/15/15, seed 1).
model = prefgrasp.AssistantModel.train(trials, hand, seed=1)
metrics = model.test_metrics
print(f"held-out exact-order accuracy {metrics['accuracy']:.3f} on {int(metrics['examples'])} trials")
model.save(folder / f"{hand}.json")
print(f"model written to {folder / (hand + '.json')}")

# The same model transferred to the other built-in hand, then refined there.
other = {"three_finger": "two_finger", "two_finger": "three_finger"}.get(hand)
if other in trials.hands:
    moved = prefgrasp.transfer(model, "trew", hand=other)
    refined, curve = prefgrasp.refine(moved, trials, other)
    print(f"TrEW to {other}, refined: accuracy per epoch {[round(x, 3) for x in curve]}")

if hand in ("three_finger", "two_finger"):
    assistant = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand), model)
    out = assistant.assist(prefgrasp.sample_command("move", seed=3))
    print(f"a Move command -> {out.strategy} (confidence {out.confidence:.2f}), ranking {out.ranking}")
