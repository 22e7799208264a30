#!/usr/bin/env python3
"""Sample-time halving study: runs a scenario at Ts, Ts/2, Ts/4, ... through the feedtune CLI
and prints each controller's headline metrics with the relative change from the previous
(coarser) Ts. The plant sub-step is kept at or below 2.5e-5 s by scaling the sub-step count.

usage: scripts/sample_time_study.py SCENARIO.json [--start 2e-4] [--levels 5] [--binary build/feedtune]
"""
import argparse
import copy
import json
import math
import os
import subprocess
import sys
import tempfile

METRICS = [
    ("mean|e| x um", lambda r: r["metrics"]["axes"][0]["mean_abs_error_um"]),
    ("mean|e| y um", lambda r: r["metrics"]["axes"][1]["mean_abs_error_um"]),
    ("max|e| x um", lambda r: r["metrics"]["axes"][0]["max_abs_error_um"]),
    ("E x J", lambda r: r["metrics"]["axes"][0]["energy_net_j"]),
    ("E y J", lambda r: r["metrics"]["axes"][1]["energy_net_j"]),
    ("rms contour um", lambda r: r["metrics"]["contour"]["rms_contour_error_um"]),
    ("TV x kN", lambda r: r["metrics"]["axes"][0]["control_total_variation_n"] / 1e3),
]
MAX_SUBSTEP_S = 2.5e-5


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--start", type=float, default=2e-4)
    p.add_argument("--levels", type=int, default=5)
    p.add_argument("--binary", default=os.path.join(root, "build", "feedtune"))
    args = p.parse_args()
    base = json.load(open(args.scenario))
    base_dir = os.path.dirname(os.path.abspath(args.scenario))
    previous = {}
    header = f"{'Ts [s]':>9} {'controller':<10} {'status':<13}" + "".join(f"{m[0]:>16}" for m in METRICS)
    print(header)
    with tempfile.TemporaryDirectory() as tmp:
        for level in range(args.levels):
            ts = args.start / 2**level
            s = copy.deepcopy(base)
            s["sample_time_s"] = ts
            s["substeps"] = max(1, math.ceil(ts / MAX_SUBSTEP_S - 1e-9))
            if s.get("trajectory", {}).get("kind") == "csv":
                s["trajectory"]["file"] = os.path.join(base_dir, s["trajectory"]["file"])
            scenario = os.path.join(tmp, "s.json")
            out = os.path.join(tmp, "o.json")
            json.dump(s, open(scenario, "w"))
            r = subprocess.run([args.binary, "simulate", scenario, "-q", "-o", out], capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"feedtune failed at Ts = {ts}: {r.stderr}")
            for run in json.load(open(out))["runs"]:
                name = run["controller"]
                values = [m[1](run) for m in METRICS] if run["status"] == "completed" else [math.nan] * len(METRICS)
                cells = []
                for k, v in enumerate(values):
                    old = previous.get(name, [math.nan] * len(METRICS))[k]
                    change = abs(v - old) / abs(old) * 100 if old and not math.isnan(old) else math.nan
                    cells.append(f"{v:>9.4g}" + (f" {change:>5.1f}%" if not math.isnan(change) else "       "))
                print(f"{ts:>9.3g} {name:<10} {run['status']:<13}" + "".join(f"{c:>16}" for c in cells))
                previous[name] = values


if __name__ == "__main__":
    main()
