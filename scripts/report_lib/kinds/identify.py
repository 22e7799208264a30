"""Report of `feedtune identify` results: measured against simulated position on the validation
data (the results' validation log, a CSV beside them), the residuals (time series, histogram,
autocorrelation with the Ljung-Box test), the parameters with their intervals (a forest chart
relative to the estimate, a table with estimate, standard errors, interval and units), the
correlation matrices, the fit percentages and Ceres' reports (README, "System identification";
results/README.md, "Identification results")."""

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num, Page
from ..timeseries import ValidationSeries, load_validation_log
from . import common

KIND = "identify"
SCHEMA_VERSIONS = (1,)

M_TO_MM = 1e3
M_TO_UM = 1e6

# Parameters the toolkit identifies (src/identification/axis_model.h): name -> (label, unit).
PARAMETER_INFO = {
    "mass_kg": ("mass m", "kg"),
    "viscous_n_s_per_m": ("viscous c", "N s/m"),
    "coulomb_n": ("Coulomb L", "N"),
    "bias_n": ("bias d", "N"),
    "stribeck_n": ("Stribeck S", "N"),
}
ESTIMATOR_LABELS = {"equation_error": "equation error", "simulation_error": "simulation error"}
MEASURED_STYLE = {"linewidth": 1.6}
SIMULATED_STYLE = {"color": "black", "linestyle": "--", "linewidth": 0.9}
# Fit percentages of good models differ in the third decimal (feedtune identify prints 6 digits).
FIT_DIGITS = 6
# The autocorrelation band of a white residual: +-1.96 / sqrt(n) holds 95% of its lags.
WHITE_BAND_Z = 1.96


@dataclass
class Parameter:
    name: str
    label: str
    unit: str
    value: float
    standard_error: float
    standard_error_white: float
    lower: float
    upper: float
    fixed: bool


@dataclass
class Fit:
    log: int
    file: str
    held_out: bool
    samples: int
    fit_percent: float
    rms_error_um: float


@dataclass
class AxisResult:
    axis: str
    parameters: list
    correlation_names: list
    correlation: object  # np.ndarray or None (not available)
    covariance: dict
    fits: list
    residual: dict
    whiteness: dict
    solver: dict
    wall_time_s: float


@dataclass
class EstimatorResult:
    name: str
    wall_time_s: float
    axes: list

    @property
    def label(self):
        return ESTIMATOR_LABELS.get(self.name, self.name)


@dataclass
class LogInfo:
    file: str
    role: str
    samples: int
    sample_time_s: float
    duration_s: float
    axes: list


@dataclass
class Validation:
    file: str           # as the results name it (relative to their folder)
    path: str           # resolved
    estimator: str
    held_out: bool
    logs: list          # [(log index, file, axes, samples, every)]
    series: dict        # (log index, axis) -> ValidationSeries


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    logs: list
    options: dict
    equation: str
    friction: str
    notes: list
    selected: str
    estimators: list
    plant: dict
    disturbances: list
    validation: object = None

    @property
    def input_files(self):
        return [self.validation.path] if self.validation is not None else []

    @property
    def selected_result(self):
        return next(e for e in self.estimators if e.name == self.selected)

    @property
    def axes(self):
        return [a.axis for a in self.estimators[0].axes] if self.estimators else []


def _count(value):
    """A count read as a number (NaN when absent) shown as an integer."""
    return int(value) if math.isfinite(value) else value


def _strings(node):
    return [v.expect("string").value for v in node.expect("array").items()]


def _read_parameters(node):
    params = []
    for name, p in node.get("parameters", "object").members():
        p.expect("object")
        label, unit = PARAMETER_INFO.get(name, (name, ""))
        fixed = p.opt("fixed", "bool")
        params.append(Parameter(name, label, unit, p.num("value"), p.num("standard_error"),
                                p.opt_num("standard_error_white"), p.num("lower"), p.num("upper"),
                                bool(fixed and fixed.value)))
    if not params:
        raise node.child("parameters").error("no parameters")
    return params


