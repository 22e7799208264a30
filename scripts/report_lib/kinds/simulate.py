"""Report of `feedtune simulate` results, on either plant (scenario.plant "feed_drive" or
"gantry"): metric tables for every run, and for each run that was logged (`--log`, the run
record's "log_file", "log_every" and, with trials, "logged_trial") its time series, energy,
controller signals and the path coloured by contour error (on the gantry the end effector's,
from the log's true state, and the yaw over time), each error plot with its start-up zoomed
beside it (timeseries.STARTUP_RULE). Every run with spectra (feedtune writes them
since issue 18) gets its power spectral densities, and a circle run its ballbar polar view. A scenario with learning trials (runs with
a "trials" array) also gets the learning curves and per-trial tables of kinds/learning.py."""

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..page import Num, Page
from .. import timeseries
from ..timeseries import load_log
from . import common, learning

# The figure functions import ..plots (matplotlib) when they run, not at module load:
# matplotlib takes about a second to import, and bad input is refused before any drawing.

KIND = "simulate"
SCHEMA_VERSIONS = (1,)

M_TO_MM = 1e3
M_TO_UM = 1e6
RAD_TO_URAD = 1e6

# Per-axis metrics shown, (key, column label); results/README.md defines them.
TRACKING_COLUMNS = (
    ("mean_abs_error_um", "mean |e| µm"), ("rms_error_um", "rms e µm"),
    ("max_abs_error_um", "max |e| µm"), ("convergence_time_s", "conv. s"),
    ("convergence_band_um", "band µm"), ("peak_force_n", "peak N"),
    ("saturation_time_s", "saturated s"), ("control_total_variation_n", "TV(τ) N"),
    ("control_hf_energy_n2s", "HF energy N²s"),
)
ENERGY_COLUMNS = (
    ("energy_net_j", "net J"), ("energy_copper_j", "copper J"),
    ("energy_mechanical_j", "mechanical J"), ("energy_no_regen_j", "no regen J"),
    ("energy_ideal_j", "ideal J"), ("energy_excess_j", "excess J"),
    ("work_viscous_j", "viscous J"), ("work_coulomb_j", "Coulomb J"),
    ("work_disturbance_j", "disturbance J"), ("kinetic_energy_change_j", "ΔKE J"),
)
TOTAL_KEYS = ("energy_net_j", "energy_copper_j", "energy_no_regen_j", "energy_ideal_j", "energy_excess_j")
# The whole plant's energy balance (total): energy stored (kinetic, and the gantry's flexure)
# at the end minus at the start, and what the plant dissipated inside (the flexure's damping).
PLANT_ENERGY_KEYS = ("stored_energy_change_j", "internal_dissipation_j")
CONTOUR_KEYS = ("mean_abs_contour_error_um", "rms_contour_error_um", "max_abs_contour_error_um")

# matplotlib's default colours: x and the gantry's x1 first, y second, x2 fifth.
AXIS_COLORS = {"x": "#1f77b4", "y": "#ff7f0e", "x1": "#1f77b4", "x2": "#9467bd"}
CONTOUR_COLOR = "#2ca02c"  # the contour error's spectrum beside the axes' (matplotlib's third)


@dataclass
class Axis:
    name: str
    values: dict
    signals: dict  # name -> {"rms", "max_abs", "final"}


@dataclass
class Run:
    name: str
    controller_type: str
    status: str
    reason: str
    end_time_s: float
    gains: list
    axes: list
    contour: dict
    total: dict
    headline: dict
    log: object = None
    log_file: str = ""
    log_every: object = None
    stem: str = ""
    learning: object = None     # the run's "learning" flag with trials; None without trials
    trials: list = field(default_factory=list)  # learning.Trial, with "trials" > 1
    logged_trial: int = 0       # 1-based trial of the log; 0: no trials (the run is the log)
    logged_axes: list = field(default_factory=list)  # metrics per axis of the logged run or trial
    logged_contour: dict = None  # its contour metrics
    logged_total: dict = None   # its total
    spectra: list = field(default_factory=list)  # (signal, axis, unit, frequency_hz, density)
    polar: tuple = None         # ballbar (angle_deg, radial_deviation_um) arrays
    ballbar: dict = None        # circularity_um and the reversal spikes


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    scenario: dict
    runs: list = field(default_factory=list)

    @property
    def input_files(self):
        """The logs the report reads (the output folder must not hold them)."""
        return [r.log.file for r in self.runs if r.log is not None]


