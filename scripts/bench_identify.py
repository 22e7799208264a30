#!/usr/bin/env python3
"""Identification speed: each estimator's time on the issue's logs, 1 vs 2 threads.

Feed drive: one axis (x) of a 10 s log at 20 kHz (200,001 samples; PD on the butterfly,
scenarios/identification/pd_butterfly_20khz.json), `feedtune identify LOG --axes x`.
Gantry: the 2 s log of scenarios/identification/gantry_circle_c1.json (40,001 samples,
three carriages), `feedtune identify-gantry LOG`. Both with the default estimators (equation
error, then multiple shooting), at --threads 1 and --threads 2, repetitions interleaved (the
order alternates, so a drifting machine load hits both alike).

Prints every repetition, and per case the medians of each estimator's `wall_time_s` (from the
results: the estimator alone, with its covariance and fit) and of the whole command (reading the
CSV, both estimators, writing the results), and the ratio 1 thread / 2 threads. The issue's
target: under 2 s for the feed drive's multiple shooting on one core.

Usage: python3 scripts/bench_identify.py [--binary build/feedtune] [--repetitions 3]
           [--only feed_drive|gantry]
"""
import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(ROOT, "scenarios", "identification")


def make_logs(binary, out_dir):
    """The two logs, written by the simulator as the README says."""
    feed = os.path.join(out_dir, "feed_drive.csv")
    subprocess.run([binary, "simulate", os.path.join(SCENARIOS, "pd_butterfly_20khz.json"), "-q",
                    "-o", os.path.join(out_dir, "feed_drive_run.json"), "--log", feed], check=True)
    gantry = os.path.join(out_dir, "gantry.csv")
    subprocess.run([binary, "trials", os.path.join(SCENARIOS, "gantry_circle_c1.json"), "-q",
                    "-o", os.path.join(out_dir, "gantry_run.json"), "--log", gantry], check=True)
    return {"feed_drive": ["identify", feed, "--axes", "x"],
            "gantry": ["identify-gantry", gantry]}


def estimator_times(results):
    """Estimator name -> wall time [s] (the feed drive reports it per axis; one axis here)."""
    times = {}
    for e in results["estimators"]:
        times[e["estimator"]] = e["axes"][0]["wall_time_s"] if "axes" in e else e["wall_time_s"]
    return times


def run(binary, command, threads, out):
    start = time.monotonic()
    subprocess.run([binary] + command + ["--threads", str(threads), "-q", "-o", out], check=True)
    wall = time.monotonic() - start
    with open(out, encoding="utf-8") as f:
        return estimator_times(json.load(f)), wall


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--only", choices=("feed_drive", "gantry"))
    args = p.parse_args()
    out_dir = tempfile.mkdtemp(prefix="feedtune_bench_identify_")
    commands = make_logs(args.binary, out_dir)
    cases = [args.only] if args.only else list(commands)
    for case in cases:
        samples = {1: [], 2: []}  # threads -> [(estimator times, command wall)]
        for rep in range(args.repetitions):
            for threads in ((1, 2) if rep % 2 == 0 else (2, 1)):
                times, wall = run(args.binary, commands[case], threads,
                                  os.path.join(out_dir, f"{case}_r{rep}_t{threads}.json"))
                samples[threads].append((times, wall))
                parts = ", ".join(f"{name} {t:.3f} s" for name, t in times.items())
                print(f"{case}, repetition {rep + 1}, --threads {threads}: {parts}; command {wall:.2f} s")
        print(f"{case}: medians of {args.repetitions}")
        for name in samples[1][0][0]:
            m = {t: statistics.median(s[0][name] for s in samples[t]) for t in (1, 2)}
            print(f"  {name:<17} {m[1]:7.3f} s at 1 thread, {m[2]:7.3f} s at 2; ratio {m[1] / m[2]:.2f}x")
        m = {t: statistics.median(s[1] for s in samples[t]) for t in (1, 2)}
        print(f"  {'whole command':<17} {m[1]:7.3f} s at 1 thread, {m[2]:7.3f} s at 2; ratio {m[1] / m[2]:.2f}x")


if __name__ == "__main__":
    main()
