#!/usr/bin/env python3
"""Prints our gantry Tables II-V (trial 6) beside paper 001's, and the per-trial RMS errors.

usage: scripts/paper001_tables.py [--binary build/feedtune] [--compare REV]
Runs `feedtune simulate` on scenarios/gantry/paper001_circle.json (task 1) and
paper001_heart.json (task 2), with the paper's gains, and the circle with stiffer gains
(lambda = 100, a = 1000) for comparison. Reads each run's trials
(runs[].trials[].metrics: axes[c].rms_error_um, max_abs_error_um, controller_signals.sliding
rms and max_abs, contour.rms_contour_error_um).

--compare REV also reads the tables of results/paper001_reproduction.md at git revision REV
and prints, per table, the largest relative change |new - old| / |old| of our numbers (the
old ones as printed there, to 3 significant digits) and where it is.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CARRIAGES = ["x1", "x2", "y"]
CONTROLLERS = ["C1", "C2", "C3"]
TRIALS = 6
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
# Table -> (value of one carriage's metrics), scale to the table's unit.
FIELDS = {"RMSE [um]": (lambda a: a["rms_error_um"], 1.0),
          "MaxAE [um]": (lambda a: a["max_abs_error_um"], 1.0),
          "RMSSV [1e-4 m/s]": (lambda a: a["controller_signals"]["sliding"]["rms"], 1e4),
          "MaxASV [1e-4 m/s]": (lambda a: a["controller_signals"]["sliding"]["max_abs"], 1e4)}
PER_TRIAL_TITLE = "mean RMS error of the three carriages per trial [um]"


def run(binary, scenario, tmp):
    """{controller: [trial metrics]} of `feedtune simulate SCENARIO`."""
    out = os.path.join(tmp, "out.json")
    r = subprocess.run([binary, "simulate", scenario, "-q", "--force", "-o", out], capture_output=True, text=True)
    if r.returncode:
        sys.exit(r.stderr)
    with open(out, encoding="utf-8") as f:
        doc = json.load(f)
    return {run["controller"]: [t["metrics"] for t in run["trials"]] for run in doc["runs"]}


def carriage(metrics, name):
    return next(a for a in metrics["axes"] if a["axis"] == name)


def tables(tasks, stiff):
    """The tables as [(title, header, rows)], each row [label cells..., (value, paper or None)...]."""
    out = []
    for table, (field, scale) in FIELDS.items():
        rows = []
        for i, c in enumerate(CARRIAGES):
            cells = [c]
            for task in ("T1", "T2"):
                for ctrl in CONTROLLERS:
                    ours = field(carriage(tasks[task][ctrl][-1], c)) * scale
                    cells.append((ours, PAPER[table][task][ctrl][i]))
            rows.append(cells)
        out.append((f"{table}, trial {TRIALS} (ours) | paper",
                    "| carriage | T1 C1 | T1 C2 | T1 C3 | T2 C1 | T2 C2 | T2 C3 |", rows))
    rows = []
    for label, runs in (("circle", tasks["T1"]), ("heart", tasks["T2"]),
                        ("circle, stiffer lambda = 100, a = 1000", stiff)):
        for ctrl, trials in runs.items():
            vals = [sum(carriage(t, c)["rms_error_um"] for c in CARRIAGES) / 3 for t in trials]
            rows.append([label, ctrl, *[(v, None) for v in vals],
                         (trials[-1]["contour"]["rms_contour_error_um"], None)])
    out.append((PER_TRIAL_TITLE, "| task | controller | " + " | ".join(f"trial {k}" for k in range(1, TRIALS + 1))
                + f" | rms contour, trial {TRIALS} [um] |", rows))
    return out


def cell_text(cell):
    if isinstance(cell, str):
        return cell
    ours, paper = cell
    return f"{ours:.3g}" if paper is None else f"{ours:.3g} \\| {paper}"


def print_tables(tabs):
    for title, header, rows in tabs:
        print(f"\n{title}")
        print(header)
        print("|" + "---|" * header.count(" | ") + "---|")
        for row in rows:
            print("| " + " | ".join(cell_text(c) for c in row) + " |")


def old_tables(rev):
    """{title: [[cell text, ...] per row]} of results/paper001_reproduction.md at rev."""
    text = subprocess.run(["git", "-C", ROOT, "show", f"{rev}:results/paper001_reproduction.md"],
                          capture_output=True, text=True, check=True).stdout
    found, title = {}, None
    for line in text.splitlines():
        if line.startswith("|"):
            if title is not None and not line.startswith("|---") and not line.startswith("| carriage") \
                    and not line.startswith("| task"):
                cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
                found[title].append(cells)
        elif line.strip():
            title = line.strip()
            found.setdefault(title, [])
    return found


def compare(tabs, rev):
    old = old_tables(rev)
    print(f"\nlargest relative change of our numbers, new vs results/paper001_reproduction.md at {rev} "
          "(old values as printed, 3 significant digits)")
    print("| table | cells | printed differently | largest abs(new - old) / abs(old) | where | new | old |")
    print("|---|---|---|---|---|---|---|")
    for title, header, rows in tabs:
        if title not in old:
            sys.exit(f"no table '{title}' in the old results/paper001_reproduction.md")
        if len(rows) != len(old[title]):
            sys.exit(f"'{title}': {len(rows)} rows, {len(old[title])} in the old tables")
        columns = [h.strip() for h in header.strip().strip("|").split("|")]
        # The per-trial table by task (the paper's gains and the stiffer ones apart).
        groups = {}
        for row, old_row in zip(rows, old[title]):
            key = f"{title}, {row[0]}" if title == PER_TRIAL_TITLE else title
            groups.setdefault(key, []).append((row, old_row))
        for key, pairs in groups.items():
            worst, count, differ = (0.0, "", 0.0, 0.0), 0, 0
            for row, old_row in pairs:
                labels = [c for c in row if isinstance(c, str)]
                if [c.strip() for c in old_row[:len(labels)]] != labels:
                    sys.exit(f"'{title}': row {labels} is {old_row[:len(labels)]} in the old tables")
                for k, cell in enumerate(row):
                    if isinstance(cell, str):
                        continue
                    printed = old_row[k].split("\\|")[0].strip()
                    before = float(printed)
                    change = abs(cell[0] - before) / abs(before)
                    count += 1
                    differ += f"{cell[0]:.3g}" != printed
                    if change > worst[0]:
                        worst = (change, f"{' '.join(labels)}, {columns[k]}", cell[0], before)
            shown = key.replace("|", "\\|")
            print(f"| {shown} | {count} | {differ} | {worst[0]:.2g} | {worst[1]} | {worst[2]:.6g} | {worst[3]:.3g} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default=os.path.join(ROOT, "build", "feedtune"))
    ap.add_argument("--compare", metavar="REV", help="git revision of the tables to compare with")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tasks = {"T1": run(args.binary, os.path.join(ROOT, "scenarios/gantry/paper001_circle.json"), tmp),
                 "T2": run(args.binary, os.path.join(ROOT, "scenarios/gantry/paper001_heart.json"), tmp)}
        with open(os.path.join(ROOT, "scenarios/gantry/paper001_circle.json"), encoding="utf-8") as f:
            s = json.load(f)
        for c in s["controllers"]:
            c["gains"].update({"lambda": 100.0, "a": 1000.0})
            if c["type"] == "modified_adaptive_smc":
                c["gains"]["epsilon"] = 1e-4
        stiff_gains = os.path.join(tmp, "stiff_gains.json")
        with open(stiff_gains, "w", encoding="utf-8") as f:
            json.dump(s, f)
        stiff = run(args.binary, stiff_gains, tmp)
    tabs = tables(tasks, stiff)
    print_tables(tabs)
    if args.compare:
        compare(tabs, args.compare)


if __name__ == "__main__":
    main()
