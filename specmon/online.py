"""Online evaluation: the specifications judged sample by sample, as the approach is flown.

``OnlineMonitor(spec, values).update(sample)`` returns, after every sample, a robustness
interval [lower, upper] for Φ and each Φi and a verdict that is final as soon as it is
decided; ``finish(open_end)`` returns exactly what :func:`specmon.monitor.evaluate` returns on
the same samples.  The semantics are the offline monitor's (its docstring):

* Φ = (Φ1 ∧ … ∧ Φ5) U (h ≤ h_f) with rtamt's discrete-time until,
  ρ = max_k min(ψ_k, min_{j<k} φ_j).  Online this is a running prefix minimum P of φ and a
  running best value B, O(1) per sample — the unbounded until, which rtamt's online monitor
  refuses, monitored exactly.
* Each Φi is "always Φi" over the judged samples (those before h ≤ h_f is first met): a
  running minimum U.  Until the window ends its interval is [−∞, U] (a later sample may still
  break it); at the end [U, U], or [−∞, U] if a sample or a gap in it was unknown.
* Unknown samples (NaN, None, a missing key, the phantom sample of a gap) give Φ's until
  three tracks: the lower bound with unknowns at −∞, the upper bound with unknowns at +∞,
  and the value over the known samples only; until the first unknown it keeps one track.
  The altitude datum's ± uncertainty widens the margins of the bounds on h, as offline.
* While the trace runs its future is unknown, so the running interval is the offline one of
  the samples so far with an open end: for Φ [B_lower, max(B_upper, P_upper)].  Lower bounds
  never decrease and upper bounds never increase (a later candidate min(ψ, P) is at most P),
  so a verdict, once satisfied (lower > 0) or violated (upper < 0), is final; each is
  announced once, in ``OnlineStatus.changes``.

Speed: the per-sample work is compiled, once per monitor, into one plain-Python function
(the folded bound expressions and the until updates inlined, state in closure cells),
because numpy's per-call overhead on single floats (~1 µs an operation) is far above the
few µs a sample that the live monitors can afford; ``bench/bench_online.py`` measures it.
Min/max are written NaN-propagating by hand to match ``np.minimum`` exactly, and functions
(tand, sqrt, ...) call the same numpy functions as the offline evaluator, so the two give
bit-identical margins.  Each operator has its emitter (:class:`_KernelSource`) and the state
its spelled-out names (:data:`ITEM_STATE`, :data:`GLOBAL_STATE`), so the generated code reads
as the semantics above; :mod:`specmon.online_reference` is the same kernel as plain Python,
and the tests require the two to agree after every sample (``kernel="reference"``).
"""

from __future__ import annotations

import ast
import copy
import functools
import math
import operator
import re
from dataclasses import dataclass
from typing import Mapping, NamedTuple

import numpy as np

from . import signals as S
from .monitor import spec_margins
from .spec import _FUNCTIONS, BoundExpression, BoundSpec, Spec
from .verdict import (SATISFIED, UNKNOWN, VIOLATED, Interval, PerSample, Verdict, blockers, parameter_missing,
                      settle_conjunction, status_of, unknown_reasons)

INF = math.inf
NAN = math.nan


@dataclass(frozen=True)
class Change:
    """A verdict that was decided at a sample: which specification, when, where, by how much."""

    id: str
    name: str
    status: str  # satisfied | violated
    t: float
    x: float
    h: float
    robustness: float  # the bound that decided it: lower (> 0) if satisfied, upper (< 0) if violated
    margin: float  # the specification's margin at this sample


class OnlineStatus(NamedTuple):
    """The monitor's answer after one sample.  ``ids[i]`` has interval ``bounds[2i:2i+2]``."""

    ids: tuple[str, ...]
    bounds: tuple[float, ...]  # lower0, upper0, lower1, upper1, ... (Φ first)
    changes: tuple[Change, ...]
    undecidable: frozenset  # ids that cannot be decided online (their signal is unavailable)

    def interval(self, spec_id: str) -> tuple[float, float]:
        i = self.ids.index(spec_id)
        return self.bounds[2 * i], self.bounds[2 * i + 1]

    def status(self, spec_id: str) -> str:
        if spec_id in self.undecidable:
            return UNKNOWN
        return status_of(*self.interval(spec_id))

    @property
    def lower(self) -> dict[str, float]:
        return {k: self.bounds[2 * i] for i, k in enumerate(self.ids)}

    @property
    def upper(self) -> dict[str, float]:
        return {k: self.bounds[2 * i + 1] for i, k in enumerate(self.ids)}

    @property
    def statuses(self) -> dict[str, str]:
        return {k: self.status(k) for k in self.ids}


