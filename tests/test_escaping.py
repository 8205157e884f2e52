"""One escaping rule: user- and file-supplied text is shown as text on every page and in every export.

- ``ui.text`` helpers: what each sink needs (Markdown, Plotly, HTML, CSV, file names).
- A lint over pages/, app.py and ui/: every Streamlit call that renders Markdown and formats a value into
  its text (f-string, %, .format, +, or a bare variable) passes that value through ``text.plain`` (or
  formats a number). Constant strings are allowed. The browser check of the same rule is
  tests/test_security_browser.py.
"""

from __future__ import annotations

import ast
import csv
import io
import re
import zipfile
from pathlib import Path

import pandas as pd
import plotly.graph_objects as go
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ui import export, renderer, text

ROOT = Path(__file__).resolve().parents[1]

# ---- the helpers ------------------------------------------------------------------------------------------------

HOSTILE = [
    "![t](http://127.0.0.1:9/x.png)",
    "[click](javascript:alert(1))",
    "<img src=x onerror=alert(1)>",
    "<style>body{display:none}</style>",
    "<http://127.0.0.1:9/auto>",
    "www.example.com",
    "mail@example.com",
    "# heading",
    "1. list",
    "**bold** _em_ ~~gone~~ `code` $x^2$",
    ":red[coloured] :material/home:",
    "a\x00b\u202ec\u200fd\u2066e",
    "line\nbreak\r\nand\ttab",
]


@pytest.mark.parametrize("value", HOSTILE)
def test_plain_escapes_every_markup_start(value):
    out = text.plain(value)
    for ch in "[]<>`*_$~&|":
        assert ch not in out.replace("\\" + ch, ""), f"unescaped {ch!r} in {out!r}"
    joiner = text.WORD_JOINER
    assert "://" not in out.replace(joiner + "://", "")
    assert not re.search(r"(?<!\\):[A-Za-z]", out), out
    assert "www." not in out.lower().replace("www" + joiner + ".", "")
    assert "@" not in out.replace(joiner + "@", "")
    assert not out.startswith(("#", "1.", "-", "+", ">")), out
    assert "\n" not in out and "\x00" not in out and "\u202e" not in out


def test_plain_leaves_ordinary_text_alone():
    message = "ignored unknown keys: colour, size (kept 2 values); ME 92.5 % - done, at 3:00 (see page 2)."
    assert text.plain(message) == message


