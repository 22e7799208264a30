#!/usr/bin/env python3
"""Tuning paper 000's proposed controller on its butterfly scenario (issue 7's claims).

Runs scenarios/tune/paper000_artsm.json with each algorithm at each budget (same seed, same
hypervolume reference point: twice Table 3's contour error, Table 3's energy + 0.2 J), then
prints the hypervolume in raw units (the results' hypervolume_raw), the front size, how many front points dominate Table 3's gains and
the best of each objective, and the evaluation rate. Usage:

    python3 scripts/paper000_tuning.py [--binary build/feedtune] [--jobs 2]
        [--budgets 60 120] [--algorithms crs2 bobyqa random]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def dominates(a, b):
    return a[0] <= b[0] and a[1] <= b[1] and (a[0] < b[0] or a[1] < b[1])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--budgets", type=int, nargs="+", default=[60, 120])
    p.add_argument("--algorithms", nargs="+", default=["crs2", "bobyqa", "random"])
    p.add_argument("--job", default=os.path.join(ROOT, "scenarios", "tune", "paper000_artsm.json"))
    args = p.parse_args()
    out_dir = tempfile.mkdtemp(prefix="feedtune_paper000_tuning_")
    print(f"{'algorithm':<9} {'evals':>5} {'hypervolume':>12} {'front':>5} {'dominate':>8} "
          f"{'best contour um':>15} {'best energy J':>13} {'eval/s':>6}")
    reference = None
    for budget in args.budgets:
        for algorithm in args.algorithms:
            out = os.path.join(out_dir, f"{algorithm}_{budget}.json")
            subprocess.run([args.binary, "tune", args.job, "-q", "--jobs", str(args.jobs), "--evaluations",
                            str(budget), "--algorithm", algorithm, "-o", out], check=True)
            with open(out) as f:
                r = json.load(f)
            ev = r["evaluations"]
            ref = r["points"]["reference"]["objectives"]
            reference = ref
            front = [ev[i]["objectives"] for i in r["front"]]
            dom = sum(dominates(f, ref) for f in front)
            print(f"{algorithm:<9} {budget:>5} {r.get('hypervolume_raw', r['hypervolume']):>12.5g} {len(front):>5} {dom:>8} "
                  f"{min(f[0] for f in front):>15.4g} {min(f[1] for f in front):>13.6g} "
                  f"{r['evaluations_per_s']:>6.2f}")
    print(f"Table 3 gains (reference): contour {reference[0]:.4g} um, energy {reference[1]:.6g} J")
    print(f"results in {out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
