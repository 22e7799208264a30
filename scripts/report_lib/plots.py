"""The report's figures. matplotlib with the Agg backend (no display, no GUI toolkit).

Builders: stacked time-series panels sharing the time axis, a path coloured by contour-error
magnitude, grouped bar charts and metric panels; for identification, histograms, interval
(forest) charts, correlation heat maps and autocorrelation stems; for tuning, the objective
space with the Pareto front, a step history over run bands, and gains along the front. Long series are decimated
with an envelope (per-bucket min and max) before plotting, so a 400 000-sample log plots as
fast as a short one and spikes and chattering stay visible.
"""

import math
from dataclasses import dataclass, field

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.ticker import FuncFormatter, MaxNLocator  # noqa: E402

from .timeseries import envelope_indices, path_indices  # noqa: E402

DPI = 100
WIDTH_IN = 10.0
PANEL_HEIGHT_IN = 2.3
COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 0.9}
STATUS_COLORS = {"completed": "#2ca02c", "diverged": "#d62728", "out_of_bounds": "#ff7f0e",
                 "failed": "#7f7f7f", "not run": "#c7c7c7"}
# A log colour scale for the contour error when its spread exceeds this ratio (peak to
# median): sliding-mode runs have a transient orders of magnitude above their steady error,
# which a linear scale would paint in one colour.
LOG_COLOUR_SPREAD = 30.0
# The log scale's lower end: this percentile of the errors (smaller ones share the lowest
# colour), so the colours spread over the bulk of the path rather than over round-off.
LOG_COLOUR_FLOOR_PERCENTILE = 5.0
# A linear scale tops at this percentile when that is below LINEAR_CLIP_BELOW x the largest
# error: a start-up transient would otherwise leave the rest of the path in one dark colour.
LINEAR_COLOUR_TOP_PERCENTILE = 99.0
LINEAR_CLIP_BELOW = 0.8

plt.rcParams.update({
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "legend.framealpha": 0.85,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
})


@dataclass
class Line:
    t: np.ndarray
    y: np.ndarray
    label: str
    style: dict = field(default_factory=dict)


@dataclass
class Panel:
    ylabel: str
    lines: list
    title: str = ""
    note: str = ""        # small text in the panel's corner
    logy: bool = False


# The start-up column beside the whole run (time_series' zoom): its width, and the PNG text
# chunk that records its time axis as drawn (x limits in s, "t0 t1"), for a reader to check.
ZOOM_WIDTH_IN = 3.6
ZOOM_WIDTH_RATIO = 0.42
ZOOM_TEXT_KEY = "feedtune:startup_window_s"


def _save(fig, path, metadata=None):
    fig.savefig(path, format="png", dpi=DPI, metadata=metadata)
    plt.close(fig)


def _plot_line(ax, line, logy, max_points, window=None):
    t, y = line.t, np.abs(line.y) if logy else line.y
    if window is not None:
        # The samples inside the window and one either side, so the line reaches its edges.
        inside = np.flatnonzero((t >= window[0]) & (t <= window[1]))
        if inside.size == 0:
            return
        keep = slice(max(inside[0] - 1, 0), min(inside[-1] + 2, len(t)))
        t, y = t[keep], y[keep]
    idx = envelope_indices(y, max_points)
    if logy:
        y = np.where(y > 0, y, np.nan)
    ax.plot(t[idx], y[idx], label=line.label, **{"linewidth": 1.0, **line.style})


def time_series(path, title, panels, max_points, xlabel="time [s]", integer_x=False, zoom=None):
    """Stacked panels sharing the time axis (or trial number: integer_x); each line decimated
    to about max_points. zoom: None, or a window (t0, t1) [s] drawn in a column beside the
    panels, each panel again over t0..t1 only with its y axis fitted to that stretch (the
    start-up transient next to the whole run); the PNG's text chunk ZOOM_TEXT_KEY records that
    column's time axis as drawn."""
    columns = 2 if zoom is not None else 1
    fig, axs = plt.subplots(len(panels), columns, sharex="col", squeeze=False,
                            figsize=(WIDTH_IN + (ZOOM_WIDTH_IN if zoom is not None else 0.0),
                                     0.9 + PANEL_HEIGHT_IN * len(panels)),
                            gridspec_kw={"width_ratios": [1.0, ZOOM_WIDTH_RATIO]} if zoom is not None else None)
    metadata = None
    if zoom is not None:
        for i, (ax, panel) in enumerate(zip(axs[:, 1], panels)):
            for line in panel.lines:
                _plot_line(ax, line, panel.logy, max_points, zoom)
            if panel.logy:
                ax.set_yscale("log")
            ax.set_xlim(*zoom)
            if i == 0:
                ax.set_title(f"start-up, {zoom[0]:.3g} to {zoom[1]:.3g} s", loc="left")
        axs[-1, 1].set_xlabel(xlabel)
    for ax, panel in zip(axs[:, 0], panels):
        for line in panel.lines:
            _plot_line(ax, line, panel.logy, max_points)
        if panel.logy:
            ax.set_yscale("log")
        ax.set_ylabel(panel.ylabel)
        if panel.title:
            ax.set_title(panel.title, loc="left")
        if len(panel.lines) > 1 or panel.lines and panel.lines[0].label:
            ax.legend(loc="best", ncol=min(4, len(panel.lines)))
        if panel.note:
            ax.set_title(panel.note, loc="right", fontsize=7.5, color="#444")
    axs[-1, 0].set_xlabel(xlabel)
    if integer_x:
        axs[-1, 0].xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    if zoom is not None:
        x0, x1 = axs[-1, 1].get_xlim()
        metadata = {ZOOM_TEXT_KEY: f"{x0!r} {x1!r}"}
    _save(fig, path, metadata)


