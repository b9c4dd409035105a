"""Offline evaluation of a specification file over a final-approach window.

Semantics (DESIGN.md, "Specification semantics"):

* Φi's margin at a sample is the smallest signed margin of its bounds (positive inside);
  the normalised margin divides each bound's margin by the bound's width.
* Φ is judged as (Φ1 ∧ … ∧ Φ5) U (h ≤ h_f) with rtamt's discrete-time until:
  ρ = max_k min(ψ_k, min_{j<k} φ_j).  This is vectorised here (prefix minimum, then a
  maximum) because it is the hot path of fleet runs and falsification:
  ``bench/bench_offline.py`` measures it against rtamt and stlrom, and the tests hold it
  equal to rtamt on random traces.
* Each Φi is judged over the window, as the invariant "always Φi" on the samples before
  h ≤ h_f is first met (rtamt: ``always(Φi)`` on those samples): its robustness is its
  worst margin there.  (Φi U (h ≤ h_f) would cap every Φi's robustness at the last
  sample's h_f − h, a few centimetres, which tells a reader nothing about Φi.)
* Undecidable samples (missing signal values, a gap in the data, the end of a track that
  stops before h ≤ h_f) are unknown values: the robustness is then an interval
  [lower, upper] computed with the unknowns at −∞ and +∞; satisfied only if lower > 0,
  violated only if upper < 0, unknown otherwise — never satisfied by default.
* Speed and memory: the bounds are compiled to straight-line numpy code once per parameter
  values; the margins are evaluated in blocks and summarised for their verdicts, so an
  evaluation keeps only Φ's margin and ψ; a verdict's per-sample arrays and violation
  intervals are computed when first read (:class:`PerSample`, :class:`Intervals`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from typing import NamedTuple

import numpy as np

from . import signals as S
from .spec import ArrayCode, Bounds, BoundSpec, Spec
from .trace import Trace
from .verdict import (UNKNOWN, Intervals, PerSample, Verdict, blockers, parameter_missing, settle_conjunction,
                      status_of, unknown_reasons)

_min = np.minimum.reduce  # ndarray.min without its Python wrapper: called ~15 times per evaluation


class _BoundArrays:
    """Recipe of a bound specification's arrays (a class, not a closure: results pickle)."""

    def __init__(self, spec: BoundSpec, columns: dict, values: dict):
        self.spec, self.columns, self.values = spec, columns, values

    def __call__(self) -> tuple:
        margin, norm, (_, lo, hi) = spec_margins(self.spec, self.columns, self.values)
        return margin, norm, (lo, hi)


class _ConjunctionArrays:
    """Recipe of Φ's arrays: the minimum of its conjuncts', folded in the evaluation's order;
    all unknown (NaN) when a conjunct could not be evaluated."""

    def __init__(self, conjuncts: list, n: int):
        self.conjuncts, self.n = conjuncts, n

    def __call__(self) -> tuple:
        conj, nconj = np.full(self.n, np.inf), np.full(self.n, np.inf)
        for v in self.conjuncts:
            if v.per_sample is None:
                conj.fill(np.nan)
                nconj.fill(np.nan)
                continue
            m, nm, _ = v.per_sample.arrays()
            np.minimum(conj, m, out=conj)
            np.minimum(nconj, nm, out=nconj)
        return conj, nconj, None


def until_robustness(phi: np.ndarray, psi: np.ndarray) -> float:
    """ρ(φ U ψ) at the first sample, rtamt's discrete-time semantics; −inf for no samples.
    ``phi`` and ``psi`` hold no NaN (:func:`until_interval` sees to it)."""
    if len(phi) == 0:
        return -np.inf
    prefix = np.empty_like(phi)
    prefix[0] = np.inf
    # without NaN fmin is minimum; numpy's fmin.accumulate is 1.6x faster than minimum's
    np.fmin.accumulate(phi[:-1], out=prefix[1:])
    return float(np.minimum(psi, prefix).max())


def until_interval(phi: np.ndarray, psi: np.ndarray) -> tuple[float, float, float]:
    """(known-sample value, lower, upper) of ρ(φ U ψ) with NaN meaning unknown."""
    if len(phi) and not (np.isnan(_min(phi)) or np.isnan(_min(psi))):  # min is NaN iff one is: one pass
        r = until_robustness(phi, psi)
        return r, r, r
    phi_nan, psi_nan = np.isnan(phi), np.isnan(psi)
    if not (phi_nan.any() or psi_nan.any()):
        r = until_robustness(phi, psi)
        return r, r, r
    lower = until_robustness(np.where(phi_nan, -np.inf, phi), np.where(psi_nan, -np.inf, psi))
    upper = until_robustness(np.where(phi_nan, np.inf, phi), np.where(psi_nan, np.inf, psi))
    known = ~(phi_nan | psi_nan)
    value = until_robustness(phi[known], psi[known]) if known.any() else np.nan
    return value, lower, upper


