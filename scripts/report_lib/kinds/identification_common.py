"""What the identification reports (kinds identify and identify_gantry) share: reading the
estimates, intervals, correlation, covariance, fits, residuals, whiteness, Ceres' reports and
the validation log sidecar, and drawing and tabulating them (results/README.md,
"Identification results" and "Gantry identification results").

The two kinds group their results differently: `feedtune identify` fits every axis on its own
(parameters, covariance and solver per axis), `feedtune identify-gantry` fits one parameter
vector for the coupled carriages (parameters, covariance and solver per estimator, residuals,
whiteness and fits per carriage). So the tables and figures here take rows or panels with the
leading cells or titles the caller gives (estimator, axis or carriage), and each kind's module
arranges its page.
"""

import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num, Page
from ..timeseries import ValidationSeries, load_validation_log

M_TO_MM = 1e3
M_TO_UM = 1e6

ESTIMATOR_LABELS = {"equation_error": "equation error", "simulation_error": "simulation error"}
MEASURED_STYLE = {"linewidth": 1.6}
SIMULATED_STYLE = {"color": "black", "linestyle": "--", "linewidth": 0.9}
# Fit percentages of good models differ in the third decimal (feedtune identify prints 6 digits).
FIT_DIGITS = 6
# The autocorrelation band of a white residual: +-1.96 / sqrt(n) holds 95% of its lags.
WHITE_BAND_Z = 1.96


def estimator_label(name):
    return ESTIMATOR_LABELS.get(name, name)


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
    relative_lower: float = math.nan   # (lower - value) / value, as the results give it
    relative_upper: float = math.nan


@dataclass
class Fit:
    log: int
    file: str
    held_out: bool
    samples: int
    fit_percent: float
    rms_error_um: float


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
class Estimator:
    """What every estimator's results have; each kind adds its own."""
    name: str
    wall_time_s: float

    @property
    def label(self):
        return estimator_label(self.name)


@dataclass
class IdentificationModel:
    """What every kind of identification results has; each kind adds its own."""
    results_path: str
    schema_version: int
    context: list
    logs: list
    options: dict
    equation: str
    notes: list
    selected: str        # the estimator of the results' model block
    estimators: list
    validation: object   # Validation, or None (results without a validation log)

    @property
    def input_files(self):
        return [self.validation.path] if self.validation is not None else []

    @property
    def selected_result(self):
        return next(e for e in self.estimators if e.name == self.selected)


@dataclass
class Trace:
    """A quantity of the validation log to plot: its name (of its series), the factor and unit
    its position is drawn in (the residual is always in µm) and its axis label (default the name)."""
    name: str
    scale: float
    unit: str
    label: str = ""

    def axis_label(self, unit):
        return f"{self.label or self.name} [{unit}]"


# ---------------------------------------------------------------------------------------
# Reading


def count(value):
    """A count read as a number (NaN when absent) shown as an integer."""
    return int(value) if math.isfinite(value) else value


def strings(node):
    return [v.expect("string").value for v in node.expect("array").items()]


def _numbers(node):
    """An array of numbers, null (a non-finite value) as NaN."""
    return np.array([math.nan if v.value is None else float(v.expect("number").value) for v in node.items()])


def read_logs(root, axes=None):
    """The results' /logs; each log's axes from its "axes" array, or `axes` when it has none
    (None: the array is required)."""
    logs = []
    for n in root.get("logs", "array").items():
        n.expect("object")
        logs.append(LogInfo(n.text("file"), n.text("role"), n.get("samples", "integer").value,
                            n.num("sample_time_s"), n.num("duration_s"),
                            strings(n.get("axes", "array")) if axes is None or n.has("axes") else list(axes)))
    if not logs:
        raise root.child("logs").error("no logs: identification results name at least one")
    return logs


def read_parameters(node, info):
    """The "parameters" object of `node`; info: name -> (label, unit), the unit used when the
    results give none."""
    params = []
    for name, p in node.get("parameters", "object").members():
        p.expect("object")
        label, unit = info.get(name, (name, ""))
        fixed = p.opt("fixed", "bool")
        params.append(Parameter(name, label, p.text("unit", unit), p.num("value"), p.num("standard_error"),
                                p.opt_num("standard_error_white"), p.num("lower"), p.num("upper"),
                                bool(fixed and fixed.value), p.opt_num("relative_lower"),
                                p.opt_num("relative_upper")))
    if not params:
        raise node.child("parameters").error("no parameters")
    return params


