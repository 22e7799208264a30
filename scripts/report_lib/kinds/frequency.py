"""Report of `feedtune frequency` results: per controller and channel, the stability margins
(measured on the sampled nonlinear loop and, for the linear controllers, analytic), Bode plots
of S, T and L with the margins marked, of the process sensitivity PS, and a Nyquist plot of L
with the -1 point and the modulus-margin circle (README, "Reports"; the writer is
src/io/frequency_json.cpp, frequency_results_json).

Measured responses are drawn as markers (one per excited line of the multisine), analytic ones
as lines. The writer stores null for a margin whose crossing is not within the response (the
margin is unbounded there) and for values that do not exist; both show as a dash.
"""

import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num, Page
from . import common

KIND = "frequency"
SCHEMA_VERSIONS = (1,)

COMPLETED = "completed"
# The transfer functions of a response (key, symbol, what it is), in the order drawn.
FUNCTIONS = (("sensitivity", "S", "sensitivity 1 / (1 + L)"),
             ("complementary_sensitivity", "T", "complementary sensitivity L / (1 + L)"),
             ("open_loop", "L", "open loop"),
             ("process_sensitivity", "PS", "process sensitivity: position per force added to the command"))
PARTS = ("magnitude_db", "phase_deg", "real", "imag")
# Margins of a response (key, label, unit), each with the frequency it is read at.
MARGINS = (("gain_margin_db", "phase_crossover_hz", "GM", "dB"),
           ("gain_reduction_margin_db", "reduction_crossover_hz", "gain-reduction margin", "dB"),
           ("phase_margin_deg", "gain_crossover_hz", "PM", "°"),
           ("modulus_margin", "modulus_frequency_hz", "modulus margin", ""))
MARGIN_KEYS = tuple(k for m in MARGINS for k in m[:2]) + ("bandwidth_hz",)
EXCITATION_KEYS = (("kind", "excitation"), ("amplitude_rms_n", "amplitude RMS [N]"),
                   ("operating_velocity_m_s", "operating velocity [m/s]"), ("lines", "excited lines"),
                   ("min_hz", "lowest line [Hz]"), ("max_hz", "highest line [Hz]"),
                   ("period_samples", "samples per period"), ("settle_periods", "settling periods"),
                   ("periods", "analysed periods"))
# The Nyquist plot is zoomed on the -1 point, the region the margins are about: L of a loop
# with an integrator grows without bound at low frequency and would shrink that region to a dot.
NYQUIST_HALF_WIDTH = 2.5


@dataclass
class Response:
    frequency_hz: np.ndarray
    functions: dict  # key of FUNCTIONS -> {part: np.ndarray}

    @property
    def empty(self):
        return self.frequency_hz.size == 0


@dataclass
class Loop:
    controller: str
    type: str
    channel: str
    status: str
    reason: str
    reversed: bool
    saturated: bool
    measured_margins: dict
    measured: Response
    analytic_available: bool
    analytic_reason: str
    analytic_margins: dict   # empty when not available
    analytic: Response       # None when not available
    learning: dict = None    # the learning law's per-trial map (frequency_hz, factor, residual, ...) or None

    @property
    def doubtful(self):
        return self.status != COMPLETED or self.reversed or self.saturated

    @property
    def drawn(self):
        return not self.measured.empty or (self.analytic is not None and not self.analytic.empty)


@dataclass
class Model:
    results_path: str
    schema_version: int
    context: list
    scenario: dict
    excitation: list
    loops: list


def _numbers(node, key, length=None):
    """The array `key` of numbers (null: NaN), of `length` items when given."""
    array = node.get(key, "array")
    values = []
    for item in array.items():
        if item.value is None:
            values.append(math.nan)
        else:
            values.append(float(item.expect("number").value))
    if length is not None and len(values) != length:
        raise array.error(f"got {len(values)} values: must have one per frequency ({length})")
    return np.asarray(values, dtype=float)


def _response(node):
    node.expect("object")
    f = _numbers(node, "frequency_hz")
    freq = node.child("frequency_hz")
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise freq.error("must be positive frequencies (a Bode plot has a log frequency axis)")
    if np.any(np.diff(f) <= 0):
        raise freq.error("must be increasing")
    functions = {}
    for key, _, _ in FUNCTIONS:
        fn = node.get(key, "object")
        functions[key] = {part: _numbers(fn, part, len(f)) for part in PARTS}
    return Response(f, functions)