# ------------------------------------------------------------------------------------------
# compiling the folded expressions to plain Python


def _var(name: str) -> str:
    return f"s_{name}"


class _ToPython(ast.NodeTransformer):
    """Signals to local variables; functions, ** and non-constant / to numpy-exact helpers."""

    def visit_Name(self, node: ast.Name) -> ast.AST:
        return ast.Name(id=_var(node.id), ctx=ast.Load())

    def visit_Call(self, node: ast.Call) -> ast.AST:
        args = [self.visit(a) for a in node.args]
        if node.func.id == "abs":  # exact either way; the builtin is much faster
            return ast.Call(func=ast.Name(id="abs", ctx=ast.Load()), args=args, keywords=[])
        return ast.Call(func=ast.Name(id=f"_fn_{node.func.id}", ctx=ast.Load()), args=args, keywords=[])

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        left, right = self.visit(node.left), self.visit(node.right)
        if isinstance(node.op, ast.Pow):
            return ast.Call(func=ast.Name(id="_pow", ctx=ast.Load()), args=[left, right], keywords=[])
        if isinstance(node.op, ast.Div) and not (isinstance(right, ast.Constant) and right.value != 0):
            return ast.Call(func=ast.Name(id="_div", ctx=ast.Load()), args=[left, right], keywords=[])
        return ast.BinOp(left=left, op=node.op, right=right)


def _py(expr: BoundExpression) -> str:
    tree = _ToPython().visit(copy.deepcopy(expr.tree))
    return ast.unparse(ast.fix_missing_locations(tree))


def _pow(a, b):
    # the offline evaluator raises arrays to powers, where numpy has fast paths (square, sqrt)
    with np.errstate(all="ignore"):
        return float((np.array([a], dtype=float) ** b)[0])


def _div(a, b):
    with np.errstate(all="ignore"):
        return float(np.float64(a) / np.float64(b))


def _nan_min(dst: str, src: str) -> str:
    """``dst = np.minimum(dst, src)`` for floats: NaN propagates."""
    return f"if {src} != {src} or {src} < {dst}: {dst} = {src}"


@dataclass
class _Item:
    """One judged until: Φ or a Φi (specifications blocked from the start have none)."""

    id: str
    name: str
    formula: str
    spec: BoundSpec | None  # None for Φ
    decidable: bool = True


# --- the kernel's state, spelled out ---------------------------------------------------------------
# Per judged item i (Φ, then each Φi not blocked), as variables ``<name>_<i>`` of the compiled
# kernel and keys of its state; the until's tracks serve Φ, the running minimum the invariants.
ITEM_STATE = {
    "exact": "True",  # Φ: one track while every sample so far is known (never with a datum spread)
    "prefix": "INF",  # Φ: min of φ over the samples so far (the until's P)
    "best": "NINF",  # Φ: max over k of min(ψ_k, min_{j<k} φ_j) so far (the until's B)
    "prefix_low": "INF", "best_low": "NINF",  # Φ, unknown samples at −∞: the lower bound's track
    "prefix_high": "INF", "best_high": "NINF",  # Φ, unknown samples at +∞: the upper bound's track
    "prefix_known": "INF", "best_known": "NINF",  # Φ over the known samples only: the value
    "known": "0",  # Φ: how many samples were known
    "worst": "INF",  # Φi: min of its margin over the judged samples ("always")
    "unsure": "False",  # Φi: an unknown sample or a gap among the judged ones (lower bound −∞)
    "in_run": "False",  # a run of negative margins is open
    "run_t": "NAN", "run_x": "NAN", "run_worst": "NAN",  # its start (t, x) and its worst margin
    "first": "None",  # the first violation (t, x, h, margin)
    "runs": "[]",  # the closed runs (violation intervals)
    "lacking": "0",  # judged samples without a value
    "decided": "0",  # 0 undecided, +1 satisfied, -1 violated (announced once)
}
GLOBAL_STATE = {
    "samples": "0",  # samples taken
    "slow_samples": "0",  # of them, taken the slow way (a missing key or a non-number)
    "judging": "True",  # before ψ ≥ 0 is first met: the samples are judged
    "end": "0",  # the sample where ψ ≥ 0 was first met
    "prev_t": "NAN", "prev_x": "NAN",  # the last sample's t and x (where a run ends)
    "last_gap": "-1",  # the sample count at the last gap (one gap per interval)
    "undecided": "0",  # decidable items not decided yet
}