@given(st.text(max_size=400))
def test_clean_removes_controls_and_bounds_length(value):
    out = text.clean(value, max_length=120)
    assert len(out) <= 120
    assert not any(ch in out for ch in "\x00\n\r\t\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
    assert out == out.strip()


@given(st.text(max_size=200))
def test_plain_drops_backslashes_back_to_the_clean_text(value):
    """Removing the escapes gives the cleaned text back: nothing is lost, only escaped."""
    out = text.plain(value).replace(text.WORD_JOINER, "")
    unescaped, i = [], 0
    while i < len(out):
        if out[i] == "\\" and i + 1 < len(out):
            i += 1
        unescaped.append(out[i])
        i += 1
    assert "".join(unescaped) == text.clean(value)


def test_chart_and_html_escape_tags():
    assert text.chart('<a href="javascript:x">y</a>') == '&lt;a href="javascript:x"&gt;y&lt;/a&gt;'
    assert text.html("<script>x</script>'\"") == "&lt;script&gt;x&lt;/script&gt;&#x27;&quot;"


@pytest.mark.parametrize(
    ("cell", "expected"),
    [
        ('=HYPERLINK("http://x")', '\'=HYPERLINK("http://x")'),
        ("+cmd", "'+cmd"),
        ("-2+3+cmd|' /C calc'!A0", "'-2+3+cmd|' /C calc'!A0"),
        ("@SUM(A1)", "'@SUM(A1)"),
        ("\t=1", "'\t=1"),
        ("\r=1", "'\r=1"),
        ("-0.5", "-0.5"),
        ("+1.25 %", "+1.25 %"),
        ("plain", "plain"),
        (3.5, 3.5),
    ],
)
def test_csv_cells_never_start_a_formula(cell, expected):
    assert text.csv_cell(cell) == expected


def test_csv_export_neutralises_cells_and_headers():
    df = pd.DataFrame({"=bad header": ["=1+1", "@x", "-0.25", "ok"], "value": [1.0, -2.0, 3.0, 4.0]})
    rows = list(csv.reader(io.StringIO(export.csv_bytes(df).decode("utf-8"))))
    assert rows[0] == ["'=bad header", "value"]
    assert [r[0] for r in rows[1:]] == ["'=1+1", "'@x", "-0.25", "ok"]
    assert [r[1] for r in rows[1:]] == ["1.0", "-2.0", "3.0", "4.0"], "numbers are unchanged"


@pytest.mark.parametrize("name", ["../../etc/passwd", "/abs/path", "a b<c>|d", ".hidden", "x" * 500, "\x00"])
def test_file_names_are_safe(name):
    out = text.file_name(name)
    assert out and len(out) <= 120 and "/" not in out and not out.startswith(".")
    assert set(out) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-")


def test_html_report_escapes_user_text_in_titles_tables_and_figures():
    hostile = "<img src=http://127.0.0.1:9/x>"
    fig = go.Figure(go.Scatter(x=[0, 1], y=[0, 1]))
    fig.update_layout(title={"text": f"Net line: {text.chart(hostile)}"})
    page = export.html_report(f"Report: {hostile}", [(hostile, [pd.DataFrame({"name": [hostile]}), hostile, fig])])
    assert "<img" not in page
    assert page.count("&lt;img") >= 4


def test_zip_entry_names_are_safe(monkeypatch):
    """figures_zip names its entries with text.file_name, never a path taken from a name."""

    def fake_write_images(specs):
        for spec in specs:
            Path(spec["path"]).write_bytes(b"x")

    monkeypatch.setattr(export.renderer, "write_images", fake_write_images)
    figs = {"../evil": go.Figure(), "a/b": go.Figure(), "a-b": go.Figure()}
    with zipfile.ZipFile(io.BytesIO(export.figures_zip(figs, formats=("svg",)))) as zf:
        names = zf.namelist()
    assert len(names) == 3 and len(set(names)) == 3
    assert all("/" not in n and not n.startswith(".") for n in names), names


def test_a_zip_of_png_and_svg_holds_real_images_of_each_figure():
    """The ZIP's renderer for real (the Report page's browser test asks for SVG only): each figure once per format."""
    if not renderer.chromium_available():  # read here, after conftest's wait for a background install
        pytest.skip("kaleido renders with the system Chromium")
    figs = {"net line": go.Figure(go.Scatter(x=[0, 1], y=[0, 2])), "bars": go.Figure(go.Bar(x=["a", "b"], y=[1, 3]))}
    with zipfile.ZipFile(io.BytesIO(export.figures_zip(figs, formats=("png", "svg")))) as zf:
        names = sorted(zf.namelist())
        assert names == ["bars.png", "bars.svg", "net-line.png", "net-line.svg"], names
        png = zf.read("bars.png")
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        # PNG header: width and height at report resolution (IMAGE_WIDTH x IMAGE_HEIGHT, times IMAGE_SCALE).
        width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
        assert (width, height) == (export.IMAGE_WIDTH * export.IMAGE_SCALE, export.IMAGE_HEIGHT * export.IMAGE_SCALE)
        assert b"<svg" in zf.read("net-line.svg")[:2000]


# ---- the lint -----------------------------------------------------------------------------------------------------

#: Streamlit calls whose first argument is rendered as Markdown.
MARKDOWN_CALLS = {
    "markdown",
    "info",
    "success",
    "error",
    "warning",
    "caption",
    "write",
    "subheader",
    "header",
    "title",
    "toast",
}
#: Calls whose result is safe inside Markdown: the escaping helper, number formatters, and ui.glossary's links and
#: citation (Markdown built from its own constant text).
SAFE_CALLS = {"plain", "signed_pct", "len", "int", "float", "round", "_summary", "link", "glossary_link", "citation"}
#: Format specs that only numbers accept (a string with one of these raises): f, e, g, d, %, with options.
NUMERIC_SPEC_ENDS = tuple("fFeEgGd%n")


def _call_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Attribute):
            return func.attr
        if isinstance(func, ast.Name):
            return func.id
    return None


