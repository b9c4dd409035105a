"""Online evaluation: the specifications judged sample by sample, as the approach is flown.

``OnlineMonitor(spec, values).update(sample)`` returns, after every sample, a robustness
interval [lower, upper] for Φ and each Φi and a verdict that is final as soon as it is
decided; ``finish(open_end)`` returns exactly what :func:`specmon.monitor.evaluate` returns on
the same samples.  The semantics are the offline monitor's (its docstring):

* ρ(φ U ψ) = max_k min(ψ_k, min_{j<k} φ_j) (rtamt's discrete-time until).  Online this is a
  running prefix minimum P of φ and a running best value B, O(1) per sample — which is how
  the unbounded until, that rtamt's online monitor refuses, is monitored here.
* Unknown samples (NaN, a missing key, the phantom sample of a gap) make three tracks: the
  lower bound with unknowns at −∞, the upper bound with unknowns at +∞, and the value over
  the known samples only.  Until the first unknown an until keeps one track ("exact").
* While the trace runs its future is unknown, i.e. the running interval is the one of an open
  end: [B_lower, max(B_upper, P_upper)].  B_lower never decreases and max(B_upper, P_upper)
  never increases (a later candidate min(ψ, P) is at most P), so the interval only narrows
  and a verdict, once satisfied (lower > 0) or violated (upper < 0), is final.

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
import math
import re
from dataclasses import dataclass
from typing import Mapping, NamedTuple

import numpy as np

from . import signals as S
from .monitor import SATISFIED, UNKNOWN, VIOLATED, Interval, Verdict, _status
from .spec import _FUNCTIONS, BoundExpression, BoundSpec, Spec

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
        return _status(*self.interval(spec_id))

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


def _nan_fmin(dst: str, src: str) -> str:
    """``dst = np.fmin(dst, src)``: NaN ignored."""
    return f"if {dst} != {dst} or {src} < {dst}: {dst} = {src}"


@dataclass
class _Item:
    """One judged until: Φ or a Φi (specifications blocked from the start have none)."""

    id: str
    name: str
    formula: str
    spec: BoundSpec | None  # None for Φ
    decidable: bool = True


_STATE = ("E", "P", "B", "Pl", "Bl", "Pu", "Bu", "Pk", "Bk", "K", "U", "X",
          "R", "RT", "RX", "RW", "F", "I", "NM", "N", "D")
_INIT = {"E": "True", "P": "INF", "B": "NINF", "Pl": "INF", "Bl": "NINF", "Pu": "INF", "Bu": "NINF",
         "Pk": "INF", "Bk": "NINF", "K": "0", "U": "INF", "X": "False", "R": "False", "RT": "NAN", "RX": "NAN", "RW": "NAN",
         "F": "None", "I": "[]", "NM": "INF", "N": "0", "D": "0"}


def _unknown_update(i: int, m: str, p: str, pk: str) -> list[str]:
    """The lower and upper tracks of item i for a sample with an unknown φ or ψ."""
    return [
        f"_ml = {m} if {m} == {m} else NINF", f"_pl = {p} if {pk} else NINF",
        f"_c = _pl if _pl < Pl{i} else Pl{i}", f"if _c > Bl{i}: Bl{i} = _c", f"if _ml < Pl{i}: Pl{i} = _ml",
        f"_mu = {m} if {m} == {m} else INF", f"_pu = {p} if {pk} else INF",
        f"_c = _pu if _pu < Pu{i} else Pu{i}", f"if _c > Bu{i}: Bu{i} = _c", f"if _mu < Pu{i}: Pu{i} = _mu",
    ]


def _known_update(i: int, m: str, p: str, tracks=("l", "u", "k")) -> list[str]:
    out = []
    for tr in tracks:
        P, B = f"P{tr}{i}", f"B{tr}{i}"
        out += [f"_c = {p} if {p} < {P} else {P}", f"if _c > {B}: {B} = _c", f"if {m} < {P}: {P} = {m}"]
    return out


def _leave_exact(i: int) -> list[str]:
    return [f"E{i} = False", f"Pl{i} = Pu{i} = Pk{i} = P{i}", f"Bl{i} = Bu{i} = Bk{i} = B{i}", f"K{i} = NS"]


def _indent(lines: list[str], n: int = 1) -> list[str]:
    return ["    " * n + ln for ln in lines]


class OnlineMonitor:
    """Φ and each Φi of ``spec``, judged sample by sample; see the module docstring."""

    def __init__(self, spec: Spec, values: Mapping[str, float], unavailable: Mapping[str, str] | None = None,
                 keep_history: bool = True):
        self.spec = spec
        self.values = dict(values)
        self.unavailable = dict(unavailable or {})
        for p in spec.missing(self.values):
            self.unavailable.setdefault(p, f"parameter {p} has no value")
        self.keep_history = keep_history
        self.seen: set[str] = set()  # signals that appeared in some sample (offline: the columns)
        self._all_seen = False
        self.samples = 0
        self._gap_reasons: list[str] = []
        self._finished = False
        self._gap_pending = False
        self._build()

    # --- construction ----------------------------------------------------------------------
    def _build(self) -> None:
        spec, values, unavailable = self.spec, self.values, self.unavailable
        self.blocked: dict[str, list[str]] = {}  # spec id -> reasons (known from the start)
        active: list[BoundSpec] = []
        for sp in spec.specs:
            needs = {b.signal for b in sp.bounds} | (sp.parameters() - set(values))
            reasons = [unavailable[k] for k in sorted(needs) if k in unavailable]
            if reasons:
                self.blocked[sp.id] = reasons
            else:
                active.append(sp)
        self.active = active
        self.needs = {sp.id: sorted({b.signal for b in sp.bounds} | (sp.parameters() - set(values)))
                      for sp in spec.specs}
        f = spec.formula
        items: list[_Item] = []
        if f is not None:
            items.append(_Item(f.id, f.name, f.text, None, decidable=f.signal not in unavailable))
        items += [_Item(sp.id, sp.name, sp.formula, sp) for sp in active]
        self.items = items
        self.ids = tuple(it.id for it in items)
        self._undecidable = frozenset(it.id for it in items if not it.decidable)

        names: set[str] = {S.TIME, S.X, S.H}
        lines: list[str] = []
        row: list[str] = []  # the history row: per active spec m, n, elo, ehi; then Φ's m, n; then p
        bound_exprs: list[tuple[str, str, str | None, str | None]] = []
        for j, sp in enumerate(active):
            for k, b in enumerate(sp.bounds):
                lo = b.lower.bind(values) if b.lower is not None else None
                hi = b.upper.bind(values) if b.upper is not None else None
                names.add(b.signal)
                for e in (lo, hi):
                    if e is not None:
                        names.update(e.signals)
                s = _var(b.signal)
                lo_v, hi_v = f"_lo{j}_{k}", f"_hi{j}_{k}"
                if lo is not None:
                    lines.append(f"{lo_v} = {_py(lo)}")
                if hi is not None:
                    lines.append(f"{hi_v} = {_py(hi)}")
                # the bound's margin, as spec_margins: min(s - lo, hi - s), NaN propagating
                if lo is not None and hi is not None:
                    lines += [f"_mb = {s} - {lo_v}", f"_a = {hi_v} - {s}", _nan_min("_mb", "_a"),
                              f"_w = {hi_v} - {lo_v}"]
                elif lo is not None:
                    lines += [f"_mb = {s} - {lo_v}", f"_w = abs({lo_v})"]
                else:
                    lines += [f"_mb = {hi_v} - {s}", f"_w = abs({hi_v})"]
                lines.append("_nb = _mb / _w if _w > 0 else NAN")
                if k == 0:
                    lines += [f"m{j} = _mb", f"n{j} = _nb",
                              f"e{j} = {lo_v if lo is not None else 'NINF'}",
                              f"f{j} = {hi_v if hi is not None else 'INF'}"]
                else:
                    lines += [_nan_min(f"m{j}", "_mb"), _nan_fmin(f"n{j}", "_nb")]
            row += [f"m{j}", f"n{j}", f"e{j}", f"f{j}"]
        item_m: list[str] = []
        item_n: list[str] = []
        if f is not None:
            # Φ's margin: the conjunction (blocked conjuncts are unknown at every sample)
            lines += ["mc = INF", "nc = INF"]
            for cid in f.conjuncts:
                j = next((q for q, sp in enumerate(active) if sp.id == cid), None)
                mv, nv = (f"m{j}", f"n{j}") if j is not None else ("NAN", "NAN")
                lines += [_nan_min("mc", mv), _nan_min("nc", nv)]
            row += ["mc", "nc"]
            item_m.append("mc")
            item_n.append("nc")
            up = f.upper.bind(values)
            names.add(f.signal)
            names.update(up.signals)
            lines.append(f"p = ({_py(up)}) - {_var(f.signal)}")
        else:
            lines.append("p = NINF")  # no until: an invariant, closed by finish()
        row.append("p")
        item_m += [f"m{j}" for j in range(len(active))]
        item_n += [f"n{j}" for j in range(len(active))]
        self._names = sorted(names)
        self._row_len = len(row)
        self._source = self._generate(lines, row, item_m, item_n)
        namespace = {"INF": INF, "NINF": -INF, "NAN": NAN, "_pow": _pow, "_div": _div,
                     **{f"_fn_{k}": v for k, v in _FUNCTIONS.items()}}
        exec(compile(self._source, "<specmon.online>", "exec"), namespace)
        self._step, self._gap, self._state = namespace["_factory"](self.keep_history)

    def _generate(self, lines: list[str], row: list[str], item_m: list[str], item_n: list[str]) -> str:
        n_items = len(self.items)
        until = [it.spec is None for it in self.items]  # Φ: the until; each Φi: "always" until the end
        state = [f"{v}{i}" for i in range(n_items) for v in _STATE] + ["NS", "JUDGING", "PT", "PX"]
        src = ["def _factory(keep_history):"]
        for i in range(n_items):
            src += _indent([f"{v}{i} = {_INIT[v]}" for v in _STATE])
        src += _indent(["NS = 0", "JUDGING = True", "PT = NAN", "PX = NAN", "HIST = []",
                        "_append = HIST.append", "_e = ()"])
        # --- step(sample): read, margins, untils, judging, decisions
        body = []
        reads = [f"{_var(nm)} = sample[{nm!r}]" for nm in self._names]
        body += ["try:"] + _indent(reads) + ["except KeyError:"]
        body += _indent([f"{_var(nm)} = sample.get({nm!r}, NAN)" for nm in self._names] + ["_missing = True"])
        body += ["else:", "    _missing = False"]
        body += lines
        used = set(re.findall(r"\bs_\w+", " ".join(lines)))
        # a non-number where only judging reads it must fail here, before any state changes
        body += [f"{_var(nm)} + 0.0" for nm in (S.TIME, S.X, S.H) if _var(nm) not in used]
        body.append("pk = p == p")
        for i in range(n_items):
            if not until[i]:
                continue
            m = item_m[i]
            body += [f"if E{i}:"]
            body += _indent([f"if {m} == {m} and pk:"])
            body += _indent([f"_c = p if p < P{i} else P{i}", f"if _c > B{i}: B{i} = _c",
                             f"if {m} < P{i}: P{i} = {m}"], 2)
            body += _indent(["else:"])
            body += _indent(_leave_exact(i) + _unknown_update(i, m, "p", "pk"), 2)
            body += ["else:"]
            body += _indent([f"if {m} == {m} and pk:"])
            body += _indent(_known_update(i, m, "p") + [f"K{i} += 1"], 2)
            body += _indent(["else:"])
            body += _indent(_unknown_update(i, m, "p", "pk"), 2)
        # judging: the samples before ψ ≥ 0 is first met (the invariants, first violation,
        # intervals, normalised margin)
        inv = [i for i in range(n_items) if not until[i]]
        body += ["if JUDGING:", "    if p >= 0:", "        JUDGING = False"]
        body += _indent([f"if R{i}: R{i} = False; I{i}.append((RT{i}, PT, RX{i}, PX, RW{i}))"
                         for i in range(n_items)], 2)
        if inv:  # nothing judged: the invariants are unknown (monitor.invariant_interval)
            body += _indent(["if NS == 0:"] + _indent([f"X{i} = True" for i in inv]), 2)
        body += ["    else:"]
        jb = []
        for i in range(n_items):
            m, nv = item_m[i], item_n[i]
            jb += [f"if {m} < 0:",
                   f"    if not R{i}:",
                   f"        R{i} = True; RT{i} = s_time; RX{i} = s_x; RW{i} = {m}",
                   f"        if F{i} is None: F{i} = (s_time, s_x, s_h, {m})",
                   f"    elif {m} < RW{i}: RW{i} = {m}",
                   f"elif {m} >= 0:",
                   f"    if R{i}: R{i} = False; I{i}.append((RT{i}, PT, RX{i}, PX, RW{i}))",
                   "else:",
                   f"    N{i} += 1",
                   f"    if R{i}: R{i} = False; I{i}.append((RT{i}, PT, RX{i}, PX, RW{i}))"]
            if not until[i]:
                jb += [f"if {m} < U{i}: U{i} = {m}", f"elif {m} != {m}: X{i} = True"]
            jb += [f"if NINF < {nv} < NM{i}: NM{i} = {nv}"]
        body += _indent(jb, 2)
        body += ["NS += 1", "PT = s_time", "PX = s_x", "if keep_history:"]
        body += ["    _append((" + ", ".join(row) + ",))"]
        # the running interval (the future unknown) and the decisions
        ch = ["_ch = _e"]
        bounds = []
        for i in range(n_items):
            if until[i]:
                ch += [f"if E{i}:", f"    _l{i} = B{i}; _u{i} = B{i} if B{i} > P{i} else P{i}",
                       "else:", f"    _l{i} = Bl{i}; _u{i} = Bu{i} if Bu{i} > Pu{i} else Pu{i}"]
            else:
                ch += [f"_u{i} = U{i}", f"_l{i} = NINF if JUDGING or X{i} else U{i}"]
            if self.items[i].decidable:
                ch += [f"if not D{i}:",
                       f"    if _l{i} > 0: D{i} = 1; _ch = _ch + (({i}, 1, _l{i}, {item_m[i]}),)",
                       f"    elif _u{i} < 0: D{i} = -1; _ch = _ch + (({i}, -1, _u{i}, {item_m[i]}),)"]
            bounds += [f"_l{i}", f"_u{i}"]
        body += ch
        body.append("return (" + ", ".join(bounds) + ",), _ch, _missing, s_time, s_x, s_h")
        src += _indent(["def step(sample):", f"    nonlocal {', '.join(state)}"] + _indent(body))
        # --- gap(): a phantom unknown sample after the last one (offline: unknown_after)
        inv = [i for i in range(n_items) if not until[i]]
        gb = ["if JUDGING:"] + _indent([f"X{i} = True" for i in inv] or ["pass"])
        for i in range(n_items):
            if until[i]:
                gb += [f"if E{i}:"] + _indent(_leave_exact(i)) + _unknown_update(i, "NAN", "NAN", "False")
        src += _indent(["def gap():", f"    nonlocal {', '.join(state)}"] + _indent(gb))
        src += _indent(["def get_state():",
                        "    return {" + ", ".join(f"{s!r}: {s}" for s in state) + ", 'HIST': HIST}"])
        src += _indent(["return step, gap, get_state"])
        return "\n".join(src) + "\n"

    # --- feeding ---------------------------------------------------------------------------
    def update(self, sample: Mapping[str, float]) -> OnlineStatus:
        """Judge one more sample (NaN, None or a missing key: the value is unknown)."""
        if self._finished:
            raise RuntimeError("update() after finish()")
        try:
            bounds, changes, missing, t, x, h = self._step(sample)
        except TypeError:  # a None (or other non-number): unknown value
            bounds, changes, missing, t, x, h = self._step(self._clean(sample))
            missing = True
        if missing:
            self.seen.update(k for k in self._names if k in sample)
        elif not self._all_seen:
            self._all_seen = True
        self._gap_pending = False
        self.samples += 1
        if changes:
            changes = tuple(self._change(c, t, x, h) for c in changes)
        return OnlineStatus(self.ids, bounds, changes, self._undecidable)

    def _clean(self, sample: Mapping[str, float]) -> dict[str, float]:
        out = {}
        for k in self._names:
            if k in sample:
                try:
                    out[k] = float(sample[k])
                except (TypeError, ValueError):
                    out[k] = NAN
        return out

    def _change(self, c: tuple, t, x, h) -> Change:
        i, sign, rob, margin = c
        it = self.items[i]
        return Change(it.id, it.name, SATISFIED if sign > 0 else VIOLATED, float(t), float(x), float(h),
                      float(rob), float(margin))

    def mark_gap(self, reason: str = "") -> None:
        """Unknown behaviour between the last sample and the next (offline: ``unknown_after``)."""
        if reason:
            self._gap_reasons.append(reason)
        if self.samples == 0 or self._gap_pending:
            return  # nothing before the first sample is judged; a gap is one unknown sample
        self._gap_pending = True
        self._gap()

    # --- the end ---------------------------------------------------------------------------
    def finish(self, open_end: bool) -> list[Verdict]:
        """The verdicts, equal to ``monitor.evaluate`` on the same samples (Φ first)."""
        if self._finished:
            raise RuntimeError("finish() called twice")
        self._finished = True
        if open_end:
            self._gap()  # the unknown future is one more unknown sample for Φ's until
        st = self._state()
        seen = set(self._names) if self._all_seen else self.seen
        hist = np.array(st["HIST"], dtype=float).reshape(-1, self._row_len) if self.keep_history else None
        judging_ended = not st["JUDGING"]
        n_items = len(self.items)
        verdicts: dict[str, Verdict] = {}
        for sp in self.spec.specs:
            blockers = list(self.blocked.get(sp.id, []))
            absent = [k for k in self.needs[sp.id] if k not in seen and k not in self.unavailable]
            if absent:
                blockers.append(f"no signal {', '.join(absent)} in the data")
            if blockers:
                verdicts[sp.id] = Verdict(sp.id, sp.name, sp.formula, UNKNOWN, None, reason="; ".join(blockers))
        out: list[Verdict] = []
        offset = 1 if self.spec.formula is not None else 0
        for i in range(n_items):
            it = self.items[i]
            if it.id in verdicts:
                continue
            v = self._verdict(i, st, hist, seen, open_end, judging_ended)
            if it.spec is not None:
                j = i - offset
                v.signal = it.spec.bounds[0].signal
                if hist is not None:
                    v.margin, v.normalised_margin = hist[:, 4 * j].copy(), hist[:, 4 * j + 1].copy()
                    v.envelope = (hist[:, 4 * j + 2].copy(), hist[:, 4 * j + 3].copy())
            elif hist is not None:
                k = 4 * len(self.active)
                v.margin, v.normalised_margin = hist[:, k].copy(), hist[:, k + 1].copy()
            verdicts[it.id] = v
        f = self.spec.formula
        if f is not None:
            phi = verdicts[f.id]
            if f.signal in self.unavailable:
                phi.status, phi.reason = UNKNOWN, self.unavailable[f.signal]
            else:
                blocked = [verdicts[c] for c in f.conjuncts if verdicts[c].status == UNKNOWN and verdicts[c].reason]
                if blocked and phi.status == UNKNOWN:
                    phi.reason = "; ".join(dict.fromkeys(f"{v.id}: {v.reason}" for v in blocked))
            out.append(phi)
        out += [verdicts[sp.id] for sp in self.spec.specs]
        return out

    def _verdict(self, i: int, st: dict, hist, seen: set, open_end: bool, judging_ended: bool) -> Verdict:
        it = self.items[i]
        g = {k: st[f"{k}{i}"] for k in _STATE}
        if it.spec is None:  # Φ: the until
            if g["E"]:
                value = lower = upper = g["B"]
            else:
                value = g["Bk"] if g["K"] else NAN
                lower, upper = g["Bl"], g["Bu"]
        else:  # Φi: the minimum over the judged samples, as monitor._judge(invariant=True)
            value = upper = g["U"]
            incomplete = g["X"] or (not judging_ended and (open_end or self.samples == 0))
            lower = -INF if incomplete else upper
        status = _status(lower, upper)
        reasons = []
        if status == UNKNOWN:
            if g["N"]:
                reasons.append(f"{g['N']} samples lack a value")
            reasons.extend(self._gap_reasons)
            if open_end and not judging_ended:
                reasons.append("the data end before h ≤ h_f")
        first = None
        if g["F"] is not None:
            ft, fx, fh, fm = g["F"]
            first = {"t": float(ft), "x": float(fx) if S.X in seen else None,
                     "h": float(fh) if S.H in seen else None, "margin": float(fm)}
        intervals = [Interval(float(a), float(b), float(c), float(d), float(w)) for a, b, c, d, w in g["I"]]
        if g["R"]:
            intervals.append(Interval(float(g["RT"]), float(st["PT"]), float(g["RX"]), float(st["PX"]),
                                      float(g["RW"])))
        nm = g["NM"]
        return Verdict(it.id, it.name, it.formula, status, float(value) if lower == upper else None,
                       float(lower), float(upper), float(nm) if nm < INF else None, first, intervals,
                       "; ".join(reasons))