def _learning(loop_node):
    """The learning block when the loop learns over trials (absent in older results): the
    frequencies, |factor| (from its dB magnitude) and 1 - Q, or None."""
    if not loop_node.has("learning"):
        return None
    node = loop_node.get("learning", "object")
    if not node.get("available", "bool").value:
        return None
    f = _numbers(node, "frequency_hz")
    factor = node.get("factor", "object")
    magnitude = 10.0 ** (_numbers(factor, "magnitude_db", len(f)) / 20.0)
    return {"frequency_hz": f, "factor": magnitude, "residual": _numbers(node, "residual", len(f)),
            "max_factor": node.num("max_factor"), "max_factor_hz": node.num("max_factor_hz"),
            "monotonic": node.get("monotonic", "bool").value}


def _learning_plot(plots, path, title, learning):
    """|Q (1 - gamma z^lead G)| per trial and 1 - Q over frequency, with the convergence bound 1."""
    plt = plots.plt
    fig, ax = plt.subplots(figsize=(plots.WIDTH_IN, 3.6))
    f = learning["frequency_hz"]
    ax.plot(f, learning["factor"], color=plots.COLORS[0], label="|factor| per trial")
    ax.plot(f, learning["residual"], color=plots.COLORS[2], linestyle="--", label="1 − Q (not learned)")
    ax.axhline(1.0, color=MODULUS_COLOUR, linewidth=0.9, label="1: monotonic convergence bound")
    ax.set_xscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("ratio")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title, loc="left")
    fig.tight_layout()
    plots._save(fig, path)


def _margins(node):
    node.expect("object")
    return {k: node.num(k) for k in MARGIN_KEYS}


def read(root, results_path, options):
    sc = root.get("scenario", "object")
    scenario = {"name": sc.text("name"), "description": sc.text("description", ""),
                "plant": sc.text("plant"), "sample_time_s": sc.num("sample_time_s"),
                "computation_delay": sc.get("computation_delay", "bool").value}
    ex = root.get("excitation", "object")
    excitation = []
    for key, label in EXCITATION_KEYS:
        if ex.has(key):
            value = ex.value[key]
            excitation.append((label, value if isinstance(value, str) else ex.num(key)))
    loops = []
    for node in root.get("loops", "array").items():
        node.expect("object")
        m = node.get("measured", "object")
        a = node.get("analytic", "object")
        available = a.get("available", "bool").value
        loops.append(Loop(
            node.text("controller"), node.text("type"), node.text("channel"),
            m.text("status"), m.get("reason", "string").value, m.get("reversed", "bool").value,
            m.get("saturated", "bool").value, _margins(m.get("margins", "object")),
            _response(m.get("response", "object")), available, a.get("reason", "string").value,
            _margins(a.get("margins", "object")) if available else {},
            _response(a.get("response", "object")) if available else None,
            _learning(node)))
    return Model(results_path, root.value["schema_version"], common.context_pairs(root), scenario, excitation,
                 loops)


def _status_text(loop):
    notes = []
    if loop.status != COMPLETED:
        notes.append(f"not completed ({loop.status})")
    if loop.reversed:
        notes.append("reversed")
    if loop.saturated:
        notes.append("saturated")
    text = ", ".join(notes) or "ok"
    return f"{text}: {loop.reason}" if loop.reason else text


def _margin_cells(margins):
    return [Num(margins.get(k, math.nan)) for k in MARGIN_KEYS]


