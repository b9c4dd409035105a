"""Users' own STL specifications, evaluated through rtamt (the reference STL engine).

A ``[[stl]]`` entry of a specification file holds a formula in rtamt's syntax over the
trace's signals, with parameters written ``{name}`` (substituted with their SI values).
rtamt's discrete-time monitor needs uniform sampling, so the samples are interpolated onto
a uniform grid at the median sampling period (time operators' bounds are then in seconds).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import re
import warnings

import numpy as np

from . import signals as S
from .errors import InputError
from .verdict import SATISFIED, UNKNOWN, VIOLATED, Verdict, parameter_missing
from .spec import StlSpec
from .trace import Trace

_PLACEHOLDER = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")
_ANY_BRACES = re.compile(r"\{([^{}]*)\}")
# an approach lasts minutes: a time bound beyond an hour is a mistake, and rtamt's discrete-time
# operators cost more than linearly in the bound's samples (always[0:10000] over 500 samples:
# 1.5 s, ten times the bound: minutes), so bounds are refused past these
MAX_HORIZON_S = 3600.0
MAX_HORIZON_SAMPLES = 10_000
_TIME_UNITS = {"": 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "ps": 1e-12}


@contextlib.contextmanager
def _rtamt_quiet():
    """rtamt reports through the root logger (``logging.warning``), which would configure
    logging and print on stderr; while it works, the root logger has a handler that drops it."""
    root, sink = logging.getLogger(), logging.NullHandler()
    root.addHandler(sink)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        root.removeHandler(sink)


def check_formula(spec: StlSpec, params: dict, where: str, place: str) -> None:
    """Refuse, when the file is loaded, what would only fail (or run for minutes) when a flight
    is judged: ``{name}`` that is not a parameter of the file, a name that is neither a signal
    nor rtamt syntax, what rtamt cannot parse, and time bounds beyond :data:`MAX_HORIZON_S`."""
    import rtamt
    from antlr4 import InputStream
    from rtamt.antlr.parser.stl.LtlLexer import LtlLexer  # the lexer rtamt's STL parser uses

    for inner in _ANY_BRACES.findall(spec.formula):
        if not _PLACEHOLDER.fullmatch("{" + inner + "}"):
            raise InputError(f"{{{inner}}} is not a parameter placeholder ({{name}})", where, place)
        if inner not in params:
            raise InputError(f"{{{inner}}} names no parameter of the file (parameters: {', '.join(params)})",
                             where, place)
    # for parsing, a parameter without a value (V_so) stands as 1.0
    text = _PLACEHOLDER.sub(lambda m: repr(params[m.group(1)].value if params[m.group(1)].value is not None
                                           else 1.0), spec.formula)
    lexer = LtlLexer(InputStream(text))
    lexer.removeErrorListeners()
    used = []
    for token in lexer.getAllTokens():
        if token.type == LtlLexer.Identifier and token.text not in used:
            used.append(token.text)
    for name in used:
        if not S.known(name):
            hint = f" (a parameter is written {{{name}}})" if name in params else ""
            raise InputError(f"STL formula names {name!r}, which is not a signal{hint}; signals: "
                             f"{', '.join(S.SCHEMA)}", where, place)
    mon = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in used:
        mon.declare_var(name, "float")
    mon.spec = text
    try:
        with _rtamt_quiet():
            mon.parse()
    except Exception as exc:  # rtamt's and antlr's own exception types
        raise InputError(f"rtamt cannot parse the formula: {' '.join(str(exc).split())}", where, place) from None
    horizon = _horizon_s(mon)
    if horizon > MAX_HORIZON_S:
        raise InputError(f"a time bound of {horizon:g} s: longer than an hour, more than any approach lasts "
                         f"(at most {MAX_HORIZON_S:g} s)", where, place)


def _horizon_s(mon) -> float:
    """The largest time bound (s) of a parsed formula's temporal operators, 0 without any."""
    largest, stack = 0.0, list(mon.ast.specs)
    while stack:
        node = stack.pop()
        for end, end_unit in ((getattr(node, "begin", None), getattr(node, "begin_unit", "")),
                              (getattr(node, "end", None), getattr(node, "end_unit", ""))):
            if end is not None:
                largest = max(largest, float(end) * _TIME_UNITS.get(end_unit or "", 1.0))
        stack.extend(getattr(node, "children", []))
    return largest


@functools.lru_cache(maxsize=64)
def _parsed(spec_id: str, text: str, variables: tuple[str, ...]):
    """rtamt's monitor of ``text`` over ``variables``, parsed once per process and reused for
    every approach: parsing is antlr's and costs milliseconds, the evaluation of a short window
    less. rtamt's offline monitor keeps no state between ``evaluate`` calls, and a new
    ``set_sampling_period`` applies to the next one (tests/test_stl.py holds both); the
    caller sets the period before each evaluation. Returns the monitor and its horizon (s)."""
    import rtamt  # the reference engine; imported here so that plain checks start fast

    mon = rtamt.StlDiscreteTimeOfflineSpecification()
    mon.name = spec_id
    for c in variables:
        mon.declare_var(c, "float")
    mon.spec = text
    mon.parse()
    return mon, _horizon_s(mon)


