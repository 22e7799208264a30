"""Report of `trials` results: files written by the `feedtune trials` of earlier versions, whose
own gantry stack is gone (`feedtune trials` is now an alias of simulate and writes simulate
results). Such a file carries per-trial metrics only, no time series (results/README.md,
"Trials results (old)"). This module reads them into kinds/learning.py's records, which draws
the same learning curves and tables as for a simulate scenario with trials."""

import math
from dataclasses import dataclass

from ..page import Num, Page
from . import common, learning

KIND = "trials"
SCHEMA_VERSIONS = (1,)

# The old per-carriage fields, read into learning.Trial's channels and signals: s was the
# sliding variable (signal "sliding" of simulate results), Gamma the adaptive gain ("gamma").
CARRIAGE_KEYS = ("rms_error_um", "max_abs_error_um", "rms_sliding", "max_abs_sliding", "final_gamma_v")
# The old per-trial fields: the contour error of the end effector, energy and saturation.
TRIAL_KEYS = ("rms_contour_error_um", "max_abs_contour_error_um", "energy_mechanical_j", "command_energy_v2s",
              "saturation_time_s")


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    scenario: dict
    runs: list      # learning.LearningRun
    gains: dict     # run name -> [(gain, value)]


def _read_trial(node):
    node.expect("object")
    channels, signals = {}, {}
    for name, c in node.get("carriages", "object").members():
        c.expect("object")
        v = {k: c.opt_num(k) for k in CARRIAGE_KEYS}
        channels[name] = {"rms_error_um": v["rms_error_um"], "max_abs_error_um": v["max_abs_error_um"]}
        signals[name] = {"sliding": {"rms": v["rms_sliding"], "max_abs": v["max_abs_sliding"], "final": math.nan},
                         "gamma": {"rms": math.nan, "max_abs": math.nan, "final": v["final_gamma_v"]}}
    values = {k: math.nan for k, _, _ in learning.TRIAL_KEYS}
    values.update({k: node.opt_num(k) for k in TRIAL_KEYS})
    return learning.Trial(node.get("trial", "integer").value, node.text("status"), "", channels, signals, values)


def read(root, results_path, options):
    sc = root.get("scenario", "object")
    law = sc.opt("learning", "object")
    scenario = {"name": sc.text("name"), "description": sc.text("description", ""), "file": sc.text("file", ""),
                "trajectory": sc.text("trajectory", ""), "sample_time_s": sc.opt_num("sample_time_s"),
                "trials": sc.value.get("trials"),
                "learning": ", ".join(f"{k} {v}" for k, v in law.value.items()) if law else ""}
    runs, gains = [], {}
    for r in root.get("runs", "array").items():
        r.expect("object")
        name = r.text("controller")
        gains[name] = [(k, float(v.expect("number").value)) for k, v in r.get("gains", "object").members()] \
            if r.has("gains") else []
        learn = r.opt("learning", "bool")
        runs.append(learning.LearningRun(name, r.text("controller_type"), bool(learn and learn.value),
                                         [_read_trial(t) for t in r.get("trials", "array").items()]))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), scenario, runs, gains)


def write(model, out_dir, options):
    sc = model.scenario
    page = Page(f"feedtune report: {sc['name']} (trials)")
    with page.provenance("Scenario and context"):
        if sc["description"]:
            page.paragraph(sc["description"])
        page.keyvalues([("results file", model.results_path), ("kind", "trials"),
                        ("schema_version", model.schema_version), ("plant", "gantry"), ("scenario file", sc["file"]),
                        ("trajectory", sc["trajectory"]), ("sample time Ts [s]", sc["sample_time_s"]),
                        ("trials", sc["trials"]), ("learning", sc["learning"]), *model.context])
    page.note("These are results of the removed `feedtune trials` stack (paper 001's gantry): per-trial "
              "metrics only, no time series. Rerun the scenario with `feedtune simulate SCENARIO.json --log "
              "run.csv` for the gantry's path, yaw and time series.")
    learning.write_sections(page, model.runs, out_dir, options, path_point="the end effector")
    for r in model.runs:
        if model.gains.get(r.name):
            page.open_details(f"gains of {r.name} ({len(model.gains[r.name])})")
            page.table(["gain", "value"], [[k, Num(v)] for k, v in model.gains[r.name]])
            page.close_details()
    return page