def _read_axis(node):
    node.expect("object")
    values = {k: node.opt_num(k) for k, _ in TRACKING_COLUMNS + ENERGY_COLUMNS}
    signals = {}
    sig = node.opt("controller_signals", "object")
    if sig is not None:
        for name, s in sig.members():
            s.expect("object")
            signals[name] = {k: s.opt_num(k) for k in ("rms", "max_abs", "final")}
    return Axis(node.text("axis"), values, signals)


def _read_metrics(metrics):
    """(axes, contour, total) of a metrics node (a run's or a trial's); None: none of them."""
    axes, contour, total = [], None, None
    if metrics is not None:
        axes = [_read_axis(a) for a in metrics.get("axes", "array").items()]
        c = metrics.opt("contour", "object")
        if c is not None:
            contour = {k: c.opt_num(k) for k in CONTOUR_KEYS + ("convergence_time_s",)}
            for approx in ("tangential_approximation", "circular_approximation"):
                a = c.opt(approx, "object")
                contour[approx] = {k: a.opt_num(k) for k in CONTOUR_KEYS} if a is not None else None
        t = metrics.opt("total", "object")
        if t is not None:
            total = {k: t.opt_num(k) for k in TOTAL_KEYS + PLANT_ENERGY_KEYS}
    return axes, contour, total


def _read_trial(node):
    """One entry of a run's "trials" array: {trial, status, reason, end_time_s, metrics}, the
    metrics in the run's layout."""
    node.expect("object")
    axes, contour, total = _read_metrics(node.get("metrics", "object"))
    trial = learning.Trial(node.get("trial", "integer").value, node.text("status"), node.text("reason", ""),
                           {a.name: {k: a.values[k] for k, _, _ in learning.CHANNEL_KEYS} for a in axes},
                           {a.name: a.signals for a in axes}, learning.trial_values(contour, axes, total))
    return trial, (axes, contour, total)


def _read_run(node, results_dir, taken):
    node.expect("object")
    gains = []
    g = node.opt("gains", "object")
    if g is not None:
        for k, v in g.members():
            gains.append((k, float(v.expect("number").value)))
    metrics = node.opt("metrics", "object")
    axes, contour, total = _read_metrics(metrics)
    run = Run(name=node.text("controller"), controller_type=node.text("controller_type"),
              status=node.text("status"), reason=node.text("reason", ""),
              end_time_s=node.num("end_time_s"), gains=gains, axes=axes,
              contour=contour, total=total, headline=common.headline(metrics))
    run.stem = common.file_stem(run.name, taken)
    learn = node.opt("learning", "bool")
    run.learning = learn.value if learn is not None else None
    trials = node.opt("trials", "array")
    trial_parts = []
    if trials is not None:
        for t in trials.items():
            trial, parts = _read_trial(t)
            run.trials.append(trial)
            trial_parts.append(parts)
    run.logged_axes, run.logged_contour, run.logged_total = axes, contour, total
    _read_analysis(node, metrics, run)
    log_file = node.opt("log_file", "string")
    if log_file is not None:
        every = node.opt("log_every", "integer")
        run.log_file = log_file.value
        run.log_every = every.value if every is not None else None
        logged = node.opt("logged_trial", "integer")
        if logged is not None and run.trials:
            if not 1 <= logged.value <= len(run.trials):
                raise logged.error(f"got {logged.value}: not a trial of this run (1 to {len(run.trials)})")
            run.logged_trial = logged.value
            # The log's trial may not be the last (feedtune simulate --log-trial): its checks
            # compare with that trial's metrics, not the headline's.
            run.logged_axes, run.logged_contour, run.logged_total = trial_parts[logged.value - 1]
        path = os.path.join(results_dir, log_file.value)
        run.log = load_log(path, run.log_every, log_file)
        if axes and len(run.log.axes) != len(axes):
            raise log_file.error(f"log '{path}' has {len(run.log.axes)} axis(es), the run's metrics "
                                 f"{len(axes)}: the log belongs to another run")
    return run


