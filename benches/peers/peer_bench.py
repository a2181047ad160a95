#!/usr/bin/env python3
"""Peer benchmark of the preference network's full-batch training (issue 17).

Not part of the tests. Runs our example `export_peer_data` (which writes the
training set and times our training on it), then trains scikit-learn's
MLPRegressor (logistic hidden layer, adam, batch = all) and a one-thread
float64 PyTorch MLP of the same shape on the same data for the same number of
full-batch Adam iterations, and prints the three times side by side.

Install: pip install numpy scikit-learn torch
Run (from the workspace root):
    python3 benches/peers/peer_bench.py [--iterations 4000] [--hidden 10 20]

All three run single-threaded (BLAS/OpenMP threads set to 1 before numpy and
torch are imported). Each time is over the whole budget divided by the number
of iterations, as the CPU time of the training thread (ours from
/proc/thread-self/schedstat, theirs from time.thread_time()) and as wall
time; CPU time is what to compare on a shared machine.
"""

import argparse
import json
import os
import subprocess
import sys
import time
import warnings

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

import numpy as np  # noqa: E402


def ours(args):
    cmd = [
        "cargo", "run", "--quiet", "--release", "-p", "prefgrasp-model",
        "--example", "export_peer_data", "--",
        args.dir, str(args.iterations), str(args.examples),
    ] + [str(h) for h in args.hidden]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return {r["hidden"]: r for r in map(json.loads, out.strip().splitlines())}


def sklearn_time(x, y, hidden, iterations):
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    net = MLPRegressor(
        hidden_layer_sizes=(hidden,), activation="logistic", solver="adam",
        batch_size=x.shape[0], learning_rate_init=0.01, alpha=0.0,
        max_iter=iterations, shuffle=False, tol=0.0,
        n_iter_no_change=iterations + 1, random_state=1,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        start, cpu = time.perf_counter(), time.thread_time()
        net.fit(x, y)
        elapsed, cpu = time.perf_counter() - start, time.thread_time() - cpu
    assert net.n_iter_ == iterations, net.n_iter_
    return cpu / iterations * 1e6, elapsed / iterations * 1e6


def torch_time(x, y, hidden, iterations):
    import torch

    torch.set_num_threads(1)
    torch.manual_seed(1)
    xt = torch.tensor(x, dtype=torch.float64)
    yt = torch.tensor(y, dtype=torch.float64)
    net = torch.nn.Sequential(
        torch.nn.Linear(x.shape[1], hidden), torch.nn.Sigmoid(),
        torch.nn.Linear(hidden, y.shape[1]),
    ).double()
    opt = torch.optim.Adam(net.parameters(), lr=0.01)
    n = x.shape[0]

    def step():
        opt.zero_grad()
        loss = 0.5 * ((net(xt) - yt) ** 2).sum() / n
        loss.backward()
        opt.step()
        return loss

    for _ in range(20):  # warm up
        step()
    start, cpu = time.perf_counter(), time.thread_time()
    for _ in range(iterations):
        step()
    elapsed, cpu = time.perf_counter() - start, time.thread_time() - cpu
    return cpu / iterations * 1e6, elapsed / iterations * 1e6


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=4000)
    p.add_argument("--examples", type=int, default=756)
    p.add_argument("--hidden", type=int, nargs="+", default=[10, 20])
    p.add_argument("--dir", default="target/peer_data")
    args = p.parse_args()

    mine = ours(args)
    x = np.loadtxt(os.path.join(args.dir, "x.csv"), delimiter=",", ndmin=2)
    y = np.loadtxt(os.path.join(args.dir, "y.csv"), delimiter=",", ndmin=2)
    try:
        import torch

        torch_version = torch.__version__
    except ImportError:
        torch_version = None
    import sklearn

    print(f"data: {x.shape[0]} examples x {x.shape[1]} inputs -> {y.shape[1]} outputs, "
          f"{args.iterations} full-batch Adam iterations (lr 0.01), float64, one thread")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"scikit-learn {sklearn.__version__}, torch {torch_version or 'not installed'}")
    print("microseconds per iteration, CPU time (wall time in brackets)")
    print(f"{'network':<10} {'ours':>15} {'scikit-learn':>17} {'torch':>17} "
          f"{'sklearn/ours':>13} {'torch/ours':>11}")
    for h in args.hidden:
        cpu = mine[h]["cpu_us_per_iteration"]
        wall = mine[h]["us_per_iteration"]
        ours_cpu = cpu if cpu is not None else wall
        sk_cpu, sk_wall = sklearn_time(x, y, h, args.iterations)
        if torch_version:
            th_cpu, th_wall = torch_time(x, y, h, args.iterations)
            th_s = f"{th_cpu:7.1f} ({th_wall:7.1f})"
            ratio = f"{th_cpu / ours_cpu:10.1f}x"
        else:
            th_s, ratio = f"{'-':>17}", f"{'-':>11}"
        name = f"{x.shape[1]}-{h}-{y.shape[1]}"
        print(f"{name:<10} {ours_cpu:6.1f} ({wall:6.1f}) {sk_cpu:7.1f} ({sk_wall:7.1f}) "
              f"{th_s} {sk_cpu / ours_cpu:12.1f}x {ratio}")


if __name__ == "__main__":
    main()
