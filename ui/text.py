"""Showing user- and file-supplied text safely: one rule for every page and every export.

Anything that came from a link, an upload or a form (vehicle and cycle ids, file names, CSV cells and
headers, JSON keys and values, tuning names, custom vehicle names, and error messages that quote them)
is text, never markup. Each sink has its helper:

- ``plain`` for Streamlit Markdown (``st.markdown``, ``st.info``, ``st.caption``, headings, labels ...),
- ``chart`` for Plotly text (titles, tick labels, legend names), which Plotly reads as a subset of HTML,
- ``html`` for the HTML report,
- ``csv_cell`` for CSV cells and headers (a spreadsheet must not read them as formulas),
- ``file_name`` for download and ZIP entry names.

All of them first ``clean`` the text: no NUL or other control characters, no bidirectional or
zero-width format characters (which can make a name read differently from what it is), whitespace
runs collapsed to one space, and the length bounded.
"""

from __future__ import annotations

import html as _html
import re
import unicodedata

#: Longest user-supplied text shown in one place (an error quoting a 12-cell CSV header fits; a 5,000-character name does not).
MAX_LENGTH = 1000
#: Format characters kept: the zero-width (non-)joiners that some scripts and emoji need.
_KEPT_FORMAT = {"\u200c", "\u200d"}
#: Characters that start Markdown or HTML anywhere in a line: backslash, code, emphasis, links and images,
#: HTML tags and entities, math, strikethrough, table cells, and Streamlit's :color[...] directives. An underscore
#: inside a word (offset_w) cannot start emphasis in CommonMark, so it stays as it is.
_MARKDOWN_ANYWHERE = re.compile(r"([\\`*\[\]<>&$~|]|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9]))")
#: Autolinks: GFM turns http://x, www.x.y and a@b.c into links without any brackets, and it finds the www and
#: e-mail forms in the parsed text, after backslash escapes are resolved. An invisible WORD JOINER (U+2060)
#: before the ':' of '://', between 'www' and '.', and before '@' breaks each pattern and shows nothing.
_AUTOLINK = re.compile(r":(?=//)|(?<=www)(?=\.)|@", re.IGNORECASE)
WORD_JOINER = "\u2060"
#: A ':' before a letter would start a directive (Streamlit's :red[...] and :material/icon:, remark-directive's
#: bare :name): backslash-escaped.
_DIRECTIVE = re.compile(r":(?=[A-Za-z])")
#: Markup that only starts a line: headings, quotes, lists, rules, setext underlines, ordered lists ("1." "1)").
_LINE_START = re.compile(r"^([#>+\-=])")
_ORDERED_LIST = re.compile(r"^(\d+)([.)])")
_WHITESPACE = re.compile(r"\s+")
#: CSV cells a spreadsheet would read as a formula (OWASP "CSV injection").
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")
#: A plain signed number (with an optional percent sign) is left as it is: "-0.5", "+1.25 %".
_SIGNED_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?( ?%)?")
_UNSAFE_FILE_CHARS = re.compile(r"[^A-Za-z0-9._-]+")


def _drop(ch: str) -> bool:
    category = unicodedata.category(ch)
    if category == "Cf":  # bidi marks and overrides (U+200E/F, U+202A-E, U+2066-9), zero-width space, BOM, ...
        return ch not in _KEPT_FORMAT
    return category in ("Cc", "Cs", "Co", "Cn") and not ch.isspace()  # NUL, C0/C1 controls, surrogates, unassigned


def clean(value, max_length: int = MAX_LENGTH) -> str:
    """``value`` as one line of ordinary text: no control or format characters, at most ``max_length`` characters."""
    text = value if isinstance(value, str) else str(value)
    if len(text) > 8 * max_length:  # the work below is linear, but bound it before doing it
        text = text[: 8 * max_length]
    text = "".join(" " if ch.isspace() else ch for ch in text if not _drop(ch))
    text = _WHITESPACE.sub(" ", text).strip()
    if len(text) > max_length:
        text = text[: max_length - 1].rstrip() + "…"
    return text


def plain(value, max_length: int = MAX_LENGTH) -> str:
    """``value`` shown literally by Streamlit's Markdown: every character that could start markup is
    backslash-escaped (CommonMark drops the backslash), the rest is left alone so messages read as written."""
    text = _MARKDOWN_ANYWHERE.sub(r"\\\1", clean(value, max_length))
    text = _DIRECTIVE.sub(r"\\:", text)
    text = _AUTOLINK.sub(lambda m: WORD_JOINER + m.group(0), text)
    text = _LINE_START.sub(r"\\\1", text)
    return _ORDERED_LIST.sub(r"\1\\\2", text)


def chart(value, max_length: int = MAX_LENGTH) -> str:
    """``value`` shown literally in Plotly text (titles, ticks, legends): HTML-escaped, so no tag is read."""
    return _html.escape(clean(value, max_length), quote=False)


def html(value, max_length: int = MAX_LENGTH) -> str:
    """``value`` as text in an HTML document (the report)."""
    return _html.escape(clean(value, max_length), quote=True)


def csv_cell(value):
    """A CSV cell or header that a spreadsheet reads as text, not as a formula; non-strings pass unchanged.

    A string starting with ``= + - @``, a tab or a line break gets a leading apostrophe (OWASP's advice),
    unless it is a plain signed number such as ``-0.5`` or ``+1.25 %``.
    """
    if not isinstance(value, str) or not value.startswith(_FORMULA_START):
        return value
    if _SIGNED_NUMBER.fullmatch(value):
        return value
    return "'" + value


def file_name(value, max_length: int = 120) -> str:
    """A download or ZIP entry name: letters, digits, ``.``, ``_`` and ``-`` only, no leading dot, bounded."""
    name = _UNSAFE_FILE_CHARS.sub("-", clean(value, 4 * max_length)).lstrip(".-") or "file"
    return name[:max_length]
