"""Learning trials, shared by two kinds: simulate (a scenario with "trials": N > 1 gives each run
a "trials" array, every entry with the run's metrics layout) and trials (results of the removed
`feedtune trials` stack, read by kinds/trials.py into the same records). Draws the learning
curves over the trials, one line per controller, and the per-trial tables.

Not a kind: it has no KIND and is not listed in kinds/__init__.py.
"""

import math
import os
from dataclasses import dataclass

import numpy as np

from ..page import Num
from . import common

# Per channel (axis or carriage) and trial: (key, label, unit).
CHANNEL_KEYS = (("rms_error_um", "RMS error", "µm"), ("max_abs_error_um", "max |e|", "µm"))
# Per trial, over the channels: contour error of the path point (the gantry's end effector),
# then energy and saturation (each run's sum of channels, saturation the worst channel's). A
# key without a value in any trial (command energy exists in old trials results only) is left
# out of the figures and tables.
TRIAL_KEYS = (("rms_contour_error_um", "RMS contour error", "µm"),
              ("max_abs_contour_error_um", "max contour error", "µm"),
              ("energy_net_j", "net energy", "J"),
              ("energy_mechanical_j", "mechanical energy", "J"),
              ("energy_excess_j", "excess energy", "J"),
              ("command_energy_v2s", "command energy ∫u² dt", "V²s"),
              ("saturation_time_s", "saturation time", "s"))
CONTOUR_KEYS = TRIAL_KEYS[:2]
EFFORT_KEYS = TRIAL_KEYS[2:]
SIGNAL_STATS = (("rms", "RMS"), ("max_abs", "max |.|"), ("final", "final"))
NAN_STATS = {"rms": math.nan, "max_abs": math.nan, "final": math.nan}


@dataclass
class Trial:
    number: int        # 1-based
    status: str
    reason: str
    channels: dict     # channel -> {CHANNEL_KEYS key: value}
    signals: dict      # channel -> {signal: {"rms", "max_abs", "final"}}
    values: dict       # TRIAL_KEYS key -> value (NaN when absent)


@dataclass
class LearningRun:
    name: str
    controller_type: str
    learning: object   # True / False, None when the results do not say
    trials: list


def trial_values(contour, axes, total):
    """A trial's TRIAL_KEYS from a metrics node's parts as kinds/simulate.py reads them:
    contour {key: value} or None, axes [simulate.Axis], total {key: value} or None."""
    v = {k: math.nan for k, _, _ in TRIAL_KEYS}
    if contour is not None:
        for k, _, _ in CONTOUR_KEYS:
            v[k] = contour.get(k, math.nan)
    if total is not None:
        v["energy_net_j"] = total.get("energy_net_j", math.nan)
        v["energy_excess_j"] = total.get("energy_excess_j", math.nan)
    if axes:
        v["energy_mechanical_j"] = sum(a.values.get("energy_mechanical_j", math.nan) for a in axes)
        saturation = [a.values.get("saturation_time_s", math.nan) for a in axes]
        finite = [s for s in saturation if not math.isnan(s)]
        v["saturation_time_s"] = max(finite) if finite else math.nan
    return v


def _ordered(runs, names_of):
    names = []
    for r in runs:
        for t in r.trials:
            for n in names_of(t):
                if n not in names:
                    names.append(n)
    return names


def channels(runs):
    return _ordered(runs, lambda t: t.channels)


def signals(runs):
    return _ordered(runs, lambda t: [s for per in t.signals.values() for s in per])


def curve_stat(signal):
    """The statistic of a controller signal that its learning curve shows: a gain's final
    value, any other signal's RMS over the trial."""
    return "final" if common.GAIN_SIGNALS.match(signal) else "rms"


def _has_values(runs, key):
    return any(not math.isnan(t.values.get(key, math.nan)) for r in runs for t in r.trials)


def _signal_value(trial, channel, signal, stat):
    return trial.signals.get(channel, {}).get(signal, NAN_STATS)[stat]