def write(model, out_dir, options):
    from .. import plots  # matplotlib, imported only to draw (bad input is refused faster)
    sc = model.scenario
    page = Page(f"feedtune report: {sc['name']} (frequency response)")

    page.heading("Margins", 2, "margins")
    if not model.loops:
        page.note("The results file has no loops.")
    else:
        header = ["controller", "type", "channel", "response"]
        for _, _, label, unit in MARGINS:
            header += [f"{label} [{unit}]" if unit else label, "at [Hz]"]
        header += ["bandwidth [Hz]", "status"]
        rows, bad = [], []
        for loop in model.loops:
            if loop.doubtful:
                bad.append(len(rows))
            rows.append([loop.controller, loop.type, loop.channel, "measured",
                         *_margin_cells(loop.measured_margins), _status_text(loop)])
            if loop.analytic_available:
                rows.append([loop.controller, loop.type, loop.channel, "analytic",
                             *_margin_cells(loop.analytic_margins), ""])
            else:
                rows.append([loop.controller, loop.type, loop.channel, "analytic",
                             *[""] * len(MARGIN_KEYS), f"not available: {loop.analytic_reason}"])
        page.table(header, rows, bad)
        page.paragraph(
            "GM: how far the loop gain may rise before instability, read where the phase of L crosses "
            "−180° with |L| < 1; gain-reduction margin: how far it may fall, where the phase crosses −180° "
            "with |L| > 1 (a loop with an integrator); PM: 180° + ∠L where |L| crosses 1; modulus margin: "
            "min |1 + L| = 1 / max |S|, the distance of L from −1; bandwidth: where |T| first falls below "
            "−3 dB. A dash: the crossing is not within the response's frequencies (that margin is unbounded "
            "there). Highlighted rows: a measurement that did not complete, reversed the axis (Coulomb "
            "friction crossed: not the linear response) or saturated the force.", "meta")
        doubtful = [lp for lp in model.loops if lp.doubtful]
        if doubtful:
            page.note("Doubtful measurements: " + "; ".join(
                f"{lp.controller} {lp.channel}: {_status_text(lp)}" for lp in doubtful) + ".")

    taken = set()
    for loop in model.loops:
        name = f"{loop.controller} {loop.channel}"
        stem = common.file_stem(f"{loop.controller}_{loop.channel}", taken)
        page.heading(f"{name} ({loop.type})", 2, stem)
        if not loop.drawn:
            why = f" ({loop.analytic_reason})" if loop.analytic_reason else ""
            page.note(f"No response to draw: the measurement has no points ({_status_text(loop)}) and "
                      f"there is no analytic one{why}.")
            continue
        source = "measured (markers)" + (", analytic (lines)" if loop.analytic is not None else
                                         f"; no analytic response: {loop.analytic_reason}")
        _bode_loop(plots, os.path.join(out_dir, f"{stem}_bode.png"), f"{name}: S, T and L", loop)
        page.figure(f"{stem}_bode.png",
                    f"{name}: Bode plots of S and T (left) and of the open loop L (right), {source}. On L, "
                    "the gain margin (GM) is marked at the phase crossover and the phase margin (PM) at the "
                    "gain crossover; on S, its peak 1 / modulus margin; on T, the bandwidth.")
        _bode_process(plots, os.path.join(out_dir, f"{stem}_ps.png"), f"{name}: process sensitivity PS", loop)
        page.figure(f"{stem}_ps.png", f"{name}: process sensitivity PS (position per force added to the "
                                      f"command, dB re 1 m/N), {source}: the loop's compliance to a force "
                                      "disturbance.")
        _nyquist(plots, os.path.join(out_dir, f"{stem}_nyquist.png"), f"{name}: Nyquist plot of L", loop)
        page.figure(f"{stem}_nyquist.png",
                    f"{name}: Nyquist plot of L, {source}, zoomed on the −1 point (±{NYQUIST_HALF_WIDTH:g} "
                    "around it; points further out are off the axes), with the modulus-margin circle "
                    "(radius min |1 + L|) around −1 and the unit circle (|L| = 1, where the PM is read).")
        if loop.learning is not None:
            lr = loop.learning
            _learning_plot(plots, os.path.join(out_dir, f"{stem}_learning.png"),
                           f"{name}: learning over trials", lr)
            verdict = ("below 1 everywhere: the error converges monotonically" if lr["monotonic"] else
                       "above 1 somewhere: errors at those frequencies grow from trial to trial")
            page.figure(f"{stem}_learning.png",
                        f"{name}: the learning law's per-trial factor |Q (1 − γ z^lead G)| (each frequency's "
                        f"error is multiplied by it from one trial to the next, on the analytic loop) and the "
                        f"share 1 − Q it leaves; largest factor {lr['max_factor']:.3g} at "
                        f"{lr['max_factor_hz']:.4g} Hz, {verdict}.")

    with page.provenance("Scenario, excitation and context"):
        if sc["description"]:
            page.paragraph(sc["description"])
        page.keyvalues([("results file", model.results_path), ("kind", KIND),
                        ("schema_version", model.schema_version), ("plant", sc["plant"]),
                        ("sample time Ts [s]", sc["sample_time_s"]), ("computation delay", sc["computation_delay"]),
                        *model.excitation, *model.context])
    return page