def _safe(node: ast.AST, constants: frozenset = frozenset()) -> bool:
    """True when the expression can only produce constant text, escaped text or formatted numbers.

    ``constants`` are the module's names bound once, at module level, to a constant string.
    """
    if isinstance(node, ast.Name):
        return node.id in constants
    if isinstance(node, ast.Constant):
        return isinstance(node.value, (str, int, float))
    if isinstance(node, ast.JoinedStr):
        return all(_safe(v, constants) for v in node.values)
    if isinstance(node, ast.FormattedValue):
        spec = node.format_spec
        if spec is not None and isinstance(spec, ast.JoinedStr):
            literal = "".join(v.value for v in spec.values if isinstance(v, ast.Constant))
            if literal.endswith(NUMERIC_SPEC_ENDS) and node.conversion == -1:
                return True
        return node.conversion == -1 and _safe(node.value, constants)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        return _safe(node.left, constants) and _safe(node.right, constants)
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div, ast.Sub)):
        return True  # arithmetic gives a number
    if isinstance(node, ast.Call):
        name = _call_name(node)
        if name in SAFE_CALLS:
            return True
        if name == "join" and isinstance(node.func, ast.Attribute):  # "sep".join(safe parts)
            return _safe(node.func.value, constants) and all(_safe_iterable(a, constants) for a in node.args)
        return False
    if isinstance(node, ast.IfExp):
        return _safe(node.body, constants) and _safe(node.orelse, constants)
    return False


def _safe_iterable(node: ast.AST, constants: frozenset) -> bool:
    if isinstance(node, (ast.GeneratorExp, ast.ListComp)):
        return _safe(node.elt, constants)
    if isinstance(node, (ast.List, ast.Tuple)):
        return all(_safe(e, constants) for e in node.elts)
    return False


def _module_constants(tree: ast.Module) -> frozenset:
    """Names assigned exactly once, at module level, to a constant string (``SHARED_NOTE = "..."``)."""
    counts: dict[str, int] = {}
    constant: set[str] = set()
    for node in ast.walk(tree):
        targets = (
            node.targets
            if isinstance(node, ast.Assign)
            else [node.target]
            if isinstance(node, ast.AugAssign | ast.AnnAssign)
            else []
        )
        for target in targets:
            if isinstance(target, ast.Name):
                counts[target.id] = counts.get(target.id, 0) + 1
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            value = node.value
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                constant.add(node.targets[0].id)
    return frozenset(name for name in constant if counts.get(name) == 1)


def _markdown_calls(tree: ast.AST):
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if isinstance(func, ast.Attribute) and func.attr in MARKDOWN_CALLS:
            receiver = ast.unparse(func.value)
            if func.attr == "error" and receiver in ("_LOG", "logging"):
                continue  # a log line, not the page
            if func.attr == "write" and receiver not in ("st", "st.sidebar"):
                continue  # a file's or a ZIP's write, not Streamlit's
            if node.args:
                yield node, node.args[0]
        elif isinstance(func, ast.Call) and _call_name(func) == "getattr" and node.args:
            yield node, node.args[0]  # getattr(st, kind)(message)


SOURCES = sorted([ROOT / "app.py", *(ROOT / "pages").glob("*.py"), *(ROOT / "ui").glob("*.py")])


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_markdown_call_escapes_what_it_formats_in(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    constants = _module_constants(tree)
    bad = [
        f"{path.relative_to(ROOT)}:{call.lineno}: {ast.unparse(arg)[:100]}"
        for call, arg in _markdown_calls(tree)
        if not _safe(arg, constants)
    ]
    assert not bad, "format user text in through ui.text.plain():\n" + "\n".join(bad)


def test_the_lint_catches_unescaped_values():
    """The rule fails on the patterns it exists for (so a pass means something)."""
    for source in [
        'st.info(f"{vehicle.name} has no data")',
        "st.caption(note)",
        'st.error("Not loaded: " + str(exc))',
        'st.warning("%s" % name)',
        'st.markdown("{}".format(name))',
        'c1.markdown(f"**{t.name}**")',
        'st.success(f"Saved {name!r}")',
        "getattr(st, kind)(message)",
    ]:
        [(_call, arg)] = list(_markdown_calls(ast.parse(source)))
        assert not _safe(arg), source
    for source in [
        'st.info(f"{text.plain(vehicle.name)} has {len(x)} rows, {100 * p:.1f} %")',
        'st.caption("constant")',
        'st.markdown(", ".join(f"**{text.plain(c)}**" for c in cycles))',
    ]:
        [(_call, arg)] = list(_markdown_calls(ast.parse(source)))
        assert _safe(arg), source


# ---- the chart lint: user text reaching Plotly goes through text.chart -------------------------------------------

#: Modules whose functions build figures (their arguments are titles, names and labels).
FIGURE_BUILDERS = {"figures", "uf", "label_figures", "uncertainty_figures", "_figures"}
#: Plotly calls and keywords whose values are shown as text (Plotly reads a subset of HTML in them).
PLOTLY_METHODS = {"update_layout", "add_annotation", "add_hline", "add_vline", "update_xaxes", "update_yaxes"}
PLOTLY_TEXT_KEYWORDS = {
    "name",
    "text",
    "title",
    "title_text",
    "hovertext",
    "annotation_text",
    "subtitle",
    "legendgrouptitle_text",
    "ticktext",
}
#: Expressions that carry a user's or a file's text: a vehicle, cycle or file ``.name``, or a table's name column.
USER_TEXT_KEYS = {"name", "vehicle", "points_label", "label"}


def _user_text(node: ast.AST) -> bool:
    if isinstance(node, ast.Attribute) and node.attr == "name":
        return True
    return (
        isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) and node.slice.value in USER_TEXT_KEYS
    )