def _v(name: str, i: int) -> str:
    """The kernel variable of item ``i``'s state ``name``."""
    return f"{name}_{i}"


def _indent(lines: list[str], n: int = 1) -> list[str]:
    return ["    " * n + ln for ln in lines]


def _expr(e: BoundExpression) -> str:
    text = _py(e)
    return f"({text})"


class _KernelSource:
    """The Python source of one monitor's kernel, ``_factory(...) -> (update, gap, get_state)``.

    Each operator of the monitor has its emitter, and each emits straight-line code on the
    state above: the bounds' margins, Φ's conjunction, ψ, the until's tracks, the judging of
    the window's samples (invariants, runs, first violation), the running intervals and
    their decisions, and the phantom samples of a gap and of an unseen start.  :mod:`specmon.online_reference`
    is the same operators written as plain Python, which the tests hold the kernel to.
    """

    def __init__(self, mon: "OnlineMonitor"):
        self.mon = mon
        self.items = mon.items
        self.until = [it.spec is None for it in self.items]
        self.invariants = [i for i, u in enumerate(self.until) if not u]
        self.names: set[str] = {S.TIME, S.X, S.H}
        self.margin_of: list[str] = []  # the variable of each item's margin
        self.phi_spread = False
        self.sample_lines = self.margins() + self.conjunction() + self.psi()
        self.names_sorted = tuple(sorted(self.names))

    # --- a sample's margins ----------------------------------------------------------------
    def margins(self) -> list[str]:
        """Each specification's margin ``margin_j``: per bound min(s − lo, hi − s), then the
        minimum over its bounds, NaN propagating (as :func:`specmon.monitor.spec_margins`)."""
        values, lines = self.mon.values, []
        for j, sp in enumerate(self.mon.active):
            for k, b in enumerate(sp.bounds):
                lo = b.lower.bind(values) if b.lower is not None else None
                hi = b.upper.bind(values) if b.upper is not None else None
                self.names.add(b.signal)
                self.names.update(*(e.signals for e in (lo, hi) if e is not None))
                s, mb = _var(b.signal), (f"margin_{j}" if k == 0 else "bound_margin")
                if lo is not None and hi is not None:
                    lines += [f"{mb} = {s} - {_expr(lo)}", f"other = {_expr(hi)} - {s}", _nan_min(mb, "other")]
                elif lo is not None:
                    lines += [f"{mb} = {s} - {_expr(lo)}"]
                else:
                    lines += [f"{mb} = {_expr(hi)} - {s}"]
                if k:
                    lines.append(_nan_min(f"margin_{j}", "bound_margin"))
        return lines

    def conjunction(self) -> list[str]:
        """Φ's margin ``phi_margin``, the minimum of its conjuncts' (a blocked one is unknown at
        every sample); with a datum spread also at its two ends, ``phi_low`` and ``phi_high``."""
        f, lines = self.mon.spec.formula, []
        if f is not None:
            parts = []
            for cid in f.conjuncts:
                j = next((q for q, sp in enumerate(self.mon.active) if sp.id == cid), None)
                parts.append(f"margin_{j}" if j is not None else "NAN")
            lines.append(f"phi_margin = {parts[0] if parts else 'INF'}")
            lines += [_nan_min("phi_margin", v) for v in parts[1:]]
            self.margin_of.append("phi_margin")
            spreads = [self.mon.spread.get(cid, 0.0) for cid in f.conjuncts]
            self.phi_spread = any(spreads)
            if self.phi_spread:
                for name, sign in (("phi_low", "-"), ("phi_high", "+")):
                    terms = [f"{v} {sign} {sp!r}" if sp and v != "NAN" else v for v, sp in zip(parts, spreads)]
                    lines.append(f"{name} = {terms[0]}")
                    for tm in terms[1:]:
                        lines += [f"other = {tm}", _nan_min(name, "other")]
        self.margin_of += [f"margin_{j}" for j in range(len(self.mon.active))]
        return lines

    def psi(self) -> list[str]:
        """ψ, the until's right-hand side (ψ ≥ 0: the window ends): from the sample's ψ key,
        else h_f − h of the formula; −∞ without an until (the window is the whole trace)."""
        f, key = self.mon.spec.formula, self.mon.psi_key
        if f is None:
            return ["psi = NINF"]
        if key is not None:
            self.names.add(key)
            return [f"psi = {_var(key)} + 0.0"]
        up = f.upper.bind(self.mon.values)
        self.names.add(f.signal)
        self.names.update(up.signals)
        return [f"psi = {_expr(up)} - {_var(f.signal)}"]

    def read(self) -> list[str]:
        """The signals, by one C call (a KeyError or TypeError: the slow way, unknowns NaN);
        a non-number where only judging reads it must fail here, before any state changes."""
        reads = [", ".join(_var(nm) for nm in self.names_sorted) + " = _read(sample)"]
        used = set(re.findall(r"\bs_\w+", " ".join(self.sample_lines)))
        checks = [f"{_var(nm)} + 0.0" for nm in (S.TIME, S.X, S.H) if _var(nm) not in used]
        return (["try:"] + _indent(reads + self.sample_lines + checks)
                + ["except (KeyError, TypeError):"]
                + _indent(["sample = _clean(sample)", "slow_samples += 1"] + reads + self.sample_lines))

    # --- Φ's until ---------------------------------------------------------------------------
    @staticmethod
    def _step(prefix: str, best: str, margin: str, psi: str) -> list[str]:
        """One until step: best = max(best, min(ψ, prefix)); prefix = min(prefix, φ)."""
        return [f"candidate = {psi} if {psi} < {prefix} else {prefix}", f"if candidate > {best}: {best} = candidate",
                f"if {margin} < {prefix}: {prefix} = {margin}"]

    def _unknown_step(self, i: int, low: str, high: str, psi: str, psi_known: str) -> list[str]:
        """The lower and upper tracks for a sample whose φ or ψ is unknown (at −∞ and +∞)."""
        return ([f"low_margin = {low} if {low} == {low} else NINF", f"low_psi = {psi} if {psi_known} else NINF"]
                + self._step(_v("prefix_low", i), _v("best_low", i), "low_margin", "low_psi")
                + [f"high_margin = {high} if {high} == {high} else INF", f"high_psi = {psi} if {psi_known} else INF"]
                + self._step(_v("prefix_high", i), _v("best_high", i), "high_margin", "high_psi"))

    def _leave_exact(self, i: int) -> list[str]:
        """The first unknown: the one track becomes three (lower, upper, known-only)."""
        p, b = _v("prefix", i), _v("best", i)
        return [f"{_v('exact', i)} = False",
                f"{_v('prefix_low', i)} = {_v('prefix_high', i)} = {_v('prefix_known', i)} = {p}",
                f"{_v('best_low', i)} = {_v('best_high', i)} = {_v('best_known', i)} = {b}",
                f"{_v('known', i)} = samples"]

    def until_step(self, i: int) -> list[str]:
        m = self.margin_of[i]
        low, high = ("phi_low", "phi_high") if self.phi_spread else (m, m)
        known = (self._step(_v("prefix_low", i), _v("best_low", i), low, "psi")
                 + self._step(_v("prefix_high", i), _v("best_high", i), high, "psi")
                 + self._step(_v("prefix_known", i), _v("best_known", i), m, "psi") + [f"{_v('known', i)} += 1"])
        return ([f"if {_v('exact', i)}:"]
                + _indent([f"if {m} == {m} and psi_known:"])
                + _indent(self._step(_v("prefix", i), _v("best", i), m, "psi"), 2)
                + _indent(["else:"])
                + _indent(self._leave_exact(i) + self._unknown_step(i, low, high, "psi", "psi_known"), 2)
                + ["else:"]
                + _indent([f"if {m} == {m} and psi_known:"]) + _indent(known, 2)
                + _indent(["else:"]) + _indent(self._unknown_step(i, low, high, "psi", "psi_known"), 2))

    # --- judging the window's samples ------------------------------------------------------------
    def _close_run(self, i: int) -> str:
        return (f"if {_v('in_run', i)}: {_v('in_run', i)} = False; {_v('runs', i)}.append(({_v('run_t', i)}, prev_t, "
                f"{_v('run_x', i)}, prev_x, {_v('run_worst', i)}))")

    def judging(self) -> list[str]:
        """The samples before ψ ≥ 0 is first met: each item's runs of negative margins, first
        violation and unknown samples, each invariant's running minimum; the sample that meets
        ψ ≥ 0 ends the window and closes the open runs."""
        ended = ["judging = False", "end = samples"] + [self._close_run(i) for i in range(len(self.items))]
        if self.invariants:  # nothing judged: the invariants are unknown
            ended += ["if samples == 0:"] + _indent([f"{_v('unsure', i)} = True" for i in self.invariants])
        judged = []
        for i in range(len(self.items)):
            m, inv = self.margin_of[i], not self.until[i]
            keep = [f"if {m} < {_v('worst', i)}: {_v('worst', i)} = {m}"] if inv else []
            judged += [f"if {m} >= 0:"] + _indent([self._close_run(i)] + keep)
            judged += [f"elif {m} < 0:",
                       f"    if not {_v('in_run', i)}:",
                       f"        {_v('in_run', i)} = True; {_v('run_t', i)} = s_time; {_v('run_x', i)} = s_x; "
                       f"{_v('run_worst', i)} = {m}",
                       f"        if {_v('first', i)} is None: {_v('first', i)} = (s_time, s_x, s_h, {m})",
                       f"    elif {m} < {_v('run_worst', i)}: {_v('run_worst', i)} = {m}"] + _indent(keep)
            judged += ["else:", f"    {_v('lacking', i)} += 1", "    " + self._close_run(i)]
            judged += [f"    {_v('unsure', i)} = True"] if inv else []
        return (["if judging:", "    if psi >= 0:"] + _indent(ended, 2) + ["    else:"] + _indent(judged, 2)
                + ["samples += 1", "prev_t = s_time", "prev_x = s_x",
                   "_append((" + ", ".join(_var(nm) for nm in self.names_sorted) + ",))"])

    # --- the running intervals and their decisions ------------------------------------------------
    def _upper(self, i: int) -> str:
        sp = self.mon.spread[self.items[i].id]
        return f"{_v('worst', i)} + {sp!r}" if sp else _v("worst", i)

    def _lower(self, i: int) -> str:
        sp = self.mon.spread[self.items[i].id]
        low = f"{_v('worst', i)} - {sp!r}" if sp else _v("worst", i)
        return f"(NINF if {_v('unsure', i)} else {low})"

    def _announce(self, i: int, sign: int, bound: str) -> str:
        return (f"{_v('decided', i)} = {sign}; undecided -= 1; "
                f"changes += (_change({i}, {sign}, {bound}, {self.margin_of[i]}, s_time, s_x, s_h),)")

    def _decide_until(self, i: int) -> list[str]:
        return [f"if not {_v('decided', i)}:",
                f"    if lower_{i} > 0: {self._announce(i, 1, f'lower_{i}')}",
                f"    elif upper_{i} < 0: {self._announce(i, -1, f'upper_{i}')}"]

    def _bounds(self, judging: bool) -> str:
        out = []
        for i in range(len(self.items)):
            if self.until[i]:
                out += [f"lower_{i}", f"upper_{i}"]
            else:  # while the window runs a later sample may still break an invariant
                out += ["NINF" if judging else self._lower(i), self._upper(i)]
        return "(" + ", ".join(out) + ",)"

    def decisions(self) -> list[str]:
        """The running interval of each item (the future unknown) and the decisions, each final
        once made and announced once; the status returned."""
        out = ["changes = ()"]
        for i in range(len(self.items)):
            if self.until[i]:
                out += [f"if {_v('exact', i)}:",
                        f"    lower_{i} = {_v('best', i)}; upper_{i} = {_v('best', i)} if {_v('best', i)} > "
                        f"{_v('prefix', i)} else {_v('prefix', i)}",
                        "else:",
                        f"    lower_{i} = {_v('best_low', i)}; upper_{i} = {_v('best_high', i)} if "
                        f"{_v('best_high', i)} > {_v('prefix_high', i)} else {_v('prefix_high', i)}"]
                if not self.items[i].decidable:  # the until's signal unavailable: as settle_conjunction,
                    for j in self.invariants:  # no more than its conjuncts' upper bounds
                        if self.items[j].id in self.mon._conjunct_ids:
                            out += [f"if {self._upper(j)} < upper_{i}: upper_{i} = {self._upper(j)}"]
                    out += [f"if lower_{i} > upper_{i}: lower_{i} = upper_{i}"]
        running, ended = [], []
        for i in (i for i, it in enumerate(self.items) if it.decidable):
            if self.until[i]:
                running += self._decide_until(i)
                ended += self._decide_until(i)
            else:
                up, low = self._upper(i), self._lower(i)
                running += [f"if not {_v('decided', i)} and {up} < 0: {self._announce(i, -1, up)}"]
                ended += [f"if not {_v('decided', i)}:", f"    if {low} > 0: {self._announce(i, 1, low)}",
                          f"    elif {up} < 0: {self._announce(i, -1, up)}"]
        out += ["if judging:"]
        out += _indent((["if undecided:"] + _indent(running)) if running else ["pass"])
        out += _indent([f"return _new(_Status, (IDS, {self._bounds(True)}, changes, UND))"])
        out += (["if undecided:"] + _indent(ended)) if ended else []
        return out + [f"return _new(_Status, (IDS, {self._bounds(False)}, changes, UND))"]

    # --- a gap ------------------------------------------------------------------------------------
    def gap(self) -> list[str]:
        """A phantom unknown sample after the last one (offline: ``unknown_after``), once per
        interval between samples and not before the first."""
        out = ["if samples == 0 or last_gap == samples:", "    return False", "last_gap = samples"]
        out += ["if judging:"] + _indent([f"{_v('unsure', i)} = True" for i in self.invariants] or ["pass"])
        for i in range(len(self.items)):
            if self.until[i]:
                # a gap hides behaviour, not the window's end (ψ −∞ there, as offline); the unknown
                # future of an open end (force) may end it (ψ unknown)
                out += ([f"if {_v('exact', i)}:"] + _indent(self._leave_exact(i))
                        + ["if force:"] + _indent(self._unknown_step(i, "NAN", "NAN", "NAN", "False"))
                        + ["else:"] + _indent(self._unknown_step(i, "NAN", "NAN", "NINF", "True")))
        return out + ["return True"]

    def start(self) -> list[str]:
        """A phantom unknown sample before the first one: the track starts inside the window
        (offline: ``Window.open_start``); only before any sample."""
        out = ["if samples != 0:", "    return False"]
        out += [f"{_v('unsure', i)} = True" for i in self.invariants]
        for i in range(len(self.items)):
            if self.until[i]:
                out += ([f"if {_v('exact', i)}:"] + _indent(self._leave_exact(i))
                        + self._unknown_step(i, "NAN", "NAN", "NINF", "True"))
        return out + ["return True"]

    # --- the whole --------------------------------------------------------------------------------
    def source(self) -> str:
        state = [_v(v, i) for i in range(len(self.items)) for v in ITEM_STATE] + list(GLOBAL_STATE)
        src = ["def _factory(IDS, UND, _clean, _change, _Status, _new, _read):"]
        for i in range(len(self.items)):
            init = dict(ITEM_STATE, exact="False") if self.until[i] and self.phi_spread else ITEM_STATE
            src += _indent([f"{_v(v, i)} = {init[v]}" for v in ITEM_STATE])
        src += _indent([f"{k} = {v}" for k, v in GLOBAL_STATE.items()] + ["HIST = []", "_append = HIST.append"])
        src += _indent([f"undecided = {sum(1 for it in self.items if it.decidable)}"])
        body = self.read() + ["psi_known = psi == psi"]
        for i in range(len(self.items)):
            if self.until[i]:
                body += self.until_step(i)
        body += self.judging() + self.decisions()
        src += _indent(["def update(sample):", f"    nonlocal {', '.join(state)}"] + _indent(body))
        src += _indent(["def gap(force=False):", f"    nonlocal {', '.join(state)}", "    if force: last_gap = -1"]
                       + _indent(self.gap()))
        src += _indent(["def start():", f"    nonlocal {', '.join(state)}"] + _indent(self.start()))
        src += _indent(["def get_state():",
                        "    return {" + ", ".join(f"{s!r}: {s}" for s in state) + ", 'HIST': HIST}"])
        src += _indent(["return update, gap, start, get_state"])
        return "\n".join(src) + "\n"


