"""The report's figures. matplotlib with the Agg backend (no display, no GUI toolkit).

Builders: stacked time-series panels sharing the time axis, a path coloured by contour-error
magnitude, grouped bar charts and metric panels; for identification, histograms, interval
(forest) charts, correlation heat maps and autocorrelation stems. Long series are decimated
with an envelope (per-bucket min and max) before plotting, so a 400 000-sample log plots as
fast as a short one and spikes and chattering stay visible.
"""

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


def _save(fig, path):
    fig.savefig(path, format="png", dpi=DPI)
    plt.close(fig)


def time_series(path, title, panels, max_points, xlabel="time [s]", integer_x=False):
    """Stacked panels sharing the time axis (or trial number: integer_x); each line decimated
    to about max_points."""
    fig, axs = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                            figsize=(WIDTH_IN, 0.9 + PANEL_HEIGHT_IN * len(panels)))
    for ax, panel in zip(axs[:, 0], panels):
        for line in panel.lines:
            y = np.abs(line.y) if panel.logy else line.y
            idx = envelope_indices(y, max_points)
            style = {"linewidth": 1.0, **line.style}
            if panel.logy:
                y = np.where(y > 0, y, np.nan)
            ax.plot(line.t[idx], y[idx], label=line.label, **style)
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
    _save(fig, path)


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


def histograms(path, title, panels, normal_overlay=True):
    """One panel per Histogram, side by side; each sample as a step histogram (density), with
    the normal density of its mean and standard deviation (normal_overlay) and those numbers in
    the legend. Non-finite values are left out (and counted in the legend)."""
    fig, axs = plt.subplots(1, len(panels), squeeze=False, figsize=(WIDTH_IN, 3.8))
    for ax, panel in zip(axs[0], panels):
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
