"""Report of `feedtune tune` results: the Pareto front of the two objectives with the knee, the
reference gains and the extreme points marked (three objectives: the three pairwise projections,
front points coloured by the objective left out), the hypervolume after each evaluation, the free
gains along the front, each run's best values, the job, the runs, and the failures by status
(README, "Reports"; the writer is tuner/tune_json.cpp, tuning_results_json).

Evaluations that did not simulate to the end (diverged, out of bounds, failed) have no
objectives: they are counted, not drawn. Evaluations that broke a constraint have objectives
and are drawn as grey crosses. The chosen points' scenario file (points_scenario_file, beside
the results) is copied into the report folder, with the command that runs it.
"""

import json
import math
import os
import shutil
from dataclasses import dataclass

import numpy as np

from ..page import Num, Page
from . import common

KIND = "tune"
SCHEMA_VERSIONS = (1,)

FEASIBLE = "feasible"
# Point names of /points, in the order shown, with their labels.
POINTS = (("reference", "reference gains"), ("knee", "knee"), ("most_accurate", "most accurate"),
          ("most_frugal", "most frugal"))
# With three objectives the results also name the third's best front point.
POINT_OBJECTIVE_2 = ("best_objective_2", "best objective 2")
OBJECTIVE_COUNTS = (2, 3)
# The three-objective figure's legend sits above its three panels, in this many columns.
LEGEND_COLUMNS = 4
# Metric name suffix -> unit (the toolkit's metric names end in their unit).
UNIT_SUFFIXES = (("_um", "µm"), ("_j", "J"), ("_s", "s"), ("_n", "N"))
EXAMPLE_REASONS = 3
# Search options that only some algorithms use (tuner/search.h): MLSL's local search, and the
# population of the evolutionary ones (0: NLopt's default).
MULTISTART = "mlsl"
POPULATION_ALGORITHMS = ("crs2", "isres", "esch")
# Runs that are not a scalarised problem along the front: no position t, no best value.
UNSCALARISED_ALGORITHMS = ("none", "random")
# Gains are shown to 6 significant digits: the front's neighbouring points differ in the 4th.
GAIN_DIGITS = 6


@dataclass
class FreeGain:
    name: str
    lower: float
    upper: float
    scale: str
    reference: float
    unit: str


@dataclass
class Objective:
    metric: str
    aggregate: str
    scale: str

    @property
    def unit(self):
        return metric_unit(self.metric)

    @property
    def label(self):
        info = common.HEADLINE_INFO.get(self.metric)
        name = info[0] if info else self.metric
        return f"{self.aggregate} {name}"

    @property
    def axis_label(self):
        return f"{self.label} [{self.unit}]" if self.unit else self.label


@dataclass
class Evaluation:
    number: int          # index in /evaluations (the archive)
    run: int
    index: int           # within its run
    x: list              # normalised free gains in [0, 1]
    gains: dict          # free gain name -> value
    status: str
    reason: str
    objectives: tuple    # (f0, f1[, f2]), NaN when not simulated to the end
    constraints: list
    completed_fraction: float
    wall_time_s: float

    @property
    def feasible(self):
        return self.status == FEASIBLE

    @property
    def has_objectives(self):
        return all(math.isfinite(v) for v in self.objectives)


@dataclass
class Point:
    name: str
    label: str
    evaluation: int
    objectives: tuple
    status: str
    gains: dict          # every gain of the controller


@dataclass
class Run:
    id: int
    role: str
    t: float
    algorithm: str
    budget: int
    evaluations: int
    best_value: float
    best_evaluation: int
    message: str
    position: tuple = ()  # three objectives: the subproblem's place on the triangle


@dataclass
class PointsScenario:
    file: str            # as the results name it (relative to their folder)
    path: str            # resolved
    exists: bool
    controllers: list    # names of the controllers it runs
    problem: str         # why it cannot be used, "" when it can


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    job: dict
    free_gains: list
    objectives: list
    constraints: list
    reference_gains: dict
    summary: dict
    reference_point: tuple
    hypervolume: float       # in the objectives' declared scale (log10 of log objectives)
    hypervolume_raw: float   # in objective units; NaN in results that predate it
    hypervolume_history: list
    front: list          # evaluation numbers, by objective 0
    points: dict         # name -> Point or None
    points_scenario: object
    runs: list
    evaluations: list

    @property
    def point_names(self):
        """(name, label) of the chosen points the results hold."""
        return POINTS + ((POINT_OBJECTIVE_2,) if len(self.objectives) == 3 else ())

    @property
    def input_files(self):
        s = self.points_scenario
        return [s.path] if s is not None and s.exists else []

    @property
    def run_by_id(self):
        return {r.id: r for r in self.runs}


def metric_unit(metric):
    for suffix, unit in UNIT_SUFFIXES:
        if metric.endswith(suffix):
            return unit
    return ""


def _number(node):
    """A number of an array, NaN for null (the writer stores non-finite values as null)."""
    return math.nan if node.value is None else float(node.expect("number").value)