# ---------------------------------------------------------------------------------------
# Figures (matplotlib through report_lib.plots: its style, colours and saving)

MEASURED_STYLE = {"linestyle": "none", "marker": "o", "markersize": 3.5}
ANALYTIC_STYLE = {"linewidth": 1.2}
MARK_STYLE = {"color": "black", "linestyle": ":", "linewidth": 0.9}
ARROW_STYLE = {"arrowstyle": "<->", "color": "black", "linewidth": 1.1, "shrinkA": 0, "shrinkB": 0}
LEVEL_STYLE = {"color": "#777777", "linestyle": "--", "linewidth": 0.8}
MODULUS_COLOUR = "#d62728"
# -3 dB: where the bandwidth is read on |T|.
BANDWIDTH_DB = -20.0 * math.log10(math.sqrt(2.0))


def _at(f, y, f0):
    """y at f0 by linear interpolation in log frequency between the finite neighbours (as the
    margins are located), NaN outside the response."""
    ok = np.isfinite(y)
    if not math.isfinite(f0) or ok.sum() < 1 or f0 < f[ok][0] or f0 > f[ok][-1]:
        return math.nan
    return float(np.interp(math.log(f0), np.log(f[ok]), y[ok]))


def _draw(ax, loop, key, part, colour, label):
    """The measured (markers) and analytic (line) values of one part of one function."""
    if not loop.measured.empty:
        ax.plot(loop.measured.frequency_hz, loop.measured.functions[key][part], color=colour,
                label=f"{label} measured", **MEASURED_STYLE)
    if loop.analytic is not None:
        ax.plot(loop.analytic.frequency_hz, loop.analytic.functions[key][part], color=colour,
                label=f"{label} analytic", **ANALYTIC_STYLE)


def _marked(loop):
    """The response and margins the marks are drawn on: the measured ones (the machine's), the
    analytic ones when nothing was measured."""
    measured_l = loop.measured.functions["open_loop"]["magnitude_db"]
    if np.any(np.isfinite(measured_l)) or loop.analytic is None or loop.analytic.empty:
        return "measured", loop.measured, loop.measured_margins
    return "analytic", loop.analytic, loop.analytic_margins


def _margin_text(margins, key, freq, label, unit):
    v, f = margins.get(key, math.nan), margins.get(freq, math.nan)
    if not math.isfinite(v):
        return f"{label} –"
    space = "" if unit in ("", "°") else " "
    return f"{label} {v:.3g}{space}{unit} at {f:.4g} Hz"


def _label(ax, f0, y, text, f_right):
    """Text beside a margin's arrow at f0: on its right, or its left near the axis' right end."""
    left = f0 > f_right
    ax.annotate(text, (f0, y), xytext=(-4 if left else 4, 0), textcoords="offset points", va="center",
                ha="right" if left else "left", fontsize=8)


