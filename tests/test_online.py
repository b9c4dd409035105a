"""The online monitor against the offline one: the same verdicts at the end, exactly, and a
running interval that is the offline interval of the prefix with an unknown future."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from specmon import signals as S
from specmon.monitor import Window, evaluate
from specmon.verdict import SATISFIED, UNKNOWN, VIOLATED
from specmon.online import OnlineMonitor
from specmon.spec import load_spec, parse_spec
from specmon.trace import Trace

PAPER = load_spec("paper")
FRAME = (S.X, S.Y, S.H, S.U, S.V, S.W)
FIELDS = ("status", "robustness", "lower", "upper", "normalised", "first_violation", "reason", "signal")


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b if a is None or b is None else a == b


def assert_same_verdicts(offline, online):
    assert [v.id for v in offline] == [v.id for v in online]
    for a, b in zip(offline, online):
        for f in FIELDS:
            assert same(getattr(a, f), getattr(b, f)), (a.id, f, getattr(a, f), getattr(b, f))
        assert len(a.intervals) == len(b.intervals), (a.id, a.intervals, b.intervals)
        for p, q in zip(a.intervals, b.intervals):
            assert all(same(getattr(p, k), getattr(q, k)) for k in ("t_start", "t_end", "x_start", "x_end", "worst"))
        for arr in ("margin", "normalised_margin"):
            pa, pb = getattr(a, arr), getattr(b, arr)
            assert (pa is None) == (pb is None), (a.id, arr)
            if pa is not None:
                assert np.array_equal(pa, pb, equal_nan=True), (a.id, arr)
        assert (a.envelope is None) == (b.envelope is None)
        if a.envelope is not None:
            assert all(np.array_equal(p, q, equal_nan=True) for p, q in zip(a.envelope, b.envelope))


def run_online(mon: OnlineMonitor, rows: list[dict], gap_after: np.ndarray, reasons: dict[int, str]):
    statuses = []
    for i, row in enumerate(rows):
        statuses.append(mon.update(row))
        if gap_after[i]:
            mon.mark_gap(reasons[i])
    return statuses


def window_of(rows: list[dict], gap_after, open_end, reasons, **kw) -> Window:
    df = pd.DataFrame(rows)
    for c in df.columns:  # None means unknown; offline that is NaN in a numeric column
        df[c] = pd.to_numeric(df[c], errors="coerce")
    return Window(Trace(df), np.asarray(gap_after, bool), open_end, [reasons[i] for i in np.flatnonzero(gap_after)],
                  **kw)


@st.composite
def traces(draw):
    """Approach-like traces around the paper's envelopes, with the defects real data have."""
    n = draw(st.integers(1, 30))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    x = np.linspace(draw(st.floats(200, 3000)), draw(st.floats(-300, 100)), n)
    spread = draw(st.sampled_from([0.2, 1.0, 3.0]))  # small: near the bounds; large: violations
    cols = {
        S.TIME: np.cumsum(rng.uniform(0.5, 2.0, n)),
        S.X: x,
        S.Y: rng.normal(0, 8 * spread, n),
        S.H: (x + 304.8) * np.tan(np.radians(3)) + rng.normal(0, 6 * spread, n),
        S.U: rng.normal(51.3, 2 * spread, n),
        S.V: rng.normal(0, 0.8 * spread, n),
        S.W: rng.normal(2.6, 0.8 * spread, n),
    }
    p_nan = draw(st.sampled_from([0.0, 0.0, 0.05, 0.3]))
    rows = []
    absent = draw(st.sets(st.sampled_from([S.V, S.W, S.Y]), max_size=1)) if draw(st.booleans()) else set()
    for i in range(n):
        row = {}
        for k, col in cols.items():
            if k in absent:
                continue
            v = float(col[i])
            r = rng.random()
            if k != S.TIME and r < p_nan:
                v = math.nan if r < p_nan / 2 else None
            if k != S.TIME and k not in (S.X, S.H) and rng.random() < p_nan / 4:
                continue  # a missing key: unknown at this sample
            row[k] = v
        rows.append(row)
    gap_after = rng.random(n) < draw(st.sampled_from([0.0, 0.1, 0.3]))
    open_end = draw(st.booleans())
    return rows, gap_after, open_end