def _numbers(node, count=None, what="values"):
    items = node.expect("array").items()
    if count is not None and len(items) != count:
        raise node.error(f"{len(items)} {what}: must be {count}")
    return [_number(v) for v in items]


def _gain_values(node):
    return {k: _number(v) for k, v in node.expect("object").members()}


def _read_job(root):
    job = root.get("job", "object")
    free = []
    for g in job.get("free_gains", "array").items():
        g.expect("object")
        scale = g.get("scale", "string")
        if scale.value not in ("linear", "log"):
            raise scale.error(f"got \"{scale.value}\": must be \"linear\" or \"log\"")
        free.append(FreeGain(g.text("name"), g.num("lower"), g.num("upper"), scale.value, g.num("reference"),
                             g.text("unit", "")))
    if not free:
        raise job.child("free_gains").error("no free gains: a tuning job tunes at least one")
    objectives = []
    for o in job.get("objectives", "array").items():
        o.expect("object")
        objectives.append(Objective(o.text("metric"), o.text("aggregate"), o.text("scale", "linear")))
    if len(objectives) not in OBJECTIVE_COUNTS:
        raise job.child("objectives").error(f"{len(objectives)} objectives: a tuning front has 2 or 3")
    constraints = []
    for c in job.get("constraints", "array").items():
        c.expect("object")
        constraints.append((c.text("metric"), c.text("aggregate"), c.num("max")))
    budget = job.get("budget", "object")
    search = job.get("search", "object")
    scenario_set = job.get("scenario_set", "object")
    scenarios = []
    for s in scenario_set.get("scenarios", "array").items():
        s.expect("object")
        scenarios.append((s.get("index", "integer").value, s.text("labels", "")))
    info = {
        "name": job.text("name"), "description": job.text("description", ""), "file": job.text("file", ""),
        "fingerprint": job.text("fingerprint", ""), "controller": job.text("controller"),
        "budget_evaluations": budget.get("evaluations", "integer").value,
        "budget_wall_time_s": budget.opt_num("wall_time_s"),
        "algorithm": search.text("algorithm"), "local_algorithm": search.text("local_algorithm", ""),
        "scalarization": search.text("scalarization", ""),
        "front_points": search.value.get("front_points"), "population": search.value.get("population"),
        "seed": job.get("seed", "integer").value,
        "scenario_set": scenario_set.text("name", ""), "scenario_set_file": scenario_set.text("file", ""),
        "scenarios": scenarios,
    }
    return info, free, objectives, constraints, _gain_values(job.get("reference_gains", "object"))


def _read_evaluation(number, node, free, run_ids, count):
    node.expect("object")
    run = node.get("run", "integer")
    if run.value not in run_ids:
        raise run.error(f"got {run.value}: not the id of a run in /runs")
    gains_node = node.get("gains", "object")
    gains = {g.name: gains_node.num(g.name) for g in free}
    return Evaluation(number, run.value, node.get("index", "integer").value,
                      _numbers(node.get("x", "array"), len(free), "normalised gains for the free gains"),
                      gains, node.text("status"), node.text("reason", ""),
                      tuple(_numbers(node.get("objectives", "array"), count, "objectives")),
                      _numbers(node.get("constraints", "array")), node.num("completed_fraction"),
                      node.opt_num("wall_time_s"))


def _evaluation_index(node, count):
    node.expect("integer")
    if not 0 <= node.value < count:
        raise node.error(f"got {node.value}: not an index of /evaluations (0..{count - 1})")
    return node.value


def _read_points(root, evaluations, count):
    block = root.get("points", "object")
    points = {}
    for name, label in POINTS + ((POINT_OBJECTIVE_2,) if count == 3 else ()):
        node = block.opt(name, "object")
        if node is None:
            if name not in block.value:
                raise block.error(f"missing key '{name}' (null when there is no such point)")
            points[name] = None
            continue
        index = _evaluation_index(node.get("evaluation", "integer"), len(evaluations))
        points[name] = Point(name, label, index,
                             tuple(_numbers(node.get("objectives", "array"), count, "objectives")),
                             node.text("status"), _gain_values(node.get("gains", "object")))
    return points


def _read_points_scenario(root, results_path):
    node = root.opt("points_scenario_file", "string")
    if node is None or not node.value:
        return None
    path = os.path.join(os.path.dirname(os.path.abspath(results_path)), node.value)
    if not os.path.isfile(path):
        return PointsScenario(node.value, path, False, [], "it is not there (moved or deleted)")
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        controllers = [c.get("name", "") for c in doc.get("controllers", []) if isinstance(c, dict)]
        problem = ""
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
        controllers, problem = [], f"it is not a scenario JSON ({e})"
    return PointsScenario(node.value, path, True, controllers, problem)


