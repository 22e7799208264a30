"""Report of `feedtune identify-gantry` results (paper 001's flexure-linked gantry): measured
against simulated position of the carriages x1, x2, y and of the twist x1 - x2, where the
flexure shows, on the validation data (the results' validation log, a CSV beside them); the
residuals (time series, histogram, autocorrelation with the Ljung-Box test per carriage); the
parameters with their intervals (a forest chart relative to the selected estimate, a table with
estimate, standard errors, interval, relative interval and units), the correlation matrices,
the covariance, the fit percentages and Ceres' reports; the model (what is identified, held or
not identifiable) and the gantry block to copy (README, "System identification", "Gantry";
results/README.md, "Gantry identification results")."""

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num
from ..timeseries import ValidationSeries
from . import common
from . import identification_common as ic
from .identification_common import M_TO_MM, M_TO_UM, Trace

KIND = "identify_gantry"
SCHEMA_VERSIONS = (1, 2)

CARRIAGES = ("x1", "x2", "y")
TWIST = "twist"
# The fits' channels: the carriages and the twist x1 - x2 (results' fit entries).
FIT_CHANNELS = (*CARRIAGES, TWIST)
CHANNEL_LABELS = {TWIST: "twist x1 − x2"}

# Parameters identify-gantry fits (src/gantry): name -> (symbol, description, unit); the unit
# is used when the results give none.
PARAMETERS = {
    "mu_k1_n_s_per_m": ("μk1", "viscous", "N s/m"),
    "mu_k2_n_s_per_m": ("μk2", "viscous", "N s/m"),
    "mu_ky_n_s_per_m": ("μky", "viscous", "N s/m"),
    "coulomb1_n": ("L1", "Coulomb", "N"),
    "coulomb2_n": ("L2", "Coulomb", "N"),
    "coulomb_y_n": ("Ly", "Coulomb", "N"),
    "k_tau_sum_n_m_per_rad": ("kτ1 + kτ2", "flexure stiffness", "N m/rad"),
    "mu_tau_sum_n_m_s_per_rad": ("μτ1 + μτ2", "flexure damping", "N m s/rad"),
    "m1_kg": ("m1", "mass", "kg"),
    "m2_kg": ("m2", "mass", "kg"),
    "m_ca_kg": ("m_ca", "cross-arm mass", "kg"),
    "m_e_kg": ("m_e", "end-effector mass", "kg"),
}
PARAMETER_INFO = {name: (f"{what} {symbol}", unit) for name, (symbol, what, unit) in PARAMETERS.items()}

# The keys of a gantry block that the fitted sums stand for (each the sum / 2).
SUM_HALVES = {"k_tau1_n_m_per_rad": "k_tau_sum_n_m_per_rad", "k_tau2_n_m_per_rad": "k_tau_sum_n_m_per_rad",
              "mu_tau1_n_m_s_per_rad": "mu_tau_sum_n_m_s_per_rad",
              "mu_tau2_n_m_s_per_rad": "mu_tau_sum_n_m_s_per_rad"}
MASSES = ("m1_kg", "m2_kg", "m_ca_kg", "m_e_kg")
GEOMETRY = ("l_ca_m", "w_ca_m", "l_e_m")
VELOCITY_SCALE = "friction_velocity_scale_m_per_s"


@dataclass
class EstimatorResult(ic.Estimator):
    parameters: list
    correlation_names: list
    correlation: object  # np.ndarray or None (not available)
    covariance: dict
    fits: dict           # channel (FIT_CHANNELS) -> [Fit per log]
    residuals: dict      # carriage -> residual
    whiteness: dict      # carriage -> whiteness
    solver: dict
    gantry: dict


@dataclass
class Model(ic.IdentificationModel):
    log_format: list
    identified: list
    masses: str
    flexure_note: str
    velocity_scale: float
    known: dict
    gantry: dict         # empty: a failed fit's results carry none
    status: str = "not recorded"
    reasons: list = None


def _gantry_block(node):
    """A gantry block: its keys with numeric values, in the results' order."""
    return {k: v.expect("number").value for k, v in node.expect("object").members()}


def _optional_gantry_block(node):
    """The gantry block under `node`, or {} where a failed fit has none."""
    block = node.opt("gantry", "object")
    return _gantry_block(block) if block is not None else {}