@dataclass
class ColourScale:
    norm: object
    scale: str         # "linear" or "log"
    top: float         # the largest error [um]
    clipped: bool      # linear scale topped below the largest error (colour bar extends)

    def describe(self):
        if self.scale == "log":
            return (f"logarithmic from the {LOG_COLOUR_FLOOR_PERCENTILE:g}th percentile of the errors "
                    f"({self.norm.vmin:.3g} µm; smaller ones share its lowest colour) to the largest "
                    f"({self.top:.4g} µm)")
        if self.clipped:
            return (f"linear from 0 to the {LINEAR_COLOUR_TOP_PERCENTILE:g}th percentile of the errors "
                    f"({self.norm.vmax:.4g} µm); larger errors, up to {self.top:.4g} µm, take the top colour")
        return f"linear from 0 to the largest error ({self.top:.4g} µm)"


def contour_scale(magnitudes_um):
    """One colour scale for every controller's path plot, so colours compare across them."""
    values = np.concatenate([m[np.isfinite(m)] for m in magnitudes_um]) if magnitudes_um else np.array([])
    top = float(values.max()) if values.size else 0.0
    if top <= 0:
        return ColourScale(Normalize(0.0, 1.0), "linear", top, False)
    median = float(np.median(values))
    if median <= 0 or top / median > LOG_COLOUR_SPREAD:
        positive = values[values > 0]
        floor = float(np.percentile(positive, LOG_COLOUR_FLOOR_PERCENTILE))
        return ColourScale(LogNorm(min(floor, top / 10), top), "log", top, False)
    vmax = float(np.percentile(values, LINEAR_COLOUR_TOP_PERCENTILE))
    clipped = vmax < LINEAR_CLIP_BELOW * top
    return ColourScale(Normalize(0.0, vmax if clipped else top), "linear", top, clipped)


def path_contour(path, title, ref_xy_mm, pos_xy_mm, magnitude_um, colour_scale, max_points):
    """The actual path coloured by |contour error| over the reference (paper 000, Figure 3)."""
    fig, ax = plt.subplots(figsize=(8.0, 6.4))
    idx = path_indices(ref_xy_mm[0], max_points)
    ax.plot(ref_xy_mm[0][idx], ref_xy_mm[1][idx], color="#999999", linewidth=0.8, linestyle="--",
            label="reference", zorder=1)
    idx = path_indices(magnitude_um, max_points)
    x, y, c = pos_xy_mm[0][idx], pos_xy_mm[1][idx], magnitude_um[idx]
    points = np.column_stack((x, y))
    segments = np.stack((points[:-1], points[1:]), axis=1)
    colour = np.maximum(c[1:], c[:-1])
    norm = colour_scale.norm
    if colour_scale.scale == "log":
        colour = np.maximum(colour, norm.vmin)
    lc = LineCollection(segments, cmap="viridis", norm=norm, linewidths=2.2, zorder=2)
    lc.set_array(colour)
    ax.add_collection(lc)
    ax.plot(x[0], y[0], marker="o", color="black", markersize=5, linestyle="none", label="start",
            zorder=3)
    bar = fig.colorbar(lc, ax=ax, fraction=0.046, pad=0.03, extend="max" if colour_scale.clipped else "neither")
    bar.set_label("|contour error| [µm]" + (" (log scale)" if colour_scale.scale == "log" else ""))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.legend(loc="upper right")
    ax.set_title(title, loc="left")
    fig.tight_layout()
    _save(fig, path)


