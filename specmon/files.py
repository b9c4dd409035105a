"""The small text files a user writes for specmon (specification, runway, column mapping):
read whole, only when they are regular files of a sensible size, as UTF-8 TOML, with every
failure one :class:`~specmon.errors.InputError` naming the file and the place.

A pipe or a device given as such a file would block or never end (``--spec /dev/stdin``
waits for a writer, ``/dev/zero`` has no end): they are refused before anything is read.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

from .errors import InputError

MAX_BYTES = 1 << 20  # 1 MiB: the bundled specification files are 4 kB


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of the regular file ``path`` (``what`` names it in errors)."""
    source = str(path)
    try:
        info = os.stat(source)
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"is a directory, not a {what}", source)
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"not a regular file (a pipe, socket or device): a {what} must be a file", source)
    if info.st_size > MAX_BYTES:
        raise InputError(f"{info.st_size} bytes: a {what} is at most {MAX_BYTES // 1024} KiB", source)
    try:
        data = Path(source).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the {what}: {exc.strerror or exc}", source) from None
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte {exc.start}: 0x{data[exc.start]:02x})", source,
                         f"line {line}") from None


def parse_toml(text: str, source: str, what: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a valid TOML {what}: {exc}", source) from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise InputError(f"nested too deeply for a {what}", source) from None


def load_toml(path: str | Path, what: str) -> dict:
    return parse_toml(read_text(path, what), str(path), what)