def write_sections(page, runs, out_dir, options, path_point="the path point"):
    """The "Learning curves" and "Trials" sections of the page, for runs with trials."""
    from .. import plots  # matplotlib, imported only to draw (bad input is refused faster)
    from ..plots import Line, Panel

    runs = [r for r in runs if r.trials]
    page.heading("Learning curves", 2, "curves")
    if not runs:
        page.note("The results file has no trials.")
        return
    colours = {r.name: plots.COLORS[i % len(plots.COLORS)] for i, r in enumerate(runs)}

    def line(run, values):
        learn = {True: ", learning", False: ", no learning"}.get(run.learning, "")
        return Line(np.array([t.number for t in run.trials], dtype=float), np.asarray(values, dtype=float),
                    f"{run.name} ({run.controller_type}{learn})",
                    {"color": colours[run.name], "marker": "o", "markersize": 4})

    def curves(name, title, panels, caption):
        plots.time_series(os.path.join(out_dir, name), title, panels, options.max_points,
                          xlabel="trial", integer_x=True)
        page.figure(name, caption)

    chans = channels(runs)
    contour = [(k, label, unit) for k, label, unit in CONTOUR_KEYS if _has_values(runs, k)]
    panels = [Panel(f"{c}: RMS error [µm]", [line(r, [t.channels.get(c, {}).get("rms_error_um", math.nan)
                                                      for t in r.trials]) for r in runs], logy=True)
              for c in chans]
    panels += [Panel(f"{label} [{unit}]", [line(r, [t.values[k] for t in r.trials]) for r in runs], logy=True)
               for k, label, unit in contour[:1]]
    curves("trials_tracking_error.png", "RMS tracking and contour error over the trials", panels,
           f"RMS tracking error per channel ({', '.join(chans)}) [µm]"
           + (f" and RMS exact contour error of {path_point} [µm]" if contour else "")
           + " per trial, one line per controller; log scale.")
    if contour:
        curves("trials_contour.png", "contour error over the trials",
               [Panel(f"{label} [{unit}]", [line(r, [t.values[k] for t in r.trials]) for r in runs], logy=True)
                for k, label, unit in contour],
               f"RMS and largest exact contour error of {path_point} [µm] per trial and controller; "
               "log scale.")
    for s in signals(runs):
        stat = curve_stat(s)
        stat_label = dict(SIGNAL_STATS)[stat]
        desc, unit = common.SIGNAL_INFO.get(s, (s, ""))
        curves(f"trials_signal_{common.file_stem(s, set())}.png", f"{stat_label} {s} over the trials",
               [Panel(f"{c}: {stat_label} {s}" + (f" [{unit}]" if unit else ""),
                      [line(r, [_signal_value(t, c, s, stat) for t in r.trials]) for r in runs])
                for c in chans],
               f"{stat_label} of the controller signal {s} ({desc}) per channel per trial and controller"
               + (" (its value at the end of each trial)." if stat == "final" else " (over each trial)."))
    effort = [(k, label, unit) for k, label, unit in EFFORT_KEYS if _has_values(runs, k)]
    if effort:
        curves("trials_energy.png", "energy and saturation over the trials",
               [Panel(f"{label} [{unit}]", [line(r, [t.values[k] for t in r.trials]) for r in runs])
                for k, label, unit in effort],
               "Per trial and controller: " + ", ".join(f"{label} [{unit}]" for _, label, unit in effort)
               + " (energies summed over the channels, saturation time the worst channel's).")

    page.heading("Trials", 2, "trial-tables")
    keys = contour + effort
    rows, bad = [], []
    for r in runs:
        for t in r.trials:
            if t.status != "completed":
                bad.append(len(rows))
            rows.append([r.name, r.controller_type, r.learning, t.number, t.status,
                         *[Num(t.values[k]) for k, _, _ in keys], t.reason])
    page.table(["controller", "type", "learning", "trial", "status",
                *[f"{label} {unit}" for _, label, unit in keys], "reason"], rows, bad)
    page.heading("Per channel", 3)
    sig_columns = [(s, stat, label) for s in signals(runs) for stat, label in SIGNAL_STATS
                   if any(not math.isnan(_signal_value(t, c, s, stat)) for r in runs for t in r.trials
                          for c in chans)]
    rows = []
    for r in runs:
        for t in r.trials:
            for c in chans:
                v = t.channels.get(c, {})
                rows.append([r.name, t.number, c, *[Num(v.get(k, math.nan)) for k, _, _ in CHANNEL_KEYS],
                             *[Num(_signal_value(t, c, s, stat)) for s, stat, _ in sig_columns]])
    page.table(["controller", "trial", "channel", *[f"{label} {unit}" for _, label, unit in CHANNEL_KEYS],
                *[f"{label} {s} {common.SIGNAL_INFO.get(s, (s, ''))[1]}".strip() for s, _, label in sig_columns]],
               rows)