def _numbers(node):
    """An array of numbers (null, the writer's non-finite value, read as NaN) as a float array."""
    values = []
    for item in node.items():
        values.append(math.nan if item.value is None else float(item.expect("number").value))
    return np.asarray(values, dtype=float)


def _read_analysis(node, metrics, run):
    """The run's spectra, ballbar block and polar view, when the results carry them."""
    spectra = node.opt("spectra", "array")
    if spectra is not None:
        for s in spectra.items():
            f, d = _numbers(s.get("frequency_hz", "array")), _numbers(s.get("density", "array"))
            if len(f) != len(d):
                raise s.error(f"frequency_hz has {len(f)} values, density {len(d)}: they must pair up")
            run.spectra.append((s.text("signal"), s.text("axis", ""), s.text("unit", ""), f, d))
    polar = node.opt("ballbar_polar", "object")
    if polar is not None:
        angle, dr = _numbers(polar.get("angle_deg", "array")), _numbers(polar.get("radial_deviation_um", "array"))
        if len(angle) != len(dr):
            raise polar.error(f"angle_deg has {len(angle)} values, radial_deviation_um {len(dr)}")
        run.polar = (angle, dr)
    b = metrics.opt("ballbar", "object") if metrics is not None else None
    if b is not None:
        spikes = b.opt("reversal_spikes", "array")
        run.ballbar = {"circularity_um": b.opt_num("circularity_um"),
                       "spikes": [(sp.opt_num("angle_deg"), sp.opt_num("peak_um"), sp.opt_num("duration_s"))
                                  for sp in (spikes.items() if spikes is not None else [])]}


def read(root, results_path, options):
    scen = root.get("scenario", "object")
    scenario = {
        "name": scen.text("name"),
        "description": scen.text("description", ""),
        "file": scen.text("file", ""),
        "trajectory": scen.text("trajectory", ""),
        "plant": scen.text("plant", "feed_drive"),
        "sample_time_s": scen.opt_num("sample_time_s"),
        "substeps": scen.value.get("substeps"),
        "trials": scen.value.get("trials"),
    }
    results_dir = os.path.dirname(os.path.abspath(results_path))
    taken = set()
    runs = [_read_run(n, results_dir, taken) for n in root.get("runs", "array").items()]
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), scenario, runs)


# ---------------------------------------------------------------------------------------
# Figures


def startup_window(run):
    """The start-up view's window (t0, t1) [s] of a logged run (timeseries.STARTUP_RULE), from
    the convergence times of the logged run or trial."""
    times = [a.values["convergence_time_s"] for a in run.logged_axes]
    if run.logged_contour is not None:
        times.append(run.logged_contour["convergence_time_s"])
    return timeseries.startup_window(run.log.t, times)


def _zoom(window):
    """The window to draw, None when it is empty (a log whose rows all have one time)."""
    return window if window[1] > window[0] else None


def _startup_caption(window):
    if _zoom(window) is None:
        return ""
    return (f" Right: the start-up, t = {window[0]:.4g} to {window[1]:.4g} s ({timeseries.STARTUP_RULE}), "
            "its own y scale.")


