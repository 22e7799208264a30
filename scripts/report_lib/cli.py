"""`scripts/report RESULTS.json [-o DIR]`: checks the file, dispatches on its kind, writes DIR.

Exit codes as the toolkit's: 0 success, 2 bad input or usage (one message naming the file,
JSON pointer, value and rule; the output folder is not created or changed), 1 any other
failure.
"""

import argparse
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass

from . import GENERATOR, KNOWN_SCHEMA_VERSIONS
from .document import load_document
from .errors import ReportInputError
from .kinds import REPORTERS, reporter_for

DEFAULT_MAX_POINTS = 4000
MIN_MAX_POINTS = 100


@dataclass
class Options:
    max_points: int


def check_schema_version(root):
    node = root.get("schema_version", "integer")
    if node.value not in KNOWN_SCHEMA_VERSIONS:
        known = ", ".join(str(v) for v in KNOWN_SCHEMA_VERSIONS)
        raise node.error(f"got {node.value}: unknown schema_version (this report reads {known}); "
                         "a newer feedtune wrote this file, so update scripts/report with it")
    return node.value


def _is_report_folder(path):
    index = os.path.join(path, "index.html")
    try:
        with open(index, "r", encoding="utf-8", errors="replace") as f:
            return f'<meta name="generator" content="{GENERATOR}">' in f.read(4096)
    except OSError:
        return False


def check_output(out_dir, inputs):
    """The output folder must be new, empty, or an earlier report (which is replaced whole),
    and must not hold the inputs."""
    for f in inputs:
        if os.path.commonpath([out_dir, os.path.abspath(f)]) == out_dir:
            raise ReportInputError(out_dir, "", f"holds the input {f}, which replacing the folder "
                                   "would delete: choose another -o")
    if os.path.exists(out_dir):
        if not os.path.isdir(out_dir):
            raise ReportInputError(out_dir, "", "exists and is not a folder: choose another -o")
        if os.listdir(out_dir) and not _is_report_folder(out_dir):
            raise ReportInputError(out_dir, "", "exists, is not empty and holds no earlier report "
                                   "(index.html written by this script): choose a new or empty folder")


def write_report(reporter, model, out_dir, options):
    """Renders into a temporary sibling folder, then swaps it into place, so a failure leaves
    any earlier report untouched and a reader never sees half a report."""
    parent = os.path.dirname(out_dir)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".report-", dir=parent)
    try:
        page = reporter.write(model, tmp, options)
        missing = [f for f in page.images + page.files if not os.path.isfile(os.path.join(tmp, f))]
        if missing:
            raise RuntimeError(f"internal error: the page references files not written: {missing}")
        with open(os.path.join(tmp, "index.html"), "w", encoding="utf-8") as f:
            f.write(page.render(f"written by scripts/report on {time.strftime('%Y-%m-%d %H:%M:%S')} "
                                f"from {model.results_path}"))
        os.chmod(tmp, 0o755)
        old = None
        if os.path.exists(out_dir):
            old = tempfile.mkdtemp(prefix=".report-old-", dir=parent)
            os.rmdir(old)
            os.rename(out_dir, old)
        os.rename(tmp, out_dir)
        if old:
            shutil.rmtree(old, ignore_errors=True)
        return page
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="report",
        description="Writes a folder of PNG plots and one HTML page (index.html, opens from disk "
                    "without a server) from a feedtune results file. Kinds: "
                    + ", ".join(sorted(REPORTERS)) + ".")
    parser.add_argument("results", help="results JSON written by feedtune (" + ", ".join(sorted(REPORTERS)) + ")")
    parser.add_argument("-o", "--output", help="output folder (default: RESULTS_report/ beside the "
                                               "results file); an earlier report there is replaced")
    parser.add_argument("--max-points", type=int, default=DEFAULT_MAX_POINTS,
                        help=f"points per plotted series after decimation (default {DEFAULT_MAX_POINTS})")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    args = parser.parse_args(argv)
    if args.max_points < MIN_MAX_POINTS:
        parser.error(f"--max-points {args.max_points}: must be >= {MIN_MAX_POINTS}")
    out_dir = os.path.abspath(args.output or os.path.splitext(args.results)[0] + "_report")
    options = Options(max_points=args.max_points)
    try:
        root = load_document(args.results)
        version = check_schema_version(root)
        reporter = reporter_for(root, version)
        model = reporter.read(root, args.results, options)
        check_output(out_dir, [args.results, *getattr(model, "input_files", [])])
    except ReportInputError as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    page = write_report(reporter, model, out_dir, options)
    if not args.quiet:
        print(f"report written to {os.path.join(out_dir, 'index.html')} ({len(page.images)} images)")
    return 0
