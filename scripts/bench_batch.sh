#!/usr/bin/env bash
# Batch engine speedup benchmark: builds the normal Release build (scripts/build.sh, binary
# build/feedtune) and times `feedtune batch <study> -q --jobs 1` against `--jobs 2`, with the
# repetitions interleaved (the order of the two alternates every repetition, so a drifting
# machine load hits both alike). Two studies, 24 jobs each:
#   baseline   scenarios/studies/baseline_matrix.json as shipped (short jobs, ~30 ms each)
#   heavy      the same study with longer trajectories (10 s butterfly, 10 s circle), written
#              to a temporary directory, so that per-job and per-process overhead matter less
# Prints per study: every repetition, the median wall times, the speedup jobs1 / jobs2
# against the 1.8x target, and the engine's overhead per job beyond the simulation itself:
# (batch wall time at --jobs 1 - sum of the jobs' wall_time_s in the results JSON) / jobs.
# It also prints the sum of the jobs' wall_time_s at --jobs 2 relative to --jobs 1 (how much
# each simulate() slows down when two run at once) and the speedup that the measured serial
# overhead alone would allow. Each repetition also shows how much CPU other processes took
# while it ran (from /proc/stat, in cores): a repetition that competed for the cores says so.
#
# Before measuring it waits until the 1-minute load average is at most FEEDTUNE_BENCH_MAX_LOAD
# (default 0.5), checking every 15 s for up to FEEDTUNE_BENCH_LOAD_WAIT_S (default 1200) s;
# it measures anyway after that and says so.
#
# Usage: scripts/bench_batch.sh
# Environment: FEEDTUNE_BATCH_REPETITIONS (default 5), FEEDTUNE_BUILD_JOBS (default 2),
# FEEDTUNE_BENCH_MAX_LOAD, FEEDTUNE_BENCH_LOAD_WAIT_S, FEEDTUNE_BATCH_STUDIES (default
# "baseline heavy").
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
REPETITIONS="${FEEDTUNE_BATCH_REPETITIONS:-5}"
JOBS="${FEEDTUNE_BUILD_JOBS:-2}"
MAX_LOAD="${FEEDTUNE_BENCH_MAX_LOAD:-0.5}"
LOAD_WAIT_S="${FEEDTUNE_BENCH_LOAD_WAIT_S:-1200}"
STUDIES="${FEEDTUNE_BATCH_STUDIES:-baseline heavy}"

FEEDTUNE_JOBS="$JOBS" bash "$ROOT/scripts/build.sh"

WORK="$(mktemp -d "${TMPDIR:-/tmp}/feedtune_bench_batch.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT

python3 - "$ROOT" "$WORK" "$REPETITIONS" "$MAX_LOAD" "$LOAD_WAIT_S" "$STUDIES" <<'PY'
import json
import os
import resource
import statistics
import subprocess
import sys
import time

root, work, repetitions, max_load, load_wait_s, studies = sys.argv[1:7]
repetitions = int(repetitions)
max_load = float(max_load)
load_wait_s = float(load_wait_s)
binary = os.path.join(root, "build", "feedtune")
baseline = os.path.join(root, "scenarios", "studies", "baseline_matrix.json")


def heavy_study():
    """The baseline study with 10 s trajectories instead of the 1.5 s circle and 2 s heart."""
    with open(baseline) as f:
        study = json.load(f)
    study["name"] = "baseline_matrix_heavy"
    study["description"] = "baseline_matrix with 10 s trajectories (bench_batch.sh)"
    study["trajectories"] = [
        {"name": "butterfly", "trajectory": {"kind": "butterfly", "period_s": 10.0}},
        {"name": "circle", "trajectory": {"kind": "circle", "duration_s": 10.0, "ramp_in_s": 0.25}},
    ]
    path = os.path.join(work, "baseline_matrix_heavy.json")
    with open(path, "w") as f:
        json.dump(study, f, indent=2)
    return path


def wait_for_quiet_machine():
    start = time.monotonic()
    while True:
        load = os.getloadavg()[0]
        if load <= max_load:
            print(f"load average {load:.2f} <= {max_load}: measuring", flush=True)
            return
        waited = time.monotonic() - start
        if waited >= load_wait_s:
            print(f"WARNING: load average still {load:.2f} > {max_load} after {waited:.0f} s; "
                  "measuring anyway, the numbers are suspect", flush=True)
            return
        print(f"load average {load:.2f} > {max_load}: waiting ({waited:.0f} s so far)", flush=True)
        time.sleep(15)