@st.composite
def settings_(draw):
    values = PAPER.values({"V_so": 39.5} if draw(st.booleans()) else {})
    unavailable = {}
    if draw(st.integers(0, 4)) == 0:
        unavailable[S.H] = "height above the threshold unknown: no datum"
    h_unc = draw(st.sampled_from([0.0, 0.0, 2.5]))
    return values, unavailable, h_unc


def check_online_equals_offline(trace, setup):
    rows, gap_after, open_end = trace
    values, unavailable, h_unc = setup
    reasons = {i: f"gap after sample {i}" for i in range(len(rows))}
    offline = evaluate(window_of(rows, gap_after, open_end, reasons, h_uncertainty=h_unc), PAPER, values, unavailable)
    mon = OnlineMonitor(PAPER, values, unavailable, h_uncertainty=h_unc)
    run_online(mon, rows, gap_after, reasons)
    assert_same_verdicts(offline, mon.finish(open_end))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces(), settings_())
def test_online_equals_offline_at_the_end(trace, setup):
    check_online_equals_offline(trace, setup)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces(), settings_(), st.integers(1, 7))
def test_offline_in_small_blocks_equals_online(trace, setup, block):
    """The offline evaluator summarises each block's margins and drops them: blocks of a few
    samples (and so many block edges, unknown samples, violations and gaps across them)
    give the verdicts of the online monitor, exactly."""
    from specmon import monitor

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(monitor, "BLOCK", block)
        check_online_equals_offline(trace, setup)


@pytest.mark.long
@settings(max_examples=5000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces(), settings_())
def test_online_equals_offline_at_the_end_many(trace, setup):
    check_online_equals_offline(trace, setup)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces(), settings_())
def test_running_interval_is_the_offline_interval_of_the_prefix(trace, setup):
    """After sample k the online interval is the offline one of samples 0..k with an open end,
    it only narrows, and a decided verdict never changes (each is announced once)."""
    rows, gap_after, open_end = trace
    values, unavailable, h_unc = setup
    reasons = {i: f"gap after sample {i}" for i in range(len(rows))}
    mon = OnlineMonitor(PAPER, values, unavailable, h_uncertainty=h_unc)
    statuses = run_online(mon, rows, gap_after, reasons)
    final = {v.id: v for v in mon.finish(open_end)}
    announced: dict[str, str] = {}
    previous = None
    for k, status in enumerate(statuses):
        prefix_gaps = gap_after[: k + 1].copy()
        prefix_gaps[k] = False  # the gap after sample k is marked after its update
        off = {v.id: v for v in evaluate(window_of(rows[: k + 1], prefix_gaps, True, reasons, h_uncertainty=h_unc),
                                         PAPER, values, unavailable)}
        for sid in status.ids:
            lo, hi = status.interval(sid)
            if off[sid].lower is None:  # offline: no such column yet; online: unknown at every sample
                assert (lo, hi) == (-math.inf, math.inf)
            else:
                assert (lo, hi) == (off[sid].lower, off[sid].upper), (k, sid)
            if final[sid].lower is not None:
                assert lo <= final[sid].lower and hi >= final[sid].upper
            if previous is not None:
                plo, phi_ = previous.interval(sid)
                assert lo >= plo and hi <= phi_, (k, sid)
            s = status.status(sid)
            if sid in announced:
                assert s == announced[sid]
        for c in status.changes:
            assert c.id not in announced and c.status in (SATISFIED, VIOLATED)
            assert status.status(c.id) == c.status
            announced[c.id] = c.status
        previous = status
    for sid, s in announced.items():
        assert final[sid].status == s


def test_violation_is_announced_at_the_sample_that_decides_it():
    values = PAPER.values({"V_so": 39.5})
    mon = OnlineMonitor(PAPER, values)
    on_path = lambda t, x, **kw: {S.TIME: t, S.X: x, S.Y: 0.0, S.H: (x + 304.8) * math.tan(math.radians(3)),
                                  S.U: 51.35, S.V: 0.0, S.W: 2.6, **kw}
    s1 = mon.update(on_path(0.0, 600.0))
    assert s1.status("phi2") == UNKNOWN and not s1.changes
    s2 = mon.update(on_path(1.0, 550.0, v=2.0))  # lateral speed 2 m/s > δ_v = 1.543 m/s
    (c,) = [c for c in s2.changes if c.id == "phi2"]
    assert c.status == VIOLATED and c.t == 1.0 and c.x == 550.0
    assert c.robustness == pytest.approx(1.543 - 2.0) and c.margin == pytest.approx(1.543 - 2.0)
    assert {c.id for c in s2.changes} == {"phi", "phi2"}
    s3 = mon.update(on_path(2.0, 500.0))  # back inside: stays violated
    assert s3.status("phi2") == VIOLATED and not s3.changes
    assert s3.status("phi1") == UNKNOWN  # not decided before the window ends


