"""Report of `feedtune trials` results (paper 001's gantry over iterative-learning trials):
learning curves of every metric over the trials, one line per controller, and the tables.
The results carry per-trial metrics only, no time series (scenarios/README.md, "Gantry
trials")."""

import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num, Page
from . import common

KIND = "trials"
SCHEMA_VERSIONS = (1,)

CARRIAGE_KEYS = (("rms_error_um", "RMS error", "µm"), ("max_abs_error_um", "max |e|", "µm"),
                 ("rms_sliding", "RMS s", ""), ("max_abs_sliding", "max |s|", ""),
                 ("final_gamma_v", "final Γ", "V"))
TRIAL_KEYS = (("rms_contour_error_um", "RMS contour error", "µm"),
              ("max_abs_contour_error_um", "max contour error", "µm"),
              ("energy_mechanical_j", "mechanical energy", "J"),
              ("command_energy_v2s", "command energy ∫u² dt", "V²s"),
              ("saturation_time_s", "saturation time", "s"))
# s = length_unit (lambda e + e') (src/gantry/trials.h): m/s when length_unit is 1.
SLIDING_UNIT_NOTE = "s = length_unit (λ e + e'), in m/s for length_unit 1 (see the gains)"


@dataclass
class Trial:
    number: int
    status: str
    carriages: dict  # carriage -> {key: value}
    values: dict     # TRIAL_KEYS -> value


@dataclass
class Run:
    name: str
    controller_type: str
    learning: bool
    gains: list
    trials: list


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    scenario: dict
    runs: list

    @property
    def carriages(self):
        names = []
        for r in self.runs:
            for t in r.trials:
                for c in t.carriages:
                    if c not in names:
                        names.append(c)
        return names


def _read_trial(node):
    node.expect("object")
    carriages = {}
    for name, c in node.get("carriages", "object").members():
        c.expect("object")
        carriages[name] = {k: c.opt_num(k) for k, _, _ in CARRIAGE_KEYS}
    return Trial(node.get("trial", "integer").value, node.text("status"), carriages,
                 {k: node.opt_num(k) for k, _, _ in TRIAL_KEYS})


def read(root, results_path, options):
    sc = root.get("scenario", "object")
    learning = sc.opt("learning", "object")
    scenario = {"name": sc.text("name"), "description": sc.text("description", ""), "file": sc.text("file", ""),
                "trajectory": sc.text("trajectory", ""), "sample_time_s": sc.opt_num("sample_time_s"),
                "trials": sc.value.get("trials"),
                "learning": ", ".join(f"{k} {v}" for k, v in learning.value.items()) if learning else ""}
    runs = []
    for r in root.get("runs", "array").items():
        r.expect("object")
        gains = [(k, float(v.expect("number").value)) for k, v in r.get("gains", "object").members()] \
            if r.has("gains") else []
        learn = r.opt("learning", "bool")
        runs.append(Run(r.text("controller"), r.text("controller_type"), bool(learn and learn.value), gains,
                        [_read_trial(t) for t in r.get("trials", "array").items()]))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), scenario, runs)


def write(model, out_dir, options):
    from .. import plots  # matplotlib, imported only to draw (bad input is refused faster)
    from ..plots import Line, Panel
    sc = model.scenario
    page = Page(f"feedtune report: {sc['name']} (trials)")
    page.heading("Scenario and context", 2, "context")
    if sc["description"]:
        page.paragraph(sc["description"])
    page.keyvalues([("results file", model.results_path), ("kind", "trials"),
                    ("schema_version", model.schema_version), ("scenario file", sc["file"]),
                    ("trajectory", sc["trajectory"]), ("sample time Ts [s]", sc["sample_time_s"]),
                    ("trials", sc["trials"]), ("learning", sc["learning"]), *model.context])
    page.note("Trials results carry per-trial metrics only (no time series), so this report shows how "
              "each metric develops over the learning trials.")

    page.heading("Learning curves", 2, "curves")
    runs = [r for r in model.runs if r.trials]
    if not runs:
        page.note("The results file has no trials.")
        return page
    colours = {r.name: plots.COLORS[i % len(plots.COLORS)] for i, r in enumerate(runs)}

    def line(run, values):
        return Line(np.array([t.number for t in run.trials], dtype=float), np.asarray(values, dtype=float),
                    f"{run.name} ({run.controller_type})",
                    {"color": colours[run.name], "marker": "o", "markersize": 4})

    def curves(name, title, panels, caption):
        plots.time_series(os.path.join(out_dir, name), title, panels, options.max_points,
                          xlabel="trial", integer_x=True)
        page.figure(name, caption)

    curves("trials_contour.png", "contour error over the trials",
           [Panel(f"{label} [{unit}]", [line(r, [t.values[key] for t in r.trials]) for r in runs])
            for key, label, unit in TRIAL_KEYS[:2]],
           "RMS and largest exact contour error of the end effector [µm] per trial and controller.")
    carriages = model.carriages
    for key, label, unit, name, what in (
            ("rms_error_um", "RMS error", "µm", "trials_tracking_error.png", "RMS tracking error"),
            ("rms_sliding", "RMS s", "", "trials_sliding.png", "RMS sliding variable"),
            ("final_gamma_v", "final Γ", "V", "trials_gain.png", "adaptive gain Γ at the end of the trial")):
        curves(name, f"{what} over the trials",
               [Panel(f"{c}: {label}" + (f" [{unit}]" if unit else ""),
                      [line(r, [t.carriages.get(c, {}).get(key, math.nan) for t in r.trials]) for r in runs])
                for c in carriages],
               f"{what} per carriage ({', '.join(carriages)}) per trial and controller"
               + (f"; {SLIDING_UNIT_NOTE}." if key == "rms_sliding" else "."))
    curves("trials_energy.png", "energy and saturation over the trials",
           [Panel(f"{label} [{unit}]", [line(r, [t.values[key] for t in r.trials]) for r in runs])
            for key, label, unit in TRIAL_KEYS[2:]],
           "Mechanical energy ∫ Σ F_i x_i' dt [J], command energy ∫ Σ u_i² dt [V²s] and time the command "
           "saturated [s] per trial and controller.")

    page.heading("Tables", 2, "tables")
    rows, bad = [], []
    for r in runs:
        for t in r.trials:
            if t.status != "completed":
                bad.append(len(rows))
            rows.append([r.name, r.controller_type, "yes" if r.learning else "no", t.number, t.status,
                         *[Num(t.values[k]) for k, _, _ in TRIAL_KEYS]])
    page.table(["controller", "type", "learning", "trial", "status",
                *[f"{label} {unit}" for _, label, unit in TRIAL_KEYS]], rows, bad)
    page.heading("Per carriage", 3)
    rows = []
    for r in runs:
        for t in r.trials:
            for c in carriages:
                v = t.carriages.get(c, {})
                rows.append([r.name, t.number, c, *[Num(v.get(k, math.nan)) for k, _, _ in CARRIAGE_KEYS]])
    page.table(["controller", "trial", "carriage",
                *[f"{label} {unit}".strip() for _, label, unit in CARRIAGE_KEYS]], rows)
    for r in runs:
        if r.gains:
            page.open_details(f"gains of {r.name} ({len(r.gains)})")
            page.table(["gain", "value"], [[k, Num(v)] for k, v in r.gains])
            page.close_details()
    return page

