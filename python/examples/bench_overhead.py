"""Python `assist` against Rust `assist` on the same command, side by side in
one run: the Rust reference example times `Assistant::assist` (median and
10th percentile of N calls after 10 untimed ones), this script times the
Python call the same way with time.perf_counter_ns, alternating rounds of
each; the figures are the medians over the rounds (the 10th percentile is
the less disturbed by other processes on a busy machine).

Both sides time the call up to its returned result: the Rust loops drop
the `Assistance` after reading the clock, so the Python loops do too
(`del r` after the clock). Dropping the result is the same Rust code on
both sides; `drop_median` times it apart (Python `del` of an `Assistance`).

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
        r = a.assist(pose, joints)
        ns.append(time.perf_counter_ns() - t)
        del r
    ns.sort()
    return statistics.median(ns), ns[len(ns) // 10]


def warmed_assistant(hand, task, seed):
    """An in-turn assistant after 10 untimed calls on the sampled command,
    with the command as a `Command` and as its two arrays."""
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand), parallel=False)
    s = prefgrasp.sample_command(task, seed=seed)
    c = prefgrasp.Command(s.wrist_pose, s.joints)
    for _ in range(10):
        a.assist(c)
    return a, c, s.wrist_pose, s.joints


def in_process(hand, task, seed):
    """The same process and assistant: Rust's own loop of `assist` calls
    (prefgrasp._prefgrasp._time_assist) against the Python loop, in
    alternating blocks of `calls`; returns the medians and 10th percentiles."""
    a, c, pose, joints = warmed_assistant(hand, task, seed)
    rust, py = [], []
    for _ in range(rounds):
        rust.extend(prefgrasp._prefgrasp._time_assist(a, c, calls))
        for _ in range(calls):
            t = time.perf_counter_ns()
            r = a.assist(pose, joints)
            py.append(time.perf_counter_ns() - t)
            del r
    rust.sort()
    py.sort()
    return (statistics.median(rust), rust[len(rust) // 10]), (statistics.median(py), py[len(py) // 10])


def paired_calls(hand, task, seed, n):
    """The same process and assistant, call by call: each Rust call
    (`_time_assist(..., 1)`, timed inside Rust) is followed by one Python
    call, so both see the same load and cache state; returns the medians of
    each and the median of the n per-pair differences (Python - Rust)."""
    a, c, pose, joints = warmed_assistant(hand, task, seed)
    rust, py, diff = [], [], []
    time_assist = prefgrasp._prefgrasp._time_assist
    for _ in range(n):
        r_ns = time_assist(a, c, 1)[0]
        t = time.perf_counter_ns()
        r = a.assist(pose, joints)
        p_ns = time.perf_counter_ns() - t
        del r
        rust.append(r_ns)
        py.append(p_ns)
        diff.append(p_ns - r_ns)
    diff.sort()
    q = len(diff) // 4
    return statistics.median(rust), statistics.median(py), statistics.median(diff), diff[q], diff[3 * q]


def drop_median(hand, task, seed):
    """What neither side's timing includes: freeing the returned
    `Assistance` (the Rust value's drop, plus the Python object's)."""
    a = prefgrasp.Assistant(prefgrasp.Hand.builtin(hand), parallel=False)
    c = prefgrasp.sample_command(task, seed=seed)
    pose, joints = c.wrist_pose, c.joints
    ns = []
    for _ in range(calls):
        r = a.assist(pose, joints)
        t = time.perf_counter_ns()
        del r
        ns.append(time.perf_counter_ns() - t)
    return statistics.median(ns)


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
    rm, pm, dm, d25, d75 = paired_calls(hand, task, seed, calls * rounds)
    print(
        f"{'':<23} paired calls ({calls * rounds}): rust median {rm / 1e3:.1f} us, python median {pm / 1e3:.1f} us, "
        f"per-pair difference median {dm / 1e3:+.1f} us (quartiles {d25 / 1e3:+.1f} to {d75 / 1e3:+.1f})"
    )
    print(f"{'':<23} argument conversion alone (Command(pose, joints)): {conversion_median(task, seed) / 1e3:.2f} us")
    print(f"{'':<23} dropping the result (del Assistance, timed by neither side): {drop_median(hand, task, seed) / 1e3:.2f} us")
print(f"load average after: {os.getloadavg()}")
