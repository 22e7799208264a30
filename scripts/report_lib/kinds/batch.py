"""Report of `feedtune batch` results: robustness per plant first (per controller x plant x
disturbance set, the spread and worst case of the key metrics over the other factors, and the
jobs that did not complete), then the study's groups (controller x trajectory x the other
group factors, statistics over plants and seeds) as tables and bar charts of the headline
metrics, the status of every group, and a table of every job."""

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..page import Num, Nums, Page
from . import common

KIND = "batch"
SCHEMA_VERSIONS = (1,)
STAT_KEYS = ("mean", "worst", "p90")
HUE_FACTOR = "controllers"
# Axis labels for the study factors (scenarios/README.md, "Studies").
FACTOR_NOUNS = {"plants": "plant", "disturbances": "disturbance set", "trajectories": "trajectory",
                "sensors": "sensor", "controllers": "controller", "seeds": "seed"}
# Robustness per plant: one cell per combination of these factors (those the study has), the
# spread over its other factors (trajectories, sensors, seeds). Key metrics, (key, label,
# unit), larger worse: the contour error, the tracking error, the energy and the chattering
# (the force's power above the scenario's chatter_cutoff_hz, results/README.md "Spectra").
ROBUSTNESS_FACTORS = ("controllers", "plants", "disturbances")
ROBUSTNESS_METRICS = (
    ("rms_contour_error_um", "RMS contour error", "µm"),
    ("max_abs_error_um", "max |e| (worst axis)", "µm"),
    ("energy_net_j", "net energy (sum of axes)", "J"),
    ("chatter_band_power_n2", "chattering band power (worst axis)", "N²"),
)
ROBUSTNESS_SHORT = {"rms_contour_error_um": "contour rms µm", "max_abs_error_um": "max |e| µm",
                    "energy_net_j": "net energy J", "chatter_band_power_n2": "chatter N²"}
COMPLETED = "completed"


@dataclass
class Group:
    labels: dict
    jobs: int
    feasible: int
    statuses: dict
    stats: dict  # metric -> {"mean", "worst", "p90"}


@dataclass
class Job:
    index: int
    labels: dict
    controller: str
    status: str
    reason: str
    end_time_s: float
    headline: dict
    values: dict = field(default_factory=dict)  # ROBUSTNESS_METRICS


@dataclass
class Cell:
    """Robustness per plant: the jobs of one combination of ROBUSTNESS_FACTORS."""
    labels: dict
    jobs: list     # Job
    statuses: dict

    def values(self, key):
        """(values, jobs) of the completed jobs with a finite `key` (the others have no metrics
        to trust)."""
        done = [j for j in self.jobs if j.status == COMPLETED and math.isfinite(j.values[key])]
        return [j.values[key] for j in done], done

    @property
    def bad(self):
        return sum(n for s, n in self.statuses.items() if s != COMPLETED)


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    study: dict
    complete: bool
    finished_jobs: int
    groups: list
    jobs: list  # Job, or None for a job not run (interrupted study)


def _labels(node):
    return {k: v.expect("string").value for k, v in node.get("labels", "object").members()}


def _strings(node, key):
    return [v.expect("string").value for v in node.get(key, "array").items()]


def read(root, results_path, options):
    st = root.get("study", "object")
    study = {"name": st.text("name"), "file": st.text("file", ""), "fingerprint": st.text("fingerprint", ""),
             "factors": _strings(st, "factors"), "group_factors": _strings(st, "group_factors"),
             "jobs": st.get("jobs", "integer").value}
    groups = []
    for g in root.get("groups", "array").items():
        g.expect("object")
        statuses = {k: v.expect("integer").value for k, v in g.get("statuses", "object").members()}
        stats = {}
        for metric, s in g.get("stats", "object").members():
            s.expect("object")
            stats[metric] = {k: s.num(k) for k in STAT_KEYS}
        groups.append(Group(_labels(g), g.get("jobs", "integer").value, g.get("feasible", "integer").value,
                            statuses, stats))
    jobs = []
    for j in root.get("jobs", "array").items():
        if j.value is None:
            jobs.append(None)
            continue
        j.expect("object")
        metrics = j.opt("metrics", "object")
        head = common.headline(metrics)
        jobs.append(Job(j.get("index", "integer").value, _labels(j), j.text("controller"), j.text("status"),
                        j.text("reason", ""), j.opt_num("end_time_s"), head,
                        {k: head[k] if k in head else common.worst_axis(metrics, k)
                         for k, _, _ in ROBUSTNESS_METRICS}))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), study,
                 root.get("complete", "bool").value, root.get("finished_jobs", "integer").value, groups, jobs)