def read_correlation(node, names):
    """(parameter names, matrix or None when the covariance was not available)."""
    corr = node.get("correlation", "object")
    labels = strings(corr.get("parameters", "array"))
    rows = corr.get("matrix", "array").items()
    if not rows:
        return labels, None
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


def read_covariance(node):
    cov = node.get("covariance", "object")
    return {"available": cov.get("available", "bool").value, "message": cov.text("message", ""),
            "method": cov.text("method", ""), "blocks": cov.opt_num("blocks"),
            "block_length_samples": cov.opt_num("block_length_samples"),
            "correlation_length_samples": cov.opt_num("correlation_length_samples"),
            "t_quantile": cov.opt_num("t_quantile")}


def read_fits(node, n_logs, channels=(None,)):
    """The "fit" array of `node`, one entry per log of /logs: {channel: [Fit per log]}, each
    channel's numbers in the entry's object of that name (channel None: in the entry itself)."""
    fits = {c: [] for c in channels}
    entries = node.get("fit", "array").items()
    for i, f in enumerate(entries):
        f.expect("object")
        file, held_out, samples = f.text("file"), f.get("held_out", "bool").value, f.get("samples", "integer").value
        for c in channels:
            at = f if c is None else f.get(c, "object")
            fits[c].append(Fit(i, file, held_out, samples, at.num("fit_percent"), at.num("rms_error_um")))
    if len(entries) != n_logs:
        raise node.child("fit").error(f"{len(entries)} fits for {n_logs} logs: one per log of /logs")
    return fits


def read_residual(res, channel=None):
    """The residual's unit, sample and segment counts, and rms and robust noise scale (in the
    object `channel` of it, or at its top level)."""
    at = res if channel is None else res.get(channel, "object")
    return {"unit": res.text("unit"), "rms": at.num("rms"), "noise_scale": at.opt_num("noise_scale"),
            "samples": res.opt_num("samples"), "segments": res.opt_num("segments")}


def read_whiteness(w):
    w.expect("object")
    return {"lags": w.get("lags", "integer").value,
            "stride": w.get("lag_stride_samples", "integer").value,
            "samples": w.get("samples", "integer").value,
            "q": w.num("q_statistic"), "p": w.num("p_value"),
            "white": w.get("white_at_5_percent", "bool").value,
            "autocorrelation": _numbers(w.get("autocorrelation", "array"))}


def read_solver(node):
    s = node.get("solver", "object")
    return {"brief_report": s.text("brief_report"), "termination": s.text("termination"),
            "message": s.text("message", ""), "converged": s.get("converged", "bool").value,
            "usable": s.get("usable", "bool").value if s.has("usable") else True,
            "iterations": s.get("iterations", "integer").value,
            "initial_cost": s.opt_num("initial_cost"), "final_cost": s.opt_num("final_cost")}


def read_status(root):
    """The results' status ("ok" or "failed"; "not recorded" before schema 2) and the messages of
    its reasons (README, "Failed fits")."""
    status = root.opt("status", "string")
    if status is None:
        return "not recorded", []
    reasons = [r.expect("object").text("message") for r in root.get("reasons", "array").items()]
    accepted = root.opt("accepted_failed", "bool")
    text = status.value + (" (accepted with --accept-failed)" if accepted is not None and accepted.value else "")
    return text, reasons


def status_note(page, status, reasons, block):
    """A note at the top of a failed fit's page: why, and that the block is absent (or accepted)."""
    if not status.startswith("failed"):
        return
    accepted = "accepted" in status
    page.note(f"The fit FAILED: " + " ".join(reasons) + " "
              + (f"The {block} block was written anyway (--accept-failed): do not use it as identified."
                 if accepted else f"The results carry no {block} block (--accept-failed writes it)."))


def read_selected(root, estimator_names):
    selected = root.get("selected_estimator", "string")
    if selected.value not in estimator_names:
        raise selected.error(f"got \"{selected.value}\": not one of the estimators in /estimators")
    return selected.value


