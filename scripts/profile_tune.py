#!/usr/bin/env python3
"""Where a tuning evaluation's time goes: a sampling profile of `feedtune tune`, by part of the engine.

Runs `perf record` (Debian's linux-perf) on `feedtune tune JOB --evaluations N --jobs 1` and
folds the self time of every symbol into the engine's parts: the plant's integration (its RK4
steps and the friction's tanh), the control law (and the fractional powers it calls), the
sensors, the contour error (the incremental tracker and its exact fallback), the reference path
(trajectory evaluations and their trigonometry), the disturbances, the metrics recorder and its
spectra, the simulator's own loop, and the rest (start-up, the tuner, the kernel). Shared libm
functions are given to the part that calls them by the symbol names alone: sin/cos/exp to the
reference path and the disturbances, pow to the law, tanh/expm1 to the plant. That split is a
reading, not a measurement: it says where a lockstep engine's lanes would save time.

Usage: python3 scripts/profile_tune.py [--binary build/feedtune]
           [--job scenarios/tune/realistic_set.json] [--evaluations 24]
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (part, regular expression on the symbol), first match wins.
PARTS = [
    ("plant (RK4, friction tanh)", r"FeedDrivePlant::|GantryPlant::|gantry_|__tanh|__expm1|tanh"),
    ("control law (and pow)", r"Controller::compute|Smc::compute|RecursiveTerminalSmc|PidController|"
                              r"PdFeedforward|IterativeSmc|signed_power|pow"),
    ("sensors", r"SensorState::"),
    ("contour error", r"ContourTracker|contour_error|probe_of|model_at|model_foot|newton_search|"
                      r"contour_error_circular"),
    ("reference path", r"Butterfly::|Circle::|Cardioid::|Heart::|SCurve::|UserPath|compose|"
                       r"smoothstep|channel_references|__sincos|__sin_fma|__cos_fma|__exp1|__exp_fma|"
                       r"__ieee754_exp"),
    ("disturbances", r"Disturbance"),
    ("metrics and spectra", r"MetricsRecorder|welch|kiss|fft|Spectrum|band_power"),
    ("simulator loop", r"feedtune::simulate"),
]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    p.add_argument("--job", default=os.path.join(ROOT, "scenarios", "tune", "realistic_set.json"))
    p.add_argument("--evaluations", type=int, default=24)
    args = p.parse_args()
    work = tempfile.mkdtemp(prefix="feedtune_profile_")
    data = os.path.join(work, "perf.data")
    cmd = ["perf", "record", "-q", "-o", data, args.binary, "tune", args.job, "-q", "--jobs", "1",
           "--evaluations", str(args.evaluations), "-o", os.path.join(work, "tune.json")]
    if subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode != 0:
        print("perf record or the tuning job failed (see above; perf is Debian's linux-perf, "
              "--evaluations must be at least the job's front_points)")
        return 1
    report = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort", "sym",
                             "--stdio", "-q"], capture_output=True, text=True, check=True).stdout
    shares = collections.OrderedDict((name, 0.0) for name, _ in PARTS)
    shares["rest (start-up, tuner, kernel)"] = 0.0
    top = collections.defaultdict(list)
    for line in report.splitlines():
        m = re.match(r"\s*([0-9.]+)%\s+\[[.k]\]\s+(.*)$", line)
        if not m:
            continue
        share, symbol = float(m.group(1)), m.group(2).strip()
        for name, pattern in PARTS:
            if re.search(pattern, symbol):
                shares[name] += share
                top[name].append((share, symbol))
                break
        else:
            shares["rest (start-up, tuner, kernel)"] += share
    print(f"{os.path.basename(args.job)}, {args.evaluations} evaluations at 1 thread: share of the samples")
    for name, share in shares.items():
        leaders = ", ".join(f"{s[:60]} {v:.1f}%" for v, s in sorted(top[name], reverse=True)[:3])
        print(f"  {share:5.1f}%  {name}" + (f"  ({leaders})" if leaders else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
