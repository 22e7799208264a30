"""The CSV sidecars: the log of `feedtune simulate --log` (results/README.md, "CSV time series")
and the validation log of `feedtune identify` (load_validation_log, at the end).

The simulate log:

Header, then one row per logged sample:
  t, ref_<c>, pos_<c>, meas_<c>, vel_<c>, force_<c>, command_<c> per channel c, contour_error,
  <signal>_<c> per controller signal and channel, the plant's state
in s, m, m/s, N. Channels are x, y on the feed drive and x1, x2, y (the carriages) on the
gantry. `pos` is the true position, `meas` the position sensor's reading (absent from logs of
older feedtune versions), `vel` the true velocity, `force` the applied force, held over
[t_k, t_k + Ts) (zero-order hold), `command` what reached the actuator before its limit. The
plant's state is the gantry's q_X, q_Theta, q_Y, qd_X, qd_Theta, qd_Y (m, rad, m/s, rad/s);
the feed drive logs none.
"""

import csv
import math
import re
import warnings

import numpy as np

AXIS_FIELDS = ("ref", "pos", "vel", "force", "command")
OPTIONAL_AXIS_FIELDS = ("meas",)
# Plant state columns (the gantry's generalised coordinates and their rates): q_<name> and
# qd_<name>, told from controller signals by a name that is no channel's.
STATE_COLUMN = re.compile(r"qd?_[A-Za-z]\w*$")
GANTRY_STATE = ("q_X", "q_Theta", "q_Y")


class TimeSeries:
    """One run's log: time `t` [s], per-axis columns, signed contour error, controller signals."""

    def __init__(self, file, header, data, axes, signals, log_every, states=()):
        self.file = file
        self.log_every = log_every
        self._col = {name: data[:, i] for i, name in enumerate(header)}
        self.t = self._col["t"]
        self.axes = axes          # channels, e.g. ["x", "y"] or ["x1", "x2", "y"]
        self.signals = signals    # controller signal names without the axis suffix, in file order
        self.states = list(states)  # plant state columns (q_X, ...), in file order

    def __len__(self):
        return len(self.t)

    def axis(self, field, axis):
        """One of AXIS_FIELDS for an axis, as logged (SI units)."""
        return self._col[f"{field}_{axis}"]

    def error(self, axis):
        """Tracking error e = q_ref - q [m] at the logged samples."""
        return self.axis("ref", axis) - self.axis("pos", axis)

    @property
    def plottable(self):
        """At least two samples (a run stopped at its first sample logs one row)."""
        return len(self.t) >= 2

    def measured(self, axis):
        """The position sensor's reading [m] (meas_), or None in logs without it."""
        return self._col.get(f"meas_{axis}")

    def state(self, name):
        """A plant state column (q_X, q_Theta, ...) or None."""
        return self._col.get(name)

    @property
    def is_gantry(self):
        """The log carries the gantry's state: the end effector's path comes from it."""
        return all(n in self._col for n in GANTRY_STATE) and {"x1", "y"} <= set(self.axes)

    def path(self):
        """((reference x, y), (actual x, y)) of the point whose contour error is logged [m], or
        None when the log has no path. The feed drive's table is (pos_x, pos_y); the gantry's
        end effector is at (X - Y sin Theta, Y cos Theta) of its state q = (X, Theta, Y), and its
        reference path is (ref_x1, ref_y), the carriages' reference at Theta = 0."""
        if self.is_gantry:
            x, theta, y = (self._col[n] for n in GANTRY_STATE)
            return ((self.axis("ref", "x1"), self.axis("ref", "y")),
                    (x - y * np.sin(theta), y * np.cos(theta)))
        if len(self.axes) == 2:
            a, b = self.axes
            return (self.axis("ref", a), self.axis("ref", b)), (self.axis("pos", a), self.axis("pos", b))
        return None

    @property
    def has_contour(self):
        """The contour error is logged and means something (there is a path: two axes, or the
        gantry's end effector)."""
        return "contour_error" in self._col and (len(self.axes) == 2 or self.is_gantry)

    @property
    def contour(self):
        """Signed contour error [m], positive to the left of the direction of travel."""
        return self._col["contour_error"]

    def signal(self, name, axis):
        return self._col.get(f"{name}_{axis}")

    def saturated(self, axis):
        """True where the actuator clipped the command."""
        return self.axis("command", axis) != self.axis("force", axis)

    def mechanical_work(self, axis):
        """Cumulative mechanical work W(t_k) = integral_0^t_k tau q' dt [J].

        The applied force is constant over each sample interval, so over a logged interval
        the work is tau_k (q_k+1 - q_k): exact when every sample is logged (log_every 1), and
        a first-order approximation when the force changed between logged rows.
        """
        f = self.axis("force", axis)
        dq = np.diff(self.axis("pos", axis))
        return np.concatenate(([0.0], np.cumsum(f[:-1] * dq)))