def _layout(model):
    """Splits the group factors into the bar charts' hue (controllers) and categories (the
    rest), leaving out factors with one value in every group (named in a note instead)."""
    factors = [f for f in model.study["group_factors"] if any(f in g.labels for g in model.groups)]
    constant = {}
    varying = []
    for f in factors:
        values = {g.labels.get(f, "") for g in model.groups}
        if len(values) == 1:
            constant[f] = values.pop()
        else:
            varying.append(f)
    hue_factor = HUE_FACTOR if HUE_FACTOR in varying else None
    category_factors = [f for f in varying if f != hue_factor]

    def category(g):
        return " / ".join(g.labels.get(f, "") for f in category_factors) or "all"

    def hue(g):
        return g.labels.get(hue_factor, "") if hue_factor else constant.get(HUE_FACTOR, "all")

    categories, hues = [], []
    for g in model.groups:
        if category(g) not in categories:
            categories.append(category(g))
        if hue(g) not in hues:
            hues.append(hue(g))
    return categories, hues, category, hue, category_factors, constant


def robustness_cells(model):
    """(cell factors, spread factors, cells): the jobs that ran, by their labels of the
    ROBUSTNESS_FACTORS the study has, in job order; the spread factors are the study's others
    (a job not run, null in an interrupted study, has no labels and is in no cell)."""
    factors = [f for f in ROBUSTNESS_FACTORS if f in model.study["factors"]]
    spread = [f for f in model.study["factors"] if f not in factors]
    cells = {}
    for j in model.jobs:
        if j is None:
            continue
        key = tuple(j.labels.get(f, "") for f in factors)
        cell = cells.setdefault(key, Cell(dict(zip(factors, key)), [], {}))
        cell.jobs.append(j)
        cell.statuses[j.status] = cell.statuses.get(j.status, 0) + 1
    return factors, spread, list(cells.values())


