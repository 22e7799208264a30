"""Dispatch on the results file's "kind".

A reporter is a module with
  KIND             the "kind" string it reads
  SCHEMA_VERSIONS  the schema_version values it understands
  read(root, results_path, options) -> model
                   validates every field it will use and loads any sidecar files, raising
                   ReportInputError on bad input; nothing is written before this returns
  write(model, out_dir, options) -> page.Page
                   draws the figures into out_dir and returns the page that shows them

To report a new kind (such as the toolkit's planned `tune` results), add kinds/<kind>.py with
those four names and list it in REPORTERS.
"""

from . import batch, identify, simulate, trials

REPORTERS = {m.KIND: m for m in (simulate, batch, trials, identify)}

# Kinds the toolkit plans to write (README: "the tuner is the next issue") that have no
# reporter yet: refused with a message that says so.
PLANNED_KINDS = ("tune",)


def reporter_for(root, schema_version):
    """The reporter for the document's kind, or ReportInputError naming the known kinds."""
    node = root.get("kind", "string")
    kind = node.value
    known = ", ".join(sorted(REPORTERS))
    if kind not in REPORTERS:
        if kind in PLANNED_KINDS:
            raise node.error(f"got \"{kind}\": this report cannot read \"{kind}\" results yet "
                             f"(it reads: {known}); scripts/report_lib/kinds/__init__.py says how "
                             "to add a kind")
        raise node.error(f"got \"{kind}\": unknown results kind (this report reads: {known})")
    reporter = REPORTERS[kind]
    if schema_version not in reporter.SCHEMA_VERSIONS:
        versions = ", ".join(str(v) for v in reporter.SCHEMA_VERSIONS)
        raise root.child("schema_version").error(
            f"got {schema_version}: \"{kind}\" results are read in schema_version {versions} only")
    return reporter