@dataclass
class Window:
    """The samples judged, with the markers of what cannot be known."""

    trace: Trace
    unknown_after: np.ndarray  # bool per sample: a gap of unknown behaviour follows it
    open_end: bool  # the data end before h ≤ h_f: the future is unknown
    gap_reasons: list[str] = field(default_factory=list)
    # when heights are unusable the window ends by distance instead: ψ per sample given here
    psi: np.ndarray | None = None
    # ± uncertainty of h (the altitude datum): bounds on h are decided only beyond it
    h_uncertainty: float = 0.0
    # the window's start is not in the data (the track starts inside the window, or the gate
    # was passed in a gap): what came before its first sample is unseen
    open_start: bool = False
    # the window ends at the data's last sample, where h ≤ h_f holds only within the datum's
    # uncertainty: the end itself is not certain (the future after it unknown)
    end_uncertain: bool = False
    # the framed signals of ``trace`` as float arrays, where the judge holds them (each looked
    # up in the frame instead costs 15-25 µs): the same values as its columns
    columns: dict[str, np.ndarray] | None = None


# samples per block: the bounds' temporaries stay in the CPU cache, and at 128 kB they are
# below glibc's mmap threshold, so they come from the heap and are reused, not faulted in afresh
BLOCK = 16000


def spec_margins(spec: BoundSpec, columns: dict, values: dict):
    """Per-sample margin, normalised margin, bounded signal and envelope of a bound spec.

    Long traces are evaluated in blocks of ``BLOCK`` samples (elementwise, so the values are
    the same), whose temporaries stay in the CPU cache and come from the heap, not from fresh
    pages (bench/bench_offline.py)."""
    bound = spec.bind(values)
    n = len(columns[bound[0][0]])
    with np.errstate(divide="ignore", invalid="ignore"):
        fn = _margins_code(bound)
        if n <= BLOCK:
            m, nm, env = fn(columns)
            return m, (m / fn.scale if nm is None else nm), env
        margin, norm = np.empty(n), np.empty(n)
        env_lo = env_hi = None
        for a in range(0, n, BLOCK):
            part = {k: v[a:a + BLOCK] for k, v in columns.items()}
            m, nm, (sig, lo, hi) = fn(part)
            margin[a:a + BLOCK], norm[a:a + BLOCK] = m, (m / fn.scale if nm is None else nm)
            if env_lo is None:
                env_lo = np.empty(n) if np.ndim(lo) else lo
                env_hi = np.empty(n) if np.ndim(hi) else hi
            if np.ndim(lo):
                env_lo[a:a + BLOCK] = lo
            if np.ndim(hi):
                env_hi[a:a + BLOCK] = hi
        return margin, norm, (sig, env_lo, env_hi)


def _margins_code(bound: Bounds):
    """The bounds' compiled margins, a function of a block's columns (made once)."""
    fn = bound.derived.get("margins")
    if fn is None:
        fn = bound.derived["margins"] = _compile_margins(bound)
    return fn