def _bode_loop(plots, path, title, loop):
    """S and T (left column) and L (right), magnitude over phase, with the margins marked."""
    plt = plots.plt
    fig, axs = plt.subplots(2, 2, sharex=True, figsize=(plots.WIDTH_IN + 2, 6.8))
    colours = plots.COLORS
    for i, (key, symbol, _) in enumerate(FUNCTIONS[:2]):
        _draw(axs[0, 0], loop, key, "magnitude_db", colours[i], symbol)
        _draw(axs[1, 0], loop, key, "phase_deg", colours[i], symbol)
    _draw(axs[0, 1], loop, "open_loop", "magnitude_db", colours[2], "L")
    _draw(axs[1, 1], loop, "open_loop", "phase_deg", colours[2], "L")
    source, response, m = _marked(loop)
    f = response.frequency_hz
    lm = response.functions["open_loop"]["magnitude_db"]
    lp = response.functions["open_loop"]["phase_deg"]
    notes = []
    # Labels flip to the left of their arrow in the last third of the decades drawn.
    f_all = np.concatenate([r.frequency_hz for r in (loop.measured, loop.analytic) if r is not None])
    f_right = float(np.exp(np.log(f_all.min()) + 2.0 / 3.0 * np.log(f_all.max() / f_all.min())))

    # Gain margin: from |L| at the phase crossover up to 0 dB.
    f_pc, gm = m["phase_crossover_hz"], m["gain_margin_db"]
    mag = _at(f, lm, f_pc)
    if math.isfinite(mag) and math.isfinite(gm):
        for ax in axs[:, 1]:
            ax.axvline(f_pc, **MARK_STYLE)
        axs[0, 1].annotate("", (f_pc, 0.0), (f_pc, mag), arrowprops=ARROW_STYLE)
        _label(axs[0, 1], f_pc, mag / 2, f"GM {gm:.3g} dB", f_right)
        axs[1, 1].plot([f_pc], [_at(f, lp, f_pc)], marker="s", color="black", markersize=4, linestyle="none")
    # Gain-reduction margin: from 0 dB up to |L| where the phase crosses -180 degrees with |L| > 1.
    f_rc, grm = m["reduction_crossover_hz"], m["gain_reduction_margin_db"]
    mag = _at(f, lm, f_rc)
    if math.isfinite(mag) and math.isfinite(grm):
        for ax in axs[:, 1]:
            ax.axvline(f_rc, **MARK_STYLE)
        axs[0, 1].annotate("", (f_rc, 0.0), (f_rc, mag), arrowprops=ARROW_STYLE)
        _label(axs[0, 1], f_rc, mag / 2, f"gain-reduction margin {grm:.3g} dB", f_right)
        axs[1, 1].plot([f_rc], [_at(f, lp, f_rc)], marker="s", color="black", markersize=4, linestyle="none")
    # Phase margin: from the -180 degree level (of the unwrapped phase's branch) up to the phase
    # of L at the gain crossover.
    f_gc, pm = m["gain_crossover_hz"], m["phase_margin_deg"]
    phase = _at(f, lp, f_gc)
    if math.isfinite(phase) and math.isfinite(pm):
        level = phase - pm
        for ax in axs[:, 1]:
            ax.axvline(f_gc, **MARK_STYLE)
        axs[1, 1].axhline(level, **LEVEL_STYLE)
        axs[1, 1].annotate("", (f_gc, phase), (f_gc, level), arrowprops=ARROW_STYLE)
        _label(axs[1, 1], f_gc, (phase + level) / 2, f"PM {pm:.3g}°", f_right)
        axs[0, 1].plot([f_gc], [0.0], marker="s", color="black", markersize=4, linestyle="none")
    axs[0, 1].axhline(0.0, **LEVEL_STYLE)
    # Peak of |S| (1 / modulus margin) and the bandwidth on |T|.
    mm, f_mm = m["modulus_margin"], m["modulus_frequency_hz"]
    if math.isfinite(mm) and mm > 0 and math.isfinite(f_mm):
        peak = -20.0 * math.log10(mm)
        axs[0, 0].plot([f_mm], [peak], marker="v", color=MODULUS_COLOUR, markersize=7, linestyle="none",
                       label=f"max |S| = 1 / modulus margin = {peak:.3g} dB")
    bw = m["bandwidth_hz"]
    axs[0, 0].axhline(BANDWIDTH_DB, **LEVEL_STYLE)
    if math.isfinite(bw):
        axs[0, 0].axvline(bw, **MARK_STYLE)
        axs[0, 0].annotate(f"bandwidth {bw:.4g} Hz", (bw, BANDWIDTH_DB), xytext=(4, -10),
                           textcoords="offset points", fontsize=8)
    for key, freq, label, unit in MARGINS[:3]:
        notes.append(_margin_text(m, key, freq, label, unit))
    if loop.analytic is not None and source == "measured":
        notes.append("analytic: " + ", ".join(_margin_text(loop.analytic_margins, k, fr, lb, u)
                                              for k, fr, lb, u in MARGINS[:3]))
    axs[0, 0].set_ylabel("magnitude [dB]")
    axs[1, 0].set_ylabel("phase [°]")
    axs[0, 0].set_title("S and T", loc="left")
    axs[0, 1].set_title(f"L, margins marked ({source})", loc="left")
    for ax in axs.flat:
        ax.set_xscale("log")
        ax.legend(loc="best", fontsize=7)
    for ax in axs[1, :]:
        ax.set_xlabel("frequency [Hz]")
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.text(0.01, 0.005, f"{source}: " + "; ".join(notes), fontsize=7.5, color="#444", va="bottom")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    plots._save(fig, path)


