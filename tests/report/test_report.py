"""System tests of scripts/report, end to end through the feedtune binary and headless Chromium.

The results are made here, by running the feedtune binary on shipped scenarios cut short
(scenarios/paper000_butterfly.json and default.json at 0.5 s), on a study trimmed to 8
short jobs (scenarios/studies/baseline_matrix.json) and the gantry's study trimmed to 8 jobs of
one short trial (scenarios/studies/gantry_matrix.json), on 3 short gantry learning trials
(scenarios/gantry/paper001_circle.json through `feedtune simulate`, logged), by identifying
the plant from two short logs of scenarios/identification/pd_butterfly_20khz.json (one
estimation, one held out), by identifying
the gantry from two short trial logs of scenarios/identification/gantry_circle_c1.json, and by tuning
scenarios/tune/pd_quick.json on a smaller budget (and a variant of it whose evaluations mostly
stop early or break a constraint), and by measuring the frequency response of
scenarios/circle.json (PD and PID: measured and analytic) and of scenarios/paper000_butterfly.json
(the sliding-mode controllers: measured only). Results of the removed `feedtune trials` stack (kind "trials",
which no feedtune writes any more) come from a fixture in its schema, tests/report/data/.
Environment:
  FEEDTUNE_BINARY        the feedtune program (CTest passes it; default build/feedtune)
  FEEDTUNE_CHROMIUM      the browser (default /usr/bin/chromium, else chromium on PATH)
  FEEDTUNE_REPORT_KEEP   a folder to copy the reports and screenshots to, for a person to look at

Run: python3 -m unittest discover -s tests/report -v   (or ctest -R report)
"""

import html.parser
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import pngcheck  # noqa: E402

SOURCE_DIR = os.path.dirname(os.path.dirname(HERE))
REPORT = os.path.join(SOURCE_DIR, "scripts", "report")
SCENARIOS = os.path.join(SOURCE_DIR, "scenarios")

SCENARIO_DURATION_S = 0.5   # short runs: the report's code paths, not the physics, are tested
LOG_EVERY = 10
STUDY_DURATION_S = 0.3
# The gantry study cut to 2 disturbance sets x 2 trajectories x 2 controllers (PD and C1) of one
# trial: each controller x disturbance set has 2 jobs (the trajectories) to spread over.
GANTRY_STUDY_CONTROLLERS = ("pd", "C1")
GANTRY_STUDY_TRAJECTORIES = 2
# Robustness per plant (kinds/batch.py): the cell factors and the key metrics, (key, where): a
# headline metric of the run's contour or total, or the largest over the channels ("axes").
ROBUSTNESS_FACTORS = ("controllers", "plants", "disturbances")
ROBUSTNESS_METRICS = (("rms_contour_error_um", "contour"), ("max_abs_error_um", "axes"),
                      ("energy_net_j", "total"), ("chatter_band_power_n2", "axes"))
# The start-up view's x limits come back from matplotlib as set; the PNG text holds their repr.
STARTUP_WINDOW_TOLERANCE_S = 1e-12
TRIALS = 3
# Results in the schema of the removed `feedtune trials` (kind "trials"): the report still reads them.
OLD_TRIALS_FIXTURE = os.path.join(HERE, "data", "trials_schema1.json")
# Plant state columns of a log (the gantry's q_X, q_Theta, ..., qd_Y): not controller signals.
STATE_COLUMN = r"qd?_[A-Z]\w*"
# Identification logs: 0.4 s at 20 kHz (8000 samples, 8 shooting segments), the butterfly at
# 1 s per period so the axes move and reverse; a different period for the held-out log.
IDENTIFY_DURATION_S = 0.4
IDENTIFY_PERIODS_S = {"estimation": 1.0, "validation": 0.8}
# Gantry identification logs: paper 001's circle (R = 20 mm, 1 Hz, ramp-in 0.25 s) cut short, one
# trial each (the log is the last), every sample: the X carriages reverse near 0.4 s, so both logs
# see a reversal (friction); another seed and length for the held-out log. identify-gantry with
# both estimators takes 3 to 5 s on them (2 cores).
GANTRY_IDENTIFY_SCENARIO = os.path.join(SCENARIOS, "identification", "gantry_circle_c1.json")
GANTRY_IDENTIFY_LOGS = {"estimation": {"seed": 1, "duration_s": 0.5},
                        "validation": {"seed": 2, "duration_s": 0.45}}
# Tuning: the shipped small job on 24 evaluations (a front of several points in under a second).
TUNE_JOB = os.path.join(SCENARIOS, "tune", "pd_quick.json")
TUNE_EVALUATIONS = 24
# Its variant with failures: bounds down to where the loop cannot follow the circle, a tight
# abort bound (out_of_bounds evaluations, without objectives) and a contour-error constraint
# (constraint evaluations, with objectives), sampled at random. With seed 1 this gives 7
# feasible, 2 constraint and 16 out_of_bounds evaluations; the test checks each kind is there.
TUNE_FAILING_CHANGES = {
    "free_gains": [{"name": "kp", "lower": 1e3, "upper": 1e8}, {"name": "kd", "lower": 1e1, "upper": 1e5}],
    "search": {"algorithm": "random", "front_points": 4},
}
TUNE_FAILING_ABORT_M = 2e-4
TUNE_FAILING_CONSTRAINT = {"metric": "max_contour_error_um", "aggregate": "mean", "max": 100.0}
# Frequency responses (`feedtune frequency`, default excitation, under a second each): the linear
# controllers, which have an analytic response too, and the sliding-mode ones, which have none.
FREQUENCY_SCENARIOS = {"frequency": "circle.json", "frequency_smc": "paper000_butterfly.json",
                       "frequency_learning": "learning_pd.json"}
FREQUENCY_FIGURES = ("bode", "ps", "nyquist")
MARGIN_KEYS = ("gain_margin_db", "phase_crossover_hz", "gain_reduction_margin_db", "reduction_crossover_hz",
               "phase_margin_deg", "gain_crossover_hz", "modulus_margin", "modulus_frequency_hz", "bandwidth_hz")
# A blank or single-colour image has 1 or 2 colours; a plot with anti-aliased text, lines and
# a colour bar has hundreds. Anything below this is a figure that failed to draw.
MIN_DISTINCT_COLOURS = 16
SCREENSHOT_SIZE = (1200, 2000)
REPORT_TIMEOUT_S = 300
CHROMIUM_TIMEOUT_S = 120
# Headless Chromium as the brief for this test prescribes: no sandbox (root in CI), no GPU,
# no network side traffic, a fresh profile per run.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars", "--enable-logging=stderr", "--v=0"]
INSTALL_CHROMIUM = ("install it with `bash scripts/install-deps.sh` (it lists Debian's `chromium` "
                    "package) or `sudo apt-get install chromium`, or set FEEDTUNE_CHROMIUM to a Chromium binary")

