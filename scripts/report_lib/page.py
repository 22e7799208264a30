"""The report's HTML page: one self-contained file (inline CSS, no script, no fonts or
resources from the network) that references its images by relative path, so the folder
opens in any browser from disk and can be moved or zipped whole.

Every page reads results first: the figures and tables a user came for, then, last, the
provenance (inputs, file digests, versions, command line, context), which a kind writes inside
`with page.provenance(...)` wherever its code has it at hand."""

import contextlib
import html
import math

from . import GENERATOR

CSS = """
body { font-family: "DejaVu Sans", Arial, sans-serif; font-size: 14px; color: #222;
       max-width: 1180px; margin: 0 auto; padding: 16px 24px 48px; line-height: 1.4; }
h1 { font-size: 22px; margin-bottom: 4px; }
h2 { font-size: 18px; border-bottom: 1px solid #ccc; padding-bottom: 3px; margin-top: 32px; }
h3 { font-size: 15px; margin-top: 22px; }
table { border-collapse: collapse; margin: 8px 0 14px; font-size: 12.5px; }
th, td { border: 1px solid #d0d0d0; padding: 3px 7px; vertical-align: top; }
th { background: #f2f2f2; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.bad td { background: #fdecea; }
table.kv th { width: 190px; }
figure { margin: 12px 0 20px; }
figure img { max-width: 100%; height: auto; border: 1px solid #e4e4e4; }
figcaption { font-size: 12.5px; color: #444; margin-top: 4px; }
.note { background: #fff8e1; border-left: 4px solid #f0b400; padding: 6px 10px; margin: 10px 0; }
.meta { color: #555; font-size: 12.5px; }
nav ul { margin: 4px 0; padding-left: 20px; }
details { margin: 8px 0; }
summary { cursor: pointer; font-weight: bold; }
code { background: #f4f4f4; padding: 0 3px; }
pre { background: #f6f6f6; border: 1px solid #e0e0e0; padding: 6px 10px; font-size: 12px;
      overflow-x: auto; white-space: pre-wrap; }
"""


def fmt(value, digits=4):
    """A value for a table: numbers to 4 significant digits (scientific when very large or
    small), NaN (absent or null in the results) as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "–"
        if math.isinf(value):
            return "∞" if value > 0 else "−∞"
        return f"{value:.{digits}g}"
    return str(value)


class Num:
    """A numeric table cell (right-aligned), to `digits` significant digits."""

    def __init__(self, value, digits=4):
        self.value = value
        self.digits = digits


class Nums:
    """A right-aligned table cell of several numbers (e.g. min / median / worst), each to
    `digits` significant digits, joined by " / "."""

    def __init__(self, values, digits=4):
        self.values = values
        self.digits = digits


class Page:
    def __init__(self, title):
        self.title = title
        self.parts = []
        self.images = []   # file names the page references, in order
        self.files = []    # other files of the folder the page links to
        self.sections = []  # (anchor, title) for the contents list
        # The provenance section's parts and contents entries: rendered after everything else.
        self._end_parts = []
        self._end_sections = []

    def heading(self, text, level=2, anchor=None, css_class=None):
        if level == 2 and anchor:
            self.sections.append((anchor, text))
        attr = f' id="{html.escape(anchor)}"' if anchor else ""
        if css_class:
            attr += f' class="{html.escape(css_class)}"'
        self.parts.append(f"<h{level}{attr}>{html.escape(text)}</h{level}>")

    @contextlib.contextmanager
    def provenance(self, title, anchor="context"):
        """The page's provenance section (what the results came from: files, versions, options,
        context): what is written inside the `with` block goes to the end of the page, after the
        results, under an h2 of class "provenance", whatever the order of the calls."""
        parts, sections = self.parts, self.sections
        self.parts, self.sections = self._end_parts, self._end_sections
        try:
            self.heading(title, 2, anchor, css_class="provenance")
            yield self
        finally:
            self.parts, self.sections = parts, sections

    def paragraph(self, text, css_class=None):
        attr = f' class="{css_class}"' if css_class else ""
        self.parts.append(f"<p{attr}>{html.escape(text)}</p>")

    def note(self, text):
        self.parts.append(f'<div class="note">{html.escape(text)}</div>')

    def keyvalues(self, pairs):
        rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(fmt(v))}</td></tr>"
                       for k, v in pairs if v not in (None, ""))
        self.parts.append(f'<table class="kv">{rows}</table>')

    def table(self, headers, rows, bad_rows=()):
        """rows: lists of str / Num / Nums / number cells; bad_rows: indices to highlight."""
        head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
        body = []
        for i, row in enumerate(rows):
            cells = []
            for cell in row:
                if isinstance(cell, Nums):
                    text = " / ".join(fmt(v, cell.digits) for v in cell.values)
                    cells.append(f'<td class="num">{html.escape(text)}</td>')
                elif isinstance(cell, Num) or (isinstance(cell, (int, float)) and not isinstance(cell, bool)):
                    v, digits = (cell.value, cell.digits) if isinstance(cell, Num) else (cell, 4)
                    cells.append(f'<td class="num">{html.escape(fmt(v, digits))}</td>')
                else:
                    cells.append(f"<td>{html.escape(fmt(cell))}</td>")
            cls = ' class="bad"' if i in bad_rows else ""
            body.append(f"<tr{cls}>{''.join(cells)}</tr>")
        self.parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>")

    def figure(self, filename, caption):
        self.images.append(filename)
        self.parts.append(
            f'<figure><img src="{html.escape(filename)}" alt="{html.escape(caption)}" loading="eager">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def link_paragraph(self, before, filename, text, after=""):
        """A paragraph with a link to a file of the report folder (relative path)."""
        self.files.append(filename)
        self.parts.append(f'<p>{html.escape(before)}<a href="{html.escape(filename)}">{html.escape(text)}</a>'
                          f"{html.escape(after)}</p>")

    def preformatted(self, text):
        """Text shown as is, in a monospaced block (solver reports, JSON to copy)."""
        self.parts.append(f"<pre>{html.escape(text)}</pre>")

    def bullets(self, items):
        self.parts.append("<ul>" + "".join(f"<li>{html.escape(str(i))}</li>" for i in items) + "</ul>")

    def open_details(self, summary):
        self.parts.append(f"<details><summary>{html.escape(summary)}</summary>")

    def close_details(self):
        self.parts.append("</details>")

    def render(self, subtitle=""):
        nav = ""
        sections = self.sections + self._end_sections
        if len(sections) > 1:
            items = "".join(f'<li><a href="#{html.escape(a)}">{html.escape(t)}</a></li>'
                            for a, t in sections)
            nav = f"<nav><ul>{items}</ul></nav>"
        sub = f'<p class="meta">{html.escape(subtitle)}</p>' if subtitle else ""
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                f"<meta name=\"generator\" content=\"{GENERATOR}\">\n"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
                # An empty icon: browsers would otherwise ask for favicon.ico next to the page.
                "<link rel=\"icon\" href=\"data:,\">\n"
                f"<title>{html.escape(self.title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
                f"<h1>{html.escape(self.title)}</h1>\n{sub}\n{nav}\n" + "\n".join(self.parts + self._end_parts) +
                "\n</body>\n</html>\n")