def _read_correlation(node, names):
    corr = node.get("correlation", "object")
    labels = _strings(corr.get("parameters", "array"))
    rows = corr.get("matrix", "array").items()
    if not rows:
        return labels, None  # the covariance was not available
    if len(rows) != len(labels):
        raise corr.child("matrix").error(f"{len(rows)} rows for {len(labels)} parameters: must be square")
    matrix = []
    for r in rows:
        cells = r.expect("array").items()
        if len(cells) != len(labels):
            raise r.error(f"{len(cells)} entries for {len(labels)} parameters: must be square")
        matrix.append([math.nan if c.value is None else float(c.expect("number").value) for c in cells])
    unknown = [n for n in labels if n not in names]
    if unknown:
        raise corr.child("parameters").error(f"names {unknown[0]}, which is not among the parameters")
    return labels, np.array(matrix)


def _read_axis(node, log_files):
    node.expect("object")
    params = _read_parameters(node)
    labels, matrix = _read_correlation(node, {p.name for p in params})
    cov = node.get("covariance", "object")
    covariance = {"available": cov.get("available", "bool").value, "message": cov.text("message", ""),
                  "blocks": cov.opt_num("blocks"), "block_length_samples": cov.opt_num("block_length_samples"),
                  "t_quantile": cov.opt_num("t_quantile")}
    fits = []
    for i, f in enumerate(node.get("fit", "array").items()):
        f.expect("object")
        fits.append(Fit(i, f.text("file"), f.get("held_out", "bool").value, f.get("samples", "integer").value,
                        f.num("fit_percent"), f.num("rms_error_um")))
    if len(fits) != len(log_files):
        raise node.child("fit").error(f"{len(fits)} fits for {len(log_files)} logs: one per log of /logs")
    res = node.get("residual", "object")
    residual = {"unit": res.text("unit"), "rms": res.num("rms"), "noise_scale": res.opt_num("noise_scale"),
                "samples": res.opt_num("samples"), "segments": res.opt_num("segments")}
    w = node.get("whiteness", "object")
    whiteness = {"lags": w.get("lags", "integer").value,
                 "stride": w.get("lag_stride_samples", "integer").value,
                 "samples": w.get("samples", "integer").value,
                 "q": w.num("q_statistic"), "p": w.num("p_value"),
                 "white": w.get("white_at_5_percent", "bool").value,
                 "autocorrelation": np.array([math.nan if v.value is None else float(v.expect("number").value)
                                              for v in w.get("autocorrelation", "array").items()])}
    s = node.get("solver", "object")
    solver = {"brief_report": s.text("brief_report"), "termination": s.text("termination"),
              "message": s.text("message", ""), "converged": s.get("converged", "bool").value,
              "usable": s.get("usable", "bool").value if s.has("usable") else True,
              "iterations": s.get("iterations", "integer").value,
              "initial_cost": s.opt_num("initial_cost"), "final_cost": s.opt_num("final_cost")}
    return AxisResult(node.text("axis"), params, labels, matrix, covariance, fits, residual, whiteness,
                      solver, node.opt_num("wall_time_s"))