def _unescaped_user_text(node: ast.AST):
    """The parts of a chart string that format in user text without ``text.chart`` (an escaped call is a leaf)."""
    if _user_text(node):
        yield node
    elif isinstance(node, ast.JoinedStr):
        for value in node.values:
            if isinstance(value, ast.FormattedValue):
                yield from _unescaped_user_text(value.value)
    elif isinstance(node, ast.BinOp):
        yield from _unescaped_user_text(node.left)
        yield from _unescaped_user_text(node.right)
    elif isinstance(node, ast.IfExp):
        yield from _unescaped_user_text(node.body)
        yield from _unescaped_user_text(node.orelse)
    elif isinstance(node, (ast.List, ast.Tuple)):
        for element in node.elts:
            yield from _unescaped_user_text(element)
    elif isinstance(node, (ast.ListComp, ast.GeneratorExp)):
        yield from _unescaped_user_text(node.elt)
        if not (isinstance(node.elt, ast.Call) and _call_name(node.elt) == "chart"):  # [n for n in df["name"]]
            for generator in node.generators:
                yield from _unescaped_user_text(generator.iter)


def _chart_arguments(tree: ast.AST):
    """(call, argument) for every argument of a figure builder and every text keyword of a Plotly call."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        builder = (
            isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and func.value.id in FIGURE_BUILDERS
        ) or (isinstance(func, ast.Name) and func.id == "style")
        if builder:
            yield from ((node, arg) for arg in node.args)
            yield from ((node, kw.value) for kw in node.keywords)
            continue
        plotly = isinstance(func, ast.Attribute) and (
            (isinstance(func.value, ast.Name) and func.value.id == "go") or func.attr in PLOTLY_METHODS
        )
        if plotly:
            yield from ((node, kw.value) for kw in node.keywords if kw.arg in PLOTLY_TEXT_KEYWORDS)


CHART_SOURCES = sorted({*SOURCES, *(ROOT / "ui").glob("*/*.py")})


@pytest.mark.parametrize("path", CHART_SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_chart_text_escapes_the_user_text_it_formats_in(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = [
        f"{path.relative_to(ROOT)}:{call.lineno}: {ast.unparse(part)[:100]}"
        for call, arg in _chart_arguments(tree)
        for part in _unescaped_user_text(arg)
    ]
    assert not bad, "format user text into chart titles, names and labels through ui.text.chart():\n" + "\n".join(bad)


def test_the_chart_lint_catches_unescaped_titles_and_legends():
    """The patterns the adversarial review found (a title, a legend from a table, a hover text) fail the rule."""
    for source in [
        'figures.learn_net_line(line, f"The EPA net Willans line: {vehicle.name}")',
        'style(fig, f"Where the data leave ME and RF: {result.vehicle.name}")',
        'uf.prediction_intervals(rows, "Predicted: " + vehicle.name)',
        'go.Scatter(x=x, y=y, name=line["name"])',
        'go.Scatter(x=x, y=y, text=[n for n in part["name"]])',
        'fig.update_layout(title=f"{cycle.name}")',
    ]:
        assert list(_unescaped_user_text_in(source)), source
    for source in [
        'figures.learn_net_line(line, f"The EPA net Willans line: {text.chart(vehicle.name)}")',
        'go.Scatter(x=x, y=y, name=text.chart(line["name"]), legendgroup=line["name"])',
        'go.Scatter(x=x, y=y, text=[text.chart(n) for n in part["name"]])',
        "cycle_from_csv(data, name=upload.name)",
    ]:
        assert not list(_unescaped_user_text_in(source)), source


def _unescaped_user_text_in(source: str):
    for _call, arg in _chart_arguments(ast.parse(source)):
        yield from _unescaped_user_text(arg)