def grouped_bars(path, title, categories, hues, means, ylabel, worst=None, p90=None, missing_note="",
                 xlabel="", hue_title=""):
    """Bars of means[h][c] per category c, one colour per hue h; optional worst and p90
    markers. NaN means no value (e.g. no feasible run): drawn as a hatched stub, labelled."""
    n_c, n_h = len(categories), len(hues)
    fig, ax = plt.subplots(figsize=(min(16.0, max(WIDTH_IN, 1.1 * n_c * max(1, n_h) + 2)), 4.6))
    width = 0.8 / max(1, n_h)
    x = np.arange(n_c)
    finite = [v for row in means for v in row if np.isfinite(v)]
    stub = 0.02 * (max(np.abs(finite)) if finite else 1.0)
    for h, hue in enumerate(hues):
        pos = x - 0.4 + width * (h + 0.5)
        vals = np.asarray(means[h], dtype=float)
        ok = np.isfinite(vals)
        ax.bar(pos[ok], vals[ok], width * 0.92, color=COLORS[h % len(COLORS)], label=hue, zorder=2)
        if (~ok).any():
            ax.bar(pos[~ok], np.full((~ok).sum(), stub), width * 0.92, color="white",
                   edgecolor="#999", hatch="///", zorder=2)
            for p in pos[~ok]:
                ax.text(p, stub, "n/a", ha="center", va="bottom", fontsize=7, color="#666")
        if worst is not None:
            w = np.asarray(worst[h], dtype=float)
            ax.plot(pos[np.isfinite(w)], w[np.isfinite(w)], linestyle="none", marker="v",
                    color="black", markersize=5, zorder=3,
                    label="worst" if h == 0 else None)
        if p90 is not None:
            q = np.asarray(p90[h], dtype=float)
            ax.plot(pos[np.isfinite(q)], q[np.isfinite(q)], linestyle="none", marker="_",
                    color="black", markersize=12, markeredgewidth=1.5, zorder=3,
                    label="90th percentile" if h == 0 else None)
    ax.set_xticks(x)
    ax.set_xticklabels(categories, rotation=20 if n_c > 4 else 0, ha="right" if n_c > 4 else "center")
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.grid(axis="x", visible=False)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), title=hue_title or None)
    ax.set_title(title, loc="left")
    if missing_note:
        ax.text(0.0, -0.22 if n_c > 4 else -0.14, missing_note, transform=ax.transAxes,
                fontsize=7.5, color="#444")
    fig.tight_layout()
    _save(fig, path)


# A range plot's y axis is logarithmic when its values are positive and span more than this
# ratio (a controller that barely follows a heavy plant beside one that does).
RANGE_LOG_SPREAD = 30.0


@dataclass
class RangePanel:
    """One metric of range_plot: values[h][c] the job values of hue h in category c (empty:
    no completed job there)."""
    ylabel: str
    values: list


