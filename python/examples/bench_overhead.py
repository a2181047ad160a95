"""Python `assist` against Rust `assist` on the same command, side by side in
one run: the Rust reference example times `Assistant::assist` (median and
10th percentile of N calls after 10 untimed ones), this script times the
Python call the same way with time.perf_counter_ns, alternating rounds of
each; the figures are the medians over the rounds (the 10th percentile is
the less disturbed by other processes on a busy machine).

    target/py-venv/bin/python python/examples/bench_overhead.py [CALLS] [ROUNDS]   (default 100 calls, 15 rounds)

Needs the reference example built with the wheel profile:
    (cd python && cargo build --profile wheel --example reference)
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
calls = int(sys.argv[1]) if len(sys.argv) > 1 else 100
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 15
binary = pathlib.Path(os.environ.get("PREFGRASP_REFERENCE", REPO / "python/target/wheel/examples/reference"))
cases = [("three_finger", "use", 7), ("two_finger", "move", 3)]


def rust_median(hand, task, seed):
    req = {"bench": {"hand": hand, "task": task, "seed": seed, "calls": calls, "parallel": False}}
    out = subprocess.run([str(binary)], input=json.dumps(req), capture_output=True, text=True, check=True)
    a = json.loads(out.stdout)
    return a["median_ns"], a["p10_ns"]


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
    ns.sort()
    return statistics.median(ns), ns[len(ns) // 10]


def in_process(hand, task, seed):
    """The same process and assistant: Rust's own loop of `assist` calls
    (prefgrasp._prefgrasp._time_assist) against the Python loop, in
    alternating blocks of `calls`; returns the medians and 10th percentiles."""
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand), parallel=False)
    s = prefgrasp.sample_command(task, seed=seed)
    c = prefgrasp.Command(s.wrist_pose, s.joints)
    pose, joints = s.wrist_pose, s.joints
    for _ in range(10):
        a.assist(c)
    rust, py = [], []
    for _ in range(rounds):
        rust.extend(prefgrasp._prefgrasp._time_assist(a, c, calls))
        for _ in range(calls):
            t = time.perf_counter_ns()
            a.assist(pose, joints)
            py.append(time.perf_counter_ns() - t)
    rust.sort()
    py.sort()
    return (statistics.median(rust), rust[len(rust) // 10]), (statistics.median(py), py[len(py) // 10])


def conversion_median(task, seed):
    """What the binding adds before the Rust call: reading and checking the
    4x4 pose and the joint array (the same code path as `assist`'s)."""
    c = prefgrasp.sample_command(task, seed=seed)
    pose, joints = c.wrist_pose, c.joints
    ns = []
    for _ in range(20000):
        t = time.perf_counter_ns()
        prefgrasp.Command(pose, joints)
        ns.append(time.perf_counter_ns() - t)
    return statistics.median(ns)


print(f"load average before: {os.getloadavg()}")
for hand, task, seed in cases:
    rust, py = [], []
    for _ in range(rounds):
        rust.append(rust_median(hand, task, seed))
        py.append(python_median(hand, task, seed))
    for i, what in ((0, "median"), (1, "p10")):
        r = statistics.median(x[i] for x in rust)
        p = statistics.median(x[i] for x in py)
        diffs = sorted(b[i] - a[i] for a, b in zip(rust, py))
        print(
            f"{hand:<13} {task:<9} {what:<6} rust {r / 1e3:8.1f} us   python {p / 1e3:8.1f} us   "
            f"overhead {(p - r) / 1e3:+6.1f} us   (paired rounds: median {statistics.median(diffs) / 1e3:+.1f} us, "
            f"range {diffs[0] / 1e3:+.1f} to {diffs[-1] / 1e3:+.1f})"
        )
    (rm, r10), (pm, p10) = in_process(hand, task, seed)
    print(
        f"{'':<23} same process: rust median {rm / 1e3:.1f} us, python median {pm / 1e3:.1f} us, "
        f"overhead {(pm - rm) / 1e3:+.1f} us (p10: {r10 / 1e3:.1f} vs {p10 / 1e3:.1f} us, {(p10 - r10) / 1e3:+.1f} us)"
    )
    print(f"{'':<23} argument conversion alone (Command(pose, joints)): {conversion_median(task, seed) / 1e3:.2f} us")
print(f"load average after: {os.getloadavg()}")
