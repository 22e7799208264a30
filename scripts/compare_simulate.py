#!/usr/bin/env python3
"""Runs `feedtune simulate` of every shipped scenario (scenarios/*.json, scenarios/gantry/*.json)
with two binaries and prints, per scenario, the largest |difference| of the numbers under a
"contour" key of the results (in the results' units: um) and of every other number.

Usage: python3 scripts/compare_simulate.py BASE_BINARY NEW_BINARY REPO_ROOT SCRATCH_DIR
(the results go to SCRATCH_DIR, which must exist; nothing else is written)."""
import glob, json, os, subprocess, sys
base, new, root, out = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
files = sorted(glob.glob(f"{root}/scenarios/*.json") + glob.glob(f"{root}/scenarios/gantry/*.json"))
def run(binary, f, tag):
    o = os.path.join(out, tag + "_" + os.path.basename(f))
    r = subprocess.run([binary, "simulate", f, "-o", o, "--force", "-q"], capture_output=True, text=True)
    if r.returncode != 0: return None, r.stderr.strip()
    return json.load(open(o)), ""
def walk(a, b, path, acc):
    if isinstance(a, dict):
        for k in a:
            if k in b: walk(a[k], b[k], path + "/" + k, acc)
    elif isinstance(a, list):
        for i, (x, y) in enumerate(zip(a, b)): walk(x, y, path + f"/{i}", acc)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if "wall" in path: return  # timings differ from run to run
        key = "contour" if "contour" in path else "other"
        d = abs(a - b)
        if d > acc[key][0]: acc[key] = (d, path)
for f in files:
    a, ea = run(base, f, "base"); b, eb = run(new, f, "new")
    if a is None or b is None:
        print(f"{os.path.basename(f)}: base {ea or 'ok'} / new {eb or 'ok'}"); continue
    acc = {"contour": (0.0, ""), "other": (0.0, "")}
    walk(a, b, "", acc)
    print(f"{os.path.relpath(f, root):40s} contour max|diff| {acc['contour'][0]:.3g} ({acc['contour'][1]})   other max|diff| {acc['other'][0]:.3g} ({acc['other'][1]})")