def test_satisfied_as_soon_as_h_f_is_reached_with_everything_held():
    values = PAPER.values({"V_so": 39.5})
    mon = OnlineMonitor(PAPER, values)
    tan3 = math.tan(math.radians(3))
    for t, x in enumerate(np.linspace(800, -300, 12)):
        h = max((x + 304.8) * tan3, 4.0)  # on the glidepath, then h ≤ h_f = 4.572 m
        status = mon.update({S.TIME: float(t), S.X: float(x), S.Y: 0.0, S.H: h, S.U: 51.35, S.V: 0.0, S.W: 2.6})
        if h > 4.572:
            assert all(s == UNKNOWN for s in status.statuses.values()), (t, status.statuses)
        else:
            assert all(s == SATISFIED for s in status.statuses.values())
            assert {c.id for c in status.changes} == set(status.ids)
            break
    verdicts = mon.finish(open_end=False)
    assert all(v.status == SATISFIED for v in verdicts)


def test_missing_keys_none_and_strings_are_unknown_values():
    values = PAPER.values({"V_so": 39.5})
    rows = [{S.TIME: 0.0, S.X: 700.0, S.Y: 1.0, S.H: 52.0, S.U: 51.0, S.V: 0.1, S.W: 2.5},
            {S.TIME: 1.0, S.X: 650.0, S.Y: None, S.H: 49.0, S.U: 51.0, S.V: 0.1, S.W: 2.5},
            {S.TIME: 2.0, S.X: 600.0, S.H: 46.0, S.U: "n/a", S.V: 0.1, S.W: 2.5},
            {S.TIME: 3.0, S.X: -100.0, S.Y: 0.0, S.H: 3.0, S.U: 51.0, S.V: 0.1, S.W: 2.5}]
    mon = OnlineMonitor(PAPER, values)
    for r in rows:
        mon.update(r)
    online = {v.id: v for v in mon.finish(open_end=False)}
    # y unknown in rows 1 (None) and 2 (no key); row 3 ends the window (h ≤ h_f)
    assert online["phi4"].status == UNKNOWN and online["phi4"].reason == "2 samples lack a value"
    assert online["phi4"].upper == (700.0 + 3048.0) * math.tan(math.radians(2.0)) - 1.0
    assert online["phi4"].lower == -math.inf
    assert online["phi1"].status == UNKNOWN and online["phi2"].status == SATISFIED
    offline = evaluate(window_of(rows, np.zeros(4, bool), False, {}), PAPER, values)
    assert_same_verdicts(offline, list(online.values()))


def test_a_gap_keeps_a_held_specification_unknown():
    """Behaviour unseen in a gap could have broken it: never satisfied over missing data."""
    values = PAPER.values({"V_so": 39.5})
    mon = OnlineMonitor(PAPER, values)
    tan3 = math.tan(math.radians(3))
    for t, x in enumerate([800.0, 700.0, 600.0, -250.0]):
        if t == 3:
            mon.mark_gap("link silent for 12 s")
        mon.update({S.TIME: float(t), S.X: x, S.Y: 0.0, S.H: max((x + 304.8) * tan3, 2.0),
                    S.U: 51.35, S.V: 0.0, S.W: 2.6})
    verdicts = {v.id: v for v in mon.finish(open_end=False)}
    assert verdicts["phi2"].status == UNKNOWN and verdicts["phi2"].lower == -math.inf
    assert "link silent for 12 s" in verdicts["phi2"].reason
    assert verdicts["phi"].status == UNKNOWN


NO_UNTIL = """
format = "specmon-spec/1"
name = "plain"
[parameters]
a = { value = 2.0 }
[[specification]]
id = "lat"
name = "lateral"
bounds = [ { signal = "y", lower = "-a*sqrt(abs(x))", upper = "a*tand(45)*sqrt(abs(x))" },
           { signal = "v", upper = "a/2" } ]
[[specification]]
id = "fast"
name = "speed"
bounds = [ { signal = "u", lower = "a**3 + x/1000" } ]
[[specification]]
id = "trig"
name = "functions of a signal"
bounds = [ { signal = "w", lower = "-a*sind(x/7)", upper = "a*cosd(x/3) + tan(y/100) + 2" } ]
"""


