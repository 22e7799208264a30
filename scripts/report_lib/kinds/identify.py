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

from . import common
from . import identification_common as ic
from .identification_common import M_TO_MM, Trace

KIND = "identify"
SCHEMA_VERSIONS = (1, 2)

# Parameters the toolkit identifies (src/identification/axis_model.h): name -> (label, unit).
PARAMETER_INFO = {
    "mass_kg": ("mass m", "kg"),
    "viscous_n_s_per_m": ("viscous c", "N s/m"),
    "coulomb_n": ("Coulomb L", "N"),
    "bias_n": ("bias d", "N"),
    "stribeck_n": ("Stribeck S", "N"),
}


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
class EstimatorResult(ic.Estimator):
    axes: list


@dataclass
class Model(ic.IdentificationModel):
    friction: str
    plant: object        # dict, or None (a failed fit's results carry none)
    disturbances: object
    status: str = "not recorded"
    reasons: list = None

    @property
    def axes(self):
        return [a.axis for a in self.estimators[0].axes] if self.estimators else []


def _read_axis(node, n_logs):
    node.expect("object")
    params = ic.read_parameters(node, PARAMETER_INFO)
    labels, matrix = ic.read_correlation(node, {p.name for p in params})
    covariance = ic.read_covariance(node)
    fits = ic.read_fits(node, n_logs)[None]
    residual = ic.read_residual(node.get("residual", "object"))
    whiteness = ic.read_whiteness(node.get("whiteness", "object"))
    return AxisResult(node.text("axis"), params, labels, matrix, covariance, fits, residual, whiteness,
                      ic.read_solver(node), node.opt_num("wall_time_s"))


def read(root, results_path, options):
    logs = ic.read_logs(root)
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
        axes = [_read_axis(a, len(logs)) for a in e.get("axes", "array").items()]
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
    estimator_names = [e.name for e in estimators]
    selected = ic.read_selected(root, estimator_names)
    results_dir = os.path.dirname(os.path.abspath(results_path))
    validation = ic.read_validation(root, results_dir, len(logs), estimator_names)
    plant_node = root.opt("plant", "object")
    disturbances_node = root.opt("disturbances", "array")
    plant = plant_node.value if plant_node is not None else None
    disturbances = disturbances_node.value if disturbances_node is not None else None
    status, reasons = ic.read_status(root)
    notes = ic.strings(root.get("notes", "array"))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), logs, option_pairs,
                 model.text("equation"), notes, selected, estimators, validation, friction=friction_text,
                 plant=plant, disturbances=disturbances, status=status, reasons=reasons)


# ---------------------------------------------------------------------------------------
# Figures


def _validation_figures(model, out_dir, options, page):
    result = next(e for e in model.estimators if e.name == model.validation.estimator)
    ic.validation_figures(model, out_dir, options, page, lambda axes: [Trace(a, M_TO_MM, "mm") for a in axes],
                          {a.axis: a.fits for a in result.axes}, "per axis", "per axis [mm]")


def _autocorrelation(model, out_dir, page):
    ic.autocorrelation_figure(
        out_dir, page, model.logs[0].sample_time_s,
        [(f"{e.label}, axis {a.axis}", a.whiteness, a.residual["unit"]) for e in model.estimators for a in e.axes],
        len(model.axes),
        " (equation error: force [N], decimated to twice the filter cutoff; simulation error: position [m])")


def _parameter_chart(model, out_dir, page):
    sel = model.selected_result
    columns = [(f"axis {a.axis}", a.parameters, [(e.label, e.axes[ai].parameters) for e in model.estimators])
               for ai, a in enumerate(sel.axes)]
    ic.parameter_chart(out_dir, page, model.options["confidence"], sel.label, "plant", PARAMETER_INFO,
                       [p.name for p in sel.axes[0].parameters], columns)


def _correlation_maps(model, out_dir, page):
    maps = [(f"{e.label}, axis {a.axis}", [PARAMETER_INFO.get(n, (n, ""))[0] for n in a.correlation_names],
             a.correlation) for e in model.estimators for a in e.axes]
    ic.correlation_figure(out_dir, page, maps, "per estimator and axis",
                          "for example Coulomb friction and bias when the axis rarely reverses")


# ---------------------------------------------------------------------------------------
# Page


def _parameter_table(model, page):
    ic.parameter_table(page, model.options["confidence"], ["estimator", "axis"],
                       [([e.label + (" (plant block)" if e.name == model.selected else ""), a.axis], p)
                        for e in model.estimators for a in e.axes for p in a.parameters])
    page.paragraph(ic.STANDARD_ERROR_NOTE + " Intervals: Student's t with (blocks − 1) "
                   "degrees of freedom, on the logarithm of m, c, L and S (so they stay positive) and on "
                   "d. Highlighted rows have no interval.", "meta")
    page.heading("Covariance", 3)
    ic.covariance_table(page, ["estimator", "axis"],
                        [([e.label, a.axis], a.covariance) for e in model.estimators for a in e.axes])


def _fit_table(model, page):
    ic.fit_table(page, ["estimator", "axis"],
                 [([e.label, a.axis], f) for e in model.estimators for a in e.axes for f in a.fits])
    ic.fit_note(page, "the positions", "model", "force")


def write(model, out_dir, options):
    sel = model.selected_result
    page = ic.start_page(model, KIND, [("status", model.status), ("plant block from", sel.label),
                                       ("model (per axis)", model.equation),
                                       ("friction f(v)", model.friction), ("axes", ", ".join(model.axes))])
    ic.status_note(page, model.status, model.reasons or [], "plant")

    page.heading("Fit", 2, "fit")
    fits = [f"axis {a.axis}: " + ", ".join(f"{f.fit_percent:.{ic.FIT_DIGITS}g}% on {f.file}"
                                           + (" (held out)" if f.held_out else "") for f in a.fits)
            for a in sel.axes]
    page.paragraph(f"{sel.label} (the plant block): " + "; ".join(fits) + ".")
    _fit_table(model, page)

    ic.validation_sections(model, page, "feedtune identify",
                           lambda: _validation_figures(model, out_dir, options, page),
                           lambda: ic.residual_histogram(model, out_dir, page, model.axes, lambda a: f"axis {a}",
                                                         "per axis"))
    _autocorrelation(model, out_dir, page)
    ic.residual_table(page, ["estimator", "axis"],
                      [([e.label, a.axis], a.residual, a.whiteness) for e in model.estimators for a in e.axes])

    page.heading("Parameters", 2, "parameters")
    _parameter_chart(model, out_dir, page)
    _parameter_table(model, page)
    _correlation_maps(model, out_dir, page)

    page.heading("Solver (Ceres)", 2, "solver")
    ic.solver_section(page, ["estimator", "axis"],
                      [([e.label, a.axis], a.solver, a.wall_time_s, f"{e.label}, axis {a.axis}")
                       for e in model.estimators for a in e.axes])

    page.heading("Blocks for a scenario", 2, "blocks")
    page.paragraph("The plant and disturbances blocks of the results, in scenario syntax "
                   "(scenarios/README.md); the results' uncertainty block has the interval ends as "
                   "parameter_mismatch entries and study plants.", "meta")
    if model.plant is None:
        page.note("No plant block: the fit failed (see the status above).")
    else:
        page.preformatted(json.dumps({"plant": model.plant, "disturbances": model.disturbances}, indent=2))
    return page
