"""The ``specmon`` command: one sub-command module per command.

This package is the one place that wires sources (adapters, the simulator) to monitors and
reports.  Each module exposes ``add_parser(subparsers)`` and ``run(args) -> int``; heavy
packages (JSBSim, OpenCV, Dask, matplotlib) are imported inside ``run`` only, so that
``specmon check`` starts fast.

Exit status: 0 nothing violated (unknowns are listed), 1 a specification was violated,
2 bad input or usage (one line on stderr naming the file, the place and the problem),
3 an internal error (a bug: please report it with the ``--debug`` traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from .. import __version__
from ..errors import InputError, printable

COMMANDS = ("check", "stats", "runways", "specs", "live", "sim", "falsify")

DESCRIPTION = """\
Check aircraft final approaches against the five final-approach specifications of
Shoouri et al. (signal temporal logic): offline on flight logs, live on a MAVLink link
or an ADS-B feed, and on a bundled JSBSim autoland with a camera-based pose estimator.
"""

EPILOG = """\
examples:
  specmon check flights/AFR26TR_20211007.csv --aircraft A320
  specmon check flights/ --html fleet.html           # many flights, one summary row each
  specmon check 'data/day=*/*.parquet' --results res/ # a dataset: one row per approach, resumable
  specmon stats res/ --html stats.html                # unstable rates with intervals, plots
  specmon runways KARB
  specmon specs                                       # the specifications and their parameters
  specmon live udp:127.0.0.1:14550 --runway KARB/06
  specmon sim --dy 5 --dh -3 --out run.csv

exit status: 0 nothing violated, 1 a specification violated, 2 bad input or usage, 3 internal error
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # usage errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="specmon", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"specmon {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of internal errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"specmon.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"specmon.cli.{name}":
                continue  # a command not built yet
            raise
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    return parser


# numpy's floating-point warnings: the NaN and infinite values they announce are unknown
# values to the monitors (and reported as such), not news for the terminal
_NUMPY_NOISE = r"(invalid value|divide by zero|overflow|underflow) encountered|Mean of empty slice|All-NaN slice"


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Any other warning: one line on stderr, as errors are (not Python's two lines)."""
    text = printable(" ".join(str(message).split()))
    print(f"specmon: warning: {category.__name__}: {text}", file=file or sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_NUMPY_NOISE, category=RuntimeWarning)
        for developers_only in (DeprecationWarning, PendingDeprecationWarning, ImportWarning):
            warnings.filterwarnings("ignore", category=developers_only)  # libraries' news for their users' code
        warnings.showwarning = _one_line_warning
        return _run(args)


def _run(args) -> int:
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"specmon: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("specmon: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # a bug: one line unless --debug
        if args.debug:
            raise
        msg = printable(" ".join(str(exc).split()))
        print(f"specmon: internal error: {type(exc).__name__}: {msg} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