# Injected into a copy of a report page: after every image has loaded or failed, writes what
# it found into the DOM (read back with --dump-dom) and logs broken images as console errors.
PROBE = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var broken = images.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                     .map(function (i) { return i.getAttribute("src"); });
  var out = document.createElement("pre");
  out.id = "probe";
  out.textContent = JSON.stringify({images: images.length, broken: broken});
  document.body.appendChild(out);
  if (broken.length) console.error("broken images: " + broken.join(", "));
});
</script>"""

WORK = None       # temporary folder of this test run
RESULTS = {}      # name -> results JSON path made in setUpModule


def feedtune_binary():
    path = os.environ.get("FEEDTUNE_BINARY") or os.path.join(SOURCE_DIR, "build", "feedtune")
    if not os.access(path, os.X_OK):
        raise AssertionError(f"feedtune binary not found at {path}: build it (bash scripts/build.sh) "
                             "or set FEEDTUNE_BINARY (CTest does)")
    return path


def chromium_binary():
    path = os.environ.get("FEEDTUNE_CHROMIUM")
    if not path:
        path = "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else shutil.which("chromium")
    if not path or not os.access(path, os.X_OK):
        raise AssertionError(f"headless Chromium not found (looked for /usr/bin/chromium and chromium on "
                             f"PATH): the page rendering test needs it; {INSTALL_CHROMIUM}")
    return path


def run(cmd, timeout=REPORT_TIMEOUT_S):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def feedtune(*args):
    r = run([feedtune_binary(), *args])
    if r.returncode != 0:
        raise AssertionError(f"feedtune {' '.join(args)} exited {r.returncode}:\n{r.stderr}")


def write_json(path, doc):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
    return path


def short_scenario(name, folder):
    with open(os.path.join(SCENARIOS, name), encoding="utf-8") as f:
        doc = json.load(f)
    doc["duration_s"] = SCENARIO_DURATION_S
    return write_json(os.path.join(WORK, folder, "scenario.json"), doc)


def setUpModule():
    global WORK
    WORK = tempfile.mkdtemp(prefix="feedtune-report-test-")
    # SO-RTSM and the proposed controller (sliding variables, adaptive gains), logged.
    sc = short_scenario("paper000_butterfly.json", "paper000")
    RESULTS["paper000"] = os.path.join(WORK, "paper000", "out", "results.json")
    feedtune("simulate", sc, "-q", "-o", RESULTS["paper000"],
             "--log", os.path.join(WORK, "paper000", "out", "logs", "run.csv"), "--log-every", str(LOG_EVERY))
    # PD (no controller signals) and PID (integral force), logged.
    sc = short_scenario("default.json", "default")
    RESULTS["default"] = os.path.join(WORK, "default", "results.json")
    feedtune("simulate", sc, "-q", "-o", RESULTS["default"], "--log", os.path.join(WORK, "default", "run.csv"),
             "--log-every", str(LOG_EVERY))
    # The same without a log: metric tables only.
    RESULTS["nolog"] = os.path.join(WORK, "nolog", "results.json")
    feedtune("simulate", sc, "-q", "-o", RESULTS["nolog"])
    # Paper 001's gantry over 3 short learning trials through simulate, logged (the last trial).
    with open(os.path.join(SCENARIOS, "gantry", "paper001_circle.json"), encoding="utf-8") as f:
        gantry = json.load(f)
    gantry["trials"] = TRIALS
    gantry["duration_s"] = SCENARIO_DURATION_S
    gt = write_json(os.path.join(WORK, "gantry", "gantry.json"), gantry)
    RESULTS["gantry"] = os.path.join(WORK, "gantry", "results.json")
    feedtune("simulate", gt, "-q", "-o", RESULTS["gantry"], "--log", os.path.join(WORK, "gantry", "run.csv"),
             "--log-every", str(LOG_EVERY))
    # Old trials results, copied into the test folder (variants are written beside them).
    RESULTS["trials"] = os.path.join(WORK, "trials", "results.json")
    os.makedirs(os.path.dirname(RESULTS["trials"]))
    shutil.copyfile(OLD_TRIALS_FIXTURE, RESULTS["trials"])
    # A study trimmed to 2 plants x 1 disturbance set x 2 trajectories x 2 controllers = 8 jobs.
    with open(os.path.join(SCENARIOS, "studies", "baseline_matrix.json"), encoding="utf-8") as f:
        study = json.load(f)
    study["plants"] = study["plants"][:2]
    study["disturbances"] = study["disturbances"][:1]
    for t in study["trajectories"]:
        t["trajectory"]["duration_s"] = STUDY_DURATION_S
    st = write_json(os.path.join(WORK, "batch", "study.json"), study)
    RESULTS["batch"] = os.path.join(WORK, "batch", "results.json")
    feedtune("batch", st, "-q", "--jobs", "2", "-o", RESULTS["batch"])
    with open(os.path.join(SCENARIOS, "studies", "gantry_matrix.json"), encoding="utf-8") as f:
        study = json.load(f)
    study["base"]["trials"] = 1
    study["controllers"] = [c for c in study["controllers"] if c["name"] in GANTRY_STUDY_CONTROLLERS]
    study["trajectories"] = study["trajectories"][:GANTRY_STUDY_TRAJECTORIES]
    for t in study["trajectories"]:
        t["trajectory"]["duration_s"] = STUDY_DURATION_S
    st = write_json(os.path.join(WORK, "batch_gantry", "study.json"), study)
    RESULTS["batch_gantry"] = os.path.join(WORK, "batch_gantry", "results.json")
    feedtune("batch", st, "-q", "--jobs", "2", "-o", RESULTS["batch_gantry"])
    # Identification from a simulator log, validated on a held-out one; results in a subfolder,
    # so the validation log's path is relative to them, not to the logs.
    with open(os.path.join(SCENARIOS, "identification", "pd_butterfly_20khz.json"), encoding="utf-8") as f:
        ident = json.load(f)
    logs = {}
    for role, period in IDENTIFY_PERIODS_S.items():
        ident["duration_s"] = IDENTIFY_DURATION_S
        ident["trajectory"] = {"kind": "butterfly", "period_s": period}
        sc = write_json(os.path.join(WORK, "identify", f"{role}.json"), ident)
        logs[role] = os.path.join(WORK, "identify", f"{role}.csv")
        feedtune("simulate", sc, "-q", "-o", os.path.join(WORK, "identify", f"{role}_run.json"),
                 "--log", logs[role])
    RESULTS["identify_logs"] = logs
    RESULTS["identify"] = os.path.join(WORK, "identify", "out", "ident.json")
    feedtune("identify", logs["estimation"], "--validate", logs["validation"], "-q", "--threads", "2",
             "-o", RESULTS["identify"])
    # Gantry identification from a trial log, validated on a held-out one, results in a subfolder.
    with open(GANTRY_IDENTIFY_SCENARIO, encoding="utf-8") as f:
        gantry_ident = json.load(f)
    gantry_ident["trials"] = 1
    logs = {}
    for role, change in GANTRY_IDENTIFY_LOGS.items():
        gantry_ident["seed"] = change["seed"]
        gantry_ident["trajectory"]["duration_s"] = change["duration_s"]
        sc = write_json(os.path.join(WORK, "identify_gantry", f"{role}.json"), gantry_ident)
        logs[role] = os.path.join(WORK, "identify_gantry", f"{role}.csv")
        feedtune("simulate", sc, "-q", "-o", os.path.join(WORK, "identify_gantry", f"{role}_run.json"),
                 "--log", logs[role], "--log-every", "1")
    RESULTS["identify_gantry_logs"] = logs
    RESULTS["identify_gantry"] = os.path.join(WORK, "identify_gantry", "out", "ident_gantry.json")
    feedtune("identify-gantry", logs["estimation"], "--validate", logs["validation"], "-q", "--threads", "2",
             "-o", RESULTS["identify_gantry"])
    # Tuning: the small shipped job, and its variant with failing evaluations.
    os.makedirs(os.path.join(WORK, "tune"), exist_ok=True)
    RESULTS["tune"] = os.path.join(WORK, "tune", "pdq.json")
    feedtune("tune", TUNE_JOB, "-q", "--jobs", "2", "--evaluations", str(TUNE_EVALUATIONS), "-o", RESULTS["tune"])
    with open(TUNE_JOB, encoding="utf-8") as f:
        job = json.load(f)
    job.update(TUNE_FAILING_CHANGES)
    job["scenario_set"]["base"]["abort"] = {"max_tracking_error_m": TUNE_FAILING_ABORT_M}
    job["constraints"].append(TUNE_FAILING_CONSTRAINT)
    failing = write_json(os.path.join(WORK, "tune_failing", "job.json"), job)
    RESULTS["tune_failing"] = os.path.join(WORK, "tune_failing", "results.json")
    feedtune("tune", failing, "-q", "--jobs", "2", "--evaluations", str(TUNE_EVALUATIONS),
             "-o", RESULTS["tune_failing"])
    # Frequency responses of the linear and of the sliding-mode controllers.
    for name, scenario in FREQUENCY_SCENARIOS.items():
        RESULTS[name] = os.path.join(WORK, "frequency", f"{name}.json")
        os.makedirs(os.path.dirname(RESULTS[name]), exist_ok=True)
        feedtune("frequency", os.path.join(SCENARIOS, scenario), "-q", "-o", RESULTS[name])


def tearDownModule():
    keep = os.environ.get("FEEDTUNE_REPORT_KEEP")
    if keep:
        shutil.copytree(WORK, keep, dirs_exist_ok=True)
    shutil.rmtree(WORK, ignore_errors=True)


def make_report(results, out_dir, *extra, as_program=False):
    """Runs scripts/report with this interpreter (as CTest picks it), or as_program through its
    own #! line, as a person runs it."""
    cmd = [REPORT] if as_program else [sys.executable, REPORT]
    return run([*cmd, results, "-o", out_dir, *extra])


_REPORTS = {}


def report_of(name):
    """The report folder of RESULTS[name], made once per test run and shared by the tests
    that only read it."""
    if name not in _REPORTS:
        out = os.path.join(WORK, "reports", name)
        r = make_report(RESULTS[name], out)
        if r.returncode != 0:
            raise AssertionError(f"report on {name} exited {r.returncode}:\n{r.stderr}")
        _REPORTS[name] = out
    return _REPORTS[name]


class _Links(html.parser.HTMLParser):
    """Every URL-valued attribute of a page."""

    def __init__(self):
        super().__init__()
        self.urls, self.images = [], []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("src", "href", "srcset", "poster", "data", "action") and value is not None:
                self.urls.append(value)
                if tag == "img" and name == "src":
                    self.images.append(value)


def page_links(folder):
    with open(os.path.join(folder, "index.html"), encoding="utf-8") as f:
        text = f.read()
    parser = _Links()
    parser.feed(text)
    return text, parser


def log_header(results, run_record):
    path = os.path.join(os.path.dirname(results), run_record["log_file"])
    with open(path, encoding="utf-8") as f:
        return f.readline().strip().split(",")


def log_rows(results, run_record):
    path = os.path.join(os.path.dirname(results), run_record["log_file"])
    with open(path, encoding="utf-8") as f:
        return sum(1 for _ in f) - 1


def expected_simulate_images(results):
    """The figures a simulate report must have, worked out from the results and log headers."""
    with open(results, encoding="utf-8") as f:
        doc = json.load(f)
    names = {"summary_metrics.png"}
    for r in doc["runs"]:
        # Spectra and the ballbar view come from the results alone, logged or not.
        if any(any(f > 0 and d is not None and d > 0 for f, d in zip(sp["frequency_hz"], sp["density"]))
               for sp in r.get("spectra", [])):
            names.add(f"{r['controller']}_spectra.png")
        if len(r.get("ballbar_polar", {}).get("angle_deg", [])) > 1:
            names.add(f"{r['controller']}_ballbar.png")
    logged = [r for r in doc["runs"] if r.get("log_file")]
    if sum(log_rows(results, r) >= 2 for r in logged) > 1:
        names |= {"compare_errors.png", "compare_energy.png"}
    for r in logged:
        header = log_header(results, r)
        if log_rows(results, r) < 2:
            continue  # a run stopped at its first sample: a note, no figures
        stem = r["controller"]  # the shipped controllers' names are file-name safe
        names |= {f"{stem}_{k}.png" for k in ("position", "tracking_error", "force", "energy")}
        first_signal = header.index("contour_error") + 1
        signals = {c.rsplit("_", 1)[0] for c in header[first_signal:] if not re.fullmatch(STATE_COLUMN, c)}
        if any(re.fullmatch(r"a_\d+", s) for s in signals):
            names.add(f"{stem}_adaptive_gains.png")
        if any(not re.fullmatch(r"a_\d+", s) for s in signals):
            names.add(f"{stem}_controller_signals.png")
        gantry = "q_Theta" in header
        if "contour_error" in header and (header.count("ref_x") + header.count("ref_y") == 2 or gantry):
            names.add(f"{stem}_path_contour.png")
        if gantry:
            names.add(f"{stem}_yaw.png")
    return names | expected_trials_images(doc)


def expected_trials_images(doc):
    """The learning-curve figures of a simulate report (runs with 2 or more trials) or of an old
    trials report: RMS error per channel, contour error, one per controller signal, energy."""
    runs = [r for r in doc["runs"] if len(r.get("trials", [])) > 1]
    if not runs:
        return set()
    names = {"trials_tracking_error.png", "trials_contour.png", "trials_energy.png"}
    for r in runs:
        for t in r["trials"]:
            if doc["kind"] == "trials":
                names |= {"trials_signal_sliding.png", "trials_signal_gamma.png"}
            else:
                for axis in t["metrics"]["axes"]:
                    names |= {f"trials_signal_{s}.png" for s in axis["controller_signals"]}
    return names


def expected_identify_images(results):
    """The figures an identify report must have: per log of the validation log, measured and
    simulated position and the residual; the residual histogram when it has logs; always the
    autocorrelation, the parameter intervals and the correlation matrices."""
    with open(results, encoding="utf-8") as f:
        doc = json.load(f)
    names = {"residual_autocorrelation.png", "parameters.png", "correlation.png"}
    if doc.get("validation_log_file"):
        entries = doc["validation_log"]["logs"]
        if entries:
            names.add("validation_residual_histogram.png")
        for e in entries:
            if e["rows"] >= 2:
                names |= {f"validation_log{e['log']}_position.png", f"validation_log{e['log']}_residual.png"}
    return names


def expected_tune_images(results):
    """The figures a tune report must have: the objective space when an evaluation has
    objectives, the hypervolume history when it rose above 0, the gains along the front when the
    front has points, and the runs' best values when an evaluation is feasible."""
    with open(results, encoding="utf-8") as f:
        doc = json.load(f)
    evaluations = doc["evaluations"]
    names = set()
    if any(None not in e["objectives"] for e in evaluations):
        names.add("tune_front.png")
    if any(h > 0 for h in doc["hypervolume_history"]):
        names.add("tune_hypervolume.png")
    if doc["front"]:
        names.add("tune_front_gains.png")
    if any(e["status"] == "feasible" for e in evaluations):
        names.add("tune_runs.png")
    return names


def expected_frequency_images(results):
    """The figures a frequency report must have: per loop with a response to draw (a measured
    one with points, or an analytic one), its Bode plot of S, T and L, of PS, and its Nyquist plot."""
    with open(results, encoding="utf-8") as f:
        doc = json.load(f)
    names = set()
    for loop in doc["loops"]:
        if loop["measured"]["response"]["frequency_hz"] or loop["analytic"]["available"]:
            stem = f"{loop['controller']}_{loop['channel']}"  # the shipped names are file-name safe
            names |= {f"{stem}_{k}.png" for k in FREQUENCY_FIGURES}
            if loop.get("learning", {}).get("available"):
                names.add(f"{stem}_learning.png")
    return names


