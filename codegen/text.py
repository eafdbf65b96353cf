"""The one place where free text becomes generated text.

A robot table's `source`, its file name and any other text that did not come from this
project may come from a stranger. Everything that reaches a generated file as prose
(docstrings, comments) or as a string literal passes through these functions, so that no
text can end a comment or a string early, splice lines, or hide characters:

- `visible`: one line of visible characters. Control, format (bidirectional overrides,
  zero-width characters), surrogate, private-use and unassigned characters, line and
  paragraph separators, tabs and newlines become spaces.
- `clean`: `visible`, with runs of spaces made one and the ends stripped.
- `paragraph`: `clean`, capped and wrapped into lines (textwrap on short text only).
- `python_doc`: a line inside a triple-quoted Python docstring: backslashes escaped, and
  double quotes wherever they could form a closing triple quote, so the literal cannot
  close and reads back as the visible text.
- `c_comment`: a line inside a C block comment: backslashes become slashes (no line
  splice), and `*/`, `/*` and the trigraph lead `??` are broken by a space.
- `c_string`: a C string literal: printable ASCII as is, `"`, `\\` and `?` escaped
  (no trigraphs), every other byte of the UTF-8 text as a three-digit octal escape.
- `python_string`: a Python string literal (`repr`, which escapes everything needed).
- `html`: text of an HTML element or attribute value (`visible`, then `&<>"'` escaped).
"""

from __future__ import annotations

import html as _html
import re
import textwrap
import unicodedata

# Longest free text carried into a generated file (characters, after `clean`).
MAX_TEXT = 2000

_SPACES = re.compile(r"\s+")
_QUOTES = re.compile(r'"(?=")|(?<=")"|^"|"$')


def _visible(ch: str) -> str:
    category = unicodedata.category(ch)
    # C*: control, format (bidi, zero-width), surrogate, private use, unassigned;
    # Zl, Zp: line and paragraph separators; other Z* spaces read as a space.
    return " " if category[0] in "CZ" else ch


def visible(text: str) -> str:
    """`text` as one line of visible characters, each hidden one a space."""
    return "".join(map(_visible, str(text)))


def clean(text: str) -> str:
    """`visible(text)` with single spaces and no spaces at the ends."""
    return _SPACES.sub(" ", visible(text)).strip()


def paragraph(text: str, width: int = 88, limit: int = MAX_TEXT) -> list[str]:
    """`text` cleaned, cut to `limit` characters (marked by an ellipsis) and wrapped
    to `width`."""
    line = clean(str(text)[:4 * limit])          # a prefix suffices: the result is cut
    if len(line) > limit:
        line = line[:limit - 1] + "…"
    return textwrap.wrap(line, width) or [""]


def python_doc(line: str) -> str:
    """A line of a triple-quoted Python docstring: reads back as `visible(line)`.
    Every backslash is escaped, and every double quote that could be part of a closing
    triple quote (next to another one, or at either end of the line)."""
    return _QUOTES.sub(r'\\"', visible(line).replace("\\", "\\\\"))


def c_comment(line: str) -> str:
    """A line of a C block comment that cannot end it or splice the next line."""
    out = visible(line).replace("\\", "/")
    while True:
        broken = out.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
        if broken == out:
            return out
        out = broken


def c_string(text: str) -> str:
    """A C99 string literal whose value is the UTF-8 bytes of `text`."""
    parts = []
    for byte in str(text).encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\?':
            parts.append("\\" + ch)
        elif 0x20 <= byte < 0x7F:
            parts.append(ch)
        else:
            parts.append(f"\\{byte:03o}")
    return '"' + "".join(parts) + '"'


def python_string(text: str) -> str:
    """A Python string literal whose value is `text`."""
    return repr(str(text))


def html(text: str) -> str:
    """HTML text or a quoted attribute value that reads as `visible(text)`."""
    return _html.escape(visible(text), quote=True)