def read(root, results_path, options):
    job, free, objectives, constraints, reference_gains = _read_job(root)
    runs = []
    for r in root.get("runs", "array").items():
        r.expect("object")
        position = r.opt("position", "array")
        runs.append(Run(r.get("id", "integer").value, r.text("role"), r.opt_num("t"), r.text("algorithm"),
                        r.get("budget", "integer").value, r.get("evaluations", "integer").value,
                        r.num("best_value"), r.get("best_evaluation", "integer").value, r.text("message", ""),
                        tuple(_numbers(position, len(objectives), "coordinates")) if position is not None else ()))
    run_ids = {r.id for r in runs}
    evaluations = [_read_evaluation(i, e, free, run_ids, len(objectives))
                   for i, e in enumerate(root.get("evaluations", "array").items())]
    history_node = root.get("hypervolume_history", "array")
    history = [_number(v) for v in history_node.items()]
    if len(history) != len(evaluations):
        raise history_node.error(f"{len(history)} values for {len(evaluations)} evaluations: "
                                 "one per evaluation of /evaluations")
    front = []
    for node in root.get("front", "array").items():
        index = _evaluation_index(node, len(evaluations))
        if not evaluations[index].has_objectives:
            raise node.error(f"evaluation {index} (status {evaluations[index].status}) has no objectives: "
                             "a front point is a feasible evaluation")
        front.append(index)
    for r in runs:
        if r.best_evaluation >= len(evaluations):
            raise root.child("runs").child(runs.index(r)).child("best_evaluation").error(
                f"got {r.best_evaluation}: not an index of /evaluations (0..{len(evaluations) - 1})")
    ref_node = root.get("reference_point", "array")
    exhausted = root.opt("wall_time_exhausted", "bool")
    replayed = root.opt("replayed_count", "integer")
    summary = {
        "complete": root.get("complete", "bool").value,
        "wall_time_exhausted": bool(exhausted and exhausted.value),
        "wall_time_s": root.num("wall_time_s"),
        "evaluations_count": root.get("evaluations_count", "integer").value,
        "feasible_count": root.get("feasible_count", "integer").value,
        "replayed_count": replayed.value if replayed is not None else None,
        "evaluations_per_s": root.opt_num("evaluations_per_s"),
        "mean_evaluation_s": root.opt_num("mean_evaluation_s"),
    }
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), job, free, objectives,
                 constraints, reference_gains, summary, tuple(_numbers(ref_node, len(objectives), "coordinates")),
                 root.num("hypervolume"), root.opt_num("hypervolume_raw"), history, front,
                 _read_points(root, evaluations, len(objectives)),
                 _read_points_scenario(root, results_path), runs, evaluations)


# ---------------------------------------------------------------------------------------
# Figures


def _run_label(run):
    return f"run {run.id}: {run.role}"


def _run_colours(model):
    from .. import plots
    return {r.id: plots.COLORS[i % len(plots.COLORS)] for i, r in enumerate(model.runs)}


def _log_axis(objective, values):
    """Log axis for a log-scaled objective whose plotted values are all positive."""
    finite = [v for v in values if math.isfinite(v)]
    return objective.scale == "log" and bool(finite) and min(finite) > 0


def _status_counts(evaluations):
    counts = {}
    for e in evaluations:
        counts[e.status] = counts.get(e.status, 0) + 1
    return counts


def _scaled_unit(objective):
    """The objective's unit in its declared scale, where the hypervolume is measured."""
    unit = objective.unit or "1"
    return f"log10 {unit}" if objective.scale == "log" else unit


def _reference_text(model, digits=4):
    return "(" + ", ".join(f"{v:.{digits}g}" for v in model.reference_point) + ")"