def _robustness_section(model, out_dir, page):
    from .. import plots
    page.heading("Robustness per plant", 2, "robustness")
    factors, spread, cells = robustness_cells(model)
    if not cells:
        page.note("No job has run: there is nothing to show per plant.")
        return
    ran = [j for j in model.jobs if j is not None]
    varying = [f for f in factors if len({c.labels[f] for c in cells}) > 1]
    spread = [f for f in spread if len({j.labels.get(f, "") for j in ran}) > 1]
    category_factors = [f for f in factors if f != HUE_FACTOR and f in varying]

    def category(c):
        return " / ".join(c.labels[f] for f in category_factors) or "all"

    def hue(c):
        return c.labels.get(HUE_FACTOR, "all")

    categories, hues = [], []
    for c in cells:
        if category(c) not in categories:
            categories.append(category(c))
        if hue(c) not in hues:
            hues.append(hue(c))
    by_cell = {(category(c), hue(c)): c for c in cells}
    over = " × ".join(FACTOR_NOUNS.get(f, f) for f in spread) or "nothing else (one job each)"
    page.paragraph(
        "One cell per " + " × ".join(FACTOR_NOUNS.get(f, f) for f in factors) + " (" + str(len(cells))
        + " cells): the smallest, median and worst (largest) value of each key metric over the cell's "
        f"completed jobs, which differ in {over}. Jobs that did not complete (diverged, out_of_bounds, "
        "failed) are counted, not in the statistics; highlighted rows have some.", "meta")
    drawn = [m for m in ROBUSTNESS_METRICS if any(c.values(m[0])[0] for c in cells)]
    if drawn:
        panels = [plots.RangePanel(f"{label} [{unit}]",
                                   [[by_cell[(cat, h)].values(key)[0] if (cat, h) in by_cell else []
                                     for cat in categories] for h in hues])
                  for key, label, unit in drawn]
        bad = [[by_cell[(cat, h)].bad if (cat, h) in by_cell else 0 for cat in categories] for h in hues]
        plots.range_plot(os.path.join(out_dir, "batch_robustness.png"), "robustness per plant", categories,
                         hues, panels, bad, xlabel=" / ".join(FACTOR_NOUNS.get(f, f) for f in category_factors),
                         hue_title="controller" if HUE_FACTOR in varying else "")
        page.figure("batch_robustness.png",
                    "Per " + (" / ".join(FACTOR_NOUNS.get(f, f) for f in category_factors) or "cell")
                    + " and controller (colour): the range of each key metric over the cell's completed jobs "
                    "(every job a dot), the median (—) and the worst (▼); ✗ counts the jobs that did not "
                    "complete, n/a where none did. " + ", ".join(f"{label} [{unit}]" for _, label, unit in drawn)
                    + f"; a panel is on a log scale when its values span more than {plots.RANGE_LOG_SPREAD:g}×.")
    rows, bad_rows = [], []
    for c in cells:
        if c.bad:
            bad_rows.append(len(rows))
        others = [f"{n} {s}" for s, n in c.statuses.items() if s != COMPLETED]
        row = [*[c.labels[f] for f in factors], f"{c.statuses.get(COMPLETED, 0)} / {len(c.jobs)}",
               ", ".join(others) or "none"]
        worst_job = ""
        for key, _, _ in ROBUSTNESS_METRICS:
            vals, done = c.values(key)
            row.append(Nums([min(vals), float(np.median(vals)), max(vals)] if vals else [math.nan] * 3))
            if key == ROBUSTNESS_METRICS[0][0] and vals:
                j = done[int(np.argmax(vals))]
                worst_job = f"job {j.index}" + (": " + " / ".join(j.labels.get(f, "") for f in spread)
                                                if spread else "")
        rows.append(row + [worst_job])
    page.table([*[FACTOR_NOUNS.get(f, f) for f in factors], "completed / jobs", "did not complete",
                *[f"{ROBUSTNESS_SHORT[k]}: min / median / worst" for k, _, _ in ROBUSTNESS_METRICS],
                "worst contour rms at"], rows, bad_rows)