def _read_estimator(node, n_logs):
    node.expect("object")
    params = ic.read_parameters(node, PARAMETER_INFO)
    labels, matrix = ic.read_correlation(node, {p.name for p in params})
    res = node.get("residual", "object")
    white = node.get("whiteness", "object")
    return EstimatorResult(node.text("estimator"), node.opt_num("wall_time_s"), params, labels, matrix,
                           ic.read_covariance(node), ic.read_fits(node, n_logs, FIT_CHANNELS),
                           {c: ic.read_residual(res, c) for c in CARRIAGES},
                           {c: ic.read_whiteness(white.get(c, "object")) for c in CARRIAGES},
                           ic.read_solver(node), _optional_gantry_block(node))


def _log_format(root):
    """The columns read and the checks of the logs, for display: the carriages' columns as an
    "axes" array [{axis, position_column, force_column}] or a "carriages" object of them."""
    f = root.opt("log_format", "object")
    if f is None:
        return []
    if f.has("axes"):
        carriages = [(c.expect("object").text("axis"), c) for c in f.get("axes", "array").items()]
    else:
        carriages = f.get("carriages", "object").members() if f.has("carriages") else []
    def force(c):
        # A force column, or a motor current times its force constant (--current-column).
        if c.has("current_column"):
            return f"{c.text('current_column')} x {c.num('force_constant_n_per_a'):g} N/A"
        return c.text("force_column")

    columns = "; ".join(f"{name}: {c.expect('object').text('position_column')}, {force(c)}"
                        for name, c in carriages)
    unit = f.text("position_unit", "m")
    if unit == "counts":
        unit = f"counts of {f.num('encoder_resolution_m'):g} m"
    return [("time column", f.text("time_column", "")),
            ("seconds per time unit", f.opt_num("seconds_per_time_unit")), ("position unit", unit),
            ("interval tolerance", f.opt_num("interval_tolerance")),
            ("minimum samples", f.value.get("minimum_samples")), ("position, force columns", columns)]


def _options(root):
    opts = root.get("options", "object")
    eq = opts.opt("equation_error", "object")
    sim = opts.opt("simulation_error", "object")
    masses = opts.opt("estimate_masses", "bool")
    return {"estimator option": ic.estimator_label(opts.text("estimator", "")),
            "robust loss": opts.text("loss", "none"), "loss threshold (0: default)": opts.opt_num("loss_threshold"),
            "estimate masses": masses.value if masses else None,
            "RK4 substeps per sample": opts.value.get("substeps"), "confidence": opts.num("confidence"),
            "equation error filter [Hz]": eq.opt_num("filter_cutoff_hz") if eq else math.nan,
            "equation error min speed [m/s]": eq.opt_num("min_speed_m_per_s") if eq else math.nan,
            "equation error max iterations": eq.value.get("max_iterations") if eq else None,
            "simulation error segment [s]": sim.opt_num("segment_s") if sim else math.nan,
            "simulation error continuity weight": sim.opt_num("continuity_weight") if sim else math.nan,
            "simulation error max iterations": sim.value.get("max_iterations") if sim else None,
            "Ljung-Box lags": opts.value.get("whiteness_lags"), "Ceres threads": opts.value.get("threads")}


def _add_twist(root, validation):
    """The twist x1 - x2 of every validation log that has both X carriages, as a series of its
    own (the writer logs x1 and x2 of a log at the same t)."""
    where = root.child("validation_log_file")
    for index, _, axes, _, _ in validation.logs:
        if "x1" not in axes or "x2" not in axes:
            continue
        a, b = validation.series[(index, "x1")], validation.series[(index, "x2")]
        if len(a) != len(b) or not np.array_equal(a.t, b.t):
            raise where.error(f"validation log {validation.path}: log {index}: the rows of x1 and x2 are not "
                              "at the same times, so their twist x1 - x2 cannot be formed")
        rows = np.column_stack((a.t, a.measured - b.measured, a.simulated - b.simulated, a.residual - b.residual))
        validation.series[(index, TWIST)] = ValidationSeries(index, TWIST, rows)