def _projections_figure(model, out_dir, page):
    """Three objectives: the pairwise projections of objective space, every feasible evaluation
    grey, the front points coloured by the objective each panel leaves out, the chosen points
    marked."""
    from .. import plots
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize
    drawn = [e for e in model.evaluations if e.has_objectives]
    if not drawn:
        return False
    front = [model.evaluations[i] for i in model.front]
    feasible = [e for e in drawn if e.feasible]
    infeasible = [e for e in drawn if not e.feasible]
    objectives = model.objectives
    pairs = ((0, 1, 2), (0, 2, 1), (1, 2, 0))
    fig, axes = plt.subplots(1, 3, figsize=(plots.WIDTH_IN * 1.5, 5.6))
    for ax, (i, j, c) in zip(axes, pairs):
        xs = [e.objectives[i] for e in drawn]
        ys = [e.objectives[j] for e in drawn]
        logx, logy = _log_axis(objectives[i], xs), _log_axis(objectives[j], ys)
        if feasible:
            ax.scatter([e.objectives[i] for e in feasible], [e.objectives[j] for e in feasible], s=10,
                       color="#c7c7c7", zorder=1, label=f"feasible evaluations ({len(feasible)})")
        if infeasible:
            ax.scatter([e.objectives[i] for e in infeasible], [e.objectives[j] for e in infeasible], s=14,
                       marker="x", color="#8c8c8c", zorder=1, label=f"infeasible, drawn ({len(infeasible)})")
        if front:
            values = [e.objectives[c] for e in front]
            log_colour = _log_axis(objectives[c], values)
            lo, hi = min(values), max(values)
            norm = LogNorm(lo, hi) if log_colour and hi > lo else Normalize(lo, hi if hi > lo else lo + 1.0)
            sc = ax.scatter([e.objectives[i] for e in front], [e.objectives[j] for e in front], c=values,
                            cmap="viridis", norm=norm, s=24, edgecolors="black", linewidths=0.4, zorder=3,
                            label=f"front ({len(front)} points)")
            bar = fig.colorbar(sc, ax=ax, orientation="horizontal", pad=0.16, fraction=0.05)
            bar.set_label(objectives[c].axis_label + (" (log)" if log_colour else ""), fontsize=8)
        for name, label in model.point_names:
            p = model.points[name]
            if p is None or not all(math.isfinite(v) for v in p.objectives):
                continue
            style = dict(plots.MARK_STYLES.get(name, {"marker": "s", "color": "#ff7f0e", "markersize": 8}))
            ax.plot([p.objectives[i]], [p.objectives[j]], linestyle="none", markeredgecolor="black",
                    markeredgewidth=0.8, zorder=5, label=f"{label} (eval {p.evaluation})", **style)
        if logx:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(objectives[i].axis_label + (" (log)" if logx else ""))
        ax.set_ylabel(objectives[j].axis_label + (" (log)" if logy else ""))
        ax.set_title(f"objective {i} vs {j}, colour: objective {c}", loc="left", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.suptitle(f"{model.job['name']}: three objectives, pairwise projections", x=0.01, y=0.99, ha="left")
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(0.01, 0.95), fontsize=7.5,
               ncol=min(len(labels), LEGEND_COLUMNS))
    fig.tight_layout(rect=(0, 0, 1, 0.88))
    name = "tune_front.png"
    plots._save(fig, os.path.join(out_dir, name))
    page.figure(name, "Three objectives, all minimised, seen as the three pairwise projections of objective "
                      "space: every feasible evaluation grey (constraint breakers as crosses), the front points "
                      "(non-dominated in all three objectives, so many lie above others in a projection) "
                      "coloured by the objective the panel leaves out. Marked: the reference gains, the knee, "
                      "and each objective's best front point. Log axes and colour scales for log objectives.")
    return True


def _front_figure(model, out_dir, page):
    from .. import plots
    drawn = [e for e in model.evaluations if e.has_objectives]
    if not drawn:
        return False
    if len(model.objectives) == 3:
        return _projections_figure(model, out_dir, page)
    colours = _run_colours(model)
    groups = []
    for r in model.runs:
        pts = [e for e in drawn if e.run == r.id and e.feasible]
        if pts:
            groups.append(plots.PointGroup(f"{_run_label(r)} ({len(pts)})", colours[r.id],
                                           [e.objectives[0] for e in pts], [e.objectives[1] for e in pts]))
    infeasible = [e for e in drawn if not e.feasible]
    if infeasible:
        statuses = ", ".join(f"{s} {n}" for s, n in _status_counts(infeasible).items())
        groups.append(plots.PointGroup(f"infeasible, drawn ({statuses})", "#8c8c8c",
                                       [e.objectives[0] for e in infeasible],
                                       [e.objectives[1] for e in infeasible], marker="x"))
    undrawn = _status_counts([e for e in model.evaluations if not e.has_objectives])
    notes = [f"not drawn, no objectives: {s} {n}" for s, n in undrawn.items()]
    front = [model.evaluations[i].objectives for i in model.front]
    marks = []
    for name, label in POINTS:
        p = model.points[name]
        if p is not None and all(math.isfinite(v) for v in p.objectives):
            marks.append(plots.Mark(f"{label} (eval {p.evaluation})", p.objectives[0], p.objectives[1], name))
    ref = model.reference_point
    ref_ok = all(math.isfinite(v) for v in ref) and (model.front or any(e.feasible for e in model.evaluations))
    xs = [e.objectives[0] for e in drawn] + ([ref[0]] if ref_ok else [])
    ys = [e.objectives[1] for e in drawn] + ([ref[1]] if ref_ok else [])
    o0, o1 = model.objectives
    logx, logy = _log_axis(o0, xs), _log_axis(o1, ys)
    name = "tune_front.png"
    plots.objective_space(os.path.join(out_dir, name), f"{model.job['name']}: objective space and Pareto front",
                          o0.axis_label + (" (log)" if logx else ""), o1.axis_label + (" (log)" if logy else ""),
                          logx, logy, groups, front, marks, ref if ref_ok else None, notes,
                          empty_note="" if front else "no feasible evaluation: the front is empty")
    log_note = [o.label for o, on in ((o0, logx), (o1, logy)) if on]
    page.figure(name, "Every evaluation in objective space (both minimised): feasible ones coloured by run "
                      "(number of points in the legend), evaluations that broke a constraint as grey crosses; "
                      "evaluations that stopped before the end (diverged, out of bounds, failed) have no "
                      "objectives and are counted in the legend instead. The black staircase is the Pareto "
                      "front (the non-dominated feasible evaluations), the shaded area the hypervolume it "
                      "dominates up to the reference point (+). Marked: the reference gains, the knee, "
                      "the most accurate and the most frugal front points."
                      + (" Log axis (the job's scale) for " + " and ".join(log_note) + "." if log_note else ""))
    return True