def _compile_margins(bound: Bounds):
    """Straight-line numpy code for the margins of a bound specification: per bound
    m = min(s − lo, hi − s) and m / (hi − lo), NaN where the width is not positive; the
    specification's margin is the minimum over its bounds (NaN propagating), its normalised
    margin the minimum of the defined ones.  Written once per set of parameter values, with
    the arithmetic in place where it can be (:class:`specmon.spec.ArrayCode`): interpreted
    instead, the tree walks and checks cost more than the arithmetic on a short trace, and
    fresh temporaries more than it on a 10⁴-sample one (bench/bench_offline.py).  The
    caller holds ``np.errstate`` for the divisions.

    The function returns (margin, normalised margin, (signal, lower, upper)); for a single
    bound of constant positive width (Φ1, Φ2) the normalised margin is None and the width is
    the function's ``scale``: the normalised margin is margin / scale, whose minimum is the
    margin's minimum / scale exactly (rounding is monotone), so a verdict needs no division
    per sample."""
    code = ArrayCode()
    add = code.lines.append

    def ref(v) -> str:  # a variable's name, or a number made one
        return code.constant(v) if isinstance(v, float) else v

    env = scale = None
    for k, (signal, lower, upper) in enumerate(bound):
        s = code.signal(signal)
        lo = hi = None  # a variable, or a number for a constant bound
        if lower is not None:
            lo = lower.constant if lower.constant is not None else code.emit(lower.tree)[0]
        if upper is not None:
            hi = upper.constant if upper.constant is not None else code.emit(upper.tree)[0]
        m, n, w = code.name("m"), code.name("n"), code.name("w")
        if lo is not None:
            add(f"{m} = np.subtract({s}, {ref(lo)})")
            if hi is not None:
                add(f"np.minimum({m}, np.subtract({ref(hi)}, {s}), out={m})")
        else:
            add(f"{m} = np.subtract({ref(hi)}, {s})")
        if all(v is None or isinstance(v, float) for v in (lo, hi)):  # a constant width
            width = (hi - lo) if lo is not None and hi is not None else abs(hi if hi is not None else lo)
            if len(bound) == 1 and width > 0:  # margin / width when asked (see above)
                scale = width
                add(f"{n} = None")
            else:
                add(f"{n} = {m} / {ref(width)}" if width > 0 else f"{n} = np.full({m}.shape, np.nan)")
        else:  # a width per sample: a fresh array, divided in place; unusable widths give NaN
            if lo is not None and hi is not None:
                add(f"{w} = {ref(hi)} - {ref(lo)}")
            else:
                add(f"{w} = np.abs({ref(hi if hi is not None else lo)})")
            add(f"if {w}.size and np.minimum.reduce({w}) > 0:")  # the usual case: every width positive, no mask
            add(f"    {n} = np.divide({m}, {w}, out={w})")
            add("else:")
            add(f"    unusable = ~({w} > 0)")
            add(f"    {n} = np.divide({m}, {w}, out={w})")
            add(f"    {n}[unusable] = np.nan")
        if k == 0:
            add(f"margin, norm = {m}, {n}")
        else:
            add(f"np.minimum(margin, {m}, out=margin)")
            add(f"np.fmin(norm, {n}, out=norm)")
        if env is None:  # scalars stay scalars (a constant bound): reports broadcast them
            env = (repr(signal), ref(lo if lo is not None else -np.inf), ref(hi if hi is not None else np.inf))
    fn = code.function(f"margin, norm, ({env[0]}, {env[1]}, {env[2]})", "<margins>")
    fn.scale = scale
    return fn


