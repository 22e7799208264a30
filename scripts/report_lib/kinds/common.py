"""Pieces every kind of results shares: the context block, headline metrics, controller
signals, file names."""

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

# Controller signals in the log and metrics: (description, unit), from the control laws in
# src/controller/recursive_terminal_smc.h (sigma ~ e'', tau_sw' = m0 sum a_j |q^(j)| sgn(s)),
# src/controller/pid.h and src/controller/iterative_smc.h (paper 001: s = length_unit (lambda e
# + e'), in m/s for length_unit 1; Gamma in the motor's command unit, V on the gantry's
# amplifiers, A on the feed drive's). Signals not listed are plotted without a unit.
SIGNAL_INFO = {
    "s": ("sliding variable s = σ + λ σ_I", "m/s²"),
    "sigma": ("recursive terminal surface σ", "m/s²"),
    "switching_force": ("switching force τ_sw", "N"),
    "integral_force": ("integral force ki z", "N"),
    "a_0": ("adaptive gain a_0", "m/s³"),
    "a_1": ("adaptive gain a_1", "1/s³"),
    "a_2": ("adaptive gain a_2", "1/s²"),
    "a_3": ("adaptive gain a_3", "1/s"),
    "sliding": ("sliding variable s = length_unit (λ e + e')", "m/s"),
    "gamma": ("adaptive gain Γ (the motor's command unit: V on the gantry)", "V"),
}
ADAPTIVE_GAIN = re.compile(r"a_\d+$")
# Signals that are gains (they grow or settle over a run): their value at the end of a run is
# what a learning curve shows; for the others, their RMS over the run.
GAIN_SIGNALS = re.compile(r"a_\d+$|gamma$")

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


def worst_axis(metrics, key):
    """The largest of the channels' `key` in a metrics node (NaN: none has it)."""
    axes = metrics.opt("axes", "array") if metrics is not None else None
    return _max([a.expect("object").opt_num(key) for a in axes.items()]) if axes is not None else math.nan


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
    for key in ("mean_abs_error_um", "max_abs_error_um", "convergence_time_s", "saturation_time_s"):
        h[key] = worst_axis(metrics, key)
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