def read(root, results_path, options):
    logs = ic.read_logs(root, CARRIAGES)
    log_format = _log_format(root)
    option_pairs = _options(root)
    model = root.get("model", "object")
    identified = ic.strings(model.get("identified", "array"))
    masses = model.get("masses", "string").value
    velocity_scale = model.num("friction_velocity_scale_m_per_s")
    known = _gantry_block(model.get("known", "object"))
    estimators = [_read_estimator(e, len(logs)) for e in root.get("estimators", "array").items()]
    if not estimators:
        raise root.child("estimators").error("no estimators")
    estimator_names = [e.name for e in estimators]
    selected = ic.read_selected(root, estimator_names)
    results_dir = os.path.dirname(os.path.abspath(results_path))
    validation = ic.read_validation(root, results_dir, len(logs), estimator_names)
    if validation is not None:
        _add_twist(root, validation)
    gantry = _optional_gantry_block(root)
    status, reasons = ic.read_status(root)
    notes = ic.strings(root.get("notes", "array"))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), logs, option_pairs,
                 model.text("equation"), notes, selected, estimators, validation, log_format=log_format,
                 identified=identified, masses=masses, flexure_note=model.text("flexure_note", ""),
                 velocity_scale=velocity_scale, known=known, gantry=gantry, status=status, reasons=reasons)


# ---------------------------------------------------------------------------------------
# Figures


def _traces(axes):
    traces = [Trace(a, M_TO_MM, "mm") for a in axes]
    if "x1" in axes and "x2" in axes:
        traces.append(Trace(TWIST, M_TO_UM, "µm", CHANNEL_LABELS[TWIST]))
    return traces


def _validation_figures(model, out_dir, options, page):
    result = next(e for e in model.estimators if e.name == model.validation.estimator)
    ic.validation_figures(model, out_dir, options, page, _traces, result.fits,
                          "per carriage and of the twist x1 − x2",
                          "per carriage x1, x2, y [mm] and of the twist x1 − x2 [µm], where the flexure shows "
                          "(its residual is the difference of the carriages')", force="forces")


def _parameter_figures(model, out_dir, page):
    sel = model.selected_result
    ic.parameter_chart(out_dir, page, model.options["confidence"], sel.label, "gantry", PARAMETER_INFO,
                       [p.name for p in sel.parameters],
                       [("gantry", sel.parameters, [(e.label, e.parameters) for e in model.estimators])])


def _correlation_maps(model, out_dir, page):
    maps = [(e.label, [PARAMETERS.get(n, (n,))[0] for n in e.correlation_names], e.correlation)
            for e in model.estimators]
    ic.correlation_figure(out_dir, page, maps, "per estimator",
                          "for example μk1 and μk2, or L1 and L2: their sums are seen in X, their "
                          "differences only in the small yaw")


# ---------------------------------------------------------------------------------------
# Page


def _channel(c):
    return CHANNEL_LABELS.get(c, c)


def _role(key, model):
    """What the identification did with a key of the gantry block."""
    if key in model.identified:
        return "identified"
    if key in SUM_HALVES:
        return f"half of the identified sum {PARAMETERS[SUM_HALVES[key]][0]} (not identifiable alone)"
    if key in MASSES:
        return "known: held at the --gantry value" if model.masses == "known" else "estimated"
    if key in GEOMETRY:
        return "known: geometry"
    if key == VELOCITY_SCALE:
        return "fixed: tanh velocity scale v_s"
    return "known"


def _model_section(model, page):
    page.bullets([f"identified: {', '.join(PARAMETER_INFO.get(n, (n,))[0] for n in model.identified)}",
                  "masses: " + ("known, held at the --gantry values (--masses-known); --estimate-masses fits them"
                                if model.masses == "known" else "estimated (--estimate-masses)"),
                  f"friction: L tanh(x'/v_s) + μ x', v_s = {model.velocity_scale:g} m/s fixed",
                  *([f"flexure: {model.flexure_note}"] if model.flexure_note else []),
                  "not identifiable: k_tau1 and k_tau2, mu_tau1 and mu_tau2 apart (only their sums enter "
                  "the dynamics, K = diag(0, k_tau1 + k_tau2, 0)); the geometry is known"
                  + (", and so are the masses" if model.masses == "known" else "")])
    keys = list(dict.fromkeys([*model.known, *model.gantry]))
    page.table(["key", "given (--gantry)", *(f"{e.label}" + (" (gantry block)" if e.name == model.selected else "")
                                            for e in model.estimators), "role"],
               [[k, Num(model.known.get(k, math.nan), 7),
                 *(Num(e.gantry.get(k, math.nan), 7) for e in model.estimators), _role(k, model)]
                for k in keys])
    page.paragraph("The gantry blocks of the results: what --gantry gave (or the notes' assumptions), and "
                   "each estimator's; the selected estimator's is the results' gantry block, below.", "meta")