def _run_figures(run, out_dir, options, contour_colours, page):
    from .. import plots
    from ..plots import Line, Panel
    ts, stem, mp = run.log, run.stem, options.max_points
    axes = ts.axes
    every = f"every {run.log_every} samples" if run.log_every else "at an unknown interval"
    decimated = len(ts) > mp
    tail = (f" {len(ts)} logged samples ({every}), drawn as a min/max envelope of about {mp} points."
            if decimated else f" {len(ts)} logged samples ({every}).")

    name = f"{stem}_position.png"
    plots.time_series(os.path.join(out_dir, name), f"{run.name}: reference and actual position", [
        Panel(f"{a} [mm]", [Line(ts.t, ts.axis("pos", a) * M_TO_MM, f"actual {a}",
                                 {"color": AXIS_COLORS.get(a), "linewidth": 1.6}),
                            Line(ts.t, ts.axis("ref", a) * M_TO_MM, f"reference {a}", plots.REFERENCE_STYLE)])
        for a in axes], mp)
    page.figure(name, f"Reference q_ref and actual position q per axis [mm]; at this scale they "
                      f"usually coincide: the next figure shows the difference.{tail}")

    name = f"{stem}_tracking_error.png"
    panels = [Panel(f"e_{a} [µm]", [Line(ts.t, ts.error(a) * M_TO_UM, f"e_{a} = q_ref - q",
                                         {"color": AXIS_COLORS.get(a)})]) for a in axes]
    if ts.has_contour:
        panels.append(Panel("contour [µm]", [Line(ts.t, ts.contour * M_TO_UM, "signed contour error",
                                                  {"color": plots.COLORS[2]})]))
    window = startup_window(run)
    plots.time_series(os.path.join(out_dir, name), f"{run.name}: tracking error", panels, mp,
                      zoom=_zoom(window))
    page.figure(name, "Tracking error e = q_ref - q per axis [µm] at the logged samples"
                + ("; the exact contour error (distance to the path, positive to the left of the "
                   "direction of travel) [µm]." if ts.has_contour else ".") + _startup_caption(window))

    name = f"{stem}_force.png"
    panels = []
    for a in axes:
        lines = [Line(ts.t, ts.axis("force", a), f"applied τ_{a}", {"color": AXIS_COLORS.get(a)})]
        if ts.saturated(a).any():
            lines.append(Line(ts.t, ts.axis("command", a), f"command {a} (before the limit)",
                              {"color": "black", "linewidth": 0.7, "alpha": 0.6}))
        panels.append(Panel(f"τ_{a} [N]", lines))
    plots.time_series(os.path.join(out_dir, name), f"{run.name}: control force", panels, mp)
    page.figure(name, "Applied control force per axis [N] (held over each sample interval); "
                      "where the actuator limit clipped the command, the command is drawn too.")

    name = f"{stem}_energy.png"
    works = {a: ts.mechanical_work(a) for a in axes}
    lines = [Line(ts.t, works[a], f"axis {a}", {"color": AXIS_COLORS.get(a)}) for a in axes]
    if len(axes) > 1:
        lines.append(Line(ts.t, sum(works.values()), "sum of axes", {"color": "black", "linewidth": 1.3}))
    plots.time_series(os.path.join(out_dir, name), f"{run.name}: cumulative mechanical work", [
        Panel("∫ τ q' dt [J]", lines,
              note="mechanical work only: copper loss needs the motor constants, which the log does not carry")],
        mp)
    check = []
    for i, a in enumerate(axes):
        sim = run.logged_axes[i].values["energy_mechanical_j"] if i < len(run.logged_axes) else math.nan
        check.append(f"axis {a}: {works[a][-1]:.4g} J from the log, {sim:.4g} J from the simulator")
    total = run.logged_total
    copper = total["energy_copper_j"] if total else math.nan
    net = total["energy_net_j"] if total else math.nan
    page.figure(name, "Cumulative mechanical work ∫ τ q' dt per axis [J], integrated from the log "
                      "(applied force times the true position increment). The energy model's copper "
                      "loss ∫ Z (τ/Ku)² dt needs the motor constants Ku and Z, which the log does not "
                      "carry, so it is not in this plot: over the whole run the simulator reports "
                      f"copper loss {copper:.4g} J and net energy {net:.4g} J (sum of axes). "
                      "Check: " + "; ".join(check) +
                      ("." if run.log_every == 1 else
                       f" (the log keeps {every} only, so its integral is approximate; "
                       "--log-every 1 makes it exact)."))

    signals = list(ts.signals)
    others = [s for s in signals if not common.ADAPTIVE_GAIN.match(s)]
    groups = [("controller_signals", "sliding variables and controller signals"
               if {"s", "sigma", "sliding"} & set(others) else "controller signals", others),
              ("adaptive_gains", "adaptive gains", [s for s in signals if common.ADAPTIVE_GAIN.match(s)])]
    for suffix, what, names in groups:
        if not names:
            continue
        panels = []
        for s in names:
            desc, unit = common.SIGNAL_INFO.get(s, (s, ""))
            lines = [Line(ts.t, ts.signal(s, a), f"{s}_{a}", {"color": AXIS_COLORS.get(a)}) for a in axes]
            panels.append(Panel(f"{s} [{unit}]" if unit else s, lines, title=desc))
        name = f"{stem}_{suffix}.png"
        plots.time_series(os.path.join(out_dir, name), f"{run.name}: {what}", panels, mp)
        page.figure(name, f"The controller's {what} per axis, as logged ("
                    + ", ".join(f"{s}: {common.SIGNAL_INFO.get(s, (s, ''))[0]}" for s in names) + ").")

    if ts.has_contour:
        name = f"{stem}_path_contour.png"
        mag = np.abs(ts.contour) * M_TO_UM
        ref, actual = ts.path()
        what = "end effector" if ts.is_gantry else "path"
        plots.path_contour(os.path.join(out_dir, name),
                           f"{run.name}: {what} coloured by |contour error|",
                           tuple(v * M_TO_MM for v in ref), tuple(v * M_TO_MM for v in actual),
                           mag, contour_colours, mp)
        page.figure(name, ("The gantry's end effector (X − Y sin Θ, Y cos Θ) of the true state q = "
                           "(X, Θ, Y) [mm] over the reference path (ref_x1, ref_y)"
                           if ts.is_gantry else "The actual path (x, y) [mm] over the reference path")
                    + ", coloured by the magnitude of the exact contour error [µm], as paper 000's "
                      "Figure 3; the colour scale is the same for every controller of this report: "
                    + contour_colours.describe() + ".")

    if ts.is_gantry:
        name = f"{stem}_yaw.png"
        twist = ts.axis("pos", "x1") - ts.axis("pos", "x2")
        plots.time_series(os.path.join(out_dir, name), f"{run.name}: yaw of the cross-arm", [
            Panel("Θ [µrad]", [Line(ts.t, ts.state("q_Theta") * RAD_TO_URAD, "yaw Θ (q_Theta)",
                                    {"color": plots.COLORS[3]})]),
            Panel("x1 − x2 [µm]", [Line(ts.t, twist * M_TO_UM, "carriage twist x1 − x2 (true positions)",
                                        {"color": plots.COLORS[4]})])], mp)
        page.figure(name, "Yaw Θ of the cross-arm over time [µrad] (the flexures' twist, from the "
                          "log's true state q_Theta), and the difference of the two X carriages' true "
                          f"positions x1 − x2 [µm], which the yaw makes.{tail}")


