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
bit-identical margins.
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


# per judged item: the until's tracks (Φ) or the invariant's minimum (Φi), then the judging
_STATE = ("E", "P", "B", "Pl", "Bl", "Pu", "Bu", "Pk", "Bk", "K", "U", "X",
          "R", "RT", "RX", "RW", "F", "I", "N", "D")
_INIT = {"E": "True", "P": "INF", "B": "NINF", "Pl": "INF", "Bl": "NINF", "Pu": "INF", "Bu": "NINF",
         "Pk": "INF", "Bk": "NINF", "K": "0", "U": "INF", "X": "False", "R": "False", "RT": "NAN",
         "RX": "NAN", "RW": "NAN", "F": "None", "I": "[]", "N": "0", "D": "0"}
_GLOBAL = {"NS": "0", "SLOW": "0", "JUDGING": "True", "END": "0", "PT": "NAN", "PX": "NAN", "LASTGAP": "-1",
           "UNDEC": "0"}


def _unknown_update(i: int, ml: str, mu: str, p: str, pk: str) -> list[str]:
    """The lower and upper tracks of Φ's until for a sample with an unknown φ or ψ."""
    return [
        f"_ml = {ml} if {ml} == {ml} else NINF", f"_pl = {p} if {pk} else NINF",
        f"_c = _pl if _pl < Pl{i} else Pl{i}", f"if _c > Bl{i}: Bl{i} = _c", f"if _ml < Pl{i}: Pl{i} = _ml",
        f"_mu = {mu} if {mu} == {mu} else INF", f"_pu = {p} if {pk} else INF",
        f"_c = _pu if _pu < Pu{i} else Pu{i}", f"if _c > Bu{i}: Bu{i} = _c", f"if _mu < Pu{i}: Pu{i} = _mu",
    ]


def _known_update(i: int, ml: str, mu: str, mk: str, p: str) -> list[str]:
    out = []
    for tr, m in (("l", ml), ("u", mu), ("k", mk)):
        P, B = f"P{tr}{i}", f"B{tr}{i}"
        out += [f"_c = {p} if {p} < {P} else {P}", f"if _c > {B}: {B} = _c", f"if {m} < {P}: {P} = {m}"]
    return out + [f"K{i} += 1"]


def _leave_exact(i: int) -> list[str]:
    return [f"E{i} = False", f"Pl{i} = Pu{i} = Pk{i} = P{i}", f"Bl{i} = Bu{i} = Bk{i} = B{i}", f"K{i} = NS"]


def _indent(lines: list[str], n: int = 1) -> list[str]:
    return ["    " * n + ln for ln in lines]


def _expr(e: BoundExpression) -> str:
    text = _py(e)
    return f"({text})"