def _bode_process(plots, path, title, loop):
    """The process sensitivity PS, magnitude in dB re 1 m/N over phase."""
    plt = plots.plt
    fig, axs = plt.subplots(2, 1, sharex=True, figsize=(plots.WIDTH_IN, 5.6))
    _draw(axs[0], loop, "process_sensitivity", "magnitude_db", plots.COLORS[3], "PS")
    _draw(axs[1], loop, "process_sensitivity", "phase_deg", plots.COLORS[3], "PS")
    axs[0].set_ylabel("magnitude [dB re 1 m/N]")
    axs[1].set_ylabel("phase [°]")
    axs[1].set_xlabel("frequency [Hz]")
    for ax in axs:
        ax.set_xscale("log")
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    plots._save(fig, path)


def _circle(ax, centre, radius, **style):
    t = np.linspace(0.0, 2.0 * math.pi, 361)
    ax.plot(centre + radius * np.cos(t), radius * np.sin(t), **style)


def _nyquist(plots, path, title, loop):
    """L in the complex plane around -1: measured markers coloured by frequency, the analytic
    line, the -1 point, the modulus-margin circles and the unit circle."""
    from matplotlib.colors import LogNorm
    plt = plots.plt
    h = NYQUIST_HALF_WIDTH
    fig, ax = plt.subplots(figsize=(7.6, 6.6))
    _circle(ax, 0.0, 1.0, color="#999999", linewidth=0.8, label="|L| = 1")
    if loop.analytic is not None:
        fn = loop.analytic.functions["open_loop"]
        ax.plot(fn["real"], fn["imag"], color="black", label="L analytic", **ANALYTIC_STYLE)
    off = 0
    fn = loop.measured.functions["open_loop"]
    if np.any(np.isfinite(fn["real"]) & np.isfinite(fn["imag"])):
        re, im, f = fn["real"], fn["imag"], loop.measured.frequency_hz
        ok = np.isfinite(re) & np.isfinite(im)
        inside = ok & (np.abs(re + 1.0) <= h) & (np.abs(im) <= h)
        off = int((ok & ~inside).sum())
        # A thin line through the measured points in frequency order shows the path's direction.
        ax.plot(re[ok], im[ok], color="#aaaaaa", linewidth=0.6, zorder=2)
        spread = f[ok].max() > f[ok].min()
        points = ax.scatter(re[ok], im[ok], c=f[ok], cmap="viridis", s=18, zorder=3,
                            norm=LogNorm(f[ok].min(), f[ok].max()) if spread else None, label="L measured")
        bar = fig.colorbar(points, ax=ax, fraction=0.046, pad=0.03)
        bar.set_label("frequency [Hz] (measured)")
    for label, margins, style in (("measured", loop.measured_margins, "--"),
                                  ("analytic", loop.analytic_margins, ":")):
        mm = margins.get("modulus_margin", math.nan)
        if math.isfinite(mm) and mm > 0:
            _circle(ax, -1.0, mm, color=MODULUS_COLOUR, linestyle=style, linewidth=1.1,
                    label=f"modulus margin {mm:.3g} ({label})")
    ax.plot([-1.0], [0.0], marker="+", color=MODULUS_COLOUR, markersize=14, markeredgewidth=2,
            linestyle="none", label="−1", zorder=4)
    ax.axhline(0.0, color="black", linewidth=0.5)
    ax.axvline(0.0, color="black", linewidth=0.5)
    ax.set_xlim(-1.0 - h, -1.0 + h)
    ax.set_ylim(-h, h)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(title + (f" ({off} measured points off the axes)" if off else ""), loc="left")
    fig.tight_layout()
    plots._save(fig, path)