def evaluate(window: Window, spec: Spec, values: dict, unavailable: dict[str, str] | None = None) -> list[Verdict]:
    """Verdicts of Φ (first) and of each Φi over ``window``.

    ``unavailable`` maps a signal or parameter name to the reason it cannot be used (V_so
    unknown, datum unresolved); the specifications that need it are unknown with that reason.

    The margins are evaluated block by block (``BLOCK`` samples): each block's margins lower
    Φ's margin and are summarised for their verdict (:class:`_Gathered`), then dropped, so
    that the memory of an evaluation is Φ's margin and ψ whatever the length of the trace.
    Fresh whole-trace arrays per specification cost more than the arithmetic, as page faults
    (bench/bench_offline.py); the per-sample arrays are computed again when a plot asks.
    """
    unavailable = dict(unavailable or {})
    tr = window.trace
    n = len(tr.data.index)
    names = spec.names(values)
    cols = _columns(tr, names.signals, window.columns)
    x, h = cols.get(S.X), cols.get(S.H)
    for p in names.missing:
        unavailable.setdefault(p, parameter_missing([p]))

    # until right-hand side ψ, with phantom unknown samples after gaps and at an open end
    f = spec.formula
    psi = window.psi
    if f is not None and psi is None:
        if f.signal not in cols:
            psi = np.full(n, np.nan)
        else:  # even when the signal is only approximate (unavailable), it still ends the window
            psi = np.asarray(f.upper.bind(values)(cols), dtype=float) - cols[f.signal]
            if psi.shape != (n,):
                psi = np.broadcast_to(psi, (n,)).astype(float)
    reached, end = _window_end(psi, n)
    # what the verdicts share; the window's end (h ≤ h_f) is taken on the nominal datum,
    # only the bounds on h widen with its uncertainty
    ctx = _Judging(window, cache(lambda: tr.t), x, h, reached, end,
                   incomplete=bool(window.unknown_after[:end].any()) or (window.open_end and end == n)
                   or window.open_start or window.end_uncertain)

    conjuncts = set(f.conjuncts) if f is not None else set()
    spread = {sp.id: window.h_uncertainty if S.H in names.needs[sp.id] else 0.0 for sp in spec.specs}
    # Φ's margin, the minimum of its conjuncts' (NaN propagates: unknown stays unknown), and
    # with a datum spread its two ends
    conj = np.full(n, np.inf) if f is not None else None
    spread_ends = (np.full(n, np.inf), np.full(n, np.inf)) if any(spread[c] for c in conjuncts) else None
    verdicts: list[Verdict] = []
    plain_worst: dict[str, float | None] = {}  # the conjuncts' smallest normalised margins
    with np.errstate(divide="ignore", invalid="ignore"):  # the normalised margins' divisions
        for sp in spec.specs:
            needs = names.needs[sp.id]
            blocking = blockers(needs, unavailable, cols)
            if blocking:
                verdicts.append(Verdict.blocked(sp.id, sp.name, sp.formula, blocking))
                plain_worst[sp.id] = None
                if sp.id in conjuncts:
                    for a in (conj, *(spread_ends or ())):
                        a.fill(np.nan)
                continue
            inside = sp.id in conjuncts
            gathered = _gather(sp.bind(values), cols, n, end, conj if inside else None,
                               spread_ends if inside else None, spread[sp.id])
            worst, plain_worst[sp.id] = gathered.worst_normalised()
            verdicts.append(_invariant_verdict(ctx, sp, gathered, worst, spread[sp.id],
                                               PerSample(_BoundArrays(sp, cols, values))))

    if f is not None:
        inside = [v for v in verdicts if v.id in conjuncts]  # in the order of the fold
        per_sample = PerSample(_ConjunctionArrays(inside, n))
        # Φ's normalised margin per sample is its conjuncts' minimum, NaN where one has none;
        # its worst finite value is the smallest of theirs when each of theirs is a plain
        # minimum (no NaN, finite), and is looked for sample by sample otherwise
        if f.conjuncts and all(plain_worst.get(cid) is not None for cid in f.conjuncts):
            worst = min(plain_worst[cid] for cid in f.conjuncts) if end else None
        else:
            worst = _worst_normalised(per_sample.arrays()[1], end)[0]
        phi = _until_verdict(ctx, f, conj, psi, spread_ends, worst, per_sample,
                             datum_spread=any(spread[c] for c in conjuncts))
        verdicts.insert(0, settle_conjunction(phi, inside, f.signal, unavailable))
    return verdicts


def _gather(bound: Bounds, cols: dict, n: int, end: int, conj: np.ndarray | None,
            spread_ends: tuple[np.ndarray, np.ndarray] | None, spread: float) -> "_Gathered":
    """A bound specification's margins block by block: Φ's margin (and the ends of its datum
    spread) lowered to them, and their summary over the judged samples (before ``end``)."""
    gathered, fn = _Gathered(), _margins_code(bound)
    for a in range(0, n, BLOCK):
        part = cols if n <= BLOCK else {k: v[a:a + BLOCK] for k, v in cols.items()}
        m, nm, _ = fn(part)
        b = a + len(m)
        if conj is not None:
            np.minimum(conj[a:b], m, out=conj[a:b])
        if spread_ends is not None:
            lo, hi = spread_ends[0][a:b], spread_ends[1][a:b]
            np.minimum(lo, m - spread, out=lo)
            np.minimum(hi, m + spread, out=hi)
        if a < end:
            gathered.add(m[:end - a], a)
            if nm is None:
                gathered.add_scaled(m[:end - a], fn.scale)
            else:
                gathered.add_normalised(nm[:end - a])
    return gathered