def load_log(path, log_every, where):
    """Reads a log CSV. Errors name the results file and the run's "log_file" pointer (from
    the document Node `where`), then the log and what is wrong with it."""

    def bad(problem):
        return where.error(f"log {path}: {problem}")

    try:
        with open(path, "r", encoding="utf-8") as f:
            header_line = f.readline()
    except OSError as e:
        raise where.error(f"log {path}: cannot read: {e.strerror} (a run's log_file is relative to "
                          "the results file's folder)") from None
    except UnicodeDecodeError:
        raise bad("not UTF-8 text") from None
    header = [h.strip() for h in header_line.strip().split(",")]
    if not header or header[0] != "t":
        raise bad(f"line 1: the header must start with 't', got '{header_line.strip()[:60]}'")
    if len(set(header)) != len(header):
        raise bad("line 1: duplicate column names")
    axes = [h[len("ref_"):] for h in header if h.startswith("ref_") and len(h) > len("ref_")]
    if not axes:
        raise bad("line 1: no axis columns (ref_x, pos_x, ...)")
    for a in axes:
        for fld in AXIS_FIELDS:
            if f"{fld}_{a}" not in header:
                raise bad(f"line 1: missing column '{fld}_{a}'")
    base = {"t", "contour_error"} | {f"{fld}_{a}" for a in axes for fld in AXIS_FIELDS + OPTIONAL_AXIS_FIELDS}
    signals, states = [], []
    for name in header:
        if name in base:
            continue
        stem, _, suffix = name.rpartition("_")
        if stem and suffix in axes:
            if stem not in signals:
                signals.append(stem)
        elif STATE_COLUMN.match(name):
            states.append(name)
        else:
            raise bad(f"line 1: column '{name}' is neither a known column, a controller signal "
                      "'<name>_<axis>' nor a plant state 'q_<name>' or 'qd_<name>'")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": a run stopped at t = 0
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
    except (ValueError, UnicodeDecodeError) as e:
        raise bad(f"not a numeric CSV table: {e}") from None
    if data.size == 0:
        data = np.empty((0, len(header)))
    if data.shape[1] != len(header):
        raise bad(f"{data.shape[1]} columns per row, the header names {len(header)}")
    t = data[:, 0]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise bad("column t: time must be finite and non-decreasing")
    return TimeSeries(path, header, data, axes, signals, log_every, states)


# The start-up view beside each whole-run error plot. It runs from the log's first sample to
# STARTUP_FACTOR times the run's convergence time (the latest of its channels' and its contour
# error's, results/README.md "Convergence time"), clamped to at least STARTUP_MIN_FRACTION of
# the logged run and STARTUP_MIN_SAMPLES logged intervals and to at most STARTUP_MAX_FRACTION
# of it. Twice the convergence time shows the approach and as long a stretch inside the band;
# the floors keep a visible transient when the run starts converged (convergence time 0) or
# converges within a few logged rows; the ceiling keeps it a zoom when the run converges late
# (or never: no convergence time), and wins over the floors on a very short log.
STARTUP_FACTOR = 2.0
STARTUP_MIN_FRACTION = 0.01
STARTUP_MIN_SAMPLES = 50
STARTUP_MAX_FRACTION = 0.25
STARTUP_RULE = (f"from the start to {STARTUP_FACTOR:g} × the run's convergence time (the latest of its "
                f"channels' and its contour error's), at least {STARTUP_MIN_FRACTION:.0%} of the logged run "
                f"and {STARTUP_MIN_SAMPLES} logged samples, at most {STARTUP_MAX_FRACTION:.0%} of it")