def _hypervolume_figure(model, out_dir, page):
    from .. import plots
    history = np.asarray(model.hypervolume_history, dtype=float)
    if not np.any(history[np.isfinite(history)] > 0):
        return False
    colours = _run_colours(model)
    spans, start = [], 0
    for i in range(1, len(model.evaluations) + 1):
        if i == len(model.evaluations) or model.evaluations[i].run != model.evaluations[start].run:
            run = model.run_by_id[model.evaluations[start].run]
            spans.append((start, i - 1, _run_label(run), colours[run.id]))
            start = i
    name = "tune_hypervolume.png"
    plots.step_history(os.path.join(out_dir, name), "hypervolume after each evaluation",
                       np.arange(len(history)), history, "evaluation (archive order: by run, then within the run)",
                       "hypervolume [" + " × ".join(_scaled_unit(o) for o in model.objectives) + "]",
                       spans, f"final {model.hypervolume:.6g}")
    what = "area" if len(model.objectives) == 2 else "volume"
    page.figure(name, f"Hypervolume ({what} dominated by the feasible evaluations so far, bounded by the "
                      f"reference point {_reference_text(model)}, measured in the objectives' declared scale: "
                      "log10 of a log objective) "
                      "after each evaluation, in archive order; the bands are the runs. Runs of one phase "
                      "run in parallel, so archive order is not wall-clock order. A curve that is still "
                      "rising at the end says a larger budget would improve the front.")
    return True


def _gains_figure(model, out_dir, page):
    from .. import plots
    if not model.front:
        return False
    o0 = model.objectives[0]
    front = [model.evaluations[i] for i in model.front]
    f0 = [e.objectives[0] for e in front]
    logx = _log_axis(o0, f0)
    marks = []  # (kind, label, position on the front)
    for name, label in POINTS[1:]:
        p = model.points[name]
        if p is not None and p.evaluation in model.front:
            marks.append((name, label, model.front.index(p.evaluation)))
    panels = []
    for k, g in enumerate(model.free_gains):
        values = [e.gains[g.name] for e in front]
        panels.append(plots.GainPanel(f"{g.name} [{g.unit}]" if g.unit else g.name, values,
                                      g.scale == "log" and min(values) > 0 and g.lower > 0,
                                      g.reference, (g.lower, g.upper)))
    normalised = [(g.name, [e.x[k] for e in front]) for k, g in enumerate(model.free_gains)]
    name = "tune_front_gains.png"
    plots.gains_along_front(os.path.join(out_dir, name), "free gains along the Pareto front",
                            o0.axis_label + (" (log)" if logx else ""), logx, f0, panels, normalised, marks)
    along = (f"along the front {model.objectives[1].label} falls as it rises" if len(model.objectives) == 2
             else "with three objectives the others need not fall as it rises")
    page.figure(name, f"Each free gain of the front points against {o0.label} (left: most accurate; {along}), "
                      "with the reference gain (dashed) "
                      "and the bounds (dotted); log axes for log-scaled gains. The last panel has every gain "
                      "normalised to its bounds (0 lower, 1 upper, in the gain's scale): a gain pinned at "
                      "0 or 1 says the bound, not the trade-off, decides it.")
    return True


def _runs_figure(model, out_dir, options, page):
    from .. import plots
    from ..plots import Line, Panel
    feasible = [e for e in model.evaluations if e.feasible and e.has_objectives]
    if not feasible:
        return False
    colours = _run_colours(model)
    panels = []
    for k, o in enumerate(model.objectives):
        lines = []
        for r in model.runs:
            evals = [e for e in model.evaluations if e.run == r.id]
            if not any(e.feasible for e in evals):
                continue
            best, ys = math.inf, []
            for e in evals:
                if e.feasible and math.isfinite(e.objectives[k]):
                    best = min(best, e.objectives[k])
                ys.append(best if math.isfinite(best) else math.nan)
            lines.append(Line(np.array([e.index for e in evals], dtype=float), np.array(ys), _run_label(r),
                              {"color": colours[r.id], "drawstyle": "steps-post", "marker": "o",
                               "markersize": 3}))
        logy = _log_axis(o, [e.objectives[k] for e in feasible])
        panels.append(Panel(f"[{o.unit}]" if o.unit else "", lines, title=f"best so far: {o.label}", logy=logy))
    name = "tune_runs.png"
    plots.time_series(os.path.join(out_dir, name), "best feasible value so far, per run", panels,
                      options.max_points, xlabel="evaluation within the run", integer_x=True)
    page.figure(name, "Each run's best feasible value of each objective so far, against the evaluation "
                      "number within the run. Each run minimises its own scalarised problem (the anchors "
                      "one objective each, the others a point along the front), so a run may trade one "
                      "objective for the other; runs without a feasible evaluation are left out.")
    return True