def _analysis_figures(run, out_dir, page):
    """Spectra (log-log) and the ballbar's polar view of one run, from its results alone."""
    from .. import plots
    import matplotlib.pyplot as plt
    drawn = [s for s in run.spectra if np.any((s[3] > 0) & (s[4] > 0))]
    if drawn:
        groups = [("error", [s for s in drawn if s[0] != "force"], "PSD [µm²/Hz]", M_TO_UM ** 2),
                  ("force", [s for s in drawn if s[0] == "force"], "PSD [N²/Hz]", 1.0)]
        groups = [g for g in groups if g[1]]
        fig, axs = plt.subplots(len(groups), 1, figsize=(9, 3.2 * len(groups)), squeeze=False)
        for ax, (_, series, ylabel, scale) in zip(axs[:, 0], groups):
            for signal, axis, _, f, d in series:
                keep = (f > 0) & (d > 0)
                label = f"{signal.replace('_', ' ')} {axis}".strip()
                colour = AXIS_COLORS.get(axis) if axis else CONTOUR_COLOR
                ax.loglog(f[keep], d[keep] * scale, label=label, color=colour, linewidth=1.0)
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize="small")
        axs[-1, 0].set_xlabel("frequency [Hz]")
        fig.suptitle(f"{run.name}: power spectral densities (Welch)")
        fig.tight_layout()
        name = f"{run.stem}_spectra.png"
        plots._save(fig, os.path.join(out_dir, name))
        page.figure(name, "Welch power spectral densities (Hann, 50% overlap, one-sided) of the tracking "
                          "error per axis, the contour error and the applied force, log-spaced bins. "
                          "chatter_band_power_n2 in the tables is the force PSD's integral above the "
                          "scenario's chatter_cutoff_hz.")
    if run.polar is not None and len(run.polar[0]) > 1 and np.any(np.isfinite(run.polar[1])):
        angle, dr = run.polar
        span = float(np.nanmax(np.abs(dr))) or 1.0
        # Magnified: the nominal circle at radius 1, the deviation scaled so the largest is 0.4.
        gain = 0.4 / span
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="polar")
        th = np.radians(angle)
        order = np.argsort(th)
        ax.plot(np.linspace(0, 2 * np.pi, 361), np.ones(361), color="0.6", linewidth=0.8, label="nominal")
        ax.plot(th[order], 1.0 + gain * dr[order], color=AXIS_COLORS["x"], linewidth=1.2, label="measured")
        ax.set_ylim(0, 1.5)
        ax.set_yticks([1.0 - gain * span, 1.0, 1.0 + gain * span])
        ax.set_yticklabels([f"{-span:.3g} µm", "0", f"+{span:.3g} µm"], fontsize="small")
        circ = run.ballbar["circularity_um"] if run.ballbar else math.nan
        ax.set_title(f"{run.name}: radial deviation, circularity {circ:.3g} µm")
        ax.legend(loc="lower right", fontsize="small")
        name = f"{run.stem}_ballbar.png"
        plots._save(fig, os.path.join(out_dir, name))
        page.figure(name, "Ballbar view: radial deviation of the true point from the circle after the ramp-in, "
                          "magnified about the nominal circle (radius 1); circularity = max - min; the "
                          "reversal spikes at the quadrants are in the table below.")
        if run.ballbar and run.ballbar["spikes"]:
            page.table(["angle °", "peak µm", "duration s"],
                       [[Num(a), Num(p), Num(d)] for a, p, d in run.ballbar["spikes"]])