def range_plot(path, title, categories, hues, panels, bad_counts, xlabel="", hue_title=""):
    """Per metric a panel, per category c and hue h a vertical range from the smallest to the
    largest job value with every job as a dot, the median as a bar and the worst (largest) as
    ▼; bad_counts[h][c] jobs that did not complete are written under the range in red (they
    have no value), "n/a" where no job completed."""
    n_c, n_h = len(categories), len(hues)
    fig, axs = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                            figsize=(min(16.0, max(WIDTH_IN, 1.1 * n_c * max(1, n_h) + 2)),
                                     0.9 + 2.5 * len(panels)))
    width = 0.8 / max(1, n_h)
    x = np.arange(n_c)
    for ax, panel in zip(axs[:, 0], panels):
        finite = np.array([v for row in panel.values for vals in row for v in vals if np.isfinite(v)])
        logy = finite.size > 0 and finite.min() > 0 and finite.max() / finite.min() > RANGE_LOG_SPREAD
        labelled = set()  # legend entries drawn (once each, at the first range drawn)
        for h, hue in enumerate(hues):
            colour = COLORS[h % len(COLORS)]
            for c in range(n_c):
                pos = x[c] - 0.4 + width * (h + 0.5)
                vals = np.asarray([v for v in panel.values[h][c] if np.isfinite(v)], dtype=float)
                bad = bad_counts[h][c]
                if vals.size:
                    def label(name, kind="hue"):
                        if (kind, name) in labelled:
                            return None
                        labelled.add((kind, name))
                        return name
                    ax.vlines(pos, vals.min(), vals.max(), color=colour, linewidth=6, alpha=0.35, zorder=2,
                              label=label(hue))
                    ax.plot(np.full(vals.size, pos), vals, linestyle="none", marker="o", markersize=3,
                            color=colour, zorder=3)
                    ax.plot([pos], [np.median(vals)], linestyle="none", marker="_", markersize=14,
                            markeredgewidth=2, color="black", zorder=4, label=label("median", "mark"))
                    ax.plot([pos], [vals.max()], linestyle="none", marker="v", markersize=5, color="black",
                            zorder=4, label=label("worst", "mark"))
                if bad or not vals.size:
                    text = f"{bad} ✗" if bad else ""
                    if not vals.size:
                        text = (text + " n/a").strip()
                    ax.annotate(text, (pos, 0.02), xycoords=("data", "axes fraction"), ha="center",
                                va="bottom", fontsize=7, color="#d62728" if bad else "#666")
        if logy:
            ax.set_yscale("log")
        ax.set_ylabel(panel.ylabel)
        ax.grid(axis="x", visible=False)
        ax.set_xlim(-0.6, n_c - 0.4)
    handles, names = axs[0, 0].get_legend_handles_labels()
    order = sorted(range(len(names)), key=lambda i: names[i] in ("median", "worst"))  # the hues first
    axs[0, 0].legend([handles[i] for i in order], [names[i] for i in order], loc="upper left",
                     bbox_to_anchor=(1.0, 1.0), title=hue_title or None)
    axs[-1, 0].set_xticks(x)
    axs[-1, 0].set_xticklabels(categories, rotation=20 if n_c > 4 else 0, ha="right" if n_c > 4 else "center")
    if xlabel:
        axs[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def metric_panels(path, title, names, metrics, columns=4):
    """Small multiples: one panel per metric (label, unit, values per name), one bar per name."""
    rows = -(-len(metrics) // columns)
    fig, axs = plt.subplots(rows, columns, squeeze=False,
                            figsize=(WIDTH_IN + 2, 0.8 + 2.6 * rows))
    x = np.arange(len(names))
    colours = [COLORS[i % len(COLORS)] for i in range(len(names))]
    for k, ax in enumerate(axs.flat):
        if k >= len(metrics):
            ax.set_visible(False)
            continue
        label, unit, values = metrics[k]
        vals = np.asarray(values, dtype=float)
        ok = np.isfinite(vals)
        bars = ax.bar(x[ok], vals[ok], 0.7, color=[c for c, o in zip(colours, ok) if o], zorder=2)
        ax.bar_label(bars, fmt="%.4g", fontsize=7, padding=2)
        ax.margins(y=0.15)
        for xi in x[~ok]:
            ax.text(xi, 0, "n/a", ha="center", va="bottom", fontsize=7, color="#666")
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=20 if len(names) > 3 else 0,
                           ha="right" if len(names) > 3 else "center")
        ax.set_title(f"{label} [{unit}]", fontsize=9)
        ax.grid(axis="x", visible=False)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def status_bars(path, title, categories, statuses, counts):
    """Stacked bars: counts[s][c] jobs of status s in category c."""
    fig, ax = plt.subplots(figsize=(min(16.0, max(WIDTH_IN, 0.7 * len(categories) + 3)), 4.2))
    x = np.arange(len(categories))
    bottom = np.zeros(len(categories))
    for i, s in enumerate(statuses):
        c = np.asarray(counts[i], dtype=float)
        ax.bar(x, c, 0.6, bottom=bottom, label=s, zorder=2,
               color=STATUS_COLORS.get(s, COLORS[i % len(COLORS)]))
        bottom += c
    ax.set_xticks(x)
    rotate = len(categories) > 4
    ax.set_xticklabels(categories, rotation=30 if rotate else 0, ha="right" if rotate else "center")
    ax.set_ylabel("jobs")
    ax.margins(y=0.08)
    ax.yaxis.get_major_locator().set_params(integer=True)
    ax.grid(axis="x", visible=False)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(title, loc="left")
    fig.tight_layout()
    _save(fig, path)


# ---------------------------------------------------------------------------------------
# Identification figures


@dataclass
class Histogram:
    """One panel of histograms: several samples (label, values) over the same axis."""
    xlabel: str
    samples: list          # [(label, np.ndarray)]
    title: str = ""


HISTOGRAM_BINS = 60


def histograms(path, title, panels, normal_overlay=True, columns=None):
    """One panel per Histogram, side by side (in rows of `columns`, default all in one); each
    sample as a step histogram (density), with the normal density of its mean and standard
    deviation (normal_overlay) and those numbers in the legend. Non-finite values are left out
    (and counted in the legend)."""
    columns = columns or len(panels)
    rows = -(-len(panels) // columns)
    fig, axs = plt.subplots(rows, columns, squeeze=False, figsize=(WIDTH_IN, 3.8 * rows))
    for ax in axs.flat[len(panels):]:
        ax.set_visible(False)
    for ax, panel in zip(axs.flat, panels):
        for i, (label, values) in enumerate(panel.samples):
            v = np.asarray(values, dtype=float)
            finite = v[np.isfinite(v)]
            colour = COLORS[i % len(COLORS)]
            dropped = len(v) - len(finite)
            if finite.size == 0:
                ax.text(0.5, 0.5 - 0.08 * i, f"{label}: no finite values", transform=ax.transAxes,
                        ha="center", color=colour)
                continue
            mean, std = float(finite.mean()), float(finite.std())
            extra = f", {dropped} non-finite left out" if dropped else ""
            ax.hist(finite, bins=HISTOGRAM_BINS, density=True, histtype="stepfilled", alpha=0.35,
                    color=colour, edgecolor=colour, linewidth=1.0,
                    label=f"{label}: mean {mean:.3g}, sd {std:.3g} (n = {finite.size}{extra})")
            if normal_overlay and std > 0:
                x = np.linspace(finite.min(), finite.max(), 200)
                ax.plot(x, np.exp(-0.5 * ((x - mean) / std) ** 2) / (std * np.sqrt(2 * np.pi)),
                        color=colour, linestyle="--", linewidth=1.0)
        ax.set_xlabel(panel.xlabel)
        ax.set_ylabel("density")
        if panel.title:
            ax.set_title(panel.title, loc="left")
        ax.legend(loc="upper left", fontsize=7)
        ax.margins(y=0.25)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


@dataclass
class Interval:
    """An estimate and its interval on a common scale (NaN bounds: no interval), labelled."""
    label: str
    value: float
    lower: float
    upper: float
    note: str = ""


def interval_grid(path, title, row_labels, column_labels, cells, xlabel):
    """A forest plot: cells[r][c] is a list of Interval drawn as error bars, one line each,
    in the panel of row r and column c; each panel scales its own x axis (the parameters of a
    row differ by orders of magnitude in precision), with the note written beside the bar."""
    rows, cols = len(row_labels), len(column_labels)
    fig, axs = plt.subplots(rows, cols, squeeze=False, figsize=(WIDTH_IN, 0.9 + 1.25 * rows))
    for r in range(rows):
        for c in range(cols):
            ax = axs[r][c]
            items = cells[r][c]
            for i, it in enumerate(items):
                y = len(items) - 1 - i
                colour = COLORS[i % len(COLORS)]
                has = np.isfinite(it.lower) and np.isfinite(it.upper)
                xerr = [[max(0.0, it.value - it.lower)], [max(0.0, it.upper - it.value)]] if has else None
                ax.errorbar([it.value], [y], xerr=xerr, fmt="o", color=colour, capsize=4,
                            markersize=4, linewidth=1.4)
                ax.annotate(it.note if has else f"{it.note} (no interval)".strip(), (1.0, y),
                            xycoords=("axes fraction", "data"), xytext=(4, 0),
                            textcoords="offset points", va="center", fontsize=7.5, color=colour)
            ax.set_yticks(range(len(items)))
            ax.set_yticklabels([it.label for it in reversed(items)] if c == 0 else [])
            ax.set_ylim(-0.7, len(items) - 0.3)
            ax.axvline(0.0, color="black", linewidth=0.6, zorder=0)
            ax.grid(axis="y", visible=False)
            # Tick labels in full (no offset text, which would sit on the axis label).
            ax.xaxis.set_major_locator(MaxNLocator(5))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.3g}"))
            ax.tick_params(axis="x", labelsize=7.5)
            ax.set_title(f"{column_labels[c]}: {row_labels[r]}", loc="left", fontsize=9)
            if r == rows - 1:
                ax.set_xlabel(xlabel)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout(w_pad=9.0)
    _save(fig, path)


def heat_maps(path, title, maps, vmin=-1.0, vmax=1.0, colour_label=""):
    """Square matrices side by side: maps is [(title, labels, matrix or None)], values written
    in the cells, one diverging colour scale from vmin to vmax; None: 'not available'."""
    n = len(maps)
    cols = min(n, 2)
    rows = -(-n // cols)
    fig, axs = plt.subplots(rows, cols, squeeze=False, figsize=(WIDTH_IN, 0.6 + 4.6 * rows),
                            layout="constrained")
    image = None
    for k, ax in enumerate(axs.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        name, labels, matrix = maps[k]
        ax.set_title(name, loc="left", fontsize=9)
        ax.grid(False)
        if matrix is None:
            ax.text(0.5, 0.5, "not available", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        m = np.asarray(matrix, dtype=float)
        image = ax.imshow(np.ma.masked_invalid(m), cmap="RdBu_r", vmin=vmin, vmax=vmax)
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right")
        ax.set_yticks(range(len(labels)))
        ax.set_yticklabels(labels if k % cols == 0 else [])
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                text = "–" if not np.isfinite(m[i, j]) else f"{m[i, j]:.2f}"
                strong = np.isfinite(m[i, j]) and abs(m[i, j]) > 0.6 * max(abs(vmin), abs(vmax))
                ax.text(j, i, text, ha="center", va="center", fontsize=8,
                        color="white" if strong else "black")
    if image is not None:
        bar = fig.colorbar(image, ax=axs, fraction=0.03, pad=0.02)
        if colour_label:
            bar.set_label(colour_label)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    _save(fig, path)


@dataclass
class Stems:
    """One autocorrelation panel: lags, values, a symmetric band (NaN: none), a title."""
    title: str
    lags: np.ndarray
    values: np.ndarray
    band: float


def stem_grid(path, title, panels, columns, xlabel, ylabel, band_label):
    """Stem plots in a grid of `columns`, each with a dashed +-band (named in a note)."""
    rows = -(-len(panels) // columns)
    fig, axs = plt.subplots(rows, columns, squeeze=False, figsize=(WIDTH_IN, 1.1 + 2.9 * rows))
    for k, ax in enumerate(axs.flat):
        if k >= len(panels):
            ax.set_visible(False)
            continue
        p = panels[k]
        lags, vals = np.asarray(p.lags, dtype=float), np.asarray(p.values, dtype=float)
        ok = np.isfinite(vals)
        ax.vlines(lags[ok], 0.0, vals[ok], color=COLORS[0], linewidth=1.6)
        ax.plot(lags[ok], vals[ok], "o", color=COLORS[0], markersize=3.5)
        if np.isfinite(p.band) and p.band > 0:
            for sign in (1, -1):
                ax.axhline(sign * p.band, color=COLORS[3], linestyle="--", linewidth=0.9)
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.set_title(p.title, loc="left", fontsize=8.5)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    fig.suptitle(f"{title}   (dashed: {band_label})", x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    _save(fig, path)


# ---------------------------------------------------------------------------------------
# Tuning figures


@dataclass
class PointGroup:
    """Evaluations drawn alike in objective space (one run's feasible points, or the
    infeasible ones with objectives)."""
    label: str
    colour: str
    x: list
    y: list
    marker: str = "o"


@dataclass
class Mark:
    """A labelled point of the front (kind: a key of MARK_STYLES)."""
    label: str
    x: float
    y: float
    kind: str


MARK_STYLES = {
    "reference": {"marker": "D", "color": "black", "markersize": 8},
    "knee": {"marker": "*", "color": "#d62728", "markersize": 17},
    "most_accurate": {"marker": "^", "color": "#2ca02c", "markersize": 10},
    "most_frugal": {"marker": "v", "color": "#9467bd", "markersize": 10},
}
# Label offsets in points. Nothing lies below and left of a front (nothing dominates it), so
# the knee's label goes there; the extreme points' labels go beside them, away from each other,
# and the reference gains' (usually dominated, above the front) up and right.
MARK_OFFSETS = {"reference": (12, 10), "knee": (-14, -18), "most_accurate": (12, 12), "most_frugal": (10, -18)}
# Log axes spanning fewer decades than this get plain numbers at 1, 2, 3, 5 per decade; fewer
# than LOG_LABEL_ALL_DECADES, at every tick.
LOG_LABEL_MAX_DECADES = 2.5
LOG_LABEL_ALL_DECADES = 0.6
# Mark labels: font size [pt], and the estimate of their box that keeps them apart (average
# character width and line height, in font sizes, with the label's padding).
LABEL_FONT_PT = 8
LABEL_CHAR_WIDTH = 0.6
LABEL_LINE_HEIGHT = 1.6
FRONT_STYLE = {"color": "black", "linewidth": 1.4}
SCATTER_SIZE = 22


def _readable_log_axis(axis):
    """Numbers on a log axis that spans few decades (matplotlib would label one or two powers
    of ten): plain numbers at 1, 2, 3 and 5 per decade, or at every tick within one decade."""
    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and hi > lo):
        return
    decades = math.log10(hi / lo)
    if decades >= LOG_LABEL_MAX_DECADES:
        return
    keep = None if decades < LOG_LABEL_ALL_DECADES else (2, 3, 5)

    def minor(v, _):
        if v <= 0:
            return ""
        lead = round(v / 10 ** math.floor(math.log10(v) + 1e-9), 6)
        return f"{v:.3g}" if keep is None or lead in keep else ""
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    axis.set_minor_formatter(FuncFormatter(minor))


def _staircase(fx, fy):
    """The attainment line of a minimised two-objective front sorted by the first objective:
    from each point right to the next one's first objective, then down to it."""
    xs, ys = [], []
    for i, (x, y) in enumerate(zip(fx, fy)):
        if i:
            xs.append(x)
            ys.append(fy[i - 1])
        xs.append(x)
        ys.append(y)
    return xs, ys


def objective_space(path, title, xlabel, ylabel, logx, logy, groups, front, marks, reference_point, notes,
                    empty_note=""):
    """Two minimised objectives: every PointGroup as a scatter, the front (list of (f0, f1)
    sorted by f0) as a staircase with the area it dominates up to reference_point shaded, the
    reference point as a +, the Marks labelled; `notes` are text-only legend entries (counts of
    what is not drawn)."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 6.2))
    for g in groups:
        style = {"marker": g.marker, "s": SCATTER_SIZE, "zorder": 2}
        if g.marker == "x":
            style.update(linewidths=1.2, s=SCATTER_SIZE * 1.3)
        else:
            style.update(edgecolors="white", linewidths=0.4, alpha=0.85)
        ax.scatter(g.x, g.y, color=g.colour, label=g.label, **style)
    if front:
        fx = [p[0] for p in front]
        fy = [p[1] for p in front]
        sx, sy = _staircase(fx, fy)
        ax.plot(sx, sy, label=f"Pareto front ({len(front)} points)", zorder=3, **FRONT_STYLE)
        if reference_point is not None:
            r0, r1 = reference_point
            inside = [(x, y) for x, y in front if x < r0 and y < r1]
            if inside:
                ix, iy = _staircase([p[0] for p in inside], [p[1] for p in inside])
                poly_x = [ix[0], *ix, r0, r0]
                poly_y = [r1, *iy, iy[-1], r1]
                ax.fill(poly_x, poly_y, color="#1f77b4", alpha=0.10, zorder=1, label="dominated area (hypervolume)")
                ax.plot([ix[0], ix[0]], [r1, iy[0]], linestyle=":", zorder=3, **FRONT_STYLE)
                ax.plot([ix[-1], r0], [iy[-1], iy[-1]], linestyle=":", zorder=3, **FRONT_STYLE)
    if reference_point is not None:
        ax.plot([reference_point[0]], [reference_point[1]], linestyle="none", marker="+", color="black",
                markersize=14, markeredgewidth=2, zorder=4, label="hypervolume reference point")
    # Marks at the same point (the knee of a two-point front is an extreme point) share one
    # label; each keeps its marker, later ones smaller on top.
    placed = []
    for m in marks:
        same = next((p for p in placed if p[0] == (m.x, m.y)), None)
        if same is None:
            placed.append(((m.x, m.y), [m]))
        else:
            same[1].append(m)
    for (x, y), group in placed:
        for k, m in enumerate(group):
            style = dict(MARK_STYLES.get(m.kind, {"marker": "o", "color": "black", "markersize": 8}))
            style["markersize"] *= 0.7 ** k
            ax.plot([x], [y], linestyle="none", markeredgecolor="black", markeredgewidth=0.8, zorder=5 + k,
                    label=m.label, **style)
    # The view frames the front, the marked points and the reference point: one wild
    # evaluation (a chattering gain set with megajoules of excess) must not flatten the front
    # into a line. What falls outside is counted in the legend.
    framed = list(front) + [(m.x, m.y) for m in marks]
    if reference_point is not None:
        framed.append(tuple(reference_point))
    limits = []
    for k, log in ((0, logx), (1, logy)):
        values = [p[k] for p in framed if p[k] is not None and math.isfinite(p[k]) and (p[k] > 0 or not log)]
        if not values:
            limits.append(None)
            continue
        lo, hi = min(values), max(values)
        if log:
            a, b = math.log10(lo), math.log10(hi)
            pad = 0.08 * (b - a) if b > a else 0.5
            limits.append((10 ** (a - pad), 10 ** (b + pad)))
        else:
            pad = 0.08 * (hi - lo) if hi > lo else max(abs(lo) * 0.05, 1e-12)
            limits.append((lo - pad, hi + pad))
    outside = 0
    for g in groups if front else []:
        for x, y in zip(g.x, g.y):
            if any(lim is not None and not (lim[0] <= v <= lim[1]) for lim, v in zip(limits, (x, y))):
                outside += 1
    if outside:
        notes = list(notes) + [f"outside this view: {outside} evaluation(s)"]
    for note in notes:
        ax.plot([], [], linestyle="none", label=note)
    if empty_note:
        ax.text(0.5, 0.92, empty_note, transform=ax.transAxes, ha="center", fontsize=10, color="#a00")
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.margins(0.08)
    if front:
        if limits[0] is not None:
            ax.set_xlim(*limits[0])
        if limits[1] is not None:
            ax.set_ylim(*limits[1])
    for on, axis in ((logx, ax.xaxis), (logy, ax.yaxis)):
        if on:
            _readable_log_axis(axis)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7.5)
    ax.set_title(title, loc="left")
    fig.tight_layout()
    # Labels last, on the final layout (they take no part in it): each at the first offset
    # that keeps it inside the axes and off the labels already placed.
    taken = []
    for (x, y), group in placed:
        first = group[0]
        colour = MARK_STYLES.get(first.kind, {}).get("color", "black") if len(group) == 1 else "black"
        text = " = ".join(m.label for m in group)
        dx, dy = _label_offset(ax, (x, y), text, MARK_OFFSETS.get(first.kind, (10, 10)), taken)
        label = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", fontsize=LABEL_FONT_PT,
                            color=colour, zorder=8, ha="right" if dx < 0 else "left",
                            va="top" if dy < 0 else "bottom",
                            arrowprops={"arrowstyle": "-", "color": colour, "linewidth": 0.7},
                            bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none",
                                  "alpha": 0.8})
        label.set_in_layout(False)
    _save(fig, path)


def _label_offset(ax, xy, text, preferred, taken):
    """An offset [points] for a label of `text` at data point xy: the preferred one, else its
    mirror images, else shifted by whole label heights, whichever first keeps the label's
    (estimated) box inside the axes and clear of the boxes in `taken` (which gets this one)."""
    scale = ax.figure.dpi / 72.0
    width = len(text) * LABEL_FONT_PT * LABEL_CHAR_WIDTH * scale
    height = LABEL_FONT_PT * LABEL_LINE_HEIGHT * scale
    px, py = ax.transData.transform(xy)
    frame = ax.bbox
    dx, dy = preferred
    step = LABEL_FONT_PT * LABEL_LINE_HEIGHT
    candidates = [(sx * dx, sy * dy) for sy in (1, -1) for sx in (1, -1)]
    candidates += [(sx * dx, sy * (abs(dy) + k * step)) for k in (1, 2, 3) for sy in (1, -1) for sx in (1, -1)]

    def box(offset):
        x = px + offset[0] * scale
        y = py + offset[1] * scale
        x0 = x - width if offset[0] < 0 else x
        y0 = y - height if offset[1] < 0 else y
        return x0, y0, x0 + width, y0 + height

    def fits(b):
        inside = b[0] >= frame.x0 and b[2] <= frame.x1 and b[1] >= frame.y0 and b[3] <= frame.y1
        return inside and not any(b[0] < t[2] and t[0] < b[2] and b[1] < t[3] and t[1] < b[3] for t in taken)

    chosen = next((c for c in candidates if fits(box(c))), candidates[0])
    taken.append(box(chosen))
    return chosen


def step_history(path, title, x, y, xlabel, ylabel, spans, note=""):
    """A value after each step (drawn as steps), over background bands (start, end, label,
    colour) that say which run each step belongs to."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 4.2))
    for start, end, label, colour in spans:
        ax.axvspan(start - 0.5, end + 0.5, color=colour, alpha=0.13, linewidth=0, label=label, zorder=0)
    ax.plot(x, y, drawstyle="steps-post", color="black", linewidth=1.4, zorder=2, label="hypervolume")
    ax.plot(x, y, linestyle="none", marker="o", markersize=2.5, color="black", zorder=2)
    ax.set_xlim(-0.5, max(0.5, len(x) - 0.5))
    ax.set_ylim(bottom=0.0)
    ax.margins(y=0.08)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7.5)
    ax.set_title(title, loc="left")
    if note:
        ax.set_title(note, loc="right", fontsize=8, color="#444")
    fig.tight_layout()
    _save(fig, path)


@dataclass
class GainPanel:
    """One gain's values along the front, its reference value and bounds."""
    ylabel: str
    values: list
    logy: bool
    reference: float
    bounds: tuple


def gains_along_front(path, title, xlabel, logx, x, panels, normalised, marks):
    """One panel per GainPanel (values against x, the front's first objective), then one with
    every gain normalised to [0, 1] (normalised: [(name, values)]); marks: (kind, label,
    position on the front) drawn in every panel."""
    n = len(panels) + 1
    cols = 1 if n <= 3 else (2 if n <= 12 else 3)
    rows = -(-n // cols)
    fig, axs = plt.subplots(rows, cols, squeeze=False, sharex=True,
                            figsize=(WIDTH_IN, 0.9 + (PANEL_HEIGHT_IN + 0.2) * rows))
    x = np.asarray(x, dtype=float)

    def draw_marks(ax, values, legend):
        for kind, label, i in marks:
            style = MARK_STYLES.get(kind, {"marker": "o", "color": "black", "markersize": 8})
            ax.plot([x[i]], [values[i]], linestyle="none", markeredgecolor="black", markeredgewidth=0.6,
                    zorder=4, label=label if legend else None, **style)

    flat = list(axs.flat)
    for k, (ax, p) in enumerate(zip(flat, panels)):
        v = np.asarray(p.values, dtype=float)
        ax.plot(x, v, color=COLORS[0], marker="o", markersize=3.5, linewidth=1.1, zorder=3)
        draw_marks(ax, v, legend=k == 0)
        if np.isfinite(p.reference):
            ax.axhline(p.reference, label="reference" if k == 0 else None, zorder=1, **REFERENCE_STYLE)
        for b in p.bounds:
            if np.isfinite(b):
                ax.axhline(b, color="#777", linestyle=":", linewidth=0.9, zorder=1)
        if p.logy:
            ax.set_yscale("log")
        ax.set_ylabel(p.ylabel)
        if k == 0:
            ax.legend(loc="best", fontsize=7)
    ax = flat[len(panels)]
    for i, (name, values) in enumerate(normalised):
        ax.plot(x, values, color=COLORS[(i + 1) % len(COLORS)], marker="o", markersize=3, linewidth=1.0,
                label=name)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("normalised gain (0 lower, 1 upper)")
    ax.legend(loc="best", fontsize=7, ncol=min(4, max(1, len(normalised) // 6 + 1)))
    for ax in flat[n:]:
        ax.set_visible(False)
    for ax, p in zip(flat[:n], [*panels, None]):
        if logx:
            ax.set_xscale("log")
        if p is not None and p.logy:
            _readable_log_axis(ax.yaxis)
    if logx:
        _readable_log_axis(flat[0].xaxis)
    for c in range(cols):
        last = max(r for r in range(rows) if r * cols + c < n)
        axs[last][c].set_xlabel(xlabel)
        axs[last][c].tick_params(labelbottom=True)
    fig.suptitle(title, x=0.01, ha="left", fontsize=11)
    fig.tight_layout()
    _save(fig, path)