# ---------------------------------------------------------------------------------------
# Page


def _job_notes(model, page):
    """What the reader must know before reading the front: an interrupted or timed-out job."""
    job, s = model.job, model.summary
    if not s["complete"]:
        page.note(f"The tuning was interrupted before its budget was spent: {len(model.evaluations)} of "
                  f"{job['budget_evaluations']} budgeted evaluations are in the results. The front, the "
                  "hypervolume and the chosen points are those of the evaluations made; "
                  "feedtune tune JOB.json --resume continues it from its checkpoint.")
    if s["wall_time_exhausted"]:
        page.note("The wall-time budget ran out: the runs stopped at machine-dependent points, so a rerun "
                  "does not reproduce these evaluations exactly.")


def _job_section(model, page):
    """The job's definition and context: the page's provenance section (shown last)."""
    job, s = model.job, model.summary
    with page.provenance("Tuning job and context"):
        if job["description"]:
            page.paragraph(job["description"])
        search = job["algorithm"] + (f" (local search {job['local_algorithm']})"
                                     if job["algorithm"] == MULTISTART and job["local_algorithm"] else "")
        budget = f"{job['budget_evaluations']} evaluations" + (
            f", {job['budget_wall_time_s']:g} s wall time" if job["budget_wall_time_s"] > 0 else "")
        page.keyvalues([("results file", model.results_path), ("kind", "tune"), ("schema_version", model.schema_version),
                        ("job", job["name"]), ("job file", job["file"]), ("fingerprint", job["fingerprint"]),
                        ("controller", job["controller"]), ("algorithm", search),
                        ("scalarisation", job["scalarization"]), ("front points (runs along the front)", job["front_points"]),
                        ("population", job["population"] if job["algorithm"] in POPULATION_ALGORITHMS else None),
                        ("budget", budget), ("seed", job["seed"]),
                        ("scenario set", f"{job['scenario_set']} ({len(job['scenarios'])} scenarios)"),
                        ("complete", s["complete"]), ("wall time [s]", s["wall_time_s"]),
                        ("evaluations", s["evaluations_count"]), ("feasible evaluations", s["feasible_count"]),
                        ("replayed from a checkpoint", s["replayed_count"]),
                        ("evaluations per second", s["evaluations_per_s"]),
                        ("mean evaluation time [s]", s["mean_evaluation_s"]), *model.context])
        page.heading("Free gains", 3)
        page.table(["gain", "unit", "lower", "upper", "scale", "reference"],
                   [[g.name, g.unit, Num(g.lower), Num(g.upper), g.scale, Num(g.reference, GAIN_DIGITS)]
                    for g in model.free_gains])
        fixed = [(k, v) for k, v in model.reference_gains.items() if k not in {g.name for g in model.free_gains}]
        if fixed:
            page.paragraph("Fixed at the reference: " + ", ".join(f"{k} = {v:.{GAIN_DIGITS}g}" for k, v in fixed) + ".",
                           "meta")
        page.heading("Objectives and constraints", 3)
        page.table(["", "metric", "aggregate over the scenarios", "unit", "scale"],
                   [[f"objective {k}", o.metric, o.aggregate, o.unit, o.scale] for k, o in enumerate(model.objectives)]
                   + [["constraint", f"{m} ≤ {limit:.6g}", a, metric_unit(m), ""] for m, a, limit in model.constraints])
        page.paragraph(("Both" if len(model.objectives) == 2 else "All three")
                       + " objectives are minimised. An evaluation is feasible when every scenario of the set "
                       "runs to the end and every constraint holds.", "meta")
        if job["scenarios"]:
            page.open_details(f"scenario set {job['scenario_set']}: {len(job['scenarios'])} scenarios")
            page.table(["index", "labels"], [[i, labels] for i, labels in job["scenarios"]])
            page.close_details()


def _marks_of(model):
    marks = {}
    for name, label in model.point_names:
        p = model.points[name]
        if p is not None:
            marks.setdefault(p.evaluation, []).append(label)
    return marks