def expected_batch_images(results):
    """The group bar charts, the status chart, and the robustness range plot when a completed
    job has a key metric."""
    with open(results, encoding="utf-8") as f:
        doc = json.load(f)
    metrics = {m for g in doc["groups"] for m in g["stats"]}
    names = {f"batch_{m}.png" for m in metrics} | {"batch_status.png"}
    if any(robustness_values(j) for j in doc["jobs"] if j is not None and j["status"] == "completed"):
        names.add("batch_robustness.png")
    return names


def robustness_values(job):
    """A batch job's key metrics that it has ({key: value}), read from its metrics record."""
    m = job.get("metrics") or {}
    values = {}
    for key, where in ROBUSTNESS_METRICS:
        if where == "axes":
            v = [a[key] for a in m.get("axes", []) if a.get(key) is not None]
            if v:
                values[key] = max(v)
        elif where == "contour" and (m.get("contour") or {}).get(key) is not None:
            values[key] = m["contour"][key]
        elif where == "total" and (m.get("total") or {}).get(key) is not None:
            values[key] = m["total"][key]
    return values


def robustness_cells(doc):
    """{(controller, plant, disturbance set): [jobs]} of the jobs that ran."""
    cells = {}
    for j in doc["jobs"]:
        if j is not None:
            cells.setdefault(tuple(j["labels"][f] for f in ROBUSTNESS_FACTORS), []).append(j)
    return cells


def expected_startup_window(results, run_record):
    """The start-up view's window (t0, t1) [s] of a logged run by the rule of README "Reports"
    (its numbers from report_lib.timeseries), from the log's times and the logged run's or
    trial's convergence times."""
    sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
    from report_lib import timeseries as ts
    path = os.path.join(os.path.dirname(results), run_record["log_file"])
    with open(path, encoding="utf-8") as f:
        t = [float(line.split(",", 1)[0]) for line in f.readlines()[1:]]
    trials = run_record.get("trials") or []
    metrics = trials[run_record.get("logged_trial", 1) - 1]["metrics"] if trials else run_record["metrics"]
    times = [a["convergence_time_s"] for a in metrics["axes"]]
    times.append((metrics.get("contour") or {}).get("convergence_time_s"))
    times = [c for c in times if c is not None]
    span = t[-1] - t[0]
    longest = ts.STARTUP_MAX_FRACTION * span
    shortest = min(max(ts.STARTUP_MIN_FRACTION * span, ts.STARTUP_MIN_SAMPLES * span / (len(t) - 1)), longest)
    length = longest if not times else min(max(ts.STARTUP_FACTOR * max(times) - t[0], shortest), longest)
    return t[0], t[0] + length


class ReportFolderChecks:
    """Checks every report folder must pass (mixed into the test cases below)."""

    def assert_on_page(self, needle, text):
        self.assertTrue(needle in text, f"the page does not say {needle!r}")

    def check_folder(self, folder, expected_images):
        self.assertTrue(os.path.isfile(os.path.join(folder, "index.html")))
        pngs = {f for f in os.listdir(folder) if f.endswith(".png")}
        self.assertEqual(pngs, expected_images, "images in the report folder")
        for name in sorted(expected_images):
            with self.subTest(image=name):
                width, height, colours = pngcheck.check_png(os.path.join(folder, name), MIN_DISTINCT_COLOURS)
                self.assertGreater(width, 100)
                self.assertGreater(height, 100)
                self.assertGreaterEqual(colours, MIN_DISTINCT_COLOURS, f"{name} looks blank")
        text, links = page_links(folder)
        self.assertEqual(set(links.images), expected_images, "images the page shows")
        for url in links.urls:
            with self.subTest(url=url):
                if url.startswith("#") or url.startswith("data:"):
                    continue
                self.assertNotRegex(url, r"^[a-zA-Z][a-zA-Z0-9+.-]*:|^//|^/",
                                    "the page must reference only files beside it")
                path = os.path.normpath(os.path.join(folder, url))
                self.assertTrue(path.startswith(os.path.normpath(folder) + os.sep), url)
                self.assertTrue(os.path.isfile(path), f"the page references {url}, which does not exist")
        for anchor in re.findall(r'href="#([^"]+)"', text):
            self.assertTrue(f'id="{anchor}"' in text, f"link to a missing section #{anchor}")
        self.assert_results_before_provenance(text)

    def assert_results_before_provenance(self, text):
        """The page's sections: results first, the one provenance section (inputs, versions,
        context) last, and the contents list in the same order."""
        sections = re.findall(r'<h2 id="([^"]+)"( class="provenance")?>', text)
        self.assertEqual(len(sections), text.count("<h2"), "every section has an anchor")
        self.assertGreaterEqual(len(sections), 2, "a results section and the provenance section")
        self.assertEqual([bool(p) for _, p in sections], [False] * (len(sections) - 1) + [True],
                         f"sections in page order (the provenance last): {[a for a, _ in sections]}")
        nav = re.findall(r'<li><a href="#([^"]+)">', text)
        self.assertEqual(nav, [a for a, _ in sections], "the contents list in page order")

    def report_changed_copy(self, source, name, change, expected_images):
        """A copy of RESULTS[source] changed by change(doc), beside the original (so the files
        it names resolve), reported and checked against expected_images(results path); returns
        (results path, report folder, page text)."""
        with open(RESULTS[source], encoding="utf-8") as f:
            doc = json.load(f)
        change(doc)
        results = write_json(os.path.join(os.path.dirname(RESULTS[source]), f"{name}.json"), doc)
        out = os.path.join(WORK, "reports", name)
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected_images(results))
        return results, out, page_links(out)[0]

    def assert_parameters_on_page(self, parameters, text, what):
        """Every estimate and bound of the results' parameters object is in a numeric cell of the
        page to a fraction of its interval's width, and its standard error to 4 digits."""
        cells = numeric_cells(text)
        for name, p in parameters.items():
            width = p["upper"] - p["lower"]
            for key in ("value", "lower", "upper"):
                self.assertTrue(any(abs(x - p[key]) <= 0.05 * width for x in cells), f"{what} {name} {key} {p[key]!r}")
            self.assert_on_page(f"{p['standard_error']:.4g}", text)

    def identify_estimation_log_and_report(self, name, command, logs, *args):
        """Runs feedtune `command` (identify, identify-gantry) on the estimation log of
        RESULTS[logs] alone, with args, then the report, and checks the folder: the validation
        log holds the estimation log, logs[0]. Returns the page text."""
        results = os.path.join(WORK, name, "ident.json")
        feedtune(command, RESULTS[logs]["estimation"], *args, "-q", "-o", results)
        expected = expected_identify_images(results)
        self.assertIn("validation_log0_position.png", expected)
        out = os.path.join(WORK, "reports", name)
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected)
        return page_links(out)[0]


class SimulateReportTest(ReportFolderChecks, unittest.TestCase):
    def test_sliding_mode_controllers_report(self):
        expected = expected_simulate_images(RESULTS["paper000"])
        # The SMC family logs sliding variables and adaptive gains, so both figures must be there.
        self.assertIn("proposed_adaptive_gains.png", expected)
        self.assertIn("so_rtsm_controller_signals.png", expected)
        self.check_folder(report_of("paper000"), expected)

    def test_baseline_controllers_report(self):
        expected = expected_simulate_images(RESULTS["default"])
        self.assertNotIn("pd_controller_signals.png", expected)  # PD has no signals
        self.assertIn("pid_controller_signals.png", expected)
        self.check_folder(report_of("default"), expected)

    def test_startup_view_beside_each_error_plot(self):
        # Every logged run's tracking-error figure, and the comparison of the controllers, has a
        # start-up column whose time axis is the documented window (recorded in the PNG as
        # drawn), stated in the caption, and shorter than the run (a zoom, not the whole run).
        for name in ("paper000", "default", "gantry"):
            results, folder = RESULTS[name], report_of(name)
            with open(results, encoding="utf-8") as f:
                doc = json.load(f)
            text, _ = page_links(folder)
            windows = []
            for run_record in doc["runs"]:
                with self.subTest(results=name, controller=run_record["controller"]):
                    t0, t1 = expected_startup_window(results, run_record)
                    windows.append((t0, t1))
                    self.assertLess(t1, run_record["end_time_s"])
                    self.assertGreater(t1, t0)
                    drawn = pngcheck.text_chunks(os.path.join(folder, f"{run_record['controller']}_tracking_error.png"))
                    x0, x1 = (float(v) for v in drawn["feedtune:startup_window_s"].split())
                    self.assertAlmostEqual(x0, t0, delta=STARTUP_WINDOW_TOLERANCE_S)
                    self.assertAlmostEqual(x1, t1, delta=STARTUP_WINDOW_TOLERANCE_S)
                    self.assert_on_page(f"the start-up, t = {t0:.4g} to {t1:.4g} s", text)
            if len(windows) > 1:
                drawn = pngcheck.text_chunks(os.path.join(folder, "compare_errors.png"))
                x0, x1 = (float(v) for v in drawn["feedtune:startup_window_s"].split())
                self.assertAlmostEqual(x0, min(w[0] for w in windows), delta=STARTUP_WINDOW_TOLERANCE_S)
                self.assertAlmostEqual(x1, max(w[1] for w in windows), delta=STARTUP_WINDOW_TOLERANCE_S)

    def test_energy_is_mechanical_work_and_says_so(self):
        text, _ = page_links(report_of("paper000"))
        self.assert_on_page("mechanical work", text)
        self.assert_on_page("motor constants", text)

    def test_tables_carry_the_metrics(self):
        with open(RESULTS["paper000"], encoding="utf-8") as f:
            doc = json.load(f)
        text, _ = page_links(report_of("paper000"))
        for run_record in doc["runs"]:
            self.assert_on_page(f"{run_record['metrics']['axes'][0]['mean_abs_error_um']:.4g}", text)
            self.assert_on_page(f"{run_record['metrics']['contour']['rms_contour_error_um']:.4g}", text)

    def test_rerun_replaces_the_earlier_report(self):
        # An earlier report (of other results, with other images) in the output folder is
        # replaced whole: no stale image stays behind.
        out = os.path.join(WORK, "reports", "rerun")
        shutil.copytree(report_of("paper000"), out)
        r = make_report(RESULTS["default"], out, "-q", as_program=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout, "")
        self.assertEqual({f for f in os.listdir(out) if f.endswith(".png")},
                         expected_simulate_images(RESULTS["default"]))


class SimulateWithoutLogTest(ReportFolderChecks, unittest.TestCase):
    def test_metric_tables_only_with_a_note(self):
        out = os.path.join(WORK, "reports", "nolog")
        r = make_report(RESULTS["nolog"], out)
        self.assertEqual(r.returncode, 0, r.stderr)
        # The figures drawn from the results alone: the headline metrics and each run's spectra.
        expected = expected_simulate_images(RESULTS["nolog"])
        self.assertTrue(any(n.endswith("_spectra.png") for n in expected))
        self.check_folder(out, expected)
        text, _ = page_links(out)
        self.assert_on_page("--log", text)
        self.assert_on_page("metric tables and the figures drawn from the results", text)