def read_validation(root, results_dir, n_logs, estimator_names):
    """The validation log sidecar (validation_log_file, validation_log), checked against the
    results, or None when the results name none (written by an older feedtune)."""
    file_node = root.opt("validation_log_file", "string")
    if file_node is None:
        return None
    block = root.get("validation_log", "object")
    estimator = block.get("estimator", "string")
    if estimator.value not in estimator_names:
        raise estimator.error(f"got \"{estimator.value}\": not one of the estimators in /estimators")
    entries = []
    for e in block.get("logs", "array").items():
        e.expect("object")
        index = e.get("log", "integer")
        if not 0 <= index.value < n_logs:
            raise index.error(f"got {index.value}: not an index of /logs (0..{n_logs - 1})")
        entries.append((index.value, e.text("file"), strings(e.get("axes", "array")),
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


# ---------------------------------------------------------------------------------------
# Figures


def _where(model, index, file, samples, every, kept):
    return (f"{file} ({model.logs[index].role}, {samples} samples"
            + (f", every {every}th kept in the validation log: {kept} rows" if every > 1 else "") + ")")


def validation_figures(model, out_dir, options, page, traces_of, fits, per, position_what, force="force"):
    """Per log of the validation log, the measured and simulated position and the residual of
    each trace (traces_of(axes) -> [Trace]); fits: trace name -> [Fit per log] of the simulated
    estimator; per: what the panels are ("per axis"), position_what: the same with the units of
    the position figure ("per axis [mm]"), for the captions."""
    from .. import plots
    from ..plots import Line, Panel
    v = model.validation
    mp = options.max_points
    for index, file, axes, samples, every in v.logs:
        stem = f"log{index}"
        kept = len(v.series[(index, axes[0])]) if axes else 0
        where = _where(model, index, file, samples, every, kept)
        traces = traces_of(axes)
        colours = {t.name: plots.COLORS[i % len(plots.COLORS)] for i, t in enumerate(traces)}
        series = [(t, v.series[(index, t.name)]) for t in traces]
        if not all(len(s) >= 2 for _, s in series):
            page.note(f"{where}: fewer than two samples, nothing to plot.")
            continue
        name = f"validation_{stem}_position.png"
        plots.time_series(os.path.join(out_dir, name), f"{file}: measured and simulated position", [
            Panel(t.axis_label(t.unit), [Line(s.t, s.measured * t.scale, f"measured {t.name}",
                                                {"color": colours[t.name], **MEASURED_STYLE}),
                                           Line(s.t, s.simulated * t.scale, f"simulated {t.name}", SIMULATED_STYLE)],
                  note=f"fit {fits[t.name][index].fit_percent:.{FIT_DIGITS}g}%" if t.name in fits else "")
            for t, s in series], mp)
        page.figure(name, f"Measured position and the identified model's free-running simulation "
                          f"({estimator_label(v.estimator)} estimates, driven by the "
                          f"logged {force} from a fitted initial state) {position_what}, {where}. "
                          "At this scale they usually coincide; the next figure shows the difference.")
        name = f"validation_{stem}_residual.png"
        plots.time_series(os.path.join(out_dir, name), f"{file}: residual measured − simulated", [
            Panel(t.axis_label("µm"), [Line(s.t, s.residual * M_TO_UM, f"residual {t.name}",
                                          {"color": colours[t.name]})],
                  note=f"rms {fits[t.name][index].rms_error_um:.4g} µm" if t.name in fits else "")
            for t, s in series], mp)
        page.figure(name, f"Residual = measured − simulated position {per} [µm], {where}. A "
                          "residual that drifts or follows the motion is model error; white noise at "
                          "the encoder's level is what a right model leaves.")


def residual_histogram(model, out_dir, page, names, title, per, columns=None):
    """The residual's distribution per name (axis or trace) over the logs of the validation log,
    in rows of `columns` panels (default one row)."""
    from .. import plots
    v = model.validation
    panels = []
    for a in names:
        samples = [(f"{file}", v.series[(i, a)].residual * M_TO_UM)
                   for i, file, *_ in v.logs if (i, a) in v.series]
        if samples:
            panels.append(plots.Histogram(f"residual {a} [µm]", samples, title=title(a)))
    if not panels:
        return
    name = "validation_residual_histogram.png"
    plots.histograms(os.path.join(out_dir, name), "distribution of the residual measured − simulated",
                     panels, columns=columns)
    page.figure(name, "Histogram (density) of the residual measured − simulated position [µm] on the "
                      + ("held-out" if v.held_out else "estimation") + f" data, {per} and log, with "
                      "the normal density of the same mean and standard deviation (dashed). "
                      + ("The validation log keeps every k-th sample (results' validation_log), an "
                         "even subsample." if any(e > 1 for *_, e in v.logs) else ""))


def autocorrelation_figure(out_dir, page, sample_time_s, panels_in, columns, residuals_what):
    """panels_in: [(title, whiteness, residual unit)]: each residual's autocorrelation with
    the white-noise band and its Ljung-Box verdict; residuals_what: what the residuals are, for
    the caption."""
    from .. import plots
    panels = []
    for title, w, unit in panels_in:
        rho = w["autocorrelation"]
        lags_ms = np.arange(1, len(rho) + 1) * w["stride"] * sample_time_s * 1e3
        band = WHITE_BAND_Z / math.sqrt(w["samples"]) if w["samples"] > 0 else math.nan
        verdict = "white" if w["white"] else "not white"
        what = {"m": "position", "N": "force"}.get(unit, unit)
        # Three panels a row leave no room for the verdict on the line of the test.
        test = f"Ljung-Box Q({w['lags']}) = {w['q']:.4g}, p = {w['p']:.3g}" + ("\n" if columns > 2 else ": ")
        panels.append(plots.Stems(f"{title} ({what} residual)\n{test}{verdict} at 5%", lags_ms, rho, band))
    name = "residual_autocorrelation.png"
    plots.stem_grid(os.path.join(out_dir, name), "residual autocorrelation and Ljung-Box test", panels,
                    max(1, columns), "lag [ms]", "autocorrelation", f"±{WHITE_BAND_Z}/√n (white noise, 95%)")
    page.figure(name, f"Autocorrelation of each estimator's own residual{residuals_what} at the tested lags, "
                      "with the band a white residual stays inside 95% of the time, and the Ljung-Box "
                      "statistic over those lags: p < 0.05 says the residual is not white, so the model "
                      "or the noise is not what the intervals assume.")


def _relative(value, ref):
    return 100.0 * (value - ref) / abs(ref)


def _half_percent(p):
    return 0.5 * (p.upper - p.lower) / abs(p.value) * 100 if p.value else math.nan


def parameter_chart(out_dir, page, confidence, selected_label, block, info, names, columns):
    """The forest chart of the estimates and intervals relative to the selected estimator's:
    a row per parameter name, columns [(label, reference parameters, [(estimator label,
    parameters)])]; block names the results' block the selected estimates are in."""
    from .. import plots
    rows, cells = [], []
    for name in names:
        label, unit = info.get(name, (name, ""))
        rows.append(label + (f" [{unit}]" if unit else ""))
        row = []
        for _, ref_params, estimators in columns:
            ref_p = next((p for p in ref_params if p.name == name), None)
            ref = ref_p.value if ref_p is not None else math.nan
            items = []
            for label_e, params in estimators:
                p = next((q for q in params if q.name == name), None)
                if p is None:
                    continue
                if math.isfinite(ref) and ref != 0:
                    half = _half_percent(p)
                    note = f"{p.value:.7g} {unit}" + (f", ±{half:.3g}%" if math.isfinite(half) else "")
                    items.append(plots.Interval(label_e, _relative(p.value, ref), _relative(p.lower, ref),
                                                _relative(p.upper, ref), note + (" (held)" if p.fixed else "")))
                else:
                    items.append(plots.Interval(label_e, p.value, p.lower, p.upper, f"{p.value:.4g} {unit}"))
            row.append(items)
        cells.append(row)
    name = "parameters.png"
    plots.interval_grid(os.path.join(out_dir, name),
                        f"estimates and {confidence * 100:g}% intervals, relative to the "
                        f"{selected_label} estimate",
                        rows, [c[0] for c in columns], cells, f"% from the {selected_label} estimate")
    page.figure(name, f"Each parameter's estimate (dot) and {confidence * 100:g}% interval "
                      f"(bar) per estimator, as the deviation in percent from the {selected_label} estimate "
                      f"(the {block} block); every panel has its own scale, and the estimate and the "
                      "interval's half-width relative to the estimate are written beside it. Intervals "
                      "that do not overlap say the estimators disagree by more than their uncertainty.")


def correlation_figure(out_dir, page, maps, per, example):
    """maps: [(title, labels, matrix or None)]; per: what a map is of, example: of a pair that
    is hard to tell apart, for the caption."""
    from .. import plots
    name = "correlation.png"
    plots.heat_maps(os.path.join(out_dir, name), "parameter correlation", maps, colour_label="correlation")
    page.figure(name, f"Correlation of the parameter estimates {per} (from the covariance the intervals "
                      "use). Values near ±1 mean the log cannot tell those parameters apart well "
                      f"({example}): their intervals widen together.")


# ---------------------------------------------------------------------------------------
# Tables


def _interval_digits(p):
    """Significant digits that resolve the interval: its half-width to about 1/10 to 1/100
    (4 at least; 16 at most, a double's precision)."""
    half = 0.5 * (p.upper - p.lower)
    if not (math.isfinite(half) and half > 0 and math.isfinite(p.value) and p.value != 0):
        return 4
    return max(4, min(16, math.ceil(math.log10(abs(p.value) / half)) + 2))


# What the parameter tables' standard error columns are (both kinds compute them alike).
STANDARD_ERROR_NOTE = ("Estimates and bounds carry the digits that resolve the interval. std error: the "
                       "batch-means sandwich the intervals use; std error (white): σ² (J'J)⁻¹, assuming "
                       "white residuals.")


def parameter_table(page, confidence, lead, rows_in, bounds_relative=False, fixed_text="held"):
    """A row per (leading cells, Parameter) of rows_in, under the lead headers; the interval
    relative to the estimate as its half-width in % or (bounds_relative) as the results'
    relative_lower and relative_upper in %; rows without an interval highlighted."""
    q = confidence * 100
    rows, bad = [], []
    for cells, p in rows_in:
        if not (math.isfinite(p.lower) and math.isfinite(p.upper)):
            bad.append(len(rows))
        d = _interval_digits(p)
        relative = ([Num(p.relative_lower * 100), Num(p.relative_upper * 100)] if bounds_relative
                    else [Num(_half_percent(p))])
        rows.append([*cells, p.label, p.unit, Num(p.value, d), Num(p.standard_error), Num(p.standard_error_white),
                     Num(p.lower, d), Num(p.upper, d), *relative, fixed_text if p.fixed else ""])
    relative = ["lower, % of estimate", "upper, % of estimate"] if bounds_relative else ["± % of estimate"]
    page.table([*lead, "parameter", "unit", "estimate", "std error", "std error (white)", f"{q:g}% lower",
                f"{q:g}% upper", *relative, "fixed"], rows, bad)


def covariance_table(page, lead, rows_in, method=False):
    """A row per (leading cells, covariance) of rows_in; method: also the method and the
    residual's correlation length."""
    rows = []
    for cells, c in rows_in:
        rows.append([*cells, *([c["method"]] if method else []), "yes" if c["available"] else "no",
                     Num(count(c["blocks"])), Num(count(c["block_length_samples"])),
                     *([Num(c["correlation_length_samples"])] if method else []), Num(c["t_quantile"]),
                     c["message"]])
    page.table([*lead, *(["method"] if method else []), "available", "blocks", "block length (samples)",
                *(["correlation length (samples)"] if method else []), "t quantile", "message"], rows)


def fit_table(page, lead, rows_in):
    """A row per (leading cells, Fit) of rows_in."""
    page.table([*lead, "log", "data", "samples", "fit %", "rms error µm"],
               [[*cells, f.file, "held out" if f.held_out else "estimation", f.samples,
                 Num(f.fit_percent, FIT_DIGITS), Num(f.rms_error_um)] for cells, f in rows_in])


def fit_note(page, what, model_word, force):
    page.paragraph(f"fit = 100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖) of {what}, with ŷ the identified {model_word} "
                   "run free over the whole log from a fitted initial state with the recorded "
                   f"{force}; on held-out data (--validate logs, --holdout-fraction tails) it is a "
                   "validation fit.", "meta")


def residual_table(page, lead, rows_in):
    """A row per (leading cells, residual, whiteness) of rows_in; residuals that are not white
    highlighted."""
    rows, bad = [], []
    for cells, r, w in rows_in:
        scale, unit = (M_TO_UM, "µm") if r["unit"] == "m" else (1.0, r["unit"])
        if not w["white"]:
            bad.append(len(rows))
        rows.append([*cells, unit, Num(r["rms"] * scale), Num(r["noise_scale"] * scale),
                     Num(count(r["samples"])), Num(count(r["segments"]) or math.nan), w["lags"], w["stride"],
                     Num(w["q"]), Num(w["p"]), "yes" if w["white"] else "no"])
    page.table([*lead, "residual unit", "rms", "robust noise scale", "samples", "segments",
                "Ljung-Box lags", "lag stride", "Q", "p", "white at 5%"], rows, bad)


def solver_section(page, lead, rows_in):
    """A row per (leading cells, solver, wall time, name in the report list) of rows_in, then
    Ceres' brief reports; runs that did not converge highlighted."""
    rows, bad = [], []
    for cells, s, wall_time_s, _ in rows_in:
        if not s["converged"]:
            bad.append(len(rows))
        rows.append([*cells, s["termination"], "yes" if s["converged"] else "no",
                     "yes" if s["usable"] else "no", s["iterations"], Num(s["initial_cost"]),
                     Num(s["final_cost"]), Num(wall_time_s), s["message"]])
    page.table([*lead, "termination", "converged", "usable", "iterations", "initial cost",
                "final cost", "wall time s", "message"], rows, bad)
    page.heading("Ceres brief reports", 3)
    page.preformatted("\n".join(f"{name}: {s['brief_report']}" for _, s, _, name in rows_in))


def logs_table(page, logs):
    page.table(["#", "file", "role", "samples", "sample time s", "duration s", "axes"],
               [[i, lg.file, lg.role, lg.samples, Num(lg.sample_time_s), Num(lg.duration_s), ", ".join(lg.axes)]
                for i, lg in enumerate(logs)])


def start_page(model, kind, pairs, after=()):
    """The page with the identifier's notes first and its provenance section, shown last (the
    results and estimators, the kind's pairs, the options of the estimators that ran, the after
    pairs, the results' context, the logs)."""
    first = os.path.splitext(os.path.basename(model.logs[0].file))[0] or "identification"
    page = Page(f"feedtune report: {first} ({kind})")
    # The options of an estimator that did not run are left out.
    ran = {e.name for e in model.estimators}
    shown = {k: v for k, v in model.options.items()
             if not (k.startswith("simulation error") and "simulation_error" not in ran)}
    if model.notes:
        page.heading("Notes", 3)
        page.bullets(model.notes)
    with page.provenance("Identification and context"):
        page.keyvalues([("results file", model.results_path), ("kind", kind),
                        ("schema_version", model.schema_version),
                        ("estimators", ", ".join(e.label for e in model.estimators)), *pairs, *shown.items(),
                        *after, *model.context])
        page.heading("Logs", 3)
        logs_table(page, model.logs)
    return page


def validation_sections(model, page, command, figures, histogram):
    """The validation section, its text around figures(), and the start of the residuals
    section, histogram(), when the results have a validation log; command: the feedtune command
    that writes one."""
    page.heading("Validation: measured against simulated", 2, "validation")
    v = model.validation
    if v is None:
        page.note("These results carry no validation log (validation_log_file): they were written by an "
                  f"older feedtune. Rerun {command} (with --validate HELDOUT.csv) for the measured "
                  "and simulated positions.")
    else:
        page.paragraph(f"Validation log: {v.file} ({estimator_label(v.estimator)} estimates).", "meta")
        if not v.held_out:
            page.note("Nothing was held out (no --validate logs, no --holdout-fraction), so these are the "
                      "estimation logs: the model is compared with the data it was fitted to. For a "
                      "validation, rerun with --validate HELDOUT.csv or --holdout-fraction 0.2.")
        figures()
    page.heading("Residuals", 2, "residuals")
    if v is not None and v.logs:
        histogram()
