#!/usr/bin/env python3
"""Prints our metrics beside paper 000's Table 4 for the paper scenarios.

usage: scripts/paper000_table.py [--binary build/feedtune]
Runs scenarios/paper000_butterfly.json (ideal sensors) and
scenarios/paper000_butterfly_realistic.json (encoder + observer), plus two variants made on
the fly: the realistic one with filtered-difference estimation, and the ideal one with the
literal state-form disturbance.
"""
import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Table 4 of paper 000: mean |e| [um], energy [J], convergence time [s], per axis.
PAPER = {
    "so_rtsm": {"mean_um": (2.351, 1.226), "energy_j": (406.86, 105.48), "conv_s": (0.329, 0.022)},
    "proposed": {"mean_um": (0.412, 0.478), "energy_j": (382.66, 95.28), "conv_s": (0.010, 0.008)},
}


def run(binary, scenario, tmp):
    out = os.path.join(tmp, "out.json")
    r = subprocess.run([binary, "simulate", scenario, "-q", "-o", out], capture_output=True, text=True)
    if r.returncode:
        sys.exit(r.stderr)
    return json.load(open(out))


def variant(path, tmp, name, change):
    s = json.load(open(path))
    change(s)
    p = os.path.join(tmp, name + ".json")
    json.dump(s, open(p, "w"))
    return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    args = ap.parse_args()
    ideal = os.path.join(ROOT, "scenarios", "paper000_butterfly.json")
    realistic = os.path.join(ROOT, "scenarios", "paper000_butterfly_realistic.json")
    with tempfile.TemporaryDirectory() as tmp:
        def differences(s):
            s["sensor"] = {"kind": "realistic", "encoder_resolution_m": 0.5e-6,
                           "velocity_filter_hz": 2000.0, "acceleration_filter_hz": 300.0}

        def state_form(s):
            s["disturbances"] = [{"kind": "paper000", "form": "state"}]

        cases = [
            ("ideal sensors (paper scenario)", ideal),
            ("ideal, literal state-form disturbance", variant(ideal, tmp, "state", state_form)),
            ("realistic: encoder + 200 Hz observer", realistic),
            ("realistic: encoder + filtered differences", variant(realistic, tmp, "diff", differences)),
        ]
        print("| case | controller | mean abs e x / y [um] | energy x / y [J] | excess over ideal x / y [J] | "
              "convergence x / y [s] | control TV x [kN] | status |")
        print("|---|---|---|---|---|---|---|---|")
        for name, paper in PAPER.items():
            print(f"| paper 000 Table 4 | {name} | {paper['mean_um'][0]} / {paper['mean_um'][1]} | "
                  f"{paper['energy_j'][0]} / {paper['energy_j'][1]} | | {paper['conv_s'][0]} / {paper['conv_s'][1]} | | |")
        for label, path in cases:
            res = run(args.binary, path, tmp)
            for r in res["runs"]:
                a = r["metrics"]["axes"]
                print(f"| {label} | {r['controller']} | {a[0]['mean_abs_error_um']:.3g} / {a[1]['mean_abs_error_um']:.3g} | "
                      f"{a[0]['energy_net_j']:.2f} / {a[1]['energy_net_j']:.2f} | "
                      f"{a[0]['energy_excess_j']:.3g} / {a[1]['energy_excess_j']:.3g} | "
                      f"{a[0]['convergence_time_s']:.4f} / {a[1]['convergence_time_s']:.4f} | "
                      f"{a[0]['control_total_variation_n'] / 1e3:.4g} | {r['status']} |")


if __name__ == "__main__":
    main()