def write(model, out_dir, options):
    from .. import plots  # matplotlib, imported only to draw (bad input is refused faster)
    study = model.study
    page = Page(f"feedtune report: {study['name']} (batch)")

    with page.provenance("Study and context"):
        page.keyvalues([("results file", model.results_path), ("kind", "batch"),
                        ("schema_version", model.schema_version), ("study file", study["file"]),
                        ("fingerprint", study["fingerprint"]), ("factors", ", ".join(study["factors"])),
                        ("group factors", ", ".join(study["group_factors"])), ("jobs", study["jobs"]),
                        ("finished jobs", model.finished_jobs), ("complete", model.complete), *model.context])
    if not model.complete:
        page.note(f"The study was interrupted: {model.finished_jobs} of {study['jobs']} jobs finished. "
                  "The statistics cover the finished jobs only; feedtune batch --resume completes it.")
    page.note("Batch results carry no time series (only each job's metrics), so this report has tables "
              "and bar charts. Each job's record holds its whole scenario document: save jobs[i].scenario "
              "to a file and run feedtune simulate on it with --log for that job's time series.")

    _robustness_section(model, out_dir, page)

    page.heading("Groups compared", 2, "groups")
    if not model.groups:
        page.note("The results file has no groups.")
        return page
    categories, hues, category, hue, category_factors, constant = _layout(model)
    by_cell = {(category(g), hue(g)): g for g in model.groups}
    const_text = ", ".join(f"{f} = {v}" for f, v in constant.items() if f != HUE_FACTOR)
    page.paragraph(
        f"Each group is one combination of {', '.join(study['group_factors'])}; its statistics are over the "
        "other factors (plants, seeds) and over feasible (completed) jobs only. Bars: mean; ▼ worst (largest); "
        "— 90th percentile. Categories: " + (" / ".join(category_factors) or "one") + "; colours: "
        + (HUE_FACTOR if HUE_FACTOR not in constant else "the one controller")
        + (f". Same in every group: {const_text}." if const_text else "."), "meta")

    metrics = [m for m in common.HEADLINE if any(m[0] in g.stats for g in model.groups)]
    metrics += [(k, k, "") for g in model.groups for k in g.stats
                if k not in common.HEADLINE_INFO and k not in [m[0] for m in metrics]]
    for key, label, unit in metrics:
        def table(stat, key=key):
            rows = []
            for h in hues:
                row = []
                for c in categories:
                    g = by_cell.get((c, h))
                    s = g.stats.get(key) if g else None
                    row.append(s[stat] if s else math.nan)
                rows.append(row)
            return rows
        means = table("mean")
        missing = any(not math.isfinite(v) for row in means for v in row)
        name = f"batch_{key}.png"
        plots.grouped_bars(os.path.join(out_dir, name), f"{label} by group", categories, hues, means,
                           f"{label} [{unit}]" if unit else label, worst=table("worst"), p90=table("p90"),
                           missing_note="n/a: no feasible job in that group (or no such group)" if missing else "",
                           xlabel=" / ".join(FACTOR_NOUNS.get(f, f) for f in category_factors),
                           hue_title="controller" if HUE_FACTOR not in constant else "")
        page.figure(name, f"{label} [{unit}]: mean over each group's feasible jobs (bars), worst (▼) and "
                          "90th percentile (—), per controller and " + (" / ".join(category_factors) or "group") + ".")

    statuses = []
    for g in model.groups:
        for s in g.statuses:
            if s not in statuses:
                statuses.append(s)
    not_run = [g.jobs - sum(g.statuses.values()) for g in model.groups]
    if any(not_run):
        statuses.append("not run")
    names = [" / ".join(v for v in (category(g), hue(g)) if v) for g in model.groups]
    counts = [[g.statuses.get(s, 0) if s != "not run" else not_run[i] for i, g in enumerate(model.groups)]
              for s in statuses]
    plots.status_bars(os.path.join(out_dir, "batch_status.png"), "job status by group", names, statuses, counts)
    page.figure("batch_status.png", "Number of jobs per group by status (completed jobs are the feasible "
                                    "ones the statistics use).")

    factor_cols = [f for f in study["group_factors"]]
    header = [*factor_cols, "ok / jobs", "statuses"]
    for stat, title in (("mean", "Group means"), ("worst", "Group worst values"), ("p90", "Group 90th percentiles")):
        if stat != "mean":
            page.open_details(title)
        else:
            page.heading(title, 3)
        rows, bad = [], []
        for i, g in enumerate(model.groups):
            if g.feasible < g.jobs:
                bad.append(i)
            rows.append([*[g.labels.get(f, "") for f in factor_cols], f"{g.feasible} / {g.jobs}",
                         ", ".join(f"{k} {v}" for k, v in g.statuses.items()),
                         *[Num(g.stats[k][stat]) if k in g.stats else Num(math.nan) for k, _, _ in metrics]])
        page.table(header + [f"{lbl} {unit}" for _, lbl, unit in metrics], rows, bad)
        if stat != "mean":
            page.close_details()

    page.heading("Jobs", 2, "jobs")
    page.open_details(f"all {len(model.jobs)} jobs")
    rows, bad = [], []
    for i, j in enumerate(model.jobs):
        if j is None:
            bad.append(len(rows))
            rows.append([i, *[""] * len(study["factors"]), "not run", "", *[""] * len(common.HEADLINE)])
            continue
        if j.status != "completed":
            bad.append(len(rows))
        rows.append([j.index, *[j.labels.get(f, "") for f in study["factors"]], j.status, j.reason,
                     *[Num(j.headline[k]) for k, _, _ in common.HEADLINE]])
    page.table(["index", *study["factors"], "status", "reason",
                *[f"{lbl} {unit}" for _, lbl, unit in common.HEADLINE]], rows, bad)
    page.close_details()
    return page
