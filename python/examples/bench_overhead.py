"""Python `assist` against Rust `assist` on the same command, side by side in
one run: the Rust reference example times `Assistant::assist` (median of
N calls after 10 untimed ones), this script times the Python call the same
way with time.perf_counter_ns, alternating rounds of each.

    target/py-venv/bin/python python/examples/bench_overhead.py [CALLS] [ROUNDS]

Needs the reference example built with the wheel profile:
    cargo build --profile wheel -p prefgrasp-py --example reference
"""

import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import prefgrasp

REPO = pathlib.Path(__file__).resolve().parents[2]
calls = int(sys.argv[1]) if len(sys.argv) > 1 else 300
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
binary = pathlib.Path(os.environ.get("PREFGRASP_REFERENCE", REPO / "target/wheel/examples/reference"))
cases = [("three_finger", "use", 7), ("two_finger", "move", 3)]


def rust_median(hand, task, seed):
    req = {"bench": {"hand": hand, "task": task, "seed": seed, "calls": calls, "parallel": False}}
    out = subprocess.run([str(binary)], input=json.dumps(req), capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["median_ns"]


def python_median(hand, task, seed):
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand), parallel=False)
    c = prefgrasp.sample_command(task, seed=seed)
    pose, joints = c.wrist_pose, c.joints
    for _ in range(10):
        a.assist(pose, joints)
    ns = []
    for _ in range(calls):
        t = time.perf_counter_ns()
        a.assist(pose, joints)
        ns.append(time.perf_counter_ns() - t)
    return statistics.median(ns)


print(f"load average before: {os.getloadavg()}")
for hand, task, seed in cases:
    rust, py = [], []
    for _ in range(rounds):
        rust.append(rust_median(hand, task, seed))
        py.append(python_median(hand, task, seed))
    r, p = statistics.median(rust), statistics.median(py)
    print(
        f"{hand:<13} {task:<9} rust median {r / 1e3:9.1f} us   python median {p / 1e3:9.1f} us   "
        f"overhead {(p - r) / 1e3:+7.1f} us   (per round: rust {[round(x / 1e3, 1) for x in rust]}, "
        f"python {[round(x / 1e3, 1) for x in py]})"
    )
print(f"load average after: {os.getloadavg()}")
