"""Strict, typed reading of a results JSON document.

Every value is read through a Node, which knows its file and JSON pointer, so a missing key
or a wrong type is reported as "FILE: /runs/0/metrics/axes: missing key 'axes'" and never as a
Python traceback. Readers ask only for the fields they use; extra fields are ignored (newer
writers may add fields within a schema version).
"""

import json
import math

from .errors import ReportInputError

_TYPE_NAMES = {
    "object": "an object",
    "array": "an array",
    "string": "a string",
    "number": "a number",
    "integer": "an integer",
    "bool": "true or false",
}


def _is(value, kind):
    if kind == "object":
        return isinstance(value, dict)
    if kind == "array":
        return isinstance(value, list)
    if kind == "string":
        return isinstance(value, str)
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    raise ValueError(kind)


def _describe(value):
    text = json.dumps(value) if not isinstance(value, (dict, list)) else (
        "an object" if isinstance(value, dict) else "an array")
    return text if len(text) <= 60 else text[:57] + "..."


def _escape(key):
    return str(key).replace("~", "~0").replace("/", "~1")


class Node:
    """A value of the document with the file and JSON pointer it came from."""

    def __init__(self, value, file, pointer=""):
        self.value = value
        self.file = file
        self.pointer = pointer

    def error(self, message):
        return ReportInputError(self.file, self.pointer or "/", message)

    def expect(self, kind):
        if not _is(self.value, kind):
            raise self.error(f"got {_describe(self.value)}: must be {_TYPE_NAMES[kind]}")
        return self

    def has(self, key):
        return isinstance(self.value, dict) and key in self.value and self.value[key] is not None

    def child(self, key):
        return Node(self.value[key], self.file, f"{self.pointer}/{_escape(key)}")

    def get(self, key, kind):
        """The member `key`, which must exist and be of `kind` (returns a Node)."""
        self.expect("object")
        if key not in self.value:
            raise self.error(f"missing key '{key}'")
        return self.child(key).expect(kind)

    def opt(self, key, kind):
        """The member `key` as a Node, or None when it is absent or null."""
        self.expect("object")
        if self.value.get(key) is None:
            return None
        return self.child(key).expect(kind)

    def items(self):
        self.expect("array")
        return [Node(v, self.file, f"{self.pointer}/{i}") for i, v in enumerate(self.value)]

    def members(self):
        self.expect("object")
        return [(k, self.child(k)) for k in self.value]

    # Plain values.
    def text(self, key, default=None):
        n = self.get(key, "string") if default is None else self.opt(key, "string")
        return n.value if n is not None else default

    def num(self, key):
        """A number, or NaN when the writer stored null (it writes non-finite values as null)."""
        self.expect("object")
        if key not in self.value:
            raise self.error(f"missing key '{key}'")
        if self.value[key] is None:
            return math.nan
        return float(self.child(key).expect("number").value)

    def opt_num(self, key):
        """A number, or NaN when absent or null."""
        self.expect("object")
        if self.value.get(key) is None:
            return math.nan
        return float(self.child(key).expect("number").value)


def load_document(path):
    """Parses the results file: a JSON object, else ReportInputError."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise ReportInputError(path, "", f"cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ReportInputError(path, "", f"not UTF-8 text (byte {e.start}): not a results file") from None
    if not text.strip():
        raise ReportInputError(path, "", "empty file: not a results file")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ReportInputError(
            path, "", f"not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    root = Node(value, path, "")
    if not isinstance(value, dict):
        raise ReportInputError(path, "/", f"got {_describe(value)}: a results file is a JSON object")
    return root
