"""One operator command: the three proposals' predicted ranking, the chosen
grasp as executed on the cup, and a picture of them.

    .venv/bin/python examples/python/quickstart.py

(the Python twin of examples/quickstart.rs; install first with
`python3 -m venv .venv && .venv/bin/pip install ./python`).
"""

import pathlib

import numpy as np

import prefgrasp

# The 3-finger robot hand with every default: the built-in strategies, the
# five features and the shipped model (trained on the SIMULATED study).
hand = prefgrasp.Hand.builtin("three_finger")
assistant = prefgrasp.Assistant(hand)

# A simulated operator command (the human hand grasping the cup to use it):
# a 4x4 wrist pose in the cup's frame and the human hand's joint array.
command = prefgrasp.sample_command("use", seed=7)
out = assistant.assist(command.wrist_pose, command.joints)

print(f"inferred intent (Use, Move, HandOver): {np.round(out.intent, 2)}")
print(f"{'strategy':<9}{'rank':>5}{'score':>9}{'task success':>14}")
for k, name in enumerate(out.strategies):
    print(f"{name:<9}{out.ranks[k]:>5}{out.scores[k]:>9.3f}{out.task_success[k]:>14.3f}")
print(f"chosen: {out.strategy} (confidence {out.confidence:.2f})")
print(f"  executed joints: {np.round(out.joints, 3)}")
print(f"  {len(out.contact_points)} contacts on the cup, e.g. {np.round(out.contact_points[0], 4)} m")

folder = pathlib.Path("target/quickstart-py")
folder.mkdir(parents=True, exist_ok=True)
picture = prefgrasp.render_grasps(out, folder / "grasps.png")
prefgrasp.render_grasps(out, folder / "grasps.glb")
print(f"picture {picture.shape[1]}x{picture.shape[0]}: {folder / 'grasps.png'} (3-D: {folder / 'grasps.glb'})")