def _dominates(a, b):
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def _front_section(model, out_dir, page):
    page.heading("Pareto front", 2, "front")
    objectives = model.objectives
    o0 = objectives[0]
    ref = model.points["reference"]
    if model.front:
        reference = ", ".join(f"{v:.6g} {o.unit}".rstrip() for v, o in zip(model.reference_point, objectives))
        raw = (f", {model.hypervolume_raw:.6g} in objective units" if math.isfinite(model.hypervolume_raw)
               else "")
        text = (f"{len(model.front)} front points out of {len(model.evaluations)} evaluations "
                f"({sum(e.feasible for e in model.evaluations)} feasible); hypervolume {model.hypervolume:.6g} "
                f"in the objectives' declared scale (log10 of a log objective){raw}, "
                f"against the reference point ({reference}).")
        if ref is not None and all(math.isfinite(v) for v in ref.objectives):
            better = sum(_dominates(model.evaluations[i].objectives, ref.objectives) for i in model.front)
            every = "both objectives" if len(objectives) == 2 else "no objective worse, one better"
            text += (f" {better} of the {len(model.front)} front points "
                     f"{'dominates' if better == 1 else 'dominate'} the reference gains ({every}).")
        page.paragraph(text)
    else:
        page.note(f"The front is empty: none of the {len(model.evaluations)} evaluations is feasible, so there "
                  "is no front, no knee and no chosen point. The failures below say why; widen the bounds, "
                  "relax the constraints or start from other reference gains.")
    _front_figure(model, out_dir, page)
    if not model.front:
        return
    marks = _marks_of(model)
    rows = []
    for i in model.front:
        e = model.evaluations[i]
        rows.append([i, ", ".join(marks.get(i, [])), _run_label(model.run_by_id[e.run]),
                     *[Num(f, GAIN_DIGITS) for f in e.objectives],
                     *[Num(e.gains[g.name], GAIN_DIGITS) for g in model.free_gains]])
    page.heading("Front points", 3)
    page.table(["evaluation", "marked", "run", *[o.axis_label for o in objectives],
                *[f"{g.name} [{g.unit}]" if g.unit else g.name for g in model.free_gains]], rows)
    if len(objectives) == 2:
        page.paragraph(f"Sorted by {o0.label}. The knee is the front point farthest from the line through the two "
                       "extreme points, after scaling each objective to [0, 1] over the front (in its declared "
                       "scale).", "meta")
    else:
        page.paragraph(f"Sorted by {o0.label}. The knee is the front point with the smallest sum of objectives "
                       "scaled to [0, 1] over the front (in their declared scale): the farthest below the plane "
                       "through the three extremes of the scaled box.", "meta")


def _points_section(model, out_dir, page):
    page.heading("Chosen points", 2, "points")
    shown = [(name, label, model.points[name]) for name, label in model.point_names]
    if all(p is None for _, _, p in shown):
        page.note("The results have no chosen points: the front is empty and the reference gains were not "
                  "evaluated.")
    else:
        names = []
        for _, _, p in shown:
            for k in (p.gains if p is not None else {}):
                if k not in names:
                    names.append(k)
        free = {g.name for g in model.free_gains}
        objectives = model.objectives
        rows, bad = [], []
        for _, label, p in shown:
            if p is None:
                rows.append([label, "none", "", *[""] * len(objectives), *[""] * len(names)])
                continue
            if p.status != FEASIBLE:
                bad.append(len(rows))
            rows.append([label, p.evaluation, p.status, *[Num(f, GAIN_DIGITS) for f in p.objectives],
                         *[Num(p.gains.get(k, math.nan), GAIN_DIGITS) for k in names]])
        page.table(["point", "evaluation", "status", *[o.axis_label for o in objectives],
                    *[k + (" (free)" if k in free else "") for k in names]], rows, bad)
        page.paragraph("Every gain of the controller (the free ones tuned, the others at the reference). "
                       "Most accurate: the front's best " + objectives[0].label + "; most frugal: its best "
                       + objectives[1].label
                       + ("; best objective 2: its best " + objectives[2].label if len(objectives) == 3 else "")
                       + ".", "meta")
    s = model.points_scenario
    page.heading("Run the chosen points", 3)
    if s is None:
        page.note("The results name no points scenario file (points_scenario_file).")
        return
    original = os.path.join(os.path.dirname(model.results_path), s.file)
    if not s.exists or s.problem:
        page.note(f"The points scenario file {original} named by points_scenario_file cannot be used: {s.problem}. "
                  "Rerun feedtune tune to write it again.")
        return
    copy = os.path.basename(s.file)
    shutil.copyfile(s.path, os.path.join(out_dir, copy))
    page.link_paragraph("The chosen points as one scenario (", copy,
                        f"{copy}, a copy of {original}", "), controllers "
                        + (", ".join(s.controllers) or "none") + ", on scenario 0 of the set. Run it with:")
    stem = os.path.splitext(original)[0]
    page.preformatted(f"feedtune simulate {original}\n"
                      f"feedtune simulate {original} -o {stem}_run.json --log {stem}_run.csv --log-every 10\n"
                      f"scripts/report {stem}_run.json     # time series and the path of each chosen point")


