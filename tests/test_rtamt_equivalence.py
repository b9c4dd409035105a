"""The vectorised offline monitor against rtamt, the reference STL engine, and the paper's five
specifications checked by hand at the edges of their bounds.

rtamt gets the same folded expressions as text (``BoundExpression.rtamt()``); both evaluate
the same IEEE operations in the same order and min/max only select, so the robustness is
expected to be bit-identical, and it is asserted so (``==``, not approx).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd
import pytest
import rtamt
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from specmon import signals as S
from specmon.monitor import Window, evaluate, spec_margins, until_robustness
from specmon.verdict import SATISFIED, VIOLATED
from specmon.spec import BoundSpec, Spec, load_spec
from specmon.trace import Trace

PAPER = load_spec("paper")
VALUES = PAPER.values({"V_so": 39.5})
FRAME = (S.X, S.Y, S.H, S.U, S.V, S.W)


def rtamt_bound_spec(sp: BoundSpec, values: dict) -> str:
    """Φi in rtamt's syntax: the conjunction of ``signal >= lower`` and ``signal <= upper``."""
    parts = []
    for b in sp.bounds:
        if b.lower is not None:
            parts.append(f"({b.signal} >= {b.lower.bind(values).rtamt()})")
        if b.upper is not None:
            parts.append(f"({b.signal} <= {b.upper.bind(values).rtamt()})")
    return "(" + " and ".join(parts) + ")"


def rtamt_until_text(spec: Spec, values: dict, lhs: str) -> str:
    f = spec.formula
    return f"({lhs}) until ({f.signal} <= {f.upper.bind(values).rtamt()})"


@functools.lru_cache(maxsize=None)
def rtamt_monitor(text: str):
    """Parsed once (rtamt's parser is slow); its offline evaluate starts afresh each call."""
    mon = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in FRAME:
        mon.declare_var(name, "float")
    mon.spec = text
    mon.parse()
    return mon


def rtamt_robustness(text: str, columns: dict[str, np.ndarray]) -> float:
    """rtamt's discrete-time offline monitor: the robustness at the first sample."""
    mon = rtamt_monitor(text)
    n = len(columns[S.X])
    if n == 1:  # rtamt needs two samples to find its period; repeating one changes neither until nor always
        columns, n = {k: np.repeat(v, 2) for k, v in columns.items()}, 2
    dataset = {"time": list(range(n)), **{k: [float(v) for v in columns[k]] for k in FRAME}}
    return mon.evaluate(dataset)[0][1]


def window(columns: dict[str, np.ndarray]) -> Window:
    n = len(columns[S.X])
    df = pd.DataFrame({S.TIME: np.arange(n, dtype=float), **columns})
    return Window(Trace(df), np.zeros(n, bool), False)