def _comparison_figures(runs, out_dir, options, page):
    from .. import plots
    from ..plots import Line, Panel
    mp = options.max_points
    logged = [r for r in runs if r.log is not None and r.log.plottable]
    colours = {r.name: plots.COLORS[i % len(plots.COLORS)] for i, r in enumerate(logged)}
    axes = logged[0].log.axes
    panels = [Panel(f"|e_{a}| [µm]", [Line(r.log.t, r.log.error(a) * M_TO_UM, r.name, {"color": colours[r.name]})
                                     for r in logged if a in r.log.axes], logy=True) for a in axes]
    with_contour = [r for r in logged if r.log.has_contour]
    if with_contour:
        panels.append(Panel("|contour| [µm]", [Line(r.log.t, r.log.contour * M_TO_UM, r.name,
                                                    {"color": colours[r.name]}) for r in with_contour],
                            logy=True))
    windows = [startup_window(r) for r in logged]
    window = (min(w[0] for w in windows), max(w[1] for w in windows))
    plots.time_series(os.path.join(out_dir, "compare_errors.png"), "tracking and contour error by controller",
                      panels, mp, zoom=_zoom(window))
    page.figure("compare_errors.png", "Magnitude of the tracking error per axis and of the contour error "
                                      "[µm], log scale, one line per controller." + _startup_caption(window)
                + (" The window is the widest of the controllers' own." if _zoom(window) else ""))
    lines = [Line(r.log.t, sum(r.log.mechanical_work(a) for a in r.log.axes), r.name, {"color": colours[r.name]})
             for r in logged]
    plots.time_series(os.path.join(out_dir, "compare_energy.png"), "cumulative mechanical work by controller",
                      [Panel("∫ τ q' dt [J]", lines, note="sum of axes; mechanical work only (no copper loss)")],
                      mp)
    page.figure("compare_energy.png", "Cumulative mechanical work ∫ τ q' dt summed over the axes [J], "
                                      "one line per controller (copper loss not included: see the "
                                      "energy figure of each controller).")