def busy_cpu_s():
    """CPU seconds all cores spent busy since boot (/proc/stat; idle and iowait excluded)."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    idle = fields[3] + fields[4]
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def children_cpu_s():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_batch(study, threads, tag):
    out = os.path.join(work, f"{tag}_jobs{threads}.json")
    if os.path.exists(out):
        os.remove(out)
    command = [binary, "batch", study, "-q", "--jobs", str(threads), "-o", out]
    busy0, own0 = busy_cpu_s(), children_cpu_s()
    start = time.perf_counter()
    subprocess.run(command, check=True)
    wall = time.perf_counter() - start
    # CPU time other processes took while the batch ran, as a share of one core: near 0 on a
    # quiet machine; much above 0.1 means the repetition competed for the 2 cores.
    foreign = max(0.0, (busy_cpu_s() - busy0) - (children_cpu_s() - own0)) / wall
    with open(out) as f:
        results = json.load(f)
    jobs = results["jobs"]
    statuses = {}
    for j in jobs:
        statuses[j["status"]] = statuses.get(j["status"], 0) + 1
    return {
        "wall": wall,
        "jobs": len(jobs),
        "sim": sum(j["wall_time_s"] for j in jobs),
        "statuses": statuses,
        "simulated_s": sum(j["end_time_s"] for j in jobs),
        "foreign": foreign,
    }


def measure(label, study):
    print(f"\n== {label}: {study}", flush=True)
    run_batch(study, 1, "warmup")  # page cache, CPU frequency
    runs = {1: [], 2: []}
    for rep in range(repetitions):
        order = (1, 2) if rep % 2 == 0 else (2, 1)
        for threads in order:
            r = run_batch(study, threads, f"{label}_{rep}")
            runs[threads].append(r)
            print(f"  repetition {rep + 1} --jobs {threads}: {r['wall'] * 1e3:8.1f} ms wall, "
                  f"sum of job wall_time_s {r['sim'] * 1e3:8.1f} ms, {r['jobs']} jobs {r['statuses']}, "
                  f"other processes {r['foreign']:.2f} core",
                  flush=True)
    one = runs[1]
    two = runs[2]
    n_jobs = one[0]["jobs"]
    t1 = statistics.median(r["wall"] for r in one)
    t2 = statistics.median(r["wall"] for r in two)
    sim1 = statistics.median(r["sim"] for r in one)
    sim2 = statistics.median(r["sim"] for r in two)
    overhead1 = statistics.median((r["wall"] - r["sim"]) / r["jobs"] for r in one)
    overhead2 = statistics.median((r["wall"] - r["sim"] / 2.0) / r["jobs"] for r in two)
    speedup = t1 / t2
    # Speedup with the measured serial part (t1 - sum of job times) not parallelised at all
    # and the simulations perfectly split over 2 threads at their --jobs 1 speed.
    serial = t1 - sim1
    amdahl = t1 / (serial + sim1 / 2.0)
    print(f"  {label}: {n_jobs} jobs, {one[0]['simulated_s']:.1f} s simulated in all, "
          f"mean job {sim1 / n_jobs * 1e3:.1f} ms (--jobs 1)")
    print(f"  median wall time --jobs 1: {t1 * 1e3:.1f} ms, --jobs 2: {t2 * 1e3:.1f} ms "
          f"(over {repetitions} repetitions)")
    print(f"  speedup --jobs 1 / --jobs 2: {speedup:.2f}x, target >= 1.80x: "
          f"{'met' if speedup >= 1.8 else 'NOT met'}")
    print(f"  engine overhead beyond simulate(), --jobs 1: {overhead1 * 1e3:.2f} ms per job "
          f"({serial * 1e3:.1f} ms in all, {100.0 * serial / t1:.1f}% of the wall time)")
    print(f"  (at --jobs 2, wall - sum/2 per job: {overhead2 * 1e3:.2f} ms)")
    print(f"  sum of job wall_time_s at --jobs 2 / at --jobs 1: {sim2 / sim1:.3f} "
          "(> 1: each simulation runs slower when two run at once)")
    print(f"  speedup the serial overhead alone allows: {amdahl:.2f}x")
    busiest = max(r["foreign"] for r in one + two)
    if busiest > 0.1:
        print(f"  WARNING: other processes took up to {busiest:.2f} of a core during a repetition: "
              "the machine was not quiet")
    return {"label": label, "t1": t1, "t2": t2, "speedup": speedup, "overhead_ms": overhead1 * 1e3}


wait_for_quiet_machine()
# Process start-up and exit of the binary, for scale (part of the per-batch overhead).
startup = []
for _ in range(5):
    start = time.perf_counter()
    subprocess.run([binary, "--help"], check=True, stdout=subprocess.DEVNULL)
    startup.append(time.perf_counter() - start)
print(f"process start-up and exit (feedtune --help): median {statistics.median(startup) * 1e3:.1f} ms")

summary = []
for label in studies.split():
    if label == "baseline":
        summary.append(measure(label, baseline))
    elif label == "heavy":
        summary.append(measure(label, heavy_study()))
    else:
        sys.exit(f"unknown study '{label}' in FEEDTUNE_BATCH_STUDIES (baseline, heavy)")
print(f"\n== summary (load average now {os.getloadavg()[0]:.2f})")
for s in summary:
    print(f"  {s['label']:9s} --jobs 1 {s['t1'] * 1e3:8.1f} ms  --jobs 2 {s['t2'] * 1e3:8.1f} ms  "
          f"speedup {s['speedup']:.2f}x  overhead {s['overhead_ms']:.2f} ms/job")
PY