class _Gathered:
    """What a verdict needs of a margin over the judged samples, gathered block by block:
    its minimum over the known samples, how many are unknown, the first negative one; and
    the worst value of the normalised margin."""

    __slots__ = ("samples", "lowest_known", "unknown", "first", "first_margin", "block_low",
                 "norm_samples", "norm_plain", "norm_fmin", "norm_finite")

    def __init__(self):
        self.samples = self.unknown = self.norm_samples = 0
        self.lowest_known = np.inf
        self.first, self.first_margin = -1, np.nan
        self.norm_plain = self.norm_fmin = self.norm_finite = np.inf

    def add(self, m: np.ndarray, offset: int) -> None:
        if not len(m):
            return
        self.samples += len(m)
        low = self.block_low = float(_min(m))  # NaN if any sample is unknown: one pass in the usual case
        if low != low:
            unknown = np.isnan(m)
            self.unknown += int(unknown.sum())
            known = m[~unknown]
            low = float(_min(known)) if len(known) else np.inf
        self.lowest_known = min(self.lowest_known, low)
        if self.first < 0 and low < 0:  # the first violation: the first negative sample
            i = int((m < 0).argmax())
            self.first, self.first_margin = offset + i, float(m[i])

    def add_scaled(self, m: np.ndarray, scale: float) -> None:
        """The normalised margin m / scale (scale > 0) of the block just added."""
        if not len(m):
            return
        low = self.block_low / scale  # min(m / scale), exactly: rounding is monotone
        if -np.inf < low < np.inf:  # no NaN, no infinity: nothing else to look for
            self._add_norm_minima(len(m), low, low, low)
        else:
            self.add_normalised(m / scale)

    def add_normalised(self, norm: np.ndarray) -> None:
        if not len(norm):
            return
        plain = float(_min(norm))  # NaN if any sample has none
        if -np.inf < plain < np.inf:  # no NaN, no −inf: the block's smallest is finite
            fmin = finite = plain
        else:
            fmin = float(np.fmin.reduce(norm))  # the smallest non-NaN value (NaN if none)
            finite = float(np.min(norm, where=np.isfinite(norm), initial=np.inf))
        self._add_norm_minima(len(norm), plain, fmin, finite)

    def _add_norm_minima(self, samples: int, plain: float, fmin: float, finite: float) -> None:
        """A block's plain minimum (NaN if a sample has none), smallest non-NaN value and
        smallest finite value, into the running ones."""
        self.norm_samples += samples
        if plain != plain or self.norm_plain != self.norm_plain:
            self.norm_plain = np.nan
        else:
            self.norm_plain = min(self.norm_plain, plain)
        if fmin == fmin:
            self.norm_fmin = min(self.norm_fmin, fmin)
        self.norm_finite = min(self.norm_finite, finite)

    def worst_normalised(self) -> tuple[float | None, float | None]:
        """As :func:`_worst_normalised` on the whole judged normalised margin."""
        if not self.norm_samples:
            return None, None
        if -np.inf < self.norm_plain < np.inf:
            return self.norm_plain, self.norm_plain
        w = self.norm_fmin if self.norm_fmin != -np.inf else self.norm_finite
        return (w if -np.inf < w < np.inf else None), None

    def invariant(self, incomplete: bool, spread: float = 0.0) -> tuple[float, float, float]:
        """(known-sample value, lower, upper) of "always" over the margin, widened by the
        datum's ``spread``: unknown samples or ``incomplete`` data (a gap, or data that stop
        early) leave room for an unseen violation.  min(m − s) is min(m) − s exactly
        (rounding is monotone), so the ends come from the minimum."""
        if not self.samples:
            return np.nan, -np.inf, np.inf
        known = self.lowest_known < np.inf
        value = self.lowest_known if known else np.nan
        if incomplete or self.unknown:
            lower = -np.inf
        else:
            lower = value - spread if spread else value
        upper = (self.lowest_known + spread if spread else self.lowest_known) if known else np.inf
        return value, lower, upper


def _worst_normalised(norm: np.ndarray, end: int) -> tuple[float | None, float | None]:
    """(worst finite normalised margin before ``end``, or None; the same when it is the plain
    minimum of those samples — none NaN, none infinite — else None)."""
    g = _Gathered()
    g.add_normalised(norm[:end])
    return g.worst_normalised()