# ---------------------------------------------------------------------------------------
# Page


def _tables(model, page):
    runs = model.runs
    rows, bad = [], []
    for r in runs:
        if r.status != "completed":
            bad.append(len(rows))
        rows.append([r.name, r.controller_type, r.status, Num(r.end_time_s),
                     *[Num(r.headline[k]) for k, _, _ in common.HEADLINE], r.reason])
    page.table(["controller", "type", "status", "end s",
                *[f"{lbl} {unit}" for _, lbl, unit in common.HEADLINE], "reason"], rows, bad)

    page.heading("Tracking, convergence and control effort per axis", 3)
    rows = []
    for r in runs:
        for a in r.axes:
            rows.append([r.name, a.name, *[Num(a.values[k]) for k, _ in TRACKING_COLUMNS]])
    page.table(["controller", "axis", *[lbl for _, lbl in TRACKING_COLUMNS]], rows)

    page.heading("Contour error", 3)
    rows = []
    for r in runs:
        c = r.contour
        if c is None:
            rows.append([r.name, "not computed (metrics.contour off)", "", "", "", "", ""])
            continue
        tan, circ = c.get("tangential_approximation") or {}, c.get("circular_approximation") or {}
        rows.append([r.name, Num(c["mean_abs_contour_error_um"]), Num(c["rms_contour_error_um"]),
                     Num(c["max_abs_contour_error_um"]), Num(c["convergence_time_s"]),
                     Num(tan.get("rms_contour_error_um", math.nan)),
                     Num(circ.get("rms_contour_error_um", math.nan))])
    page.table(["controller", "mean µm", "rms µm", "max µm", "conv. s", "tangential approx. rms µm",
                "circular approx. rms µm"], rows)

    page.heading("Energy per axis", 3)
    rows = []
    for r in runs:
        for a in r.axes:
            rows.append([r.name, a.name, *[Num(a.values[k]) for k, _ in ENERGY_COLUMNS]])
        if r.total is not None:
            rows.append([r.name, "total", *[Num(r.total.get(k, math.nan)) for k, _ in ENERGY_COLUMNS]])
    page.table(["controller", "axis", *[lbl for _, lbl in ENERGY_COLUMNS]], rows)
    page.paragraph("net = copper loss ∫ Z (τ/Ku)² dt + mechanical work ∫ τ q' dt (braking regenerated); "
                   "no regen counts only positive mechanical power; ideal is the net energy of the force "
                   "that makes the true plant follow the reference exactly; excess = net − ideal. "
                   "Definitions: results/README.md.", "meta")
    rows = [[r.name, *[Num(r.total.get(k, math.nan)) for k in PLANT_ENERGY_KEYS]] for r in runs
            if r.total is not None and any(not math.isnan(r.total.get(k, math.nan)) for k in PLANT_ENERGY_KEYS)]
    if rows:
        page.table(["controller", "stored energy change J", "internal dissipation J"], rows)
        page.paragraph("The whole plant's balance: the mechanical work of all channels = stored energy "
                       "change (kinetic, and the gantry flexures' potential energy, end minus start) + "
                       "viscous, Coulomb and disturbance work + internal dissipation (the flexures' "
                       "damping; zero on the feed drive).", "meta")

    sig_rows = []
    for r in runs:
        for a in r.axes:
            for s, v in a.signals.items():
                unit = common.SIGNAL_INFO.get(s, (s, ""))[1]
                sig_rows.append([r.name, a.name, s, unit, Num(v["rms"]), Num(v["max_abs"]), Num(v["final"])])
    if sig_rows:
        page.heading("Controller signals", 3)
        page.table(["controller", "axis", "signal", "unit", "rms", "max |.|", "final"], sig_rows)