@st.composite
def complete_traces(draw):
    n = draw(st.integers(1, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    k = draw(st.sampled_from([0.3, 1.0, 3.0]))
    x = np.sort(rng.uniform(-400, 2500, n))[::-1]
    return {
        S.X: x,
        S.Y: rng.normal(0, 10 * k, n),
        S.H: (x + 304.8) * math.tan(math.radians(3)) + rng.normal(0, 8 * k, n),
        S.U: rng.normal(1.3 * 39.5 + 1.0, 2.5 * k, n),
        S.V: rng.normal(0, 0.8 * k, n),
        S.W: rng.normal(2.7, 1.0 * k, n),
    }


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(complete_traces())
def test_robustness_equals_rtamt_offline(cols):
    verdicts = {v.id: v for v in evaluate(window(cols), PAPER, VALUES)}
    psi = VALUES["h_f"] - cols[S.H]
    done = np.flatnonzero(psi >= 0)
    end = int(done[0]) if len(done) else len(psi)

    conj = " and ".join(rtamt_bound_spec(sp, VALUES) for sp in PAPER.specs)
    assert verdicts["phi"].robustness == rtamt_robustness(rtamt_until_text(PAPER, VALUES, conj), cols)

    for sp in PAPER.specs:
        text = rtamt_bound_spec(sp, VALUES)
        # each Φi as the report judges it: always Φi over the samples before h ≤ h_f
        if end:
            judged = {k: v[:end] for k, v in cols.items()}
            assert verdicts[sp.id].robustness == rtamt_robustness(f"always {text}", judged), sp.id
        else:
            assert verdicts[sp.id].robustness is None  # nothing judged: no number
        # and Φi U (h ≤ h_f), the until of the paper's Φ for one conjunct
        margin, _, _ = spec_margins(sp, cols, VALUES)
        assert until_robustness(margin, psi) == rtamt_robustness(rtamt_until_text(PAPER, VALUES, text), cols)


# --- the paper's specifications by hand, at each bound's edge -----------------------------

V_SO = 39.5
TAN = lambda deg: math.tan(math.radians(deg))  # noqa: E731
EPS = 0.01  # m or m/s: "just inside" / "just outside"


def nominal(x: float) -> dict[str, float]:
    """A sample well inside every envelope at distance x (on the 3° path through the aim point)."""
    u = 1.3 * V_SO + 1.0
    return {S.X: x, S.Y: 0.0, S.H: max((x + 304.8) * TAN(3.0), 1.0), S.U: u, S.V: 0.0, S.W: 0.5 * 2 * TAN(3.0) * u}


# (spec, signal, value at the edge from the paper's Table 5 formulas at x = 500 m, side)
X_EDGE = 500.0
U_NOM = 1.3 * V_SO + 1.0
EDGES = [
    ("phi1", S.U, 1.3 * V_SO - 2.572, "lower"),  # u_c·V_so − u_l (5 kt)
    ("phi1", S.U, 1.3 * V_SO + 5.144, "upper"),  # u_c·V_so + u_u (10 kt)
    ("phi2", S.V, -1.543, "lower"),  # −δ_v (3 kt)
    ("phi2", S.V, 1.543, "upper"),
    ("phi3", S.W, 0.0, "lower"),  # w_l = 0
    ("phi3", S.W, 2.0 * TAN(3.0) * U_NOM, "upper"),  # w_u·tan α·u
    ("phi4", S.Y, -(X_EDGE + 3048.0) * TAN(2.0), "lower"),  # (x + d_r)·tan β, 10000 ft, 2°
    ("phi4", S.Y, (X_EDGE + 3048.0) * TAN(2.0), "upper"),
    ("phi5", S.H, (X_EDGE + 304.8 - 304.8) * TAN(3.0 - 0.7), "lower"),  # (x + d − t)·tan(α − α_h)
    ("phi5", S.H, (X_EDGE + 304.8 + 304.8) * TAN(3.0 + 0.7), "upper"),  # (x + d + t)·tan(α + α_h)
]


def edge_trace(signal: str, value: float) -> Window:
    rows = [nominal(x) for x in (900.0, 700.0)]
    edge = nominal(X_EDGE)
    edge[signal] = value
    rows += [edge, nominal(300.0), nominal(100.0), nominal(-300.0)]  # the last one: h ≤ h_f
    df = pd.DataFrame(rows)
    df.insert(0, S.TIME, np.arange(len(rows), dtype=float))
    return Window(Trace(df), np.zeros(len(rows), bool), False)


@pytest.mark.parametrize("sid,signal,edge,side", EDGES, ids=[f"{e[0]}-{e[3]}" for e in EDGES])
@pytest.mark.parametrize("inside", [True, False], ids=["inside", "outside"])
def test_paper_specification_at_the_edge_of_its_bound(sid, signal, edge, side, inside):
    toward_inside = 1.0 if side == "lower" else -1.0
    value = edge + toward_inside * (EPS if inside else -EPS)
    verdicts = {v.id: v for v in evaluate(edge_trace(signal, value), PAPER, VALUES)}
    v = verdicts[sid]
    assert v.status == (SATISFIED if inside else VIOLATED)
    assert v.robustness == pytest.approx(EPS if inside else -EPS, abs=1e-9)
    # Φ holds exactly when every Φi does; its robustness is capped by h_f − h at the end
    assert verdicts["phi"].status == v.status
    if not inside:
        assert verdicts["phi"].robustness == pytest.approx(-EPS, abs=1e-9)
        assert v.first_violation["t"] == 2.0 and v.first_violation["x"] == X_EDGE
        assert [(i.t_start, i.t_end) for i in v.intervals] == [(2.0, 2.0)]
    else:
        assert v.first_violation is None and not v.intervals
        others = [o for o in verdicts.values() if o.id not in ("phi", sid)]
        assert all(o.status == SATISFIED for o in others)


def test_violation_intervals_are_runs_of_negative_margin_and_survive_pickling():
    """Intervals are built only when read; they equal the list of runs and pickle as it."""
    import pickle

    from specmon.verdict import Interval

    xs = [900.0, 800.0, 700.0, 600.0, 500.0, 400.0, 300.0, 200.0, -300.0]  # the last: h ≤ h_f
    rows = [nominal(x) for x in xs]
    for i in (2, 3, 6):  # two runs of Φ2 violations: samples 2-3 and 6
        rows[i][S.V] = 2.0 + i / 10
    df = pd.DataFrame(rows)
    df.insert(0, S.TIME, np.arange(len(rows), dtype=float) * 0.5)
    v = {v.id: v for v in evaluate(Window(Trace(df), np.zeros(len(rows), bool), False), PAPER, VALUES)}["phi2"]
    assert len(v.intervals) == 2
    want = [Interval(1.0, 1.5, 700.0, 600.0, 1.543 - 2.3), Interval(3.0, 3.0, 300.0, 300.0, 1.543 - 2.6)]
    assert [tuple(pytest.approx(a) for a in i) for i in v.intervals] == [tuple(w) for w in want]
    assert v.intervals == list(v.intervals) and list(v.intervals) == v.intervals
    again = pickle.loads(pickle.dumps(v))
    assert type(again.intervals) is list and again.intervals == v.intervals
    assert v.to_dict()["intervals"][1]["t_start"] == 3.0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(complete_traces(), st.booleans())
def test_per_sample_arrays_are_those_the_verdicts_were_judged_on(cols, v_so_known):
    """The per-sample arrays are computed when first read, after the verdicts; they must be
    the ones judged: each Φi's robustness is the minimum of its margin before h ≤ h_f, Φ's
    margin is its conjuncts' minimum, and they read the same after pickling, before first use."""
    import pickle

    values = VALUES if v_so_known else {k: v for k, v in VALUES.items() if k != "V_so"}
    verdicts = evaluate(window(cols), PAPER, values)
    shipped = pickle.loads(pickle.dumps(verdicts))  # no array read yet: the recipe travels
    by_id = {v.id: v for v in verdicts}
    psi = VALUES["h_f"] - cols[S.H]
    done = np.flatnonzero(psi >= 0)
    end = int(done[0]) if len(done) else len(psi)
    for sp in PAPER.specs:
        v = by_id[sp.id]
        if not v_so_known and sp.id == "phi1":
            assert v.status == "unknown" and v.margin is None and v.envelope is None
            continue
        margin, norm, (_, lo, hi) = spec_margins(sp, cols, values)
        assert np.array_equal(v.margin, margin) and np.array_equal(v.normalised_margin, norm, equal_nan=True)
        assert all(np.array_equal(a, b) for a, b in zip(v.envelope, (lo, hi)))
        if end:
            assert v.robustness == margin[:end].min()
    phi = by_id["phi"]
    if v_so_known:
        want = functools.reduce(np.minimum, [by_id[sp.id].margin for sp in PAPER.specs])
        assert np.array_equal(phi.margin, want)
    else:  # a conjunct without a margin leaves Φ's margin unknown at every sample
        assert np.isnan(phi.margin).all()
    for a, b in zip(verdicts, shipped):
        assert (a.margin is None) == (b.margin is None)
        if a.margin is not None:
            assert np.array_equal(a.margin, b.margin, equal_nan=True)
            assert np.array_equal(a.normalised_margin, b.normalised_margin, equal_nan=True)


# --- the online monitor against rtamt's online monitor -------------------------------------


def rtamt_online_lower_bound():
    """rtamt's online monitor cannot do Φ's unbounded until; what the online until knows after
    each sample — its lower bound — is the past-time formula once(ψ ∧ prev historically φ)."""
    mon = rtamt.StlDiscreteTimeSpecification()
    for name in FRAME:
        mon.declare_var(name, "float")
    conj = " and ".join(rtamt_bound_spec(sp, VALUES) for sp in PAPER.specs)
    f = PAPER.formula
    mon.spec = f"once(({f.signal} <= {f.upper.bind(VALUES).rtamt()}) and (prev (historically ({conj}))))"
    mon.parse()
    return mon


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(complete_traces())
def test_online_lower_bound_equals_rtamt_online_monitor(cols):
    from specmon.online import OnlineMonitor

    rt = rtamt_online_lower_bound()  # a fresh one: rtamt 0.4.10's reset() fails before a first update
    mon = OnlineMonitor(PAPER, VALUES)
    for i in range(len(cols[S.X])):
        sample = {S.TIME: float(i), **{k: float(cols[k][i]) for k in FRAME}}
        lower, _ = mon.update(sample).interval("phi")
        assert lower == rt.update(i, [(k, sample[k]) for k in FRAME]), i