@settings(max_examples=100, deadline=None)
@given(traces())
def test_specifications_without_until_functions_powers_and_divisions(trace):
    """A user's file: no [formula] (invariants over the whole trace), numpy functions, ** and /."""
    rows, gap_after, open_end = trace
    spec = parse_spec(NO_UNTIL, "plain.toml")
    values = spec.values()
    reasons = {i: f"gap {i}" for i in range(len(rows))}
    offline = evaluate(window_of(rows, gap_after, open_end, reasons), spec, values)
    mon = OnlineMonitor(spec, values)
    run_online(mon, rows, gap_after, reasons)
    assert_same_verdicts(offline, mon.finish(open_end))


def test_psi_given_per_sample_like_the_offline_window():
    values = PAPER.values({"V_so": 39.5})
    rng = np.random.default_rng(3)
    n = 20
    x = np.linspace(900, -100, n)
    psi = np.where(x <= -50, np.inf, -np.inf)
    rows = [{S.TIME: float(i), S.X: float(x[i]), S.Y: float(rng.normal(0, 5)), S.H: math.nan,
             S.U: float(rng.normal(51, 2)), S.V: float(rng.normal(0, 1)), S.W: 2.5, "psi": float(psi[i])}
            for i in range(n)]
    unavailable = {S.H: "height above the threshold unknown: no datum"}
    w = window_of([{k: v for k, v in r.items() if k != "psi"} for r in rows], np.zeros(n, bool), False, {}, psi=psi)
    offline = evaluate(w, PAPER, values, unavailable)
    mon = OnlineMonitor(PAPER, values, unavailable, psi_key="psi")
    for r in rows:
        mon.update(r)
    online = mon.finish(open_end=False)
    assert_same_verdicts(offline, online)
    # heights unknown, the window ends by distance: Φ is unknown for its until's sake, unless a
    # conjunct is violated in that window (then Φ is too: the two never disagree)
    violated = [v.id for v in online[1:] if v.status == "violated"]
    if violated:
        assert online[0].status == "violated" and online[0].reason.endswith(unavailable[S.H])
        assert online[0].upper <= min(v.upper for v in online[1:] if v.upper is not None)
    else:
        assert online[0].status == UNKNOWN and online[0].reason == unavailable[S.H]


def test_update_after_finish_is_an_error():
    mon = OnlineMonitor(PAPER, PAPER.values({"V_so": 39.5}))
    mon.update({S.TIME: 0.0, S.X: 500.0, S.Y: 0.0, S.H: 30.0, S.U: 51.0, S.V: 0.0, S.W: 2.6})
    mon.finish(open_end=True)
    with pytest.raises(RuntimeError):
        mon.update({S.TIME: 1.0})
    with pytest.raises(RuntimeError):
        mon.finish(open_end=True)


def test_long_trace_evaluated_in_blocks_equals_online():
    """A trace longer than monitor.BLOCK (the offline evaluator's block size): blocks change nothing."""
    from specmon import monitor

    n = 3 * monitor.BLOCK + 123
    rng = np.random.default_rng(7)
    x = np.linspace(40_000, -300, n)
    cols = {S.TIME: np.arange(n, dtype=float), S.X: x, S.Y: rng.normal(0, 30, n),
            S.H: np.maximum((x + 304.8) * math.tan(math.radians(3)), 1.0) + rng.normal(0, 5, n),
            S.U: rng.normal(51.3, 3, n), S.V: rng.normal(0, 1, n), S.W: rng.normal(2.6, 1.5, n)}
    for c in (S.Y, S.W):
        cols[c][rng.random(n) < 0.001] = np.nan
    df = pd.DataFrame(cols)
    gap_after = rng.random(n) < 0.0005
    reasons = {i: f"gap {i}" for i in np.flatnonzero(gap_after)}
    values = PAPER.values({"V_so": 39.5})
    offline = evaluate(Window(Trace(df), gap_after, False, list(reasons.values())), PAPER, values)
    mon = OnlineMonitor(PAPER, values)
    update = mon.update
    for i, row in enumerate(df.to_dict("records")):
        update(row)
        if gap_after[i]:
            mon.mark_gap(reasons[i])
    assert_same_verdicts(offline, mon.finish(open_end=False))
    assert sum(len(v.intervals) for v in offline) > 10  # many violations to agree on
    # and the per-sample margins and envelopes are those of one whole-array evaluation
    blocks = {v.id: v for v in offline}
    monkey = pytest.MonkeyPatch()
    monkey.setattr(monitor, "BLOCK", 10 * n)
    try:
        whole = evaluate(Window(Trace(df), gap_after, False, list(reasons.values())), PAPER, values)
    finally:
        monkey.undo()
    assert_same_verdicts(whole, list(blocks.values()))


