"""Report of `feedtune batch` results: the study's groups (controller x trajectory x the other
group factors, statistics over plants and seeds) as tables and bar charts of the headline
metrics, the status of every group, and a table of every job."""

import math
import os
from dataclasses import dataclass

from ..page import Num, Page
from . import common

KIND = "batch"
SCHEMA_VERSIONS = (1,)
STAT_KEYS = ("mean", "worst", "p90")
HUE_FACTOR = "controllers"
# Axis labels for the study factors (scenarios/README.md, "Studies").
FACTOR_NOUNS = {"plants": "plant", "disturbances": "disturbance set", "trajectories": "trajectory",
                "sensors": "sensor", "controllers": "controller", "seeds": "seed"}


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
        jobs.append(Job(j.get("index", "integer").value, _labels(j), j.text("controller"), j.text("status"),
                        j.text("reason", ""), j.opt_num("end_time_s"),
                        common.headline(j.opt("metrics", "object"))))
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
