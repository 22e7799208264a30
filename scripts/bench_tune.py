#!/usr/bin/env python3
"""Tuner throughput: evaluations per second on the paper 000 scenario set, 1 vs 2 threads.

Runs `feedtune tune scenarios/tune/paper000_artsm.json --evaluations N --algorithm A` at
--jobs 1 and --jobs 2, repetitions interleaved (the order alternates, so a drifting machine
load hits both alike), and prints every repetition, the medians of evaluations/s (from the
results' "evaluations_per_s": new evaluations over the job's wall time) and the ratio.
With --default-job it also times the README's default job (scenarios/tune/default.json)
once at --jobs 2. Every evaluation of this set is one 10 s, 40 kHz simulation of ARTSM, so
evaluations/s is also closed-loop seconds simulated per wall second / 10.

With --baseline OLD_BINARY it measures an older build in the same run, interleaved, and
prints the speed-up. With --job it measures another job instead, for example the realistic set (issue 17:
scenarios/tune/realistic_set.json, nine 20 kHz scenarios per evaluation).

Usage: python3 scripts/bench_tune.py [--binary build/feedtune] [--evaluations 36]
           [--algorithm crs2] [--repetitions 3] [--default-job] [--job JOB.json]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(binary, job, jobs, evaluations, algorithm, out):
    cmd = [binary, "tune", job, "-q", "--jobs", str(jobs), "-o", out]
    if evaluations:
        cmd += ["--evaluations", str(evaluations)]
    if algorithm:
        cmd += ["--algorithm", algorithm]
    start = time.monotonic()
    subprocess.run(cmd, check=True)
    wall = time.monotonic() - start
    with open(out) as f:
        r = json.load(f)
    return r["evaluations_per_s"], wall, r


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    p.add_argument("--baseline", default="",
                   help="a second feedtune binary (an older build) measured in the same run, "
                        "interleaved: prints the speed-up of --binary over it")
    p.add_argument("--evaluations", type=int, default=36)
    p.add_argument("--algorithm", default="crs2")
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--default-job", action="store_true")
    p.add_argument("--job", default=os.path.join(ROOT, "scenarios", "tune", "paper000_artsm.json"))
    args = p.parse_args()
    job = args.job
    out_dir = tempfile.mkdtemp(prefix="feedtune_bench_tune_")
    binaries = {"binary": args.binary}
    if args.baseline:
        binaries["baseline"] = args.baseline
    rates = {(b, j): [] for b in binaries for j in (1, 2)}
    results = {}
    for rep in range(args.repetitions):
        order = [(b, j) for j in ((1, 2) if rep % 2 == 0 else (2, 1))
                 for b in (binaries if rep % 2 == 0 else reversed(list(binaries)))]
        for name, jobs in order:
            rate, wall, r = run(binaries[name], job, jobs, args.evaluations, args.algorithm,
                                os.path.join(out_dir, f"r{rep}_{name}_j{jobs}.json"))
            rates[(name, jobs)].append(rate)
            results[name] = r
            print(f"repetition {rep + 1}, {name}, --jobs {jobs}: {rate:.3f} evaluations/s ({wall:.1f} s wall)")
    label = f"{os.path.basename(job)}, {args.algorithm}, {args.evaluations + 1} evaluations"
    for name in binaries:
        m1, m2 = statistics.median(rates[(name, 1)]), statistics.median(rates[(name, 2)])
        print(f"{label}, {name} ({binaries[name]}): median {m1:.3f} evaluations/s at 1 thread, "
              f"{m2:.3f} at 2 threads; ratio {m2 / m1:.2f}x")
    if args.baseline:
        for jobs in (1, 2):
            new = statistics.median(rates[("binary", jobs)])
            old = statistics.median(rates[("baseline", jobs)])
            print(f"speed-up over the baseline at {jobs} thread(s): {new / old:.2f}x (medians)")
        worst = 0.0
        pairs = zip(results["binary"]["evaluations"], results["baseline"]["evaluations"])
        for a, b in pairs:
            for x, y in zip(a["objectives"], b["objectives"]):
                if isinstance(x, (int, float)) and isinstance(y, (int, float)) and x == x and y == y:
                    worst = max(worst, abs(x - y) / max(abs(y), 1e-300))
        print(f"objectives of the last repetition's evaluations: largest relative difference "
              f"between the binaries {worst:.3g}")
    if args.default_job:
        _, wall, r = run(args.binary, os.path.join(ROOT, "scenarios", "tune", "default.json"), 2, 0, "",
                         os.path.join(out_dir, "default.json"))
        print(f"default job (scenarios/tune/default.json, --jobs 2): {wall:.1f} s wall, "
              f"{r['evaluations_count']} evaluations, {r['feasible_count']} feasible, "
              f"{r['evaluations_per_s']:.2f} evaluations/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