def _read_validation(root, results_dir, logs, estimators):
    file_node = root.opt("validation_log_file", "string")
    if file_node is None:
        return None
    block = root.get("validation_log", "object")
    estimator = block.get("estimator", "string")
    if estimator.value not in [e.name for e in estimators]:
        raise estimator.error(f"got \"{estimator.value}\": not one of the estimators in /estimators")
    entries = []
    for e in block.get("logs", "array").items():
        e.expect("object")
        index = e.get("log", "integer")
        if not 0 <= index.value < len(logs):
            raise index.error(f"got {index.value}: not an index of /logs (0..{len(logs) - 1})")
        entries.append((index.value, e.text("file"), _strings(e.get("axes", "array")),
                        e.get("samples", "integer").value, e.get("every", "integer").value,
                        e.get("rows", "integer").value))
    path = os.path.join(results_dir, file_node.value)
    series = load_validation_log(path, file_node)
    expected = set()
    for index, _, axes, _, _, rows in entries:
        for a in axes:
            expected.add((index, a))
            got = series.setdefault((index, a), ValidationSeries(index, a, []))
            n = len(got)
            if n != rows:
                raise file_node.error(f"validation log {path}: {n} rows for log {index}, axis {a}; "
                                      f"/validation_log says {rows}: the file belongs to other results")
    extra = sorted(set(series) - expected)
    if extra:
        raise file_node.error(f"validation log {path}: rows for log {extra[0][0]}, axis {extra[0][1]}, "
                              "which /validation_log/logs does not list: the file belongs to other results")
    return Validation(file_node.value, path, estimator.value, block.get("held_out", "bool").value,
                      [t[:5] for t in entries], series)


def read(root, results_path, options):
    logs = []
    for n in root.get("logs", "array").items():
        n.expect("object")
        logs.append(LogInfo(n.text("file"), n.text("role"), n.get("samples", "integer").value,
                            n.num("sample_time_s"), n.num("duration_s"), _strings(n.get("axes", "array"))))
    if not logs:
        raise root.child("logs").error("no logs: identification results name at least one")
    opts = root.get("options", "object")
    eq = opts.opt("equation_error", "object")
    sim = opts.opt("simulation_error", "object")
    option_pairs = {"loss": opts.text("loss", ""), "confidence": opts.num("confidence"),
                    "equation error filter [Hz]": eq.opt_num("filter_cutoff_hz") if eq else math.nan,
                    "equation error min speed [m/s]": eq.opt_num("min_speed_m_per_s") if eq else math.nan,
                    "simulation error segment [s]": sim.opt_num("segment_s") if sim else math.nan,
                    "simulation error RK4 substeps": sim.value.get("substeps") if sim else None,
                    "Ljung-Box lags": opts.value.get("whiteness_lags"), "Ceres threads": opts.value.get("threads")}
    model = root.get("model", "object")
    friction = model.get("friction", "object")
    friction_text = friction.text("shape") + (
        f", v_s = {friction.opt_num('velocity_scale_m_per_s'):g} m/s (fixed)"
        if friction.has("velocity_scale_m_per_s") else "")
    estimators = []
    for e in root.get("estimators", "array").items():
        e.expect("object")
        axes = [_read_axis(a, logs) for a in e.get("axes", "array").items()]
        if not axes:
            raise e.child("axes").error("no axes")
        estimators.append(EstimatorResult(e.text("estimator"), e.opt_num("wall_time_s"), axes))
    if not estimators:
        raise root.child("estimators").error("no estimators")
    names = [a.axis for a in estimators[0].axes]
    for i, e in enumerate(estimators[1:], start=1):
        if [a.axis for a in e.axes] != names:
            raise root.child("estimators").child(i).child("axes").error(
                f"axes {[a.axis for a in e.axes]} differ from those of /estimators/0 ({names})")
    selected = root.get("selected_estimator", "string")
    if selected.value not in [e.name for e in estimators]:
        raise selected.error(f"got \"{selected.value}\": not one of the estimators in /estimators")
    results_dir = os.path.dirname(os.path.abspath(results_path))
    validation = _read_validation(root, results_dir, logs, estimators)
    plant = root.get("plant", "object").value
    disturbances = root.get("disturbances", "array").value
    notes = _strings(root.get("notes", "array"))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), logs, option_pairs,
                 model.text("equation"), friction_text, notes, selected.value, estimators, plant,
                 disturbances, validation)


# ---------------------------------------------------------------------------------------
# Figures