def test_monitors_of_one_specification_keep_their_own_state():
    """Monitors share compiled code (one per specification), never state."""
    values = PAPER.values({"V_so": 39.5})
    a, b = OnlineMonitor(PAPER, values), OnlineMonitor(PAPER, values)
    tan3 = math.tan(math.radians(3))
    for t, x in enumerate([800.0, 600.0, 400.0]):
        row = {S.TIME: float(t), S.X: x, S.Y: 0.0, S.H: (x + 304.8) * tan3, S.U: 51.35, S.V: 0.0, S.W: 2.6}
        a.update(row)
        b.update({**row, S.V: 3.0})  # b drifts sideways: Φ2 violated
    va, vb = {v.id: v for v in a.finish(True)}, {v.id: v for v in b.finish(True)}
    assert va["phi2"].upper == 1.543 and vb["phi2"].status == VIOLATED
    assert vb["phi2"].upper == pytest.approx(1.543 - 3.0)


def check_compiled_equals_reference(trace, setup, psi: bool):
    """The compiled kernel against the plain-Python reference (specmon.online_reference): the
    same status -- intervals, decisions announced -- after every sample and every gap, and the
    same verdicts at the end."""
    rows, gap_after, open_end = trace
    values, unavailable, h_unc = setup
    psi_key = "__psi" if psi else None
    if psi:  # the window ends by distance (heights unknown): ψ given with each sample
        rows = [dict(r, __psi=math.inf if (r.get(S.X) or 0.0) < 0 else -math.inf) for r in rows]
    reasons = {i: f"gap after sample {i}" for i in range(len(rows))}
    compiled = OnlineMonitor(PAPER, values, unavailable, h_uncertainty=h_unc, psi_key=psi_key)
    reference = OnlineMonitor(PAPER, values, unavailable, h_uncertainty=h_unc, psi_key=psi_key, kernel="reference")
    for i, row in enumerate(rows):
        a, b = compiled.update(dict(row)), reference.update(dict(row))
        assert a.ids == b.ids and a.undecidable == b.undecidable
        assert all(same(p, q) for p, q in zip(a.bounds, b.bounds)), (i, a.bounds, b.bounds)
        assert len(a.changes) == len(b.changes), i
        for p, q in zip(a.changes, b.changes):  # NaN (an unknown x or margin) compares equal here
            assert all(same(getattr(p, f), getattr(q, f)) for f in p.__dataclass_fields__), (i, p, q)
        if gap_after[i]:
            compiled.mark_gap(reasons[i])
            reference.mark_gap(reasons[i])
    state_a, state_b = compiled._state(), reference._state()
    assert state_a.keys() == state_b.keys()
    for k in state_a:
        assert same(state_a[k], state_b[k]) or state_a[k] == state_b[k], k
    assert_same_verdicts(compiled.finish(open_end), reference.finish(open_end))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traces(), settings_(), st.booleans())
def test_compiled_kernel_equals_the_plain_reference(trace, setup, psi):
    check_compiled_equals_reference(trace, setup, psi)


def test_the_kernel_source_names_its_state():
    """The generated code is readable: its state is the spelled-out names, one set per item."""
    from specmon.online import GLOBAL_STATE, ITEM_STATE

    mon = OnlineMonitor(PAPER, PAPER.values({"V_so": 39.5}), h_uncertainty=2.0)
    for name in list(ITEM_STATE) + list(GLOBAL_STATE):
        assert f"{name}_0" in mon._source or name in mon._source
    assert "def update(sample):" in mon._source and "phi_margin" in mon._source
    assert set(mon._state()) == {f"{k}_{i}" for i in range(len(mon.ids)) for k in ITEM_STATE} | set(GLOBAL_STATE) | {
        "HIST"}