def _fit_summary(model, page):
    sel = model.selected_result
    parts = []
    for i, lg in enumerate(model.logs):
        f = sel.fits
        parts.append(f"{lg.file}" + (" (held out)" if f["x1"][i].held_out else "") + ": "
                     + ", ".join(f"{_channel(c)} {f[c][i].fit_percent:.{ic.FIT_DIGITS}g}% "
                                 f"({f[c][i].rms_error_um:.3g} µm rms)" for c in FIT_CHANNELS))
    page.paragraph(f"{sel.label} (the gantry block): " + "; ".join(parts) + ".")


def _parameter_tables(model, page):
    ic.parameter_table(page, model.options["confidence"], ["estimator"],
                       [([e.label + (" (gantry block)" if e.name == model.selected else "")], p)
                        for e in model.estimators for p in e.parameters],
                       bounds_relative=True, fixed_text="at its lower bound")
    page.paragraph(ic.STANDARD_ERROR_NOTE + " Intervals: Student's t with (blocks − 1) degrees of freedom "
                   "on log θ (every parameter is positive), so they are asymmetric; the relative columns "
                   "are the results' relative_lower and relative_upper. At its lower bound: the fit ended "
                   "at the bound (1e-6 of its start), the logs want it at 0 or below; its interval is "
                   "[0, value + t se]. Highlighted rows have no interval.", "meta")


def write(model, out_dir, options):
    sel = model.selected_result
    page = ic.start_page(model, KIND, [("status", model.status), ("gantry block from", sel.label),
                                       ("model", model.equation),
                                       ("carriages", ", ".join(CARRIAGES) + "; twist x1 − x2")], model.log_format)
    ic.status_note(page, model.status, model.reasons or [], "gantry")

    page.heading("Model", 2, "model")
    _model_section(model, page)

    page.heading("Fit", 2, "fit")
    _fit_summary(model, page)
    ic.fit_table(page, ["estimator", "carriage"],
                 [([e.label, _channel(c)], f) for e in model.estimators for c in FIT_CHANNELS for f in e.fits[c]])
    ic.fit_note(page, "the positions x1, x2, y and of the twist x1 − x2", "gantry", "motor forces")

    ic.validation_sections(model, page, "feedtune identify-gantry",
                           lambda: _validation_figures(model, out_dir, options, page),
                           lambda: ic.residual_histogram(model, out_dir, page, FIT_CHANNELS, _channel,
                                                         "per carriage, twist", columns=2))
    ic.autocorrelation_figure(
        out_dir, page, model.logs[0].sample_time_s,
        [(f"{e.label}, {c}", e.whiteness[c], e.residuals[c]["unit"]) for e in model.estimators for c in CARRIAGES],
        len(CARRIAGES), " per carriage (equation error: motor force [N], decimated to twice the filter "
                        "cutoff; simulation error: position [m])")
    ic.residual_table(page, ["estimator", "carriage"],
                      [([e.label, c], e.residuals[c], e.whiteness[c]) for e in model.estimators for c in CARRIAGES])

    page.heading("Parameters", 2, "parameters")
    _parameter_figures(model, out_dir, page)
    _parameter_tables(model, page)
    _correlation_maps(model, out_dir, page)
    page.heading("Covariance", 3)
    ic.covariance_table(page, ["estimator"], [([e.label], e.covariance) for e in model.estimators], method=True)

    page.heading("Solver (Ceres)", 2, "solver")
    ic.solver_section(page, ["estimator"], [([e.label], e.solver, e.wall_time_s, e.label) for e in model.estimators])

    page.heading("Gantry block to copy", 2, "gantry")
    page.paragraph(f"The {sel.label} estimator's gantry block (the results' gantry), in trial file syntax "
                   "(scenarios/README.md, \"Gantry trials\"): paste it over a trial file's gantry key, or give "
                   "the results file itself as a later run's --gantry.", "meta")
    if not model.gantry:
        page.note("No gantry block: the fit failed (see the status above).")
    else:
        page.preformatted(json.dumps({"gantry": model.gantry}, indent=2))
    return page