def _validation_figures(model, out_dir, options, page):
    from .. import plots
    from ..plots import Line, Panel
    v = model.validation
    mp = options.max_points
    result = next(e for e in model.estimators if e.name == v.estimator)
    for index, file, axes, samples, every in v.logs:
        stem = f"log{index}"
        kept = len(v.series[(index, axes[0])]) if axes else 0
        where = (f"{file} ({model.logs[index].role}, {samples} samples"
                 + (f", every {every}th kept in the validation log: {kept} rows" if every > 1 else "") + ")")
        fits = {a.axis: a.fits[index] for a in result.axes}
        colours = {a: plots.COLORS[i % len(plots.COLORS)] for i, a in enumerate(axes)}
        series = [(a, v.series[(index, a)]) for a in axes]
        plottable = all(len(s) >= 2 for _, s in series)
        if not plottable:
            page.note(f"{where}: fewer than two samples, nothing to plot.")
            continue
        name = f"validation_{stem}_position.png"
        plots.time_series(os.path.join(out_dir, name), f"{file}: measured and simulated position", [
            Panel(f"{a} [mm]", [Line(s.t, s.measured * M_TO_MM, f"measured {a}",
                                     {"color": colours[a], **MEASURED_STYLE}),
                                Line(s.t, s.simulated * M_TO_MM, f"simulated {a}", SIMULATED_STYLE)],
                  note=f"fit {fits[a].fit_percent:.{FIT_DIGITS}g}%" if a in fits else "")
            for a, s in series], mp)
        page.figure(name, f"Measured position and the identified model's free-running simulation "
                          f"({ESTIMATOR_LABELS.get(v.estimator, v.estimator)} estimates, driven by the "
                          f"logged force from a fitted initial state) per axis [mm], {where}. At this "
                          "scale they usually coincide; the next figure shows the difference.")
        name = f"validation_{stem}_residual.png"
        plots.time_series(os.path.join(out_dir, name), f"{file}: residual measured − simulated", [
            Panel(f"{a} [µm]", [Line(s.t, s.residual * M_TO_UM, f"residual {a}", {"color": colours[a]})],
                  note=f"rms {fits[a].rms_error_um:.4g} µm" if a in fits else "")
            for a, s in series], mp)
        page.figure(name, f"Residual = measured − simulated position per axis [µm], {where}. A "
                          "residual that drifts or follows the motion is model error; white noise at "
                          "the encoder's level is what a right model leaves.")


def _residual_histogram(model, out_dir, page):
    from .. import plots
    v = model.validation
    panels = []
    for a in model.axes:
        samples = [(f"{file}", v.series[(i, a)].residual * M_TO_UM)
                   for i, file, axes, _, _ in v.logs if a in axes]
        if samples:
            panels.append(plots.Histogram(f"residual {a} [µm]", samples, title=f"axis {a}"))
    if not panels:
        return
    name = "validation_residual_histogram.png"
    plots.histograms(os.path.join(out_dir, name), "distribution of the residual measured − simulated",
                     panels)
    page.figure(name, "Histogram (density) of the residual measured − simulated position [µm] on the "
                      + ("held-out" if v.held_out else "estimation") + " data, per axis and log, with "
                      "the normal density of the same mean and standard deviation (dashed). "
                      + ("The validation log keeps every k-th sample (results' validation_log), an "
                         "even subsample." if any(e > 1 for *_, e in v.logs) else ""))