def startup_window(t, convergence_times_s):
    """The start-up view's time window (t0, t1) [s] over the logged times t (non-decreasing, at
    least 2) for a run whose convergence times [s, from t = 0] are convergence_times_s (NaN:
    not reported), by the rule above."""
    t0, span = float(t[0]), float(t[-1] - t[0])
    step = span / (len(t) - 1)
    finite = [c for c in convergence_times_s if math.isfinite(c)]
    high = STARTUP_MAX_FRACTION * span
    low = min(max(STARTUP_MIN_FRACTION * span, STARTUP_MIN_SAMPLES * step), high)
    length = high if not finite else min(max(STARTUP_FACTOR * max(finite) - t0, low), high)
    return t0, t0 + length


def envelope_indices(y, max_points):
    """Indices of at most ~max_points samples that keep y's envelope: the first and last sample
    and the minimum and maximum of each of max_points/2 equal buckets (so chattering and
    spikes survive decimation, unlike a plain stride)."""
    n = len(y)
    if n <= max_points:
        return np.arange(n)
    buckets = max(1, max_points // 2)
    size = -(-n // buckets)  # ceil
    finite = np.where(np.isfinite(y), y, 0.0)
    m = (n // size) * size
    blocks = finite[:m].reshape(-1, size)
    offsets = np.arange(blocks.shape[0]) * size
    idx = [offsets + blocks.argmin(axis=1), offsets + blocks.argmax(axis=1), [0, n - 1]]
    if m < n:
        tail = finite[m:]
        idx.append([m + int(tail.argmin()), m + int(tail.argmax())])
    return np.unique(np.concatenate([np.asarray(i, dtype=int) for i in idx]))


def path_indices(magnitude, max_points):
    """Indices for a path plot: an even stride over the path plus each bucket's largest
    `magnitude` (the contour error), so the worst points keep their colour."""
    n = len(magnitude)
    if n <= max_points:
        return np.arange(n)
    stride = np.linspace(0, n - 1, max_points // 2).astype(int)
    return np.unique(np.concatenate((stride, envelope_indices(magnitude, max_points // 2))))


# The validation log of `feedtune identify` (results/README.md, "Identification results"):
# measured and simulated positions per held-out log and axis, long format.
VALIDATION_COLUMNS = ("log", "axis", "t", "measured_m", "simulated_m", "residual_m")


class ValidationSeries:
    """One log's axis of the validation log: t [s], measured, simulated, residual [m]."""

    def __init__(self, log, axis, rows):
        self.log = log
        self.axis = axis
        data = np.asarray(rows, dtype=float).reshape(-1, 4)
        self.t, self.measured, self.simulated, self.residual = (data[:, i] for i in range(4))

    def __len__(self):
        return len(self.t)


def load_validation_log(path, where):
    """Reads the validation log CSV: {(log index, axis name): ValidationSeries}, in file order.
    Errors name the results file and the "validation_log_file" pointer (the document Node
    `where`), then the CSV, its line and what is wrong."""

    def bad(problem):
        return where.error(f"validation log {path}: {problem}")

    groups = {}
    try:
        with open(path, "r", encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise bad("empty file: no header")
            header = [h.strip() for h in header]
            if tuple(header) != VALIDATION_COLUMNS:
                raise bad(f"line 1: the header must be {','.join(VALIDATION_COLUMNS)}, got "
                          f"'{','.join(header)[:80]}'")
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(VALIDATION_COLUMNS):
                    raise bad(f"line {line}: {len(row)} fields, the header names {len(VALIDATION_COLUMNS)}")
                try:
                    log = int(row[0])
                except ValueError:
                    raise bad(f"line {line}, column log: '{row[0][:30]}' is not a log index") from None
                axis = row[1].strip()
                if log < 0 or not axis:
                    raise bad(f"line {line}: log must be >= 0 and axis a name")
                try:
                    values = [float(v) for v in row[2:]]
                except ValueError:
                    raise bad(f"line {line}: '{','.join(row[2:])[:60]}' is not numbers") from None
                if not math.isfinite(values[0]):
                    raise bad(f"line {line}, column t: time must be finite")
                groups.setdefault((log, axis), []).extend(values)
    except OSError as e:
        raise where.error(f"validation log {path}: cannot read: {e.strerror} (validation_log_file is "
                          "relative to the results file's folder)") from None
    except UnicodeDecodeError:
        raise bad("not UTF-8 text") from None
    except csv.Error as e:
        raise bad(f"not a CSV table: {e}") from None
    series = {}
    for (log, axis), values in groups.items():
        s = ValidationSeries(log, axis, values)
        if np.any(np.diff(s.t) < 0):
            raise bad(f"log {log}, axis {axis}: time must be non-decreasing")
        series[(log, axis)] = s
    return series