class SimulateEdgeCasesTest(ReportFolderChecks, unittest.TestCase):
    def scenario(self, name, change, log_every=LOG_EVERY):
        with open(os.path.join(SCENARIOS, "default.json"), encoding="utf-8") as f:
            doc = json.load(f)
        doc["duration_s"] = SCENARIO_DURATION_S
        change(doc)
        folder = os.path.join(WORK, name)
        sc = write_json(os.path.join(folder, "scenario.json"), doc)
        results = os.path.join(folder, "results.json")
        feedtune("simulate", sc, "-q", "-o", results, "--log", os.path.join(folder, "run.csv"),
                 "--log-every", str(log_every))
        return results

    def test_runs_stopped_at_the_start(self):
        # An abort bound crossed (at 4.7 ms) within the first log interval (100 ms): each log
        # holds only the row of t = 0.
        def change(doc):
            doc["abort"] = {"max_tracking_error_m": 2e-5}
        results = self.scenario("stopped", change, log_every=1000)
        with open(results, encoding="utf-8") as f:
            self.assertEqual({r["status"] for r in json.load(f)["runs"]}, {"out_of_bounds"})
        out = os.path.join(WORK, "reports", "stopped")
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected_simulate_images(results))
        text, _ = page_links(out)
        self.assert_on_page("too few to plot", text)
        self.assert_on_page("out_of_bounds", text)

    def test_one_axis_plant(self):
        def change(doc):
            doc["plant"] = {"preset": "paper000", "axes": [{}]}
        results = self.scenario("one_axis", change)
        out = os.path.join(WORK, "reports", "one_axis")
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        expected = expected_simulate_images(results)
        self.assertNotIn("pd_path_contour.png", expected)  # no path with one axis
        self.check_folder(out, expected)


class BatchReportTest(ReportFolderChecks, unittest.TestCase):
    def test_groups_compared(self):
        out = report_of("batch")
        expected = expected_batch_images(RESULTS["batch"])
        self.assertIn("batch_rms_contour_error_um.png", expected)
        self.check_folder(out, expected)
        text, _ = page_links(out)
        for controller in ("pd", "pid"):
            self.assert_on_page(f"<td>{controller}</td>", text)
        for trajectory in ("circle", "heart"):
            self.assert_on_page(f"<td>{trajectory}</td>", text)

    def check_robustness(self, results, folder):
        """The robustness table has a row per controller x plant x disturbance set with its job
        counts by status and the min, median and worst of each key metric over its completed
        jobs, worked out here from the jobs."""
        with open(results, encoding="utf-8") as f:
            doc = json.load(f)
        text, _ = page_links(folder)
        start, end = text.index('id="robustness"'), text.index('id="groups"')
        section = text[start:end]
        cells = robustness_cells(doc)
        rows = re.findall(r"<tr(?: class=\"bad\")?>(.*?)</tr>", section)[1:]
        self.assertEqual(len(rows), len(cells), "one row per controller x plant x disturbance set")
        for (controller, plant, disturbances), jobs in cells.items():
            with self.subTest(cell=(controller, plant, disturbances)):
                lead = f"<td>{controller}</td><td>{plant}</td><td>{disturbances}</td>"
                row = next((r for r in rows if r.startswith(lead)), None)
                self.assertIsNotNone(row, f"no row for {lead}")
                done = [j for j in jobs if j["status"] == "completed"]
                others = {}
                for j in jobs:
                    if j["status"] != "completed":
                        others[j["status"]] = others.get(j["status"], 0) + 1
                text = ", ".join(f"{n} {s}" for s, n in others.items()) or "none"
                self.assertIn(f"<td>{len(done)} / {len(jobs)}</td><td>{text}</td>", row)
                for key, _ in ROBUSTNESS_METRICS:
                    values = sorted(robustness_values(j)[key] for j in done if key in robustness_values(j))
                    if not values:  # no completed job has it: a dash for min, median and worst
                        self.assertIn('<td class="num">– / – / –</td>', row, key)
                        continue
                    n = len(values)
                    median = values[n // 2] if n % 2 else (values[n // 2 - 1] + values[n // 2]) / 2
                    spread = " / ".join(f"{v:.4g}" for v in (values[0], median, values[-1]))
                    self.assertIn(f'<td class="num">{spread}</td>', row, f"{key}: min, median, worst")
        self.assert_on_page('<img src="batch_robustness.png"', section)

    def test_robustness_per_plant(self):
        out = report_of("batch")
        with open(RESULTS["batch"], encoding="utf-8") as f:
            doc = json.load(f)
        # The trimmed study: a cell per controller x plant (2 each), each over the 2 trajectories.
        cells = robustness_cells(doc)
        self.assertEqual(len(cells), 4)
        self.assertEqual(len({k[1] for k in cells}), 2)
        self.assertTrue(all(len(jobs) == 2 for jobs in cells.values()))
        self.check_robustness(RESULTS["batch"], out)

    def test_robustness_on_the_gantry(self):
        out = report_of("batch_gantry")
        self.check_folder(out, expected_batch_images(RESULTS["batch_gantry"]))
        with open(RESULTS["batch_gantry"], encoding="utf-8") as f:
            doc = json.load(f)
        self.assertEqual(len(robustness_cells(doc)), 2 * len(GANTRY_STUDY_CONTROLLERS))
        self.check_robustness(RESULTS["batch_gantry"], out)

    def test_robustness_counts_jobs_that_did_not_complete(self):
        # Of the 4 cells (2 jobs each): one out of bounds in both jobs (no statistics: dashes), one
        # with a diverged job, one with a failed job, and the last job not run (an interrupted
        # study: in no cell). They are counted in their cells, left out of the statistics.
        def change(doc):
            cells = list(robustness_cells(doc).values())
            for j in cells[0]:
                j["status"] = "out_of_bounds"
            cells[1][0]["status"] = "diverged"
            cells[2][1]["status"] = "failed"
            doc["jobs"][doc["jobs"].index(cells[3][1])] = None
            doc["complete"] = False
            doc["finished_jobs"] -= 1
        results, out, text = self.report_changed_copy("batch", "batch_robustness_failures", change,
                                                      expected_batch_images)
        with open(results, encoding="utf-8") as f:
            doc = json.load(f)
        self.assertEqual(sorted(len(jobs) for jobs in robustness_cells(doc).values()), [1, 2, 2, 2])
        self.check_robustness(results, out)

    def test_interrupted_study_with_an_infeasible_group(self):
        with open(RESULTS["batch"], encoding="utf-8") as f:
            doc = json.load(f)
        doc["complete"] = False
        doc["finished_jobs"] -= 1
        doc["jobs"][-1] = None
        doc["groups"][0]["statuses"] = {"diverged": doc["groups"][0]["jobs"]}
        doc["groups"][0]["feasible"] = 0
        doc["groups"][0]["stats"] = {}
        results = write_json(os.path.join(WORK, "batch_interrupted", "results.json"), doc)
        out = os.path.join(WORK, "reports", "batch_interrupted")
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected_batch_images(results))
        text, _ = page_links(out)
        self.assert_on_page("interrupted", text)
        self.assert_on_page("not run", text)


class OldTrialsReportTest(ReportFolderChecks, unittest.TestCase):
    """Results of the removed `feedtune trials` stack are still read (through kinds/trials.py,
    an adapter onto the learning curves of kinds/learning.py)."""

    def test_learning_curves(self):
        out = report_of("trials")
        with open(RESULTS["trials"], encoding="utf-8") as f:
            doc = json.load(f)
        expected = expected_trials_images(doc)
        self.assertIn("trials_signal_gamma.png", expected)
        self.check_folder(out, expected)
        text, _ = page_links(out)
        self.assert_on_page("removed `feedtune trials` stack", text)
        for run_record in doc["runs"]:
            self.assert_on_page(f"<td>{run_record['controller']}</td>", text)
            last = run_record["trials"][-1]
            for key in ("rms_contour_error_um", "command_energy_v2s"):
                self.assert_on_page(f"{last[key]:.4g}", text)
            for carriage in last["carriages"].values():
                for key in ("rms_error_um", "rms_sliding", "final_gamma_v"):
                    self.assert_on_page(f"{carriage[key]:.4g}", text)


