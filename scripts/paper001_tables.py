#!/usr/bin/env python3
"""Prints our gantry Tables II-V (trial 6) beside paper 001's, and the per-trial RMS errors.

usage: scripts/paper001_tables.py [--binary build/feedtune]
Runs scenarios/gantry/paper001_circle.json (task 1) and paper001_heart.json (task 2), with the
paper's gains, and the circle with stiffer gains (lambda = 100, a = 1000) for comparison.
"""
import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CARRIAGES = ["x1", "x2", "y"]
# Paper 001, experiments: [task][controller][carriage]
PAPER = {
    "RMSE [um]": {"T1": {"C1": [16.81, 11.62, 5.990], "C2": [334.0, 300.0, 444.0], "C3": [27.71, 18.27, 20.10]},
                  "T2": {"C1": [10.39, 10.05, 6.540], "C2": [321.9, 218.4, 470.6], "C3": [65.18, 40.77, 17.31]}},
    "MaxAE [um]": {"T1": {"C1": [37.77, 26.63, 16.80], "C2": [562.6, 556.5, 708.7], "C3": [69.84, 39.58, 156.3]},
                   "T2": {"C1": [35.34, 40.04, 17.23], "C2": [679.4, 386.0, 740.8], "C3": [121.1, 100.2, 50.70]}},
    "RMSSV [1e-4 m/s]": {"T1": {"C1": [3.25, 4.41, 5.58], "C2": [32.32, 26.43, 46.13], "C3": [4.41, 4.38, 7.16]},
                         "T2": {"C1": [2.62, 2.31, 3.38], "C2": [23.27, 17.82, 40.74], "C3": [5.50, 4.15, 4.61]}},
    "MaxASV [1e-4 m/s]": {"T1": {"C1": [15.36, 25.75, 13.30], "C2": [85.49, 60.21, 177.8], "C3": [15.58, 26.93, 29.16]},
                          "T2": {"C1": [16.64, 12.93, 43.03], "C2": [58.94, 45.50, 120.6], "C3": [24.38, 18.35, 35.63]}},
}
FIELDS = {"RMSE [um]": ("rms_error_um", 1.0), "MaxAE [um]": ("max_abs_error_um", 1.0),
          "RMSSV [1e-4 m/s]": ("rms_sliding", 1e4), "MaxASV [1e-4 m/s]": ("max_abs_sliding", 1e4)}


def run(binary, scenario, tmp):
    out = os.path.join(tmp, "out.json")
    r = subprocess.run([binary, "trials", scenario, "-q", "-o", out], capture_output=True, text=True)
    if r.returncode:
        sys.exit(r.stderr)
    return {run["controller"]: run["trials"] for run in json.load(open(out))["runs"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tasks = {"T1": run(args.binary, os.path.join(ROOT, "scenarios/gantry/paper001_circle.json"), tmp),
                 "T2": run(args.binary, os.path.join(ROOT, "scenarios/gantry/paper001_heart.json"), tmp)}
        s = json.load(open(os.path.join(ROOT, "scenarios/gantry/paper001_circle.json")))
        for c in s["controllers"]:
            c["gains"].update({"lambda": 100.0, "a": 1000.0})
            if c["type"] == "modified_adaptive_smc":
                c["gains"]["epsilon"] = 1e-4
        paper_gains = os.path.join(tmp, "stiff_gains.json")
        json.dump(s, open(paper_gains, "w"))
        own = run(args.binary, paper_gains, tmp)
    for table, (field, scale) in FIELDS.items():
        print(f"\n{table}, trial 6 (ours) | paper")
        print("| carriage | T1 C1 | T1 C2 | T1 C3 | T2 C1 | T2 C2 | T2 C3 |")
        print("|---|---|---|---|---|---|---|")
        for i, c in enumerate(CARRIAGES):
            cells = []
            for task in ("T1", "T2"):
                for ctrl in ("C1", "C2", "C3"):
                    ours = tasks[task][ctrl][-1]["carriages"][c][field] * scale
                    cells.append(f"{ours:.3g} \\| {PAPER[table][task][ctrl][i]}")
            print(f"| {c} | " + " | ".join(cells) + " |")
    print("\nmean RMS error of the three carriages per trial [um]")
    print("| task | controller | " + " | ".join(f"trial {k}" for k in range(1, 7)) + " | rms contour, trial 6 [um] |")
    print("|---|---|" + "---|" * 7)
    for task, label in (("T1", "circle"), ("T2", "heart")):
        for ctrl, trials in tasks[task].items():
            vals = [sum(t["carriages"][c]["rms_error_um"] for c in CARRIAGES) / 3 for t in trials]
            print(f"| {label} | {ctrl} | " + " | ".join(f"{v:.3g}" for v in vals) + f" | {trials[-1]['rms_contour_error_um']:.3g} |")
    for ctrl, trials in own.items():
        vals = [sum(t["carriages"][c]["rms_error_um"] for c in CARRIAGES) / 3 for t in trials]
        print(f"| circle, stiffer lambda = 100, a = 1000 | {ctrl} | " + " | ".join(f"{v:.3g}" for v in vals) +
              f" | {trials[-1]['rms_contour_error_um']:.3g} |")


if __name__ == "__main__":
    main()