def _autocorrelation(model, out_dir, page):
    from .. import plots
    ts = model.logs[0].sample_time_s
    panels = []
    for e in model.estimators:
        for a in e.axes:
            w = a.whiteness
            rho = w["autocorrelation"]
            lags_ms = np.arange(1, len(rho) + 1) * w["stride"] * ts * 1e3
            band = WHITE_BAND_Z / math.sqrt(w["samples"]) if w["samples"] > 0 else math.nan
            verdict = "white" if w["white"] else "not white"
            what = {"m": "position", "N": "force"}.get(a.residual["unit"], a.residual["unit"])
            panels.append(plots.Stems(
                f"{e.label}, axis {a.axis} ({what} residual)\nLjung-Box Q({w['lags']}) = {w['q']:.4g}, "
                f"p = {w['p']:.3g}: {verdict} at 5%", lags_ms, rho, band))
    name = "residual_autocorrelation.png"
    plots.stem_grid(os.path.join(out_dir, name), "residual autocorrelation and Ljung-Box test", panels,
                    max(1, len(model.axes)), "lag [ms]", "autocorrelation",
                    f"±{WHITE_BAND_Z}/√n (white noise, 95%)")
    page.figure(name, "Autocorrelation of each estimator's own residual (equation error: force [N], "
                      "decimated to twice the filter cutoff; simulation error: position [m]) at the "
                      "tested lags, with the band a white residual stays inside 95% of the time, and "
                      "the Ljung-Box statistic over those lags: p < 0.05 says the residual is not "
                      "white, so the model or the noise is not what the intervals assume.")


def _relative(value, ref):
    return 100.0 * (value - ref) / abs(ref)


def _parameter_chart(model, out_dir, page):
    from .. import plots
    sel = model.selected_result
    names = [p.name for p in sel.axes[0].parameters]
    rows, cells = [], []
    for name in names:
        label, unit = PARAMETER_INFO.get(name, (name, ""))
        rows.append(label + (f" [{unit}]" if unit else ""))
        row = []
        for ai, a in enumerate(sel.axes):
            ref_p = next((p for p in a.parameters if p.name == name), None)
            ref = ref_p.value if ref_p is not None else math.nan
            items = []
            for e in model.estimators:
                p = next((q for q in e.axes[ai].parameters if q.name == name), None)
                if p is None:
                    continue
                if math.isfinite(ref) and ref != 0:
                    half = 0.5 * (p.upper - p.lower) / abs(p.value) * 100 if p.value else math.nan
                    note = f"{p.value:.7g} {unit}" + (f", ±{half:.3g}%" if math.isfinite(half) else "")
                    items.append(plots.Interval(e.label, _relative(p.value, ref), _relative(p.lower, ref),
                                                _relative(p.upper, ref), note + (" (held)" if p.fixed else "")))
                else:
                    items.append(plots.Interval(e.label, p.value, p.lower, p.upper, f"{p.value:.4g} {unit}"))
            row.append(items)
        cells.append(row)
    name = "parameters.png"
    plots.interval_grid(os.path.join(out_dir, name),
                        f"estimates and {model.options['confidence'] * 100:g}% intervals, relative to the "
                        f"{sel.label} estimate",
                        rows, [f"axis {a.axis}" for a in sel.axes], cells,
                        f"% from the {sel.label} estimate")
    page.figure(name, f"Each parameter's estimate (dot) and {model.options['confidence'] * 100:g}% interval "
                      f"(bar) per estimator, as the deviation in percent from the {sel.label} estimate "
                      "(the plant block); every panel has its own scale, and the estimate and the "
                      "interval's half-width relative to the estimate are written beside it. Intervals "
                      "that do not overlap say the estimators disagree by more than their uncertainty.")


def _correlation_maps(model, out_dir, page):
    from .. import plots
    maps = []
    for e in model.estimators:
        for a in e.axes:
            labels = [PARAMETER_INFO.get(n, (n, ""))[0] for n in a.correlation_names]
            maps.append((f"{e.label}, axis {a.axis}", labels, a.correlation))
    name = "correlation.png"
    plots.heat_maps(os.path.join(out_dir, name), "parameter correlation", maps, colour_label="correlation")
    page.figure(name, "Correlation of the parameter estimates per estimator and axis (from the "
                      "covariance the intervals use). Values near ±1 mean the log cannot tell those "
                      "parameters apart well (for example Coulomb friction and bias when the axis "
                      "rarely reverses): their intervals widen together.")


# ---------------------------------------------------------------------------------------
# Page


