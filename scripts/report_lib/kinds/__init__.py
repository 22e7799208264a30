"""Dispatch on the results file's "kind".

A reporter is a module with
  KIND             the "kind" string it reads
  SCHEMA_VERSIONS  the schema_version values it understands
  read(root, results_path, options) -> model
                   validates every field it will use and loads any sidecar files, raising
                   ReportInputError on bad input; nothing is written before this returns
  write(model, out_dir, options) -> page.Page
                   draws the figures into out_dir and returns the page that shows them

To report a new kind, add kinds/<kind>.py with those four names and list it in REPORTERS.
"""

from . import batch, frequency, identify, identify_gantry, simulate, trials, tune

REPORTERS = {m.KIND: m for m in (simulate, batch, trials, identify, identify_gantry, tune, frequency)}


def reporter_for(root, schema_version):
    """The reporter for the document's kind, or ReportInputError naming the known kinds."""
    node = root.get("kind", "string")
    kind = node.value
    if kind not in REPORTERS:
        known = ", ".join(sorted(REPORTERS))
        raise node.error(f"got \"{kind}\": unknown results kind (this report reads: {known})")
    reporter = REPORTERS[kind]
    if schema_version not in reporter.SCHEMA_VERSIONS:
        versions = ", ".join(str(v) for v in reporter.SCHEMA_VERSIONS)
        raise root.child("schema_version").error(
            f"got {schema_version}: \"{kind}\" results are read in schema_version {versions} only")
    return reporter
