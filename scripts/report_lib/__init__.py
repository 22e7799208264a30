"""feedtune's report generator: results JSON (+ CSV logs) -> a folder of PNG plots and one HTML page.

Layout:
  errors.py      ReportInputError: bad input, reported as "FILE: /json/pointer: problem" (exit 2)
  document.py    strict, typed access to the results JSON with JSON pointers in every error
  timeseries.py  the CSV sidecars (simulate's log, identify's validation log): parsing,
                 per-sample energy, decimation for plotting
  plots.py       the figures (matplotlib, Agg backend)
  page.py        the HTML page (self-contained: inline CSS, no script, relative image paths)
  kinds/         one module per results "kind" (simulate, batch, trials, identify, identify_gantry, tune, frequency); kinds/__init__.py
                 dispatches; kinds/learning.py draws learning trials for simulate and trials
  cli.py         argument parsing, schema check, writing the output folder
"""

# Results formats this report understands (results/README.md). A file with any other
# schema_version is refused: its fields may mean something else.
KNOWN_SCHEMA_VERSIONS = (1, 2)  # any kind's (identification results are at 2); each kind checks its own

GENERATOR = "feedtune report"