class GantryReportTest(ReportFolderChecks, unittest.TestCase):
    """Paper 001's gantry through simulate with learning trials: the runs' tables (the last
    trial), learning curves per channel and controller, the end effector's path, the yaw."""

    def load(self):
        with open(RESULTS["gantry"], encoding="utf-8") as f:
            return json.load(f)

    def test_learning_curves_path_and_yaw(self):
        doc = self.load()
        self.assertEqual(doc["scenario"]["plant"], "gantry")
        expected = expected_simulate_images(RESULTS["gantry"])
        for name in ("C1_yaw.png", "C1_path_contour.png", "trials_tracking_error.png", "trials_contour.png",
                     "trials_signal_sliding.png", "trials_signal_gamma.png", "trials_energy.png"):
            self.assertIn(name, expected)
        out = report_of("gantry")
        self.check_folder(out, expected)
        text, _ = page_links(out)
        self.assert_on_page("end effector", text)
        self.assert_on_page(f"trial {TRIALS} of {TRIALS}", text)
        for run_record in doc["runs"]:
            self.assertEqual(len(run_record["trials"]), TRIALS)
            self.assert_on_page(f"<td>{run_record['controller']}</td>", text)
            for trial in run_record["trials"]:
                m = trial["metrics"]
                self.assert_on_page(f"{m['contour']['rms_contour_error_um']:.4g}", text)
                for axis in m["axes"]:
                    self.assert_on_page(f"{axis['rms_error_um']:.4g}", text)
                    self.assert_on_page(f"{axis['controller_signals']['sliding']['rms']:.4g}", text)
            self.assert_on_page(f"{run_record['metrics']['total']['internal_dissipation_j']:.4g}", text)

    def test_path_is_the_point_whose_contour_error_is_logged(self):
        # The report's end effector, (X - Y sin Theta, Y cos Theta) of the logged state, lies at
        # the logged contour error's distance from the reference path (ref_x1, ref_y), to within
        # the sag of the polyline through the logged reference points on the circle of radius R.
        import numpy as np
        sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
        from report_lib import document
        from report_lib.kinds import simulate
        doc = self.load()
        root = document.load_document(RESULTS["gantry"])
        model = simulate.read(root, RESULTS["gantry"], None)
        with open(os.path.join(WORK, "gantry", "gantry.json"), encoding="utf-8") as f:
            radius = json.load(f)["trajectory"]["radius_m"]
        for run in model.runs:
            ts = run.log
            self.assertTrue(ts.is_gantry)
            (rx, ry), (ex, ey) = ts.path()
            ref = np.column_stack((rx, ry))
            a, b = ref[:-1], ref[1:]
            ab = b - a
            length2 = np.maximum((ab ** 2).sum(axis=1), 1e-30)
            sag = length2.max() / (8 * radius)
            csv_round_off = 1e-9  # the log's 12 significant digits of positions of up to 0.04 m
            for i in range(0, len(ts), 7):
                p = np.array([ex[i], ey[i]])
                t = np.clip(((p - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
                distance = np.sqrt(((p - (a + ab * t[:, None])) ** 2).sum(axis=1)).min()
                self.assertAlmostEqual(distance, abs(ts.contour[i]), delta=sag + csv_round_off,
                                       msg=f"{run.name} at t = {ts.t[i]}")
        self.assertEqual(len(model.runs), len(doc["runs"]))

    def test_log_of_an_earlier_trial(self):
        # --log-trial 1: the log is trial 1's, the tables the last trial's, and the page says so.
        # C1 alone (a third of the figures to draw).
        with open(os.path.join(WORK, "gantry", "gantry.json"), encoding="utf-8") as f:
            scenario = json.load(f)
        scenario["controllers"] = scenario["controllers"][:1]
        sc = write_json(os.path.join(WORK, "gantry_trial1", "c1.json"), scenario)
        results = os.path.join(WORK, "gantry_trial1", "results.json")
        feedtune("simulate", sc, "-q", "-o", results, "--log", os.path.join(WORK, "gantry_trial1", "run.csv"),
                 "--log-every", str(LOG_EVERY), "--log-trial", "1")
        out = os.path.join(WORK, "reports", "gantry_trial1")
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected_simulate_images(results))
        text, _ = page_links(out)
        self.assert_on_page(f"trial 1 of {TRIALS} (not the last", text)
        # The energy check compares the log with trial 1's mechanical energy.
        with open(results, encoding="utf-8") as f:
            first = json.load(f)["runs"][0]["trials"][0]["metrics"]["axes"][0]
        self.assert_on_page(f"{first['energy_mechanical_j']:.4g} J from the simulator", text)


def numeric_cells(text):
    """The numbers of a page's numeric table cells."""
    cells = []
    for cell in re.findall(r'<td class="num">([^<]+)</td>', text):
        try:
            cells.append(float(cell))
        except ValueError:
            pass
    return cells


class IdentifyReportTest(ReportFolderChecks, unittest.TestCase):
    def test_validation_residuals_and_parameters(self):
        results = RESULTS["identify"]
        expected = expected_identify_images(results)
        # The held-out log is logs[1] of the results.
        self.assertIn("validation_log1_position.png", expected)
        self.assertIn("validation_log1_residual.png", expected)
        out = report_of("identify")
        self.check_folder(out, expected)
        with open(results, encoding="utf-8") as f:
            doc = json.load(f)
        text, _ = page_links(out)
        self.assert_on_page("Ceres Solver Report", text)
        self.assert_on_page("Ljung-Box", text)
        self.assert_on_page("N s/m", text)
        for estimator in doc["estimators"]:
            for axis in estimator["axes"]:
                for fit in axis["fit"]:
                    self.assert_on_page(f"{fit['fit_percent']:.6g}", text)
                self.assert_parameters_on_page(axis["parameters"], text,
                                               f"{estimator['estimator']} {axis['axis']}")
        self.assert_on_page(json.dumps(doc["plant"]["axes"][0]["mass_kg"]), text)  # the plant block
        self.assertNotIn("Nothing was held out", text)

    def test_nothing_held_out_one_estimator(self):
        # Equation error only, no held-out data: the validation log holds the estimation log,
        # and the page says so.
        text = self.identify_estimation_log_and_report("identify_own", "identify", "identify_logs",
                                                       "--estimator", "equation")
        self.assert_on_page("Nothing was held out", text)
        self.assertNotIn("<td>simulation error", text)
        self.assertNotIn("simulation error segment", text)

    def test_results_without_a_validation_log(self):
        # Results of an identify that wrote no validation log: everything but those figures.
        with open(RESULTS["identify"], encoding="utf-8") as f:
            doc = json.load(f)
        del doc["validation_log_file"]
        del doc["validation_log"]
        results = write_json(os.path.join(WORK, "identify_old", "ident.json"), doc)
        out = os.path.join(WORK, "reports", "identify_old")
        r = make_report(results, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, {"residual_autocorrelation.png", "parameters.png", "correlation.png"})
        text, _ = page_links(out)
        self.assert_on_page("no validation log", text)


GANTRY_FIT_CHANNELS = ("x1", "x2", "y", "twist")
GANTRY_CARRIAGES = ("x1", "x2", "y")


class IdentifyGantryReportTest(ReportFolderChecks, unittest.TestCase):
    def load(self):
        with open(RESULTS["identify_gantry"], encoding="utf-8") as f:
            return json.load(f)

    def report_variant(self, name, change, expected_images):
        return self.report_changed_copy("identify_gantry", name, change, expected_images)[2]

    def test_validation_twist_residuals_and_parameters(self):
        doc = self.load()
        self.assertTrue("validation_log_file" in doc, "identify-gantry wrote no validation log")
        expected = expected_identify_images(RESULTS["identify_gantry"])
        # The held-out log is logs[1] of the results.
        self.assertIn("validation_log1_position.png", expected)
        self.assertIn("validation_log1_residual.png", expected)
        self.assertIn("validation_residual_histogram.png", expected)
        out = report_of("identify_gantry")
        self.check_folder(out, expected)
        text, _ = page_links(out)
        self.assertEqual({e["estimator"] for e in doc["estimators"]}, {"equation_error", "simulation_error"})
        for needle in ("Ceres Solver Report", "Ljung-Box", "N m/rad", "N m s/rad", "twist x1 − x2",
                       html.escape(doc["model"]["flexure_note"]), "<td>half of the identified sum",
                       "batch-means sandwich"):
            self.assert_on_page(needle, text)
        for estimator in doc["estimators"]:
            for fit in estimator["fit"]:
                for channel in GANTRY_FIT_CHANNELS:
                    self.assert_on_page(f"{fit[channel]['fit_percent']:.6g}", text)
                    self.assert_on_page(f"{fit[channel]['rms_error_um']:.4g}", text)
            self.assert_parameters_on_page(estimator["parameters"], text, estimator["estimator"])
            for p in estimator["parameters"].values():
                self.assert_on_page(f"{p['standard_error_white']:.4g}", text)
                for key in ("relative_lower", "relative_upper"):  # in percent
                    self.assert_on_page(f"{100 * p[key]:.4g}", text)
            for carriage in GANTRY_CARRIAGES:
                self.assert_on_page(f"{estimator['whiteness'][carriage]['q_statistic']:.4g}", text)
        # The gantry block to copy, as pretty JSON.
        self.assert_on_page(html.escape(json.dumps({"gantry": doc["gantry"]}, indent=2)), text)
        self.assertNotIn("Nothing was held out", text)
        self.assertNotIn("at its lower bound</td>", text)

    def test_twist_is_x1_minus_x2_of_the_validation_log(self):
        sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
        from report_lib import document
        from report_lib.kinds import identify_gantry
        doc = self.load()
        self.assertTrue("validation_log_file" in doc, "identify-gantry wrote no validation log")
        root = document.load_document(RESULTS["identify_gantry"])
        model = identify_gantry.read(root, RESULTS["identify_gantry"], None)
        series = model.validation.series
        for index, *_ in model.validation.logs:
            x1, x2, twist = (series[(index, c)] for c in ("x1", "x2", "twist"))
            for field in ("measured", "simulated", "residual"):
                self.assertTrue((getattr(twist, field) == getattr(x1, field) - getattr(x2, field)).all(), field)
            self.assertTrue((twist.t == x1.t).all())

    def test_results_without_a_validation_log(self):
        # Results of an identify-gantry that wrote no validation log: everything but those figures.
        def change(doc):
            doc.pop("validation_log_file", None)
            doc.pop("validation_log", None)
        text = self.report_variant("identify_gantry_old", change,
                                   lambda _: {"residual_autocorrelation.png", "parameters.png", "correlation.png"})
        self.assert_on_page("no validation log", text)
        self.assert_on_page("Rerun feedtune identify-gantry", text)
        self.assert_on_page("Ceres Solver Report", text)

    def test_machine_log_layout_with_currents_and_a_loss(self):
        # Results of a machine log (identify-gantry's log format options): encoder counts, ms, motor
        # currents with force constants, a Cauchy loss. The format block is the writer's
        # (log_format_json) for such a log.
        def change(doc):
            doc["log_format"].update(time_column="time_ms", seconds_per_time_unit=1e-3, position_unit="counts",
                                     encoder_resolution_m=5e-7)
            for axis, name, constant in (("x1", "1", 20.0), ("x2", "2", 20.0), ("y", "_y", 12.5)):
                entry = next(a for a in doc["log_format"]["axes"] if a["axis"] == axis)
                entry.pop("force_column")
                entry.update(position_column=f"enc{name}", current_column=f"iq{name}",
                             force_constant_n_per_a=constant)
            doc["options"].update(loss="cauchy", loss_threshold=0.0)
        text = self.report_variant("identify_gantry_machine", change, expected_identify_images)
        for needle in ("x1: enc1, iq1 x 20 N/A", "y: enc_y, iq_y x 12.5 N/A", "counts of 5e-07 m", "time_ms",
                       "<td>cauchy</td>"):
            self.assert_on_page(needle, text)

    def test_parameter_at_its_bound_and_no_covariance(self):
        # The equation error's flexure damping at its lower bound (interval [0, value + t se]),
        # its covariance not available (no correlation matrix) and its solver not converged.
        def change(doc):
            e = doc["estimators"][0]
            p = e["parameters"]["mu_tau_sum_n_m_s_per_rad"]
            p.update(fixed=True, value=1e-5, lower=0.0, upper=4.2, relative_lower=-1.0, relative_upper=4.2e5)
            e["correlation"]["matrix"] = []
            e["covariance"] = {"available": False, "method": e["covariance"]["method"],
                               "message": "the normal matrix is singular (test)"}
            e["solver"].update(converged=False, termination="NO_CONVERGENCE", message="iteration limit (test)")
        text = self.report_variant("identify_gantry_bound", change, expected_identify_images)
        self.assert_on_page("<td>at its lower bound</td>", text)
        self.assert_on_page("the normal matrix is singular (test)", text)
        self.assert_on_page('<tr class="bad"><td>equation error</td><td>NO_CONVERGENCE</td>', text)

    def test_equation_error_only_with_masses_nothing_held_out(self):
        # Equation error only, masses estimated, no held-out data: the validation log holds the
        # estimation log, and the page says so.
        text = self.identify_estimation_log_and_report("identify_gantry_own", "identify-gantry",
                                                       "identify_gantry_logs", "--estimator", "equation",
                                                       "--estimate-masses")
        self.assert_on_page("Nothing was held out", text)
        self.assert_on_page("end-effector mass m_e", text)
        self.assert_on_page("masses: estimated", text)
        self.assertNotIn("<td>simulation error", text)
        self.assertNotIn("simulation error segment", text)


class TuneReportTest(ReportFolderChecks, unittest.TestCase):
    def load(self, name="tune"):
        with open(RESULTS[name], encoding="utf-8") as f:
            return json.load(f)

    def report_variant(self, name, change):
        return self.report_changed_copy("tune", name, change, expected_tune_images)

    def test_front_hypervolume_and_gains(self):
        doc = self.load()
        expected = expected_tune_images(RESULTS["tune"])
        self.assertEqual(expected, {"tune_front.png", "tune_hypervolume.png", "tune_front_gains.png",
                                    "tune_runs.png"})
        self.assertGreaterEqual(len(doc["front"]), 2, "a front to draw")
        out = report_of("tune")
        self.check_folder(out, expected)
        text, links = page_links(out)
        # The chosen points' scenario is copied beside the page, linked, with the command.
        points_file = os.path.basename(doc["points_scenario_file"])
        self.assertIn(points_file, links.urls)
        with open(os.path.join(os.path.dirname(RESULTS["tune"]), doc["points_scenario_file"]), "rb") as a, \
                open(os.path.join(out, points_file), "rb") as b:
            self.assertEqual(a.read(), b.read())
        self.assert_on_page("feedtune simulate ", text)
        # Every front point with its objectives and free gains; every chosen point's gains.
        for i in doc["front"]:
            e = doc["evaluations"][i]
            for v in [*e["objectives"], *e["gains"].values()]:
                self.assert_on_page(f"{v:.6g}", text)
        for name in ("reference", "knee", "most_accurate", "most_frugal"):
            p = doc["points"][name]
            self.assertIsNotNone(p, name)
            for v in p["gains"].values():
                self.assert_on_page(f"{v:.6g}", text)
        self.assert_on_page(f"{doc['hypervolume']:.6g}", text)
        for r in doc["runs"]:
            self.assert_on_page(f"<td>{r['role']}</td>", text)
        for g in doc["job"]["free_gains"]:
            self.assert_on_page(f"<td>{g['name']}</td>", text)
        self.assert_on_page(doc["job"]["search"]["algorithm"], text)
        if all(e["status"] == "feasible" for e in doc["evaluations"]):
            self.assert_on_page(f"All {len(doc['evaluations'])} evaluations are feasible", text)

    def test_failures_counted_and_drawn(self):
        doc = self.load("tune_failing")
        statuses = {e["status"] for e in doc["evaluations"]}
        self.assertTrue({"feasible", "constraint", "out_of_bounds"} <= statuses, statuses)
        out = os.path.join(WORK, "reports", "tune_failing")
        r = make_report(RESULTS["tune_failing"], out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_folder(out, expected_tune_images(RESULTS["tune_failing"]))
        text, _ = page_links(out)
        counts = {s: sum(e["status"] == s for e in doc["evaluations"]) for s in statuses}
        for s in ("constraint", "out_of_bounds"):
            self.assert_on_page(f"<td>{s}</td><td class=\"num\">{counts[s]}</td>", text)
            reason = next(e["reason"] for e in doc["evaluations"] if e["status"] == s)
            self.assert_on_page(html.escape(reason), text)

    def test_interrupted_tuning_still_reports(self):
        def change(doc):
            doc["complete"] = False
        _, _, text = self.report_variant("tune_partial", change)
        self.assert_on_page("interrupted", text)
        self.assert_on_page("--resume", text)

    def test_empty_front_says_so(self):
        # Every evaluation stopped early: no objectives, no front, no knee; the reference gains'
        # point stays (the writer records it whatever its status), without objectives.
        def change(doc):
            for e in doc["evaluations"]:
                e.update(status="diverged", reason="scenario 0: diverged at t = 0.01 s (test)",
                         objectives=[None, None], completed_fraction=0.01)
            doc["front"] = []
            doc["points"] = {k: None for k in doc["points"]}
            doc["points"]["reference"] = {"evaluation": 0, "objectives": [None, None], "status": "diverged",
                                          "gains": doc["job"]["reference_gains"]}
            doc["hypervolume"] = 0.0
            doc["hypervolume_history"] = [0.0] * len(doc["evaluations"])
            doc["reference_point"] = [0.0, 0.0]
            doc["feasible_count"] = 0
        results, _, text = self.report_variant("tune_empty", change)
        self.assertEqual(expected_tune_images(results), set())
        self.assert_on_page("The front is empty", text)
        self.assert_on_page("no evaluation is feasible", text)
        self.assert_on_page("<td>diverged</td>", text)


class FrequencyReportTest(ReportFolderChecks, unittest.TestCase):
    def load(self, name):
        with open(RESULTS[name], encoding="utf-8") as f:
            return json.load(f)

    def assert_margins_on_page(self, margins, text, what):
        """Every margin and crossover frequency the results hold is in a numeric cell of the
        page (4 significant digits, as the table shows them)."""
        cells = numeric_cells(text)
        for key in MARGIN_KEYS:
            v = margins[key]
            if v is not None:
                self.assertIn(float(f"{v:.4g}"), cells, f"{what} {key} {v!r}")

    def test_linear_controllers_measured_and_analytic(self):
        doc = self.load("frequency")
        expected = expected_frequency_images(RESULTS["frequency"])
        self.assertEqual(expected, {f"{c}_{a}_{k}.png" for c in ("pd", "pid") for a in ("x", "y")
                                    for k in FREQUENCY_FIGURES})
        out = report_of("frequency")
        self.check_folder(out, expected)
        text, _ = page_links(out)
        for loop in doc["loops"]:
            self.assertTrue(loop["analytic"]["available"], loop["controller"])
            what = f"{loop['controller']} {loop['channel']}"
            self.assert_margins_on_page(loop["measured"]["margins"], text, what + " measured")
            self.assert_margins_on_page(loop["analytic"]["margins"], text, what + " analytic")
        # PID's integrator: the phase crosses -180 degrees where |L| > 1, a gain-reduction margin.
        self.assertTrue(any(lp["measured"]["margins"]["gain_reduction_margin_db"] is not None
                            for lp in doc["loops"] if lp["type"] == "pid"))
        # Results before provenance: the margins table, then the figures, then the scenario.
        self.assertLess(text.index('id="margins"'), text.index("_bode.png"))
        self.assertLess(text.index("_nyquist.png"), text.index('id="context"'))
        self.assertEqual(text.count("<td>measured</td>"), len(doc["loops"]))
        self.assertEqual(text.count("<td>analytic</td>"), len(doc["loops"]))
        self.assertNotIn('<tr class="bad">', text, "every measurement completed, none doubtful")

    def test_sliding_mode_controllers_measured_only(self):
        doc = self.load("frequency_smc")
        out = report_of("frequency_smc")
        self.check_folder(out, expected_frequency_images(RESULTS["frequency_smc"]))
        text, _ = page_links(out)
        for loop in doc["loops"]:
            self.assertFalse(loop["analytic"]["available"])
            self.assert_on_page(html.escape(f"not available: {loop['analytic']['reason']}"), text)
            self.assert_margins_on_page(loop["measured"]["margins"], text, loop["controller"])
        # Its loops cross the phase -180 degrees above the gain crossover: a gain margin to mark.
        self.assertTrue(any(lp["measured"]["margins"]["gain_margin_db"] is not None for lp in doc["loops"]))

    def test_learning_factor_beside_the_loop_of_a_learning_controller(self):
        # learning_pd.json: PD learning over trials beside PD without; only the first has the
        # learning figure, whose largest factor and verdict the caption states.
        doc = self.load("frequency_learning")
        out = report_of("frequency_learning")
        expected = expected_frequency_images(RESULTS["frequency_learning"])
        self.assertEqual({n for n in expected if n.endswith("_learning.png")},
                         {"pd_learning_x_learning.png", "pd_learning_y_learning.png"})
        self.check_folder(out, expected)
        text, _ = page_links(out)
        for loop in doc["loops"]:
            learning = loop["learning"]
            self.assertEqual(learning["available"], loop["controller"] == "pd_learning", learning["reason"])
            if learning["available"]:
                self.assertTrue(learning["monotonic"])
                self.assert_on_page(f"largest factor {learning['max_factor']:.3g}", text)
        self.assertIn("converges monotonically", text)

    def test_doubtful_and_failed_measurements_are_flagged(self):
        reason = "the excitation reversed the axis: Coulomb friction was crossed (test)"

        def change(doc):
            loops = doc["loops"]
            loops[0]["measured"].update(reversed=True, reason=reason)
            loops[1]["measured"].update(saturated=True, reason="the force limit clipped the command (test)")
            # A measurement that diverged has no response and no margins; the analytic stays drawn.
            loops[2]["measured"].update(status="diverged", reason="diverged at t = 0.1 s (test)",
                                        margins={k: None for k in MARGIN_KEYS})
            r = loops[2]["measured"]["response"]
            r["frequency_hz"] = []
            for fn in ("process_sensitivity", "sensitivity", "complementary_sensitivity", "open_loop"):
                r[fn] = {p: [] for p in ("magnitude_db", "phase_deg", "real", "imag")}
        results, _, text = self.report_changed_copy("frequency", "frequency_doubtful", change,
                                                    expected_frequency_images)
        self.assertEqual(len(expected_frequency_images(results)), 4 * len(FREQUENCY_FIGURES))
        self.assertEqual(text.count('<tr class="bad">'), 3)
        self.assert_on_page(html.escape(f"reversed: {reason}"), text)
        self.assert_on_page("saturated: ", text)
        self.assert_on_page("not completed (diverged)", text)
        self.assert_on_page("Doubtful measurements", text)

    def test_nothing_to_draw_says_so(self):
        # A sliding-mode loop (no analytic response) whose measurement diverged: a note, no figures.
        def change(doc):
            m = doc["loops"][0]["measured"]
            m.update(status="diverged", reason="diverged at t = 0.2 s (test)", margins={k: None for k in MARGIN_KEYS})
            m["response"] = {"frequency_hz": [], **{fn: {p: [] for p in ("magnitude_db", "phase_deg", "real", "imag")}
                             for fn in ("process_sensitivity", "sensitivity", "complementary_sensitivity",
                                        "open_loop")}}
        results, out, text = self.report_changed_copy("frequency_smc", "frequency_nothing", change,
                                                      expected_frequency_images)
        loop = self.load("frequency_smc")["loops"][0]
        stem = f"{loop['controller']}_{loop['channel']}"
        self.assertFalse(any(n.startswith(stem + "_") for n in expected_frequency_images(results)))
        self.assert_on_page("No response to draw", text)


class BadInputTest(unittest.TestCase):
    def variant(self, name, change, source="paper000"):
        """A copy of a results file (beside the original, so its logs resolve) changed by `change`."""
        with open(RESULTS[source], encoding="utf-8") as f:
            doc = json.load(f)
        change(doc)
        return write_json(os.path.join(os.path.dirname(RESULTS[source]), f"{name}.json"), doc)

    def assert_refused(self, results, *needles):
        out = os.path.join(WORK, "reports", "refused-" + os.path.basename(results))
        r = make_report(results, out)
        self.assertEqual(r.returncode, 2, f"stdout: {r.stdout}\nstderr: {r.stderr}")
        self.assertTrue(r.stderr.startswith("report: error: "), r.stderr)
        self.assertIn(results, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, "one clear message")
        for needle in needles:
            self.assertIn(needle, r.stderr)
        self.assertFalse(os.path.exists(out), "no output on bad input")
        return r.stderr

    def test_unknown_schema_version(self):
        def change(d):
            d["schema_version"] = 99
        self.assert_refused(self.variant("v99", change), "/schema_version", "99", "unknown schema_version")

    def test_schema_version_of_wrong_type(self):
        def change(d):
            d["schema_version"] = "1"
        self.assert_refused(self.variant("vstr", change), "/schema_version", "must be an integer")

    def test_not_json(self):
        path = os.path.join(WORK, "truncated.json")
        with open(RESULTS["paper000"], encoding="utf-8") as f:
            text = f.read()
        with open(path, "w", encoding="utf-8") as f:
            f.write(text[: len(text) // 2])
        self.assert_refused(path, "not valid JSON", "line")

    def test_not_an_object(self):
        path = write_json(os.path.join(WORK, "array.json"), [1, 2])
        self.assert_refused(path, "JSON object")

    def test_missing_schema_version(self):
        def change(d):
            del d["schema_version"]
        self.assert_refused(self.variant("nov", change), "missing key 'schema_version'")

    def test_missing_runs(self):
        def change(d):
            del d["runs"]
        self.assert_refused(self.variant("noruns", change), "missing key 'runs'")

    def test_wrong_type_deep_inside(self):
        def change(d):
            d["runs"][1]["metrics"]["axes"] = "x"
        self.assert_refused(self.variant("axes", change), "/runs/1/metrics/axes", "must be an array")

    def test_malformed_batch(self):
        def change(d):
            d["groups"][0]["stats"]["rms_contour_error_um"]["mean"] = "big"
        self.assert_refused(self.variant("bstats", change, "batch"),
                            "/groups/0/stats/rms_contour_error_um/mean", "must be a number")

    def test_malformed_trials(self):
        def change(d):
            d["runs"][2]["trials"][0]["carriages"] = []
        self.assert_refused(self.variant("btrials", change, "trials"), "/runs/2/trials/0/carriages",
                            "must be an object")

    def test_malformed_simulate_trials(self):
        # (variant name, change, what the message must name), on the gantry's trials.
        def axes_not_array(d):
            d["runs"][1]["trials"][0]["metrics"]["axes"] = "x1"

        def trial_not_integer(d):
            d["runs"][0]["trials"][2]["trial"] = "third"

        def logged_trial_out_of_range(d):
            d["runs"][2]["logged_trial"] = TRIALS + 1

        def no_metrics(d):
            del d["runs"][0]["trials"][1]["metrics"]
        cases = [("gt_axes", axes_not_array, ("/runs/1/trials/0/metrics/axes", "must be an array")),
                 ("gt_trial", trial_not_integer, ("/runs/0/trials/2/trial", "must be an integer")),
                 ("gt_logged", logged_trial_out_of_range, ("/runs/2/logged_trial", str(TRIALS + 1),
                                                           "not a trial of this run")),
                 ("gt_nometrics", no_metrics, ("/runs/0/trials/1", "missing key 'metrics'"))]
        for name, change, needles in cases:
            with self.subTest(name):
                self.assert_refused(self.variant(name, change, "gantry"), *needles)

    def test_unknown_kind(self):
        def change(d):
            d["kind"] = "banana"
        self.assert_refused(self.variant("banana", change), "/kind", "unknown results kind",
                            "batch, frequency, identify, identify_gantry, simulate, trials, tune")

    def test_simulate_results_labelled_tune(self):
        # The kind decides the reader: simulate results that say "tune" miss the tune fields.
        def change(d):
            d["kind"] = "tune"
        self.assert_refused(self.variant("tune_kind", change), "missing key 'job'")

    def test_tune_unknown_schema_version(self):
        def change(d):
            d["schema_version"] = 99
        self.assert_refused(self.variant("tune_v99", change, "tune"), "/schema_version", "99",
                            "unknown schema_version")

    def test_malformed_tune_missing_front(self):
        def change(d):
            del d["front"]
        self.assert_refused(self.variant("tune_nofront", change, "tune"), "missing key 'front'")

    def test_malformed_tune_history_not_an_array(self):
        def change(d):
            d["hypervolume_history"] = "rising"
        self.assert_refused(self.variant("tune_hvstr", change, "tune"), "/hypervolume_history",
                            "must be an array")

    def test_malformed_tune_history_length(self):
        def change(d):
            d["hypervolume_history"].pop()
        self.assert_refused(self.variant("tune_hvlen", change, "tune"), "/hypervolume_history",
                            "one per evaluation")

    def test_malformed_tune_front_index(self):
        def change(d):
            d["front"][0] = len(d["evaluations"])
        self.assert_refused(self.variant("tune_frontidx", change, "tune"), "/front/0",
                            "not an index of /evaluations")

    def test_malformed_tune_objective(self):
        def change(d):
            d["evaluations"][3]["objectives"] = [1.0, "low"]
        self.assert_refused(self.variant("tune_obj", change, "tune"), "/evaluations/3/objectives/1",
                            "must be a number")

    def test_identify_unknown_schema_version(self):
        def change(d):
            d["schema_version"] = 99
        self.assert_refused(self.variant("ident_v99", change, "identify"), "/schema_version", "99",
                            "unknown schema_version")

    def test_failed_fits_show_their_status(self):
        # Schema 2 results of a failed fit: no plant or gantry block, the reasons on the page.
        for source, blocks, name in (("identify", ("plant", "disturbances", "uncertainty"), "plant"),
                                     ("identify_gantry", ("gantry",), "gantry")):
            with self.subTest(source):
                def change(d):
                    d["status"] = "failed"
                    d["reasons"] = [{"reason": "rank_deficient", "parameters": ["a", "b"],
                                     "message": "a and b cannot be told apart from these logs"}]
                    d["accepted_failed"] = False
                    for key in blocks:
                        del d[key]
                    for e in d["estimators"]:
                        e.pop("gantry", None)
                results = self.variant(f"{source}_failed", change, source)
                out = os.path.join(WORK, "reports", f"{source}_failed")
                r = make_report(results, out)
                self.assertEqual(r.returncode, 0, r.stderr)
                text, _ = page_links(out)
                for needle in ("The fit FAILED", "a and b cannot be told apart", f"No {name} block"):
                    self.assertIn(needle, text)

    def test_malformed_identify_missing_field(self):
        def change(d):
            del d["estimators"][1]["axes"][0]["parameters"]["mass_kg"]["standard_error"]
        self.assert_refused(self.variant("ident_nose", change, "identify"),
                            "/estimators/1/axes/0/parameters/mass_kg", "missing key 'standard_error'")

    def test_malformed_identify_wrong_type(self):
        def change(d):
            d["estimators"][0]["axes"][1]["fit"][0]["fit_percent"] = "high"
        self.assert_refused(self.variant("ident_fit", change, "identify"),
                            "/estimators/0/axes/1/fit/0/fit_percent", "must be a number")

    def test_identify_missing_validation_log(self):
        def change(d):
            d["validation_log_file"] = "nowhere.csv"
        self.assert_refused(self.variant("ident_nolog", change, "identify"), "/validation_log_file",
                            "nowhere.csv")

    def test_identify_validation_log_of_other_results(self):
        def change(d):
            d["validation_log"]["logs"][0]["rows"] += 1
        self.assert_refused(self.variant("ident_rows", change, "identify"), "/validation_log_file",
                            "belongs to other results")

    def test_identify_malformed_validation_log(self):
        def edit(lines):
            lines[5] = "1,x,0.1,oops,0,0\n"
            return lines
        self.assert_refused(self.sidecar_variant("identify", "bad_validation", edit), "bad_validation.csv",
                            "line 6", "not numbers")

    def test_malformed_identify_gantry(self):
        # (variant name, change, what the message must name), on the gantry identification.
        logs = ("validation_log", "logs", 0)
        cases = [
            ("gid_v99", ((), "schema_version", 99), ("/schema_version", "99", "unknown schema_version")),
            ("gid_nose", (("estimators", 1, "parameters", "coulomb1_n"), "standard_error", None),
             ("/estimators/1/parameters/coulomb1_n", "missing key 'standard_error'")),
            ("gid_nox2", (("estimators", 0, "whiteness"), "x2", None), ("/estimators/0/whiteness", "missing key 'x2'")),
            ("gid_fit", (("estimators", 0, "fit", 1, "twist"), "fit_percent", "high"),
             ("/estimators/0/fit/1/twist/fit_percent", "must be a number")),
            ("gid_block", (("gantry",), "k_tau1_n_m_per_rad", "stiff"), ("/gantry/k_tau1_n_m_per_rad", "must be a number")),
            ("gid_sel", ((), "selected_estimator", "guess"), ("/selected_estimator", "not one of the estimators")),
            ("gid_vest", (("validation_log",), "estimator", "guess"),
             ("/validation_log/estimator", "not one of the estimators")),
            ("gid_nolog", ((), "validation_log_file", "nowhere.csv"), ("/validation_log_file", "nowhere.csv")),
            ("gid_rows", (logs, "rows", lambda rows: rows + 1), ("/validation_log_file", "belongs to other results")),
        ]
        for name, (where, key, value), needles in cases:
            with self.subTest(name):
                def change(d):
                    for k in where:
                        d = d[k]
                    if value is None:
                        del d[key]
                    else:
                        d[key] = value(d[key]) if callable(value) else value
                self.assert_refused(self.variant(name, change, "identify_gantry"), *needles)

    def test_malformed_frequency(self):
        # (variant name, where, key, value (None: delete), what the message must name).
        measured = ("loops", 0, "measured")
        response = (*measured, "response")
        cases = [
            ("fr_v99", (), "schema_version", 99, ("/schema_version", "99")),
            ("fr_noloops", (), "loops", None, ("missing key 'loops'",)),
            ("fr_nopm", (*measured, "margins"), "phase_margin_deg", None,
             ("/loops/0/measured/margins", "missing key 'phase_margin_deg'")),
            ("fr_pm", (*measured, "margins"), "phase_margin_deg", "60", ("/loops/0/measured/margins/phase_margin_deg",
                                                                         "must be a number")),
            ("fr_available", ("loops", 1, "analytic"), "available", "yes",
             ("/loops/1/analytic/available", "must be true or false")),
            ("fr_status", measured, "status", 0, ("/loops/0/measured/status", "must be a string")),
            ("fr_noS", response, "sensitivity", None, ("/loops/0/measured/response", "missing key 'sensitivity'")),
            ("fr_real", (*response, "open_loop"), "real", lambda v: v[:-1],
             ("/loops/0/measured/response/open_loop/real", "one per frequency")),
            ("fr_phase", (*response, "open_loop", "phase_deg"), 3, "x",
             ("/loops/0/measured/response/open_loop/phase_deg/3", "must be a number")),
            ("fr_freq", (*response, "frequency_hz"), 0, 0.0,
             ("/loops/0/measured/response/frequency_hz", "positive")),
            ("fr_order", (*response, "frequency_hz"), 1, 0.5,
             ("/loops/0/measured/response/frequency_hz", "increasing")),
            ("fr_noanalytic", ("loops", 0, "analytic"), "response", None,
             ("/loops/0/analytic", "missing key 'response'")),
        ]
        for name, where, key, value, needles in cases:
            with self.subTest(name):
                def change(d):
                    for k in where:
                        d = d[k]
                    if value is None:
                        del d[key]
                    else:
                        d[key] = value(d[key]) if callable(value) else value
                self.assert_refused(self.variant(name, change, "frequency"), *needles)

    def sidecar_variant(self, source, name, edit):
        """A copy of the results' validation log beside it, its lines changed by edit(lines),
        and a variant of the results that names it."""
        folder = os.path.dirname(RESULTS[source])
        with open(RESULTS[source], encoding="utf-8") as f:
            log = os.path.join(folder, json.load(f)["validation_log_file"])
        with open(log, encoding="utf-8") as src, open(os.path.join(folder, f"{name}.csv"), "w",
                                                      encoding="utf-8") as dst:
            dst.writelines(edit(src.readlines()))

        def change(d):
            d["validation_log_file"] = f"{name}.csv"
        return self.variant(name, change, source)

    def test_identify_gantry_validation_log_twist_times_differ(self):
        # x2's rows of a log shifted in time against x1's: no twist x1 - x2 to form.
        def shift_x2(lines):
            rows = [line.rstrip("\n").split(",") for line in lines]
            return [",".join(r[:2] + [repr(float(r[2]) + 1e-3)] + r[3:] if r[1] == "x2" else r) + "\n"
                    for r in rows]
        self.assert_refused(self.sidecar_variant("identify_gantry", "shifted_validation", shift_x2),
                            "/validation_log_file", "shifted_validation.csv", "not at the same times")

    def test_missing_log(self):
        def change(d):
            d["runs"][0]["log_file"] = "logs/nowhere.csv"
        self.assert_refused(self.variant("nolog", change), "/runs/0/log_file", "nowhere.csv")

    def test_malformed_log(self):
        folder = os.path.dirname(RESULTS["paper000"])
        with open(RESULTS["paper000"], encoding="utf-8") as f:
            log = os.path.join(folder, json.load(f)["runs"][0]["log_file"])
        bad = os.path.join(folder, "logs", "bad.csv")
        with open(log, encoding="utf-8") as src, open(bad, "w", encoding="utf-8") as dst:
            lines = src.readlines()
            lines[3] = "1,2,oops\n"
            dst.writelines(lines)

        def change(d):
            d["runs"][0]["log_file"] = "logs/bad.csv"
        self.assert_refused(self.variant("badlog", change), "bad.csv", "numeric")

    def test_output_folder_of_other_files_is_refused(self):
        out = os.path.join(WORK, "reports", "occupied")
        os.makedirs(out, exist_ok=True)
        with open(os.path.join(out, "notes.txt"), "w", encoding="utf-8") as f:
            f.write("mine")
        r = make_report(RESULTS["default"], out)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("not empty", r.stderr)
        self.assertEqual(os.listdir(out), ["notes.txt"])


class BrowserTest(unittest.TestCase):
    """The page renders in headless Chromium without console errors, every image decodes in the
    browser, and a screenshot is not blank. Fails (does not skip) without Chromium."""

    def chromium(self, page, *args):
        profile = tempfile.mkdtemp(prefix="chromium-profile-", dir=WORK)
        try:
            r = run([chromium_binary(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args,
                     "file://" + os.path.abspath(page)], timeout=CHROMIUM_TIMEOUT_S)
        finally:
            shutil.rmtree(profile, ignore_errors=True)
        console = [line for line in r.stderr.splitlines() if ":CONSOLE" in line]
        return r, console

    def probe(self, folder, remove=None):
        """Loads a copy of the page with PROBE injected; returns (probe result, console lines)."""
        copy_dir = folder + "-probe" + ("-broken" if remove else "")
        shutil.copytree(folder, copy_dir)
        if remove:
            os.remove(os.path.join(copy_dir, remove))
        with open(os.path.join(copy_dir, "index.html"), encoding="utf-8") as f:
            text = f.read()
        page = os.path.join(copy_dir, "probe.html")
        with open(page, "w", encoding="utf-8") as f:
            f.write(text.replace("</body>", PROBE + "\n</body>"))
        r, console = self.chromium(page, "--dump-dom", "--virtual-time-budget=10000")
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.S)
        self.assertIsNotNone(m, "the probe did not run (no load event?)\n" + r.stdout[-1000:])
        return json.loads(html.unescape(m.group(1))), console

    def check_page(self, name):
        folder = report_of(name)
        shot = os.path.join(WORK, "reports", f"{name}-screenshot.png")
        r, console = self.chromium(os.path.join(folder, "index.html"), f"--screenshot={shot}",
                                   "--window-size={},{}".format(*SCREENSHOT_SIZE))
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        self.assertEqual(console, [], "console messages while rendering the page")
        width, height, colours = pngcheck.check_png(shot, MIN_DISTINCT_COLOURS)
        self.assertEqual((width, height), SCREENSHOT_SIZE)
        self.assertGreaterEqual(colours, MIN_DISTINCT_COLOURS, "the screenshot looks blank")

        result, console = self.probe(folder)
        _, links = page_links(folder)
        self.assertEqual(result["images"], len(links.images))
        self.assertEqual(result["broken"], [], "images the browser could not show")
        self.assertEqual(console, [])

    def test_simulate_page(self):
        self.check_page("paper000")

    def test_batch_page(self):
        self.check_page("batch")

    def test_gantry_batch_page(self):
        self.check_page("batch_gantry")

    def test_trials_page(self):
        self.check_page("trials")

    def test_gantry_page(self):
        self.check_page("gantry")

    def test_identify_page(self):
        self.check_page("identify")

    def test_identify_gantry_page(self):
        self.check_page("identify_gantry")

    def test_tune_page(self):
        self.check_page("tune")

    def test_frequency_page(self):
        self.check_page("frequency")

    def test_the_probe_sees_a_broken_image(self):
        # Negative control: without it, an empty probe result would pass the checks above.
        folder = report_of("batch")
        result, console = self.probe(folder, remove="batch_status.png")
        self.assertEqual(result["broken"], ["batch_status.png"])
        self.assertTrue(any("broken images" in line for line in console), console)


class LibraryTest(unittest.TestCase):
    """Units of scripts/report_lib that the end-to-end checks cannot see."""

    @classmethod
    def setUpClass(cls):
        sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts"))
        for module in ("numpy", "matplotlib"):
            if importlib.util.find_spec(module) is None:
                raise AssertionError(f"no module {module} in {sys.executable}: run the tests with Debian's "
                                     "python3 (python3-numpy, python3-matplotlib: bash scripts/install-deps.sh)")

    def test_startup_window_rule(self):
        # STARTUP_FACTOR x the latest convergence time, clamped to [max(1% of the run, 50 logged
        # intervals), 25% of the run], the ceiling winning on a short log; from the log's start.
        import numpy as np
        from report_lib import timeseries as ts
        t = np.linspace(0.0, 10.0, 10_001)   # 10 s logged every 1 ms: the floor is 1% (0.1 s)
        cases = [([0.3, 0.1], 0.6),              # within the clamps: twice the latest
                 ([0.0, 0.0], 0.1),              # converged from the start: the 1% floor
                 ([6.0], 2.5),                   # late: the 25% ceiling
                 ([math.nan, math.nan], 2.5),    # no convergence time: the ceiling
                 ([math.nan, 0.2], 0.4)]         # the finite ones only
        for times, end in cases:
            with self.subTest(times=times):
                start, stop = ts.startup_window(t, times)
                self.assertEqual(start, 0.0)
                self.assertAlmostEqual(stop, end, places=12)
        coarse = np.linspace(0.0, 10.0, 201)  # logged every 50 ms: 50 intervals (2.5 s) is the floor
        self.assertAlmostEqual(ts.startup_window(coarse, [0.0])[1], 2.5, places=12)
        short = np.linspace(0.0, 1.0, 21)      # 20 intervals: the floor would pass the ceiling
        self.assertAlmostEqual(ts.startup_window(short, [0.0])[1], 0.25, places=12)
        shifted = t + 1.0                      # a log from t = 1 s: the window starts there
        self.assertEqual(ts.startup_window(shifted, [0.0])[0], 1.0)
        self.assertAlmostEqual(ts.startup_window(shifted, [1.3])[1], 1.0 + 1.6, places=12)

    def test_provenance_renders_last(self):
        # Written first, shown last: the provenance block and its contents entry follow the results.
        from report_lib.page import Page
        page = Page("t")
        with page.provenance("Inputs", "context"):
            page.paragraph("digest abc")
        page.heading("Results", 2, "results")
        page.paragraph("value 42")
        html_text = page.render()
        self.assertLess(html_text.index("value 42"), html_text.index("digest abc"))
        self.assertLess(html_text.index('href="#results"'), html_text.index('href="#context"'))
        self.assertIn('<h2 id="context" class="provenance">Inputs</h2>', html_text)
        page.paragraph("after")  # the page writes into the results again after the block
        self.assertLess(page.render().index("after"), page.render().index("digest abc"))

    def test_envelope_decimation_keeps_extremes(self):
        import numpy as np
        from report_lib.timeseries import envelope_indices
        y = np.sin(np.linspace(0, 60, 200_001))
        y[123_457] = 9.0    # a one-sample spike a stride would miss
        y[7] = -5.0
        idx = envelope_indices(y, 1000)
        self.assertLessEqual(len(idx), 1010)
        self.assertIn(123_457, idx)
        self.assertIn(7, idx)
        self.assertEqual((idx[0], idx[-1]), (0, len(y) - 1))
        self.assertTrue(np.all(np.diff(idx) > 0))
        np.testing.assert_array_equal(envelope_indices(y[:500], 1000), np.arange(500))

    def test_mechanical_work_is_exact_for_held_force(self):
        import numpy as np
        from report_lib.timeseries import TimeSeries
        # Force held over each interval, any positions: W = sum tau_k (q_k+1 - q_k).
        t = np.array([0.0, 0.1, 0.2, 0.3])
        pos = np.array([0.0, 0.01, 0.03, 0.02])
        force = np.array([10.0, 20.0, -5.0, 7.0])
        header = ["t", "ref_x", "pos_x", "vel_x", "force_x", "command_x"]
        data = np.column_stack((t, pos, pos, np.zeros(4), force, force))
        ts = TimeSeries("mem.csv", header, data, ["x"], [], 1)
        np.testing.assert_allclose(ts.mechanical_work("x"), [0.0, 0.1, 0.5, 0.55])

    def test_gantry_log_columns(self):
        # A gantry log: three channels with meas_, controller signals, the plant's state. The
        # end effector is (X - Y sin Theta, Y cos Theta); a column that is none of those is refused.
        import numpy as np
        from report_lib.errors import ReportInputError
        from report_lib.timeseries import load_log
        from report_lib.document import Node
        channels = ("x1", "x2", "y")
        header = ["t", *[f"{f}_{c}" for c in channels for f in ("ref", "pos", "meas", "vel", "force", "command")],
                  "contour_error", *[f"{s}_{c}" for s in ("sliding", "gamma") for c in channels],
                  "q_X", "q_Theta", "q_Y", "qd_X", "qd_Theta", "qd_Y"]
        rows = np.zeros((3, len(header)))
        rows[:, 0] = [0.0, 0.1, 0.2]
        state = {"q_X": [0.01, 0.02, 0.03], "q_Theta": [0.0, 0.1, -0.2], "q_Y": [0.005, 0.01, -0.02]}
        for name, values in state.items():
            rows[:, header.index(name)] = values
        folder = tempfile.mkdtemp(dir=WORK)
        path = os.path.join(folder, "gantry.csv")
        np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="")
        where = Node("log.csv", "results.json", "/runs/0/log_file")
        ts = load_log(path, 1, where)
        self.assertEqual(ts.axes, list(channels))
        self.assertEqual(ts.signals, ["sliding", "gamma"])
        self.assertEqual(ts.states, ["q_X", "q_Theta", "q_Y", "qd_X", "qd_Theta", "qd_Y"])
        self.assertTrue(ts.is_gantry and ts.has_contour)
        (_, _), (ex, ey) = ts.path()
        x, theta, y = (np.array(state[k]) for k in ("q_X", "q_Theta", "q_Y"))
        np.testing.assert_allclose(ex, x - y * np.sin(theta), rtol=0, atol=1e-15)
        np.testing.assert_allclose(ey, y * np.cos(theta), rtol=0, atol=1e-15)
        self.assertIsNotNone(ts.measured("x2"))
        with open(path, encoding="utf-8") as f:
            lines = f.readlines()
        lines[0] = lines[0].rstrip("\n") + ",stray\n"
        for i in range(1, len(lines)):
            lines[i] = lines[i].rstrip("\n") + ",0\n"
        with open(path, "w", encoding="utf-8") as f:
            f.writelines(lines)
        with self.assertRaises(ReportInputError) as e:
            load_log(path, 1, where)
        self.assertIn("'stray'", str(e.exception))

    def test_contour_colour_scale(self):
        import numpy as np
        from report_lib.plots import contour_scale
        steady = np.full(1000, 75.0)   # PD's constant offset: linear, to its maximum
        self.assertEqual(contour_scale([steady]).scale, "linear")
        self.assertFalse(contour_scale([steady]).clipped)
        transient = np.concatenate(([1e3], np.full(999, 1e-3)))   # SMC: log
        s = contour_scale([transient])
        self.assertEqual(s.scale, "log")
        self.assertEqual(s.norm.vmax, 1e3)
        self.assertEqual(contour_scale([np.zeros(10)]).scale, "linear")


if __name__ == "__main__":
    unittest.main()