class OnlineMonitor:
    """Φ and each Φi of ``spec``, judged sample by sample; see the module docstring.

    ``update(sample)`` is compiled per monitor (an instance attribute); ``mark_gap(reason)``
    says that behaviour between the last sample and the next is unknown; ``finish(open_end)``
    gives the verdicts.  The samples are kept (a tuple of the needed signals each), so that
    ``finish`` can give the per-sample margins, normalised margins and envelopes for plots,
    computed by the offline code itself.
    """

    def __init__(self, spec: Spec, values: Mapping[str, float], unavailable: Mapping[str, str] | None = None,
                 h_uncertainty: float = 0.0, psi_key: str | None = None):
        """``h_uncertainty``: ± metres of h (the altitude datum), as ``Window.h_uncertainty``;
        ``psi_key``: the sample key that carries ψ (where the window ends), as ``Window.psi``."""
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

    # --- construction ----------------------------------------------------------------------
    def _build(self) -> None:
        spec, values, unavailable, psi_key = self.spec, self.values, self.unavailable, self.psi_key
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

        names: set[str] = {S.TIME, S.X, S.H}
        lines: list[str] = []
        for j, sp in enumerate(active):
            for k, b in enumerate(sp.bounds):
                lo = b.lower.bind(values) if b.lower is not None else None
                hi = b.upper.bind(values) if b.upper is not None else None
                names.add(b.signal)
                names.update(*(e.signals for e in (lo, hi) if e is not None))
                s, mb = _var(b.signal), (f"m{j}" if k == 0 else "_mb")
                # the bound's margin as spec_margins has it: min(s - lo, hi - s), NaN propagating
                if lo is not None and hi is not None:
                    lines += [f"{mb} = {s} - {_expr(lo)}", f"_a = {_expr(hi)} - {s}", _nan_min(mb, "_a")]
                elif lo is not None:
                    lines += [f"{mb} = {s} - {_expr(lo)}"]
                else:
                    lines += [f"{mb} = {_expr(hi)} - {s}"]
                if k:
                    lines.append(_nan_min(f"m{j}", "_mb"))
        item_m: list[str] = []
        self._phi_spread = False
        self._conjunct_ids = frozenset(f.conjuncts) if f is not None else frozenset()
        if f is not None:
            # Φ's margin: the conjunction (blocked conjuncts are unknown at every sample)
            parts = []
            for cid in f.conjuncts:
                j = next((q for q, sp in enumerate(active) if sp.id == cid), None)
                parts.append(f"m{j}" if j is not None else "NAN")
            lines.append(f"mc = {parts[0] if parts else 'INF'}")
            lines += [_nan_min("mc", v) for v in parts[1:]]
            item_m.append("mc")
            spreads = [self.spread.get(cid, 0.0) for cid in f.conjuncts]
            self._phi_spread = any(spreads)
            if any(spreads):  # the conjunction at the two ends of what the datum allows
                for name, sign in (("mcl", "-"), ("mch", "+")):
                    terms = [f"{v} {sign} {sp!r}" if sp and v != "NAN" else v for v, sp in zip(parts, spreads)]
                    lines.append(f"{name} = {terms[0]}")
                    for tm in terms[1:]:
                        lines += [f"_a = {tm}", _nan_min(name, "_a")]
            if psi_key is not None:
                names.add(psi_key)
                lines.append(f"p = {_var(psi_key)} + 0.0")
            else:
                up = f.upper.bind(values)
                names.add(f.signal)
                names.update(up.signals)
                lines.append(f"p = {_expr(up)} - {_var(f.signal)}")
        else:
            lines.append("p = NINF")  # no until: the window is the whole trace
        item_m += [f"m{j}" for j in range(len(active))]
        self._names = tuple(sorted(names))
        self._source = self._generate(lines, item_m)
        namespace = {"INF": INF, "NINF": -INF, "NAN": NAN, "_pow": _pow, "_div": _div,
                     **{f"_fn_{k}": v for k, v in _FUNCTIONS.items()}}
        exec(_compiled(self._source), namespace)
        self.update, self._gap, self._start, self._state = namespace["_factory"](
            self.ids, self._undecidable, self._clean, self._change, OnlineStatus, tuple.__new__,
            operator.itemgetter(*self._names))

    def _generate(self, lines: list[str], item_m: list[str]) -> str:
        n_items = len(self.items)
        until = [it.spec is None for it in self.items]  # Φ: the until; each Φi: "always" until the end
        inv = [i for i in range(n_items) if not until[i]]
        state = [f"{v}{i}" for i in range(n_items) for v in _STATE] + list(_GLOBAL)
        src = ["def _factory(IDS, UND, _clean, _change, _Status, _new, _read):"]
        for i in range(n_items):
            src += _indent([f"{v}{i} = {_INIT[v]}" for v in _STATE])
            if until[i] and self._phi_spread:
                src += _indent([f"E{i} = False"])
        src += _indent([f"{k} = {v}" for k, v in _GLOBAL.items()] + ["HIST = []", "_append = HIST.append"])
        src += _indent([f"UNDEC = {sum(1 for it in self.items if it.decidable)}"])
        body = []
        # one C call reads every signal (a KeyError if one is missing: then the slow way)
        reads = [", ".join(_var(nm) for nm in self._names) + " = _read(sample)"]  # time, x, h at least
        used = set(re.findall(r"\bs_\w+", " ".join(lines)))
        # a non-number where only judging reads it must fail here, before any state changes
        checks = [f"{_var(nm)} + 0.0" for nm in (S.TIME, S.X, S.H) if _var(nm) not in used]
        body += ["try:"] + _indent(reads + lines + checks)
        body += ["except (KeyError, TypeError):"]
        body += _indent(["sample = _clean(sample)", "SLOW += 1"] + reads + lines)
        body.append("pk = p == p")
        for i in range(n_items):
            if not until[i]:
                continue
            m = item_m[i]
            ml, mu = ("mcl", "mch") if self._phi_spread else (m, m)
            body += [f"if E{i}:"]  # one track while everything is known (never with a spread)
            body += _indent([f"if {m} == {m} and pk:"])
            body += _indent([f"_c = p if p < P{i} else P{i}", f"if _c > B{i}: B{i} = _c",
                             f"if {m} < P{i}: P{i} = {m}"], 2)
            body += _indent(["else:"])
            body += _indent(_leave_exact(i) + _unknown_update(i, ml, mu, "p", "pk"), 2)
            body += ["else:"]
            body += _indent([f"if {m} == {m} and pk:"])
            body += _indent(_known_update(i, ml, mu, m, "p"), 2)
            body += _indent(["else:"])
            body += _indent(_unknown_update(i, ml, mu, "p", "pk"), 2)
        # judging: the samples before ψ ≥ 0 is first met (the invariants, first violation,
        # intervals); the sample that meets it closes the runs of violations
        body += ["if JUDGING:", "    if p >= 0:", "        JUDGING = False", "        END = NS"]
        body += _indent([f"if R{i}: R{i} = False; I{i}.append((RT{i}, PT, RX{i}, PX, RW{i}))"
                         for i in range(n_items)], 2)
        if inv:  # nothing judged: the invariants are unknown (monitor.invariant_interval)
            body += _indent(["if NS == 0:"] + _indent([f"X{i} = True" for i in inv]), 2)
        body += ["    else:"]
        jb = []
        for i in range(n_items):
            m = item_m[i]
            close = f"if R{i}: R{i} = False; I{i}.append((RT{i}, PT, RX{i}, PX, RW{i}))"
            keep = [f"if {m} < U{i}: U{i} = {m}"] if not until[i] else []
            jb += [f"if {m} >= 0:"] + _indent([close] + keep)
            jb += [f"elif {m} < 0:",
                   f"    if not R{i}:",
                   f"        R{i} = True; RT{i} = s_time; RX{i} = s_x; RW{i} = {m}",
                   f"        if F{i} is None: F{i} = (s_time, s_x, s_h, {m})",
                   f"    elif {m} < RW{i}: RW{i} = {m}"] + _indent(keep)
            jb += ["else:", f"    N{i} += 1", "    " + close] + ([f"    X{i} = True"] if not until[i] else [])
        body += _indent(jb, 2)
        body += ["NS += 1", "PT = s_time", "PX = s_x",
                 "_append((" + ", ".join(_var(nm) for nm in self._names) + ",))"]
        # the running interval (the future unknown) and the decisions, final once made; while
        # the window runs (JUDGING) an invariant's lower bound is −∞, so it can only be violated
        def upper(i: int) -> str:
            sp = self.spread[self.items[i].id]
            return f"U{i} + {sp!r}" if sp else f"U{i}"

        def lower(i: int) -> str:
            sp = self.spread[self.items[i].id]
            return f"(NINF if X{i} else U{i} - {sp!r})" if sp else f"(NINF if X{i} else U{i})"

        ch = ["_ch = ()"]
        for i in range(n_items):
            if until[i]:
                ch += [f"if E{i}:", f"    _l{i} = B{i}; _u{i} = B{i} if B{i} > P{i} else P{i}",
                       "else:", f"    _l{i} = Bl{i}; _u{i} = Bu{i} if Bu{i} > Pu{i} else Pu{i}"]
                if not self.items[i].decidable:  # the until's signal unavailable: as settle_conjunction
                    for j in range(n_items):
                        if not until[j] and self.items[j].id in self._conjunct_ids:
                            ch += [f"if {upper(j)} < _u{i}: _u{i} = {upper(j)}"]
                    ch += [f"if _l{i} > _u{i}: _l{i} = _u{i}"]

        def change(i: int, sign: int, bound: str) -> str:
            return (f"D{i} = {sign}; UNDEC -= 1; "
                    f"_ch += (_change({i}, {sign}, {bound}, {item_m[i]}, s_time, s_x, s_h),)")

        def decide_until(i: int) -> list[str]:
            return [f"if not D{i}:", f"    if _l{i} > 0: {change(i, 1, f'_l{i}')}",
                    f"    elif _u{i} < 0: {change(i, -1, f'_u{i}')}"]

        decidable = [i for i in range(n_items) if self.items[i].decidable]
        running, ended = [], []
        for i in decidable:
            if until[i]:
                running += decide_until(i)
                ended += decide_until(i)
            else:
                running += [f"if not D{i} and {upper(i)} < 0: {change(i, -1, upper(i))}"]
                ended += [f"if not D{i}:", f"    if {lower(i)} > 0: {change(i, 1, lower(i))}",
                          f"    elif {upper(i)} < 0: {change(i, -1, upper(i))}"]

        def bounds(judging: bool) -> str:
            out = []
            for i in range(n_items):
                if until[i]:
                    out += [f"_l{i}", f"_u{i}"]
                else:
                    out += ["NINF" if judging else lower(i), upper(i)]
            return "(" + ", ".join(out) + ",)"

        ch += ["if JUDGING:"]
        ch += _indent((["if UNDEC:"] + _indent(running)) if running else ["pass"])
        ch += _indent([f"return _new(_Status, (IDS, {bounds(True)}, _ch, UND))"])
        ch += (["if UNDEC:"] + _indent(ended)) if ended else []
        ch += [f"return _new(_Status, (IDS, {bounds(False)}, _ch, UND))"]
        body += ch
        src += _indent(["def update(sample):", f"    nonlocal {', '.join(state)}"] + _indent(body))
        # gap(): a phantom unknown sample after the last one (offline: unknown_after)
        gb = ["if NS == 0 or LASTGAP == NS:", "    return False", "LASTGAP = NS"]
        gb += ["if JUDGING:"] + _indent([f"X{i} = True" for i in inv] or ["pass"])
        for i in range(n_items):
            if until[i]:
                # a gap hides behaviour, not the window's end (ψ −∞ there, as offline); the
                # unknown future of an open end (force) may end it (ψ unknown)
                gb += [f"if E{i}:"] + _indent(_leave_exact(i))
                gb += ["if force:"] + _indent(_unknown_update(i, "NAN", "NAN", "NAN", "False"))
                gb += ["else:"] + _indent(_unknown_update(i, "NAN", "NAN", "NINF", "True"))
        gb.append("return True")
        src += _indent(["def gap(force=False):", f"    nonlocal {', '.join(state)}", "    if force: LASTGAP = -1"]
                       + _indent(gb))
        # start(): a phantom unknown sample before the first one (offline: Window.open_start)
        sb = ["if NS != 0:", "    return False"]
        sb += [f"X{i} = True" for i in inv]
        for i in range(n_items):
            if until[i]:
                sb += [f"if E{i}:"] + _indent(_leave_exact(i)) + _unknown_update(i, "NAN", "NAN", "NINF", "True")
        sb.append("return True")
        src += _indent(["def start():", f"    nonlocal {', '.join(state)}"] + _indent(sb))
        src += _indent(["def get_state():",
                        "    return {" + ", ".join(f"{s!r}: {s}" for s in state) + ", 'HIST': HIST}"])
        src += _indent(["return update, gap, start, get_state"])
        return "\n".join(src) + "\n"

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

    def reword_gap(self, reason: str) -> None:
        """The reason of the last gap marked, now that more is known of it (its length);
        an empty ``reason`` drops it (the gap stays: behaviour there is still unknown)."""
        if self._gap_reasons:
            if reason:
                self._gap_reasons[-1] = reason
            else:
                self._gap_reasons.pop()

    @property
    def samples(self) -> int:
        return self._state()["NS"]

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
        n = st["NS"]
        seen = set(self._names) if n > st["SLOW"] else self._seen
        hist = np.array(st["HIST"], dtype=float).reshape(n, len(self._names))
        cols = {nm: hist[:, k] for k, nm in enumerate(self._names)
                if nm in seen and nm not in (S.TIME, self.psi_key)}
        end = n if st["JUDGING"] else st["END"]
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
        g = {k: st[f"{k}{i}"] for k in _STATE}
        judging = st["JUDGING"]
        if it.spec is None:  # Φ: the until
            if g["E"]:
                value = lower = upper = g["B"]
            else:
                value = g["Bk"] if g["K"] else NAN
                lower, upper = g["Bl"], g["Bu"]
        else:  # Φi: "always" over the judged samples, as monitor.invariant_interval
            spread = self.spread[it.id]
            value = g["U"]
            upper = value + spread
            lower = -INF if (g["X"] or (judging and (open_end or st["NS"] == 0))) else value - spread
        status = status_of(lower, upper)
        on_h = self._phi_spread if it.spec is None else bool(self.spread[it.id])  # bounds h: the datum counts
        reason = "" if status != UNKNOWN else unknown_reasons(
            g["N"], self._gap_reasons, open_end and judging, self.h_uncertainty if on_h else 0.0)
        first = None
        if g["F"] is not None:
            ft, fx, fh, fm = g["F"]
            first = {"t": float(ft), "x": float(fx) if S.X in seen else None,
                     "h": float(fh) if S.H in seen else None, "margin": float(fm)}
        intervals = [Interval(float(a), float(b), float(c), float(d), float(w)) for a, b, c, d, w in g["I"]]
        if g["R"]:
            intervals.append(Interval(float(g["RT"]), float(st["PT"]), float(g["RX"]), float(st["PX"]),
                                      float(g["RW"])))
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