def _interval_digits(p):
    """Significant digits that resolve the interval: its half-width to about 1/10 to 1/100
    (4 at least; 16 at most, a double's precision)."""
    half = 0.5 * (p.upper - p.lower)
    if not (math.isfinite(half) and half > 0 and math.isfinite(p.value) and p.value != 0):
        return 4
    return max(4, min(16, math.ceil(math.log10(abs(p.value) / half)) + 2))


def _parameter_table(model, page):
    q = model.options["confidence"]
    rows, bad = [], []
    for e in model.estimators:
        for a in e.axes:
            for p in a.parameters:
                half = 0.5 * (p.upper - p.lower) / abs(p.value) * 100 if p.value else math.nan
                if not (math.isfinite(p.lower) and math.isfinite(p.upper)):
                    bad.append(len(rows))
                d = _interval_digits(p)
                rows.append([e.label + (" (plant block)" if e.name == model.selected else ""), a.axis,
                             p.label, p.unit, Num(p.value, d), Num(p.standard_error), Num(p.standard_error_white),
                             Num(p.lower, d), Num(p.upper, d), Num(half), "held" if p.fixed else ""])
    page.table(["estimator", "axis", "parameter", "unit", "estimate", "std error", "std error (white)",
                f"{q * 100:g}% lower", f"{q * 100:g}% upper", "± % of estimate", "fixed"], rows, bad)
    page.paragraph("Estimates and bounds carry the digits that resolve the interval. "
                   "std error: the batch-means sandwich the intervals use; std error (white): "
                   "σ² (J'J)⁻¹, assuming white residuals. Intervals: Student's t with (blocks − 1) "
                   "degrees of freedom, on the logarithm of m, c, L and S (so they stay positive) and on "
                   "d. Highlighted rows have no interval.", "meta")
    rows = []
    for e in model.estimators:
        for a in e.axes:
            c = a.covariance
            rows.append([e.label, a.axis, "yes" if c["available"] else "no", Num(_count(c["blocks"])),
                         Num(_count(c["block_length_samples"])), Num(c["t_quantile"]), c["message"]])
    page.heading("Covariance", 3)
    page.table(["estimator", "axis", "available", "blocks", "block length (samples)", "t quantile", "message"],
               rows)


def _fit_table(model, page):
    rows = []
    for e in model.estimators:
        for a in e.axes:
            for f in a.fits:
                rows.append([e.label, a.axis, f.file, "held out" if f.held_out else "estimation",
                             f.samples, Num(f.fit_percent, FIT_DIGITS), Num(f.rms_error_um)])
    page.table(["estimator", "axis", "log", "data", "samples", "fit %", "rms error µm"], rows)
    page.paragraph("fit = 100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖) of the positions, with ŷ the identified "
                   "model run free over the whole log from a fitted initial state with the recorded "
                   "force; on held-out data (--validate logs, --holdout-fraction tails) it is a "
                   "validation fit.", "meta")


def _residual_table(model, page):
    rows, bad = [], []
    for e in model.estimators:
        for a in e.axes:
            r, w = a.residual, a.whiteness
            scale, unit = (M_TO_UM, "µm") if r["unit"] == "m" else (1.0, r["unit"])
            if not w["white"]:
                bad.append(len(rows))
            rows.append([e.label, a.axis, unit, Num(r["rms"] * scale), Num(r["noise_scale"] * scale),
                         Num(_count(r["samples"])), Num(_count(r["segments"]) or math.nan), w["lags"], w["stride"], Num(w["q"]),
                         Num(w["p"]), "yes" if w["white"] else "no"])
    page.table(["estimator", "axis", "residual unit", "rms", "robust noise scale", "samples", "segments",
                "Ljung-Box lags", "lag stride", "Q", "p", "white at 5%"], rows, bad)


