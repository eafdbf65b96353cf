"""The one error type for bad robot tables and expressions.

A `TableError` renders as a single line naming the file, the link (1-based) and the
field, and what was expected; the CLI prints it and exits with status 2. What a table
puts into a message (a key, a name) may hold newlines, terminal escapes or megabytes:
`one_line` escapes and caps it.
"""

from __future__ import annotations

import sys
import warnings
from types import FrameType

MAX_MESSAGE = 800          # characters of a message shown; the rest is counted
MAX_FIELD = 80             # of a field's name in it (an unknown key may be any string)


def one_line(text: object, limit: int = MAX_MESSAGE) -> str:
    """`text` on one line: characters that do not print (newlines, tabs, ESC, BEL, the
    bidirectional controls, U+2028) as Python escapes, and at most `limit` characters."""
    raw = str(text)
    out = "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in raw[:limit])
    if len(out) > limit or len(raw) > limit:
        out = f"{out[:limit]}... ({len(raw)} characters in all)"
    return out


def location(file: str | None, link: int | None, field: str | None) -> str:
    """"file: link 2, field 'mass'": where in a table something is."""
    parts = [file] if file else []
    where = []
    if link is not None:
        where.append(f"link {link}")
    if field:
        where.append(f"field '{one_line(field, MAX_FIELD)}'")
    if where:
        parts.append(", ".join(where))
    return ": ".join(parts)


def warn(message: str, category: type[Warning]) -> None:
    """warnings.warn attributed to the first caller outside eomgen (numpy's and the
    toolbox's convention): Python's echo of the source line then shows the user's line,
    not ours, and the warning filters see the user's module."""
    frame: FrameType | None = sys._getframe(1)
    level = 2                                  # stacklevel 2: the caller of warn
    while frame is not None and str(frame.f_globals.get("__name__", "")).split(".")[0] == "eomgen":
        level, frame = level + 1, frame.f_back
    warnings.warn(message, category, stacklevel=level)


class ReplacedWarning(UserWarning):
    """A regeneration replaces a module that was generated from another source."""


class TableWarning(UserWarning):
    """A table value that is suspicious but kept; rendered like a TableError."""


class TableError(ValueError):
    """A robot table (or an expression inside it) is not valid."""

    def __init__(self, message: str, *, file: str | None = None,
                 link: int | None = None, field: str | None = None):
        self.file = file
        self.link = link
        self.field = field
        self.message = message
        super().__init__(self._render())

    def _render(self) -> str:
        # "file: link 2, field 'mass': expected ..."
        where = location(self.file, self.link, self.field)
        return one_line(f"{where}: {self.message}" if where else self.message)

    def located(self, *, file: str | None = None, link: int | None = None,
                field: str | None = None) -> "TableError":
        """The same error with missing location parts filled in."""
        return TableError(self.message, file=self.file or file,
                          link=self.link if self.link is not None else link,
                          field=self.field or field)
