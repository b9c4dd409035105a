"""Running a campaign: the method proposes, the executor flies, the record keeps every run.

:func:`run_campaign` gives each proposed point the next index (the campaign's order),
flies the new ones in batches on the executor, appends each finished run to
``OUT/runs.jsonl`` and saves each falsifying run's trace as ``OUT/counterexamples/cex-N.csv``
(with its record beside it, ``cex-N.json``).  On a resume the finished runs come from the
record: the methods are deterministic given their seed and the objective values, so they
propose the same points again and those are answered from the record, not flown.

Batches are cut at ``chunk`` runs (twice the workers by default) and the stop tests (the
budget, the first falsifying run) are applied between chunks, in the campaign's order: the
set of runs flown does not depend on which worker finished first, so a local run and a
Dask run of the same campaign record the same runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from specmon.errors import InputError

from .evaluate import RunRecord, RunRequest, save_counterexample
from .methods import METHODS, SearchStop
from .record import RecordWriter, read_record
from .space import Campaign, SearchSpace


@dataclass
class Progress:
    """What a progress display needs after each run."""

    done: int
    total: int
    flown: int  # runs flown in this session (not from the record)
    reused: int
    falsified: int
    elapsed_s: float
    last: RunRecord | None

    @property
    def eta_s(self) -> float | None:
        if self.flown == 0:
            return None
        return self.elapsed_s / self.flown * max(0, self.total - self.done)


@dataclass
class CampaignResult:
    campaign: Campaign
    records: list[RunRecord]
    counterexamples: dict[int, Path] = field(default_factory=dict)
    flown: int = 0
    reused: int = 0
    wall_s: float = 0.0
    stop: str = ""
    executor: str = ""
    sweep: list[dict] = field(default_factory=list)  # kind = sweep: one row per parameter

    @property
    def first_falsifying(self) -> int | None:
        """Runs needed to the first counterexample (1-based, in the campaign's order)."""
        hits = [r.index for r in self.records if r.falsified]
        return min(hits) + 1 if hits else None


class _Runner:
    """The evaluator the methods call: indices, budget, resume, record, stop rules."""

    def __init__(self, campaign: Campaign, executor, writer: RecordWriter | None, done: Mapping[int, RunRecord],
                 out: Path | None, progress: Callable[[Progress], None] | None, chunk: int | None,
                 budget: int | None = None, keep_traces: bool = True):
        self.c = campaign
        self.executor = executor
        self.writer = writer
        self.done = dict(done)
        self.out = out
        self.progress = progress
        self.chunk = chunk or max(2, 2 * getattr(executor, "workers", 1))
        self.budget = budget if budget is not None else campaign.budget
        self.keep_traces = keep_traces
        self.next_index = 0
        self.records: dict[int, RunRecord] = {}
        self.cex: dict[int, Path] = {}
        self.flown = 0
        self.reused = 0
        self.t0 = time.perf_counter()
        self.stop = ""

    def request(self, index: int, values: Mapping[str, Any]) -> RunRequest:
        return RunRequest(index=index, params={**self.c.fixed, **values}, source=self.c.source, spec=self.c.spec,
                          objective=self.c.objective, early_stop=self.c.early_stop,
                          keep_trace="falsified" if self.keep_traces else "never", campaign=self.c.name)

    def evaluate_values(self, batch: Sequence[Mapping[str, Any]]) -> list[float]:
        out: list[float] = []
        for start in range(0, len(batch), self.chunk):
            out += self._chunk(batch[start:start + self.chunk])
        return out

    def _chunk(self, batch: Sequence[Mapping[str, Any]]) -> list[float]:
        if self.stop:
            raise SearchStop(self.stop)
        left = self.budget - self.next_index
        if left <= 0:
            self.stop = "budget"
            raise SearchStop(self.stop)
        asked = len(batch)
        batch = list(batch)[:left]
        requests = []
        for values in batch:
            requests.append(self.request(self.next_index, values))
            self.next_index += 1
        todo = []
        for r in requests:
            old = self.done.get(r.index)
            if old is not None and _same_params(old.params, r.params):
                self.records[r.index] = old
                self.reused += 1
                saved = self.out / "counterexamples" / f"cex-{r.index:05d}.csv" if self.out else None
                if old.falsified and saved is not None and saved.exists():
                    self.cex[r.index] = saved
                self._report(old)
            elif old is not None:
                raise InputError(f"run {r.index} of the record has other parameters than the campaign proposes "
                                 "now (a changed declaration?); use another --out or --restart", "runs.jsonl")
            else:
                todo.append(r)
        if todo:
            for outcome in self.executor.run(todo):
                rec = outcome.record
                self.records[rec.index] = rec
                self.flown += 1
                if outcome.trace is not None and self.out is not None:
                    self.cex[rec.index] = save_counterexample(outcome, self.out / "counterexamples")
                if self.writer is not None:
                    self.writer.add(rec)
                self._report(rec)
        values = [self.records[r.index].objective for r in requests]
        if self.c.stop_at_first and self.c.kind == "search" and any(self.records[r.index].falsified for r in requests):
            self.stop = "falsified"
        elif self.next_index >= self.budget:
            self.stop = "budget"
        if self.stop == "falsified" or len(values) < asked:
            # a method must not go on with fewer values than it asked for (CMA-ES's tell)
            raise SearchStop(self.stop or "budget")
        return values

    def _report(self, rec: RunRecord) -> None:
        if self.progress is not None:
            self.progress(Progress(len(self.records), self.budget, self.flown, self.reused,
                                   sum(r.falsified for r in self.records.values()),
                                   time.perf_counter() - self.t0, rec))


def _same_params(a: Mapping, b: Mapping) -> bool:
    import json

    return json.dumps(a, sort_keys=True) == json.dumps(dict(b), sort_keys=True)


def _search(runner: _Runner, space: SearchSpace, method: str, budget: int, seed: int, grid_steps: int) -> str:
    def evaluate(points: Sequence[np.ndarray]) -> list[float]:
        return runner.evaluate_values([space.values(p) for p in points])

    try:
        METHODS[method](evaluate, space, budget, seed, grid_steps=grid_steps)
    except SearchStop as stop:
        return runner.stop or str(stop)
    return runner.stop or "method finished"


def run_campaign(campaign: Campaign, out: str | Path | None = None, executor=None, resume: bool = True,
                 progress: Callable[[Progress], None] | None = None, chunk: int | None = None,
                 keep_traces: bool = True) -> CampaignResult:
    """Run (or resume) ``campaign``; with ``out`` the record and the counterexamples go there."""
    from .execute import SerialExecutor

    executor = executor or SerialExecutor()
    out = Path(out) if out is not None else None
    done: dict[int, RunRecord] = {}
    writer = None
    if out is not None:
        path = out / "runs.jsonl"
        if resume:
            done = read_record(path, campaign.to_dict())
        writer = RecordWriter(path, campaign.to_dict(), keep=[done[i] for i in sorted(done)])
    t0 = time.perf_counter()
    budget = campaign.budget
    runner = _Runner(campaign, executor, writer, done, out, progress, chunk, budget=budget, keep_traces=keep_traces)
    sweep_rows: list[dict] = []
    try:
        if campaign.kind == "sweep":
            sweep_rows = _sweep(runner, campaign)
            stop = runner.stop or "sweep finished"
        else:
            stop = _search(runner, campaign.space, campaign.method, budget, campaign.seed, campaign.grid_steps)
    finally:
        if writer is not None:
            writer.close()
    records = [runner.records[i] for i in sorted(runner.records)]
    return CampaignResult(campaign, records, runner.cex, runner.flown, runner.reused, time.perf_counter() - t0,
                          stop, getattr(executor, "name", ""), sweep_rows)


# ------------------------------------------------------------------------------------------
# sweeps: one parameter at a time, growing, until the specification fails (the paper's Table 2)


def _sweep(runner: _Runner, c: Campaign) -> list[dict]:
    """For each swept parameter: its levels in order, ``sweep_samples`` seeds each (or a search of
    the noise sequence with the campaign's method when the space has ``levels.STATE``), with the
    two corners first when ``sweep_corners``.  A level fails when any of its runs falsifies;
    with corners the row also says what the random sequences alone gave (``random``), and the
    sweep goes on until they fail too."""
    rows = []
    for name, levels in c.sweep_levels.items():
        t0, first_index = time.perf_counter(), runner.next_index
        searched = any(p.name == "levels." + name.split(".", 1)[-1] for p in c.space.parameters)
        corners = c.sweep_corners and name.startswith("noise.") and not searched
        found = {"all": [None, None, set()], "random": [None, None, set()]}  # tolerable, failing, specs
        valid = {}
        for level in levels:
            runs = _sweep_level(runner, c, name, level)
            shares = [r.perception["valid_share"] for r in runs if (r.perception or {}).get("valid_share") is not None]
            if shares:  # with vision in the loop: how much of the approach the camera gave a pose
                valid[level] = min(shares)
            for kind, pool in (("all", runs), ("random", [r for r in runs if not _is_corner(r)])):
                entry = found[kind]
                if entry[1] is not None:
                    continue
                hits = [r for r in pool if r.falsified]
                if hits:
                    entry[1] = level
                    entry[2] = {k for r in hits for k, s in r.statuses.items() if s == "violated" and k != "phi"}
                else:
                    entry[0] = level
            if found["random" if corners else "all"][1] is not None or runner.stop:
                break
        tolerable, failing, failed_specs = found["all"]
        row = {"parameter": name, "tolerable": tolerable, "failing": failing,
               "failed_specs": sorted(failed_specs), "runs": runner.next_index - first_index,
               "valid_share": valid, "wall_s": time.perf_counter() - t0,
               "complete": failing is not None or not runner.stop}
        if corners:
            r_tol, r_fail, r_specs = found["random"]
            row["random"] = {"tolerable": r_tol, "failing": r_fail, "failed_specs": sorted(r_specs)}
        rows.append(row)
        if runner.stop == "budget":
            break
    return rows


def _is_corner(record: RunRecord) -> bool:
    return any(k.startswith("levels.") for k in record.params) and "seed" not in record.params


def _sweep_level(runner: _Runner, c: Campaign, name: str, level) -> list[RunRecord]:
    state = name.split(".", 1)[1] if name.startswith("noise.") else None
    inner = [p for p in c.space.parameters if state and p.name == f"levels.{state}"]
    base = {name: level}
    if inner:
        # the optimiser instead of samples: search this state's noise sequence at this bound
        space = SearchSpace(tuple(inner))
        start = runner.next_index
        local_stop = _SweepBudget(runner, c.sweep_samples)

        def evaluate(points):
            return local_stop([{**base, **space.values(p)} for p in points])

        try:
            METHODS[c.method](evaluate, space, c.sweep_samples, c.seed, grid_steps=c.grid_steps)
        except SearchStop:
            pass
        return [runner.records[i] for i in range(start, runner.next_index)]
    start = runner.next_index
    batch = [{**base, f"levels.{state}": [sign]} for sign in (1.0, -1.0)] if c.sweep_corners and state else []
    batch += [{**base, "seed": s} for s in range(c.sweep_samples)]
    try:
        runner.evaluate_values(batch)
    except SearchStop:
        pass
    return [runner.records[i] for i in range(start, runner.next_index)]


class _SweepBudget:
    """An inner search's own budget (runs per level), stopping at its first falsifying run."""

    def __init__(self, runner: _Runner, budget: int):
        self.runner, self.budget, self.used = runner, budget, 0

    def __call__(self, batch):
        left = self.budget - self.used
        if left <= 0:
            raise SearchStop("level budget")
        batch = batch[:left]
        start = self.runner.next_index
        values = self.runner.evaluate_values(batch)
        self.used += len(values)
        if any(self.runner.records[i].falsified for i in range(start, self.runner.next_index)):
            raise SearchStop("level falsified")
        if len(batch) < left or self.used >= self.budget:
            if self.used >= self.budget:
                raise SearchStop("level budget")
        return values
