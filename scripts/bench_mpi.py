#!/usr/bin/env python3
"""Cost of the MPI distribution layer (src/distributed/): per job and per tuning evaluation.

Per job: studies of N1 and N2 jobs that simulate almost nothing (a 2 ms circle at 10 kHz, twenty
samples), run single-process (`batch --jobs 1`) and under `mpirun -n R` (R - 1 workers of one
thread each). The slope (T(N2) - T(N1)) / (N2 - N1) removes start-up (loading, MPI_Init) and
leaves the cost per job; the MPI slope minus the single-process slope is what distribution
adds per job: the task message, the result's encoding and message, rank 0's bookkeeping and
the polling interval. The message sizes are printed too (a result's wire bytes: the JSON
record is larger). Per evaluation: the same slope over the evaluation budget of a one-scenario
tuning job of such a tiny scenario (random search, so every evaluation is one job).

Repetitions are interleaved; medians are printed. With 2 cores, R - 1 workers plus rank 0
oversubscribe the machine when R > 2: rank 0 sleeps between polls, so it costs little.

Usage: python3 scripts/bench_mpi.py [--binary build/feedtune] [--ranks 2] [--repetitions 3]
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MPIRUN = shutil.which("mpirun")


def tiny_study(n):
    return {"name": f"tiny{n}",
            "base": {"sample_time_s": 1e-4,
                     "trajectory": {"kind": "circle", "duration_s": 0.002, "ramp_in_s": 0.0}},
            "controllers": [{"name": "pd", "type": "pd"}],
            "seeds": list(range(1, n + 1))}


def tiny_tune(study_file):
    return {"name": "tiny_tune", "controller": {"type": "pd"}, "free_gains": ["kp", "kd"],
            "scenario_set": {"name": "one", "base": json.load(open(study_file))["base"], "seeds": [1]},
            "budget": {"evaluations": 10}, "search": {"algorithm": "random"}, "seed": 1}


def timed(cmd):
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def mpi_prefix(ranks):
    prefix = [MPIRUN, "--oversubscribe", "-n", str(ranks)]
    if os.geteuid() == 0:
        prefix.insert(1, "--allow-run-as-root")
    return prefix


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--repetitions", type=int, default=3)
    parser.add_argument("--jobs", type=int, nargs=2, default=[100, 600])
    args = parser.parse_args()
    if not MPIRUN:
        sys.exit("bench_mpi: mpirun not found (scripts/install-deps.sh --mpi)")
    work = tempfile.mkdtemp(prefix="feedtune_bench_mpi_")
    n1, n2 = args.jobs
    files = {}
    for n in (n1, n2):
        files[n] = os.path.join(work, f"tiny{n}.json")
        json.dump(tiny_study(n), open(files[n], "w"))
    tune_file = os.path.join(work, "tiny_tune.json")
    json.dump(tiny_tune(files[n1]), open(tune_file, "w"))

    times = {}
    for rep in range(args.repetitions):
        for mode in (("single", []), ("mpi", mpi_prefix(args.ranks)))[:: 1 if rep % 2 == 0 else -1]:
            name, prefix = mode
            for n in (n1, n2):
                out = os.path.join(work, f"out_{name}_{n}.json")
                t = timed(prefix + [args.binary, "batch", files[n], "-q", "--jobs", "1", "-o", out, "--force"])
                times.setdefault(("batch", name, n), []).append(t)
                out = os.path.join(work, f"tune_{name}_{n}.json")
                t = timed(prefix + [args.binary, "tune", tune_file, "-q", "--jobs", "1", "--evaluations", str(n),
                                    "-o", out, "--force"])
                times.setdefault(("tune", name, n), []).append(t)
                for f in os.listdir(work):
                    if f.endswith(".checkpoint.jsonl"):
                        os.remove(os.path.join(work, f))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"context: {os.cpu_count()} cores, mpirun -n {args.ranks} ({args.ranks - 1} worker(s) x 1 thread), "
          f"{args.repetitions} repetitions, medians; jobs {n1} and {n2}")
    for kind, unit in (("batch", "job"), ("tune", "evaluation")):
        slope = {m: (med[(kind, m, n2)] - med[(kind, m, n1)]) / (n2 - n1) for m in ("single", "mpi")}
        print(f"{kind}: single {slope['single'] * 1e6:.0f} us/{unit}, mpi {slope['mpi'] * 1e6:.0f} us/{unit}: "
              f"distribution adds {(slope['mpi'] - slope['single']) * 1e6:.0f} us per {unit} "
              f"(ratio mpi/single {slope['mpi'] / slope['single']:.2f}); start-up single "
              f"{med[(kind, 'single', n1)] - n1 * slope['single']:.2f} s, mpi {med[(kind, 'mpi', n1)] - n1 * slope['mpi']:.2f} s")
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