def _solver_section(model, page):
    rows, bad = [], []
    for e in model.estimators:
        for a in e.axes:
            s = a.solver
            if not s["converged"]:
                bad.append(len(rows))
            rows.append([e.label, a.axis, s["termination"], "yes" if s["converged"] else "no",
                         "yes" if s["usable"] else "no", s["iterations"], Num(s["initial_cost"]),
                         Num(s["final_cost"]), Num(a.wall_time_s), s["message"]])
    page.table(["estimator", "axis", "termination", "converged", "usable", "iterations", "initial cost",
                "final cost", "wall time s", "message"], rows, bad)
    page.heading("Ceres brief reports", 3)
    page.preformatted("\n".join(f"{e.label}, axis {a.axis}: {a.solver['brief_report']}"
                                for e in model.estimators for a in e.axes))


def write(model, out_dir, options):
    first = os.path.splitext(os.path.basename(model.logs[0].file))[0] or "identification"
    page = Page(f"feedtune report: {first} (identify)")
    sel = model.selected_result
    # The options of an estimator that did not run are left out.
    ran = {e.name for e in model.estimators}
    shown = {k: v for k, v in model.options.items()
             if not (k.startswith("simulation error") and "simulation_error" not in ran)}

    page.heading("Identification and context", 2, "context")
    page.keyvalues([("results file", model.results_path), ("kind", "identify"),
                    ("schema_version", model.schema_version),
                    ("estimators", ", ".join(e.label for e in model.estimators)),
                    ("plant block from", sel.label), ("model (per axis)", model.equation),
                    ("friction f(v)", model.friction), ("axes", ", ".join(model.axes)),
                    *shown.items(), *model.context])
    page.heading("Logs", 3)
    page.table(["#", "file", "role", "samples", "sample time s", "duration s", "axes"],
               [[i, lg.file, lg.role, lg.samples, Num(lg.sample_time_s), Num(lg.duration_s), ", ".join(lg.axes)]
                for i, lg in enumerate(model.logs)])
    if model.notes:
        page.heading("Notes", 3)
        page.bullets(model.notes)

    page.heading("Fit", 2, "fit")
    fits = [f"axis {a.axis}: " + ", ".join(f"{f.fit_percent:.{FIT_DIGITS}g}% on {f.file}"
                                           + (" (held out)" if f.held_out else "") for f in a.fits)
            for a in sel.axes]
    page.paragraph(f"{sel.label} (the plant block): " + "; ".join(fits) + ".")
    _fit_table(model, page)

    page.heading("Validation: measured against simulated", 2, "validation")
    v = model.validation
    if v is None:
        page.note("These results carry no validation log (validation_log_file): they were written by an "
                  "older feedtune. Rerun feedtune identify (with --validate HELDOUT.csv) for the measured "
                  "and simulated positions.")
    else:
        page.paragraph(f"Validation log: {v.file} ({ESTIMATOR_LABELS.get(v.estimator, v.estimator)} "
                       "estimates).", "meta")
        if not v.held_out:
            page.note("Nothing was held out (no --validate logs, no --holdout-fraction), so these are the "
                      "estimation logs: the model is compared with the data it was fitted to. For a "
                      "validation, rerun with --validate HELDOUT.csv or --holdout-fraction 0.2.")
        _validation_figures(model, out_dir, options, page)

    page.heading("Residuals", 2, "residuals")
    if v is not None and v.logs:
        _residual_histogram(model, out_dir, page)
    _autocorrelation(model, out_dir, page)
    _residual_table(model, page)

    page.heading("Parameters", 2, "parameters")
    _parameter_chart(model, out_dir, page)
    _parameter_table(model, page)
    _correlation_maps(model, out_dir, page)

    page.heading("Solver (Ceres)", 2, "solver")
    _solver_section(model, page)

    page.heading("Blocks for a scenario", 2, "blocks")
    page.paragraph("The plant and disturbances blocks of the results, in scenario syntax "
                   "(scenarios/README.md); the results' uncertainty block has the interval ends as "
                   "parameter_mismatch entries and study plants.", "meta")
    page.preformatted(json.dumps({"plant": model.plant, "disturbances": model.disturbances}, indent=2))
    return page