def write(model, out_dir, options):
    from .. import plots
    sc = model.scenario
    page = Page(f"feedtune report: {sc['name']} (simulate)")
    runs = model.runs
    logged = [r for r in runs if r.log is not None and r.log.plottable]

    with page.provenance("Scenario and context"):
        if sc["description"]:
            page.paragraph(sc["description"])
        page.keyvalues([("results file", model.results_path), ("kind", "simulate"),
                        ("schema_version", model.schema_version), ("scenario file", sc["file"]),
                        ("plant", sc["plant"]), ("trajectory", sc["trajectory"]),
                        ("sample time Ts [s]", sc["sample_time_s"]), ("RK4 substeps", sc["substeps"]),
                        ("trials", sc["trials"]), *model.context])

    page.heading("Summary", 2, "summary")
    if not runs:
        page.note("The results file has no runs.")
        return page
    if not any(r.log is not None for r in runs):
        page.note("No run has a time-series log, so this report shows metric tables and the figures "
                  "drawn from the results (spectra, ballbar) only. For plots "
                  "over time and the path coloured by contour error, simulate with a log: "
                  "feedtune simulate SCENARIO.json -o OUT.json --log run.csv --log-every 10")
    plots.metric_panels(os.path.join(out_dir, "summary_metrics.png"), "headline metrics by controller",
                        [r.name for r in runs],
                        [(lbl, unit, [r.headline[k] for r in runs]) for k, lbl, unit in common.HEADLINE])
    page.figure("summary_metrics.png", "Headline metrics per controller (as the batch engine defines "
                                       "them: worst axis for errors and times, sum of axes for energies). "
                                       "n/a: not available for that run.")
    with_trials = [r for r in runs if len(r.trials) > 1]
    if with_trials:
        page.paragraph("The scenario runs learning trials: each run's metrics (the tables here) are "
                       "those of its last trial; the learning curves and the per-trial tables follow.",
                       "meta")
    _tables(model, page)
    if with_trials:
        gantry = sc["plant"] == "gantry"
        learning.write_sections(page, [learning.LearningRun(r.name, r.controller_type, r.learning, r.trials)
                                       for r in runs], out_dir, options,
                                path_point="the end effector" if gantry else "the path point")

    if len(logged) > 1:
        page.heading("Controllers compared over time", 2, "compare")
        _comparison_figures(runs, out_dir, options, page)

    contour_colours = plots.contour_scale([np.abs(r.log.contour) * M_TO_UM for r in logged if r.log.has_contour])
    for r in runs:
        page.heading(f"Controller {r.name} ({r.controller_type})", 2, f"run-{r.stem}")
        if r.status != "completed":
            page.note(f"The run stopped early: status {r.status} at t = {r.end_time_s:.6g} s"
                      + (f": {r.reason}" if r.reason else "") + ". Its time series end there.")
        if r.log is None:
            page.note("No time series for this run: it was simulated without --log, so only its "
                      "metrics are reported (tables above).")
        elif not r.log.plottable:
            page.note(f"The log {r.log_file} has {len(r.log)} row(s), too few to plot: the run stopped "
                      "at its first samples.")
        else:
            every = f"every {r.log_every} samples" if r.log_every else "logging interval not recorded"
            trial = (f", trial {r.logged_trial} of {len(r.trials)}"
                     + (" (not the last: the tables' metrics are the last trial's)"
                        if r.logged_trial != len(r.trials) else "")) if r.logged_trial else ""
            page.paragraph(f"Log: {r.log_file} ({len(r.log)} rows, {every}{trial}).", "meta")
            _run_figures(r, out_dir, options, contour_colours, page)
        _analysis_figures(r, out_dir, page)
        if r.gains:
            page.open_details(f"gains of {r.name} ({len(r.gains)})")
            page.table(["gain", "value"], [[k, Num(v)] for k, v in r.gains])
            page.close_details()
    return page
