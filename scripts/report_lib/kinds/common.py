"""Pieces every kind of results shares: the context block, headline metrics, file names."""

import math
import re

# Headline metrics as the batch engine defines them (results/README.md, "Batch results"):
# (key, label, unit). Worst axis for the per-axis ones, sum of axes for the energies.
HEADLINE = (
    ("rms_contour_error_um", "RMS contour error", "µm"),
    ("max_contour_error_um", "max contour error", "µm"),
    ("mean_abs_error_um", "mean |e| (worst axis)", "µm"),
    ("max_abs_error_um", "max |e| (worst axis)", "µm"),
    ("energy_net_j", "net energy (sum of axes)", "J"),
    ("energy_excess_j", "excess energy (sum of axes)", "J"),
    ("convergence_time_s", "convergence time (worst axis)", "s"),
    ("saturation_time_s", "saturation time (worst axis)", "s"),
)
HEADLINE_INFO = {k: (label, unit) for k, label, unit in HEADLINE}

CONTEXT_KEYS = ("date", "host", "feedtune_version", "git_revision", "build_type", "compiler",
                "threads", "cli11")


def context_pairs(root):
    """(label, value) rows of the results' context block (all optional for display)."""
    ctx = root.get("context", "object")
    pairs = []
    for key in CONTEXT_KEYS:
        if ctx.has(key) and not isinstance(ctx.value[key], (dict, list)):
            pairs.append((key, ctx.value[key]))
    libs = ctx.opt("libraries", "object")
    if libs is not None:
        pairs.append(("libraries", ", ".join(f"{k} {v}" for k, v in libs.value.items())))
    seeds = ctx.opt("seeds", "array")
    if seeds is not None:
        shown = seeds.value[:20]
        pairs.append(("seeds", ", ".join(str(s) for s in shown) + (" ..." if len(seeds.value) > 20 else "")))
    return pairs


def _max(values):
    finite = [v for v in values if not math.isnan(v)]
    return max(finite) if finite else math.nan


def headline(metrics):
    """The headline metrics of one run's metrics node (NaN where absent), as the batch
    engine computes them for its groups."""
    h = {k: math.nan for k, _, _ in HEADLINE}
    if metrics is None:
        return h
    contour = metrics.opt("contour", "object")
    if contour is not None:
        h["rms_contour_error_um"] = contour.opt_num("rms_contour_error_um")
        h["max_contour_error_um"] = contour.opt_num("max_abs_contour_error_um")
    axes = metrics.opt("axes", "array")
    axes = axes.items() if axes is not None else []
    for key in ("mean_abs_error_um", "max_abs_error_um", "convergence_time_s", "saturation_time_s"):
        h[key] = _max([a.expect("object").opt_num(key) for a in axes])
    total = metrics.opt("total", "object")
    if total is not None:
        h["energy_net_j"] = total.opt_num("energy_net_j")
        h["energy_excess_j"] = total.opt_num("energy_excess_j")
    return h


def file_stem(name, taken):
    """A file-name-safe, unique stem for a controller or group name."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "run"
    candidate, i = stem, 2
    while candidate in taken:
        candidate, i = f"{stem}_{i}", i + 1
    taken.add(candidate)
    return candidate