def _columns(tr: Trace, names: tuple[str, ...], held: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """The numeric columns of ``names`` as float arrays (views where the data are float
    already): only those, as a trace may carry many more (positions, raw fields); ``held``:
    some of them, as the window holds them."""
    data, out = tr.data, {}
    present = data.columns
    for c in names:  # one lookup each: a pandas Series costs ~10 µs, more than a margin
        if held is not None and c in held:
            out[c] = held[c]
        elif c in present and (col := data[c]).dtype.kind in "fiub":
            out[c] = col.to_numpy(dtype=float)
    return out


class _Judging(NamedTuple):
    """What the verdicts of one evaluation share."""

    window: Window
    times: object  # the samples' times, read when first needed
    x: np.ndarray | None
    h: np.ndarray | None
    reached: bool  # ψ ≥ 0 met
    end: int  # first sample where it is, else n
    incomplete: bool  # a gap before the end, or data that stop before it


def _invariant_verdict(ctx: _Judging, sp: BoundSpec, g: _Gathered, worst_norm, spread: float,
                       per_sample: PerSample) -> Verdict:
    """Φi: "always" over the judged samples, decided only when both ends of what the datum's
    uncertainty (``spread``) allows agree."""
    value, lower, upper = g.invariant(ctx.incomplete, spread)
    return _verdict(ctx, sp.id, sp.name, sp.formula, value, lower, upper, g, worst_norm, bool(spread),
                    sp.bounds[0].signal, per_sample)


def _until_verdict(ctx: _Judging, f, conj: np.ndarray, psi: np.ndarray, spread_ends, worst_norm,
                   per_sample: PerSample, datum_spread: bool = False) -> Verdict:
    """Φ: its conjunction until ψ, with the phantom unknown samples of gaps and an open end;
    with a datum spread, the lower and upper ends from the conjunction's two ends."""
    window = ctx.window
    gap_rows = np.flatnonzero(window.unknown_after) + 1

    def extend(a: np.ndarray, in_gap: float = np.nan) -> np.ndarray:
        """Insert an unknown sample after each gap (``in_gap`` its value), one before an open
        start (the same) and one at an open end (unknown)."""
        out = np.insert(a, gap_rows, in_gap) if len(gap_rows) else a
        if window.open_start:
            out = np.insert(out, 0, in_gap)
        return np.append(out, np.nan) if window.open_end or window.end_uncertain else out

    # a gap hides the conjuncts' behaviour, not the window's end: the end is where the data
    # show h ≤ h_f, as for the conjuncts' own window, so ψ is −∞ in a gap (Φ and a conjunct
    # violated before the end never disagree); the unknown future of an open end may end it
    psi_ext = extend(psi, -np.inf)
    psi_low = psi_ext
    if window.end_uncertain:  # the lower end: h ≤ h_f may not hold at the data's last samples
        psi_low = psi.copy()
        psi_low[ctx.end:] = np.nan
        psi_low = extend(psi_low, -np.inf)
    value, lower, upper = until_interval(extend(conj), psi_ext)
    lower = until_interval(extend(conj), psi_low)[1] if window.end_uncertain else lower
    if spread_ends is not None:
        lower = until_interval(extend(spread_ends[0]), psi_low)[1]
        upper = until_interval(extend(spread_ends[1]), psi_ext)[2]
    g = _Gathered()
    g.add(conj[:ctx.end], 0)
    return _verdict(ctx, f.id, f.name, f.text, value, lower, upper, g, worst_norm, datum_spread, "", per_sample)


def _verdict(ctx: _Judging, sid, name, formula, value, lower, upper, g: _Gathered, worst_norm,
             spread: bool, signal: str, per_sample: PerSample) -> Verdict:
    window = ctx.window
    status = status_of(lower, upper)
    reason = "" if status != UNKNOWN else unknown_reasons(
        g.unknown, window.gap_reasons, window.open_end and not ctx.reached, window.h_uncertainty if spread else 0.0)
    first, intervals = None, []
    if g.first >= 0:  # the first violation is where the first run of negative margins starts
        i, x, h = g.first, ctx.x, ctx.h
        first = {"t": _time_at(window.trace, i), "x": float(x[i]) if x is not None else None,
                 "h": float(h[i]) if h is not None else None, "margin": g.first_margin}
        intervals = Intervals(_judged_margin(per_sample, ctx.end), ctx.times, x)
    # a number when the data decide it exactly; an interval (lower, upper) otherwise
    exact = lower == upper or (np.isfinite(lower) and np.isfinite(upper))
    return Verdict(sid, name, formula, status, value if exact else None, lower, upper,
                   worst_norm, first, intervals, reason, signal, per_sample)


def _time_at(trace: Trace, i: int) -> float:
    """One sample's time, without reading the whole column (a pandas Series costs ~10 µs)."""
    data = trace.data
    return float(data.iat[i, data.columns.get_loc(S.TIME)])


def _judged_margin(per_sample: PerSample, end: int):
    return lambda: per_sample.arrays()[0][:end]


def _window_end(psi: np.ndarray | None, n: int) -> tuple[bool, int]:
    """(ψ ≥ 0 met?, index of the first sample where it is, else n)."""
    if psi is None:
        return False, n
    if not len(psi):
        return False, n
    done = psi >= 0
    i = int(done.argmax())
    return (True, i) if done[i] else (False, n)
