"""The one error type users see: a message naming the file, the place and the problem; and
:func:`printable`, what any text from a file goes through before it reaches a terminal."""

from __future__ import annotations

import re

# C0 and C1 control characters (ESC starts the sequences that retitle or clear a terminal),
# DEL, and the bidirectional overrides that reorder what a line shows
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
# numpy 2's repr of its scalars, np.float64(1.5): a message shows the number
_NUMPY_REPR = re.compile(r"\bnp\.(?:float|int|uint|bool|complex|str)_?\d*\(([^()]*)\)")


def printable(text: str) -> str:
    """``text`` with control characters written as escapes (``\\x1b``), as HTML reports
    escape markup: a callsign or a file name cannot drive the terminal it is printed on."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}" if ord(m.group()) < 256
                        else f"\\u{ord(m.group()):04x}", text)


class InputError(Exception):
    """Bad input: the CLI prints ``str(error)`` on one line and exits with status 2.

    ``source`` is the file (or stream) and ``where`` the place in it (``line 12``,
    ``column 'altitude'``, ``byte 4096``), so the message always reads
    ``FILE:WHERE: PROBLEM``.
    """

    def __init__(self, problem: str, source: str | None = None, where: str | None = None):
        self.problem = problem
        self.source = source
        self.where = where
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = [p for p in (self.source, self.where) if p]
        prefix = ":".join(str(p) for p in parts)
        text = f"{prefix}: {self.problem}" if prefix else self.problem
        return printable(_NUMPY_REPR.sub(r"\1", " ".join(text.split())))


class NoApproachError(InputError):
    """A track that approaches no runway (exit status 2, with the reason)."""
