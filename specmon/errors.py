"""The one error type users see: a message naming the file, the place and the problem."""

from __future__ import annotations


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
        return " ".join(text.split())


class NoApproachError(InputError):
    """A track that approaches no runway (exit status 2, with the reason)."""