def _runs_section(model, out_dir, options, page):
    page.heading("Runs", 2, "runs")
    _runs_figure(model, out_dir, options, page)
    counts = {}
    for e in model.evaluations:
        made, ok = counts.get(e.run, (0, 0))
        counts[e.run] = (made + 1, ok + e.feasible)
    rows, bad = [], []
    for r in model.runs:
        made, ok = counts.get(r.id, (0, 0))
        if made and not ok:
            bad.append(len(rows))
        scalarised = r.algorithm not in UNSCALARISED_ALGORITHMS
        three = len(model.objectives) == 3
        if three:
            where = "(" + ", ".join(f"{v:.3g}" for v in r.position) + ")" if r.position else ""
        else:
            where = Num(r.t if scalarised else math.nan)
        rows.append([r.id, r.role, where, r.algorithm, r.budget, r.evaluations,
                     f"{ok} / {made}", Num(r.best_value if scalarised and r.best_evaluation >= 0 else math.nan),
                     r.best_evaluation if r.best_evaluation >= 0 else "none", r.message])
    three = len(model.objectives) == 3
    page.table(["run", "role", "position r on the triangle" if three else "t along the front", "algorithm",
                "budget", "evaluations", "feasible / in results",
                "best scalarised value", "best evaluation", "how it ended"], rows, bad)
    if three:
        page.paragraph("Run 0 evaluates the reference gains; the three anchors minimise one objective each; the "
                       "other runs minimise the job's scalarisation at a position r on the triangle r0 + r1 + r2 "
                       "= 1 (a small r_k favours objective k). Best scalarised value: of the run's own problem, "
                       "not comparable across runs.", "meta")
    else:
        page.paragraph("Run 0 evaluates the reference gains; the two anchors minimise one objective each; the other "
                       "runs minimise the job's scalarisation at position t along the front (0: objective 0's "
                       "anchor). Best scalarised value: of the run's own problem, not comparable across runs.",
                       "meta")


def _failures_section(model, page):
    page.heading("Failures", 2, "failures")
    bad = [e for e in model.evaluations if not e.feasible]
    if not model.evaluations:
        page.note("The results hold no evaluations.")
        return
    if not bad:
        page.paragraph(f"All {len(model.evaluations)} evaluations are feasible.")
        return
    rows = []
    for status, count in sorted(_status_counts(bad).items(), key=lambda kv: -kv[1]):
        reasons = []
        for e in bad:
            if e.status == status and e.reason and e.reason not in reasons:
                reasons.append(e.reason)
        examples = "; ".join(f"eval {next(e.number for e in bad if e.reason == r)}: {r}"
                             for r in reasons[:EXAMPLE_REASONS])
        fractions = [e.completed_fraction for e in bad if e.status == status and math.isfinite(e.completed_fraction)]
        rows.append([status, count, Num(float(np.mean(fractions)) if fractions else math.nan),
                     examples + (f" (and {len(reasons) - EXAMPLE_REASONS} other reasons)"
                                 if len(reasons) > EXAMPLE_REASONS else "")])
    page.table(["status", "evaluations", "mean completed fraction", "example reasons"], rows)
    page.paragraph(f"{len(bad)} of {len(model.evaluations)} evaluations are infeasible. constraint: simulated to "
                   "the end but a constraint broke (it has objectives); diverged, out_of_bounds: a scenario "
                   "stopped early (completed fraction: the share of the set's simulated time that ran); "
                   "failed: the controller rejected the gains or an objective was not finite.", "meta")


def _evaluations_table(model, page):
    page.heading("Evaluations", 2, "evaluations")
    page.open_details(f"all {len(model.evaluations)} evaluations")
    rows, bad = [], []
    for e in model.evaluations:
        if not e.feasible:
            bad.append(len(rows))
        rows.append([e.number, e.run, e.index, e.status, *[Num(f, GAIN_DIGITS) for f in e.objectives],
                     *[Num(e.gains[g.name], GAIN_DIGITS) for g in model.free_gains],
                     Num(e.completed_fraction), Num(e.wall_time_s), e.reason])
    page.table(["evaluation", "run", "index in run", "status", *[o.axis_label for o in model.objectives],
                *[g.name for g in model.free_gains], "completed fraction", "wall time s", "reason"], rows, bad)
    page.close_details()


def write(model, out_dir, options):
    page = Page(f"feedtune report: {model.job['name']} (tune)")
    _job_notes(model, page)
    _job_section(model, page)
    _front_section(model, out_dir, page)
    _points_section(model, out_dir, page)
    page.heading("Hypervolume", 2, "hypervolume")
    if not _hypervolume_figure(model, out_dir, page):
        if any(e.feasible for e in model.evaluations):
            page.note("The hypervolume stayed 0: no feasible evaluation is better than the reference point "
                      f"{_reference_text(model, 6)} in every objective.")
        else:
            page.note("The hypervolume stayed 0: no evaluation is feasible.")
    page.heading("Gains along the front", 2, "gains")
    if not _gains_figure(model, out_dir, page):
        page.note("The front is empty: there are no gains along it.")
    _runs_section(model, out_dir, options, page)
    _failures_section(model, page)
    _evaluations_table(model, page)
    return page