def substitute(formula: str, values: dict[str, float], where: str) -> str:
    def repl(m):
        name = m.group(1)
        if name not in values:
            raise KeyError(name)
        return repr(float(values[name]))
    try:
        return _PLACEHOLDER.sub(repl, formula)
    except KeyError as exc:
        raise InputError(f"STL formula uses parameter {{{exc.args[0]}}} that has no value", where) from None


def evaluate_stl(spec: StlSpec, trace: Trace, values: dict[str, float], where: str,
                 unavailable: dict[str, str] | None = None, gap_after: np.ndarray | None = None,
                 h_uncertainty: float = 0.0) -> Verdict:
    """rtamt's robustness at the first sample.  Gaps (``gap_after``) and missing values can
    hide a violation: then only a violation is decided.  A formula over h is also evaluated
    with h at both ends of the altitude datum's ± ``h_uncertainty``; it is decided only when
    the three evaluations agree (a sensitivity check, not a proof for formulas that are not
    monotone in h)."""
    unavailable = unavailable or {}
    needed_params = set(_PLACEHOLDER.findall(spec.formula))
    blockers = [unavailable[p] for p in sorted(needed_params) if p in unavailable]
    missing = sorted(p for p in needed_params if p not in values and p not in unavailable)
    if missing:
        blockers.append(parameter_missing(missing))
    if blockers:
        return Verdict(spec.id, spec.name, spec.formula, UNKNOWN, None, reason="; ".join(blockers))
    text = substitute(spec.formula, values, where)
    numeric = [c for c in trace.data.columns if c != S.TIME and np.issubdtype(trace.data[c].dtype, np.number)]
    used = [c for c in numeric if re.search(rf"\b{re.escape(c)}\b", text)]
    blocked = [unavailable[c] for c in used if c in unavailable]
    if blocked:
        return Verdict(spec.id, spec.name, spec.formula, UNKNOWN, None, reason="; ".join(blocked))
    t = trace.t
    if len(t) < 2:
        return Verdict(spec.id, spec.name, spec.formula, UNKNOWN, None, reason="fewer than two samples")
    cols = {c: trace[c] for c in used}
    good = np.all([np.isfinite(v) for v in cols.values()], axis=0) if cols else np.ones(len(t), bool)
    period = float(np.median(np.diff(t[good]))) if good.sum() > 1 else 1.0
    period = max(period, 1e-3)
    grid = t[good][0] + np.arange(int(math.floor((t[good][-1] - t[good][0]) / period)) + 1) * period
    shifts = [0.0]
    if S.H in used and h_uncertainty > 0:
        shifts += [-h_uncertainty, h_uncertainty]  # the datum's two extremes
    try:
        with _rtamt_quiet():
            mon, horizon = _parsed(spec.id, text, tuple(used))
            if horizon / period > MAX_HORIZON_SAMPLES:
                raise InputError(f"STL specification {spec.id}: a time bound of {horizon:g} s is "
                                 f"{horizon / period:.0f} samples at the data's {period:g}-s period; at most "
                                 f"{MAX_HORIZON_SAMPLES} are evaluated (rtamt's cost grows faster than the bound)",
                                 where)
            mon.set_sampling_period(period, "s", 0.5)
            values_at = []
            for shift in shifts:
                dataset = {"time": (grid - grid[0]).tolist()}
                for c in used:
                    dataset[c] = (np.interp(grid, t[good], cols[c][good]) + (shift if c == S.H else 0.0)).tolist()
                rob = mon.evaluate(dataset)
                values_at.append(float(rob[0][1]) if rob else float("nan"))
    except InputError:
        raise
    except Exception as exc:  # rtamt raises its own and antlr errors: report them as input errors
        raise InputError(f"STL specification {spec.id}: {type(exc).__name__}: {exc}", where) from None
    value, lower, upper = values_at[0], min(values_at), max(values_at)
    incomplete = (not good.all()) or (gap_after is not None and gap_after.any())
    if upper < 0:
        status = VIOLATED
    elif lower > 0 and not incomplete:
        status = SATISFIED
    else:
        status = UNKNOWN
    reason = ""
    if status == UNKNOWN:
        if len(shifts) > 1 and lower <= 0 <= upper and lower != upper:
            reason = (f"the verdict changes within the altitude datum's uncertainty (±{h_uncertainty:.1f} m on h: "
                      f"robustness {lower:+.2f} … {upper:+.2f})")
        elif incomplete:
            reason = "gaps or missing values in the data"
        else:
            reason = "robustness exactly 0 (on the boundary)"
    return Verdict(spec.id, spec.name, spec.formula, status, value, lower, upper, reason=reason)