class OnlineMonitor:
    """Φ and each Φi of ``spec``, judged sample by sample; see the module docstring.

    ``update(sample)`` is compiled per monitor (an instance attribute); ``mark_gap(reason)``
    says that behaviour between the last sample and the next is unknown; ``finish(open_end)``
    gives the verdicts.  The samples are kept (a tuple of the needed signals each), so that
    ``finish`` can give the per-sample margins, normalised margins and envelopes for plots,
    computed by the offline code itself.
    """

    def __init__(self, spec: Spec, values: Mapping[str, float], unavailable: Mapping[str, str] | None = None,
                 h_uncertainty: float = 0.0, psi_key: str | None = None, kernel: str = "compiled"):
        """``h_uncertainty``: ± metres of h (the altitude datum), as ``Window.h_uncertainty``;
        ``psi_key``: the sample key that carries ψ (where the window ends), as ``Window.psi``;
        ``kernel``: "compiled" (the generated code), or "reference" (the same operators as
        plain Python, :mod:`specmon.online_reference`, which the tests hold the compiled to)."""
        self.spec = spec
        self.psi_key = psi_key
        self.h_uncertainty = float(h_uncertainty)
        self.values = dict(values)
        self.unavailable = dict(unavailable or {})
        for p in spec.missing(self.values):
            self.unavailable.setdefault(p, parameter_missing([p]))
        self._seen: set[str] = set()  # signals present in some sample taken the slow way
        self._gap_reasons: list[str] = []
        self._finished = False
        self._build()
        if kernel == "reference":
            from .online_reference import ReferenceKernel

            ref = ReferenceKernel(self)
            self.update, self._gap, self._start, self._state = ref.update, ref.gap, ref.start, ref.get_state
        elif kernel != "compiled":
            raise ValueError(f"kernel must be 'compiled' or 'reference', not {kernel!r}")

    # --- construction ----------------------------------------------------------------------
    def _build(self) -> None:
        spec, values, unavailable = self.spec, self.values, self.unavailable
        self.needs = {sp.id: sorted({b.signal for b in sp.bounds} | (sp.parameters() - set(values)))
                      for sp in spec.specs}
        self.blocked = {sp.id: [unavailable[k] for k in self.needs[sp.id] if k in unavailable]
                        for sp in spec.specs}
        self.blocked = {k: v for k, v in self.blocked.items() if v}
        active = [sp for sp in spec.specs if sp.id not in self.blocked]
        self.active = active
        f = spec.formula
        items: list[_Item] = []
        if f is not None:
            items.append(_Item(f.id, f.name, f.text, None, decidable=f.signal not in unavailable))
        items += [_Item(sp.id, sp.name, sp.formula, sp) for sp in active]
        self.items = items
        self.ids = tuple(it.id for it in items)
        # the datum's uncertainty widens the margins of the bounds that involve h (monitor.evaluate)
        self.spread = {sp.id: (self.h_uncertainty if S.H in sp.signals(set(values)) else 0.0) for sp in active}
        self._undecidable = frozenset(it.id for it in items if not it.decidable)

        self._conjunct_ids = frozenset(f.conjuncts) if f is not None else frozenset()
        kernel = _KernelSource(self)
        self._phi_spread = kernel.phi_spread
        self._names = kernel.names_sorted
        self._source = kernel.source()
        namespace = {"INF": INF, "NINF": -INF, "NAN": NAN, "_pow": _pow, "_div": _div,
                     **{f"_fn_{k}": v for k, v in _FUNCTIONS.items()}}
        exec(_compiled(self._source), namespace)
        self.update, self._gap, self._start, self._state = namespace["_factory"](
            self.ids, self._undecidable, self._clean, self._change, OnlineStatus, tuple.__new__,
            operator.itemgetter(*self._names))

    # --- feeding ---------------------------------------------------------------------------
    def update(self, sample: Mapping[str, float]) -> OnlineStatus:  # replaced per instance in _build
        """Judge one more sample (NaN, None or a missing key: the value is unknown)."""
        raise NotImplementedError

    def _clean(self, sample: Mapping[str, float]) -> dict[str, float]:
        """The slow way for a sample with missing keys or non-numbers: those are unknown."""
        out = {}
        for k in self._names:
            v = sample.get(k) if hasattr(sample, "get") else None
            if k in sample:
                self._seen.add(k)
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                out[k] = NAN
        return out

    def _change(self, i: int, sign: int, rob: float, margin: float, t, x, h) -> Change:
        it = self.items[i]
        return Change(it.id, it.name, SATISFIED if sign > 0 else VIOLATED, float(t), float(x), float(h),
                      float(rob), float(margin))

    def mark_gap(self, reason: str = "") -> None:
        """Unknown behaviour between the last sample and the next (offline: ``unknown_after``)."""
        if self._finished:
            raise RuntimeError("mark_gap() after finish()")
        if reason:
            self._gap_reasons.append(reason)
        self._gap()  # nothing before the first sample is judged; a gap is one unknown sample

    def mark_unseen_start(self, reason: str = "") -> None:
        """What came before the first sample is unseen: the track starts inside the window
        (offline: ``Window.open_start``); called before the first ``update``."""
        if self._finished:
            raise RuntimeError("mark_unseen_start() after finish()")
        if self._start() and reason:
            self._gap_reasons.append(reason)

    @property
    def samples(self) -> int:
        return self._state()["samples"]

    # --- the end ---------------------------------------------------------------------------
    def finish(self, open_end: bool) -> list[Verdict]:
        """The verdicts, equal to ``monitor.evaluate`` on the same samples (Φ first)."""
        if self._finished:
            raise RuntimeError("finish() called twice")
        self._finished = True
        self.update = self._after_finish
        if open_end:
            self._gap(force=True)  # the unknown future: one more unknown sample for Φ's until
        st = self._state()
        n = st["samples"]
        seen = set(self._names) if n > st["slow_samples"] else self._seen
        hist = np.array(st["HIST"], dtype=float).reshape(n, len(self._names))
        cols = {nm: hist[:, k] for k, nm in enumerate(self._names)
                if nm in seen and nm not in (S.TIME, self.psi_key)}
        end = n if st["judging"] else st["end"]
        verdicts: dict[str, Verdict] = {}
        per_spec: dict[str, np.ndarray] = {}
        norms: dict[str, np.ndarray] = {}
        for sp in self.spec.specs:
            blocking = blockers(self.needs[sp.id], self.unavailable, cols)
            if blocking:
                verdicts[sp.id] = Verdict.blocked(sp.id, sp.name, sp.formula, blocking)
                per_spec[sp.id] = norms[sp.id] = np.full(n, np.nan)
        for i, it in enumerate(self.items):
            if it.id in verdicts:
                continue
            v = self._verdict(i, st, seen, open_end)
            if it.spec is not None:
                margin, norm, env = spec_margins(it.spec, cols, self.values)
                per_spec[it.id], norms[it.id] = margin, norm
                v.signal, v.per_sample = env[0], PerSample(arrays=(margin, norm, (env[1], env[2])))
                v.normalised = _finite_min(norm[:end])
            verdicts[it.id] = v
        out: list[Verdict] = []
        f = self.spec.formula
        if f is not None:
            phi = verdicts[f.id]
            conj, nconj = np.full(n, np.inf), np.full(n, np.inf)
            for cid in f.conjuncts:
                conj, nconj = np.minimum(conj, per_spec[cid]), np.minimum(nconj, norms[cid])
            phi.per_sample, phi.normalised = PerSample(arrays=(conj, nconj, None)), _finite_min(nconj[:end])
            out.append(settle_conjunction(phi, [verdicts[c] for c in f.conjuncts], f.signal, self.unavailable))
        return out + [verdicts[sp.id] for sp in self.spec.specs]

    def _after_finish(self, sample):
        raise RuntimeError("update() after finish()")

    def _verdict(self, i: int, st: dict, seen: set, open_end: bool) -> Verdict:
        it = self.items[i]
        g = {k: st[_v(k, i)] for k in ITEM_STATE}
        judging = st["judging"]
        if it.spec is None:  # Φ: the until
            if g["exact"]:
                value = lower = upper = g["best"]
            else:
                value = g["best_known"] if g["known"] else NAN
                lower, upper = g["best_low"], g["best_high"]
        else:  # Φi: "always" over the judged samples, as monitor.invariant_interval
            spread = self.spread[it.id]
            value = g["worst"]
            upper = value + spread
            lower = -INF if (g["unsure"] or (judging and (open_end or st["samples"] == 0))) else value - spread
        status = status_of(lower, upper)
        on_h = self._phi_spread if it.spec is None else bool(self.spread[it.id])  # bounds h: the datum counts
        reason = "" if status != UNKNOWN else unknown_reasons(
            g["lacking"], self._gap_reasons, open_end and judging, self.h_uncertainty if on_h else 0.0)
        first = None
        if g["first"] is not None:
            ft, fx, fh, fm = g["first"]
            first = {"t": float(ft), "x": float(fx) if S.X in seen else None,
                     "h": float(fh) if S.H in seen else None, "margin": float(fm)}
        intervals = [Interval(float(a), float(b), float(c), float(d), float(w)) for a, b, c, d, w in g["runs"]]
        if g["in_run"]:
            intervals.append(Interval(float(g["run_t"]), float(st["prev_t"]), float(g["run_x"]), float(st["prev_x"]),
                                      float(g["run_worst"])))
        exact = lower == upper or (math.isfinite(lower) and math.isfinite(upper))
        return Verdict(it.id, it.name, it.formula, status, float(value) if exact else None,
                       float(lower), float(upper), None, first, intervals, reason)


@functools.lru_cache(maxsize=64)
def _compiled(source: str):
    """Compiling costs ~10 ms; a live feed starts a monitor per aircraft and runway with the
    same specification, i.e. the same source (a pure function of it, so memoised)."""
    return compile(source, "<specmon.online>", "exec")


def _finite_min(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(a.min()) if len(a) else None
