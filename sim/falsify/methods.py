"""Search methods over the unit cube [0, 1]^d: sampling and robustness-guided optimisation.

Every method is a function ``method(evaluate, space, budget, seed) -> None`` that proposes
points to ``evaluate(points) -> objective values`` (a batch: the campaign runs a batch in
parallel) until ``evaluate`` raises :class:`SearchStop` (budget spent, or a falsifying run
with ``stop_at_first``) or the method has nothing more to propose.  The objective is a
robustness, minimised: a negative value is a falsifying run.

* ``grid``: the product of each parameter's grid (``steps``, or its list of values).
* ``corners``: every combination of each parameter's ends.
* ``uniform``: independent uniform points (numpy's PCG64, seeded).
* ``sobol``, ``halton``: scrambled quasi-random sequences (scipy.stats.qmc).
* ``annealing``: scipy.optimize.dual_annealing (generalised simulated annealing with a local
  search), one run at a time.
* ``nelder-mead``: Breach's global Nelder–Mead: the corners (at most 64: up to 6
  dimensions) and 2·d Halton seeds are run as one batch, then a local Nelder–Mead
  (scipy.optimize.minimize) starts from the best seed, restarting from the next best one
  whenever it converges, until the budget is spent.
* ``cma``: CMA-ES (the ``cma`` package, pip ``cma``; bounded to the cube), one
  generation per batch.
"""

from __future__ import annotations

import itertools
import math
from typing import Callable, Sequence

import numpy as np

from .space import SearchSpace


#: global Nelder–Mead flies every corner first when there are at most this many
MAX_CORNERS = 64


class SearchStop(Exception):
    """Raised by the evaluator: no more runs (budget spent, or stop at the first falsification)."""


Evaluate = Callable[[Sequence[np.ndarray]], list[float]]


def _product(axes: list[list[float]], budget: int) -> list[np.ndarray]:
    out = []
    for combo in itertools.product(*axes):
        out.append(np.array(combo, dtype=float))
        if len(out) >= budget:
            break
    return out


def _axes(space: SearchSpace, per_param: Callable) -> list[list[float]]:
    axes = []
    for p in space.parameters:
        unit = sorted({p.to_unit(v) for v in per_param(p)})
        axes += [unit] * p.count
    return axes


def grid(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, grid_steps: int = 5) -> None:
    evaluate(_product(_axes(space, lambda p: p.grid(grid_steps)), budget))


def corners(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    evaluate(_product(_axes(space, lambda p: p.corners()), budget))


def uniform(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    rng = np.random.default_rng(seed)
    evaluate(list(rng.random((budget, space.dims))))


def _qmc(kind: str, dims: int, n: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    engine = qmc.Sobol(dims, scramble=True, seed=seed) if kind == "sobol" else qmc.Halton(dims, scramble=True, seed=seed)
    if kind == "sobol":
        # Sobol' points are balanced in powers of two: draw the next power and keep the first n
        return engine.random_base2(max(0, math.ceil(math.log2(max(n, 1)))))[:n]
    return engine.random(n)


def sobol(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    evaluate(list(_qmc("sobol", space.dims, budget, seed)))


def halton(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    evaluate(list(_qmc("halton", space.dims, budget, seed)))


def _one(evaluate: Evaluate) -> Callable[[np.ndarray], float]:
    def f(x: np.ndarray) -> float:
        return float(evaluate([np.clip(np.asarray(x, dtype=float), 0.0, 1.0)])[0])
    return f


def annealing(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    from scipy.optimize import dual_annealing

    # the evaluator raises SearchStop at the budget; maxfun keeps scipy's own count in step
    dual_annealing(_one(evaluate), bounds=[(0.0, 1.0)] * space.dims, seed=seed, maxfun=budget,
                   x0=np.full(space.dims, 0.5))
    raise SearchStop("annealing finished")


def nelder_mead(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    """Breach's GNM: corners + quasi-random seeds, then local Nelder–Mead from the best ones."""
    from scipy.optimize import minimize

    d = space.dims
    seeds: list[np.ndarray] = []
    if 2 ** d <= MAX_CORNERS:
        # Breach starts at the corners: worst cases often sit at the ends of the ranges
        # (bang-bang noise, the largest deviations)
        seeds += [np.array(c, dtype=float) for c in itertools.product((0.0, 1.0), repeat=d)]
    n_quasi = max(2, min(budget // 4, 2 * d))
    seeds += list(_qmc("halton", d, n_quasi, seed))
    values = evaluate(seeds)
    order = np.argsort(values, kind="stable")
    f = _one(evaluate)
    step = 0.15  # initial simplex: 15 % of each range around the seed
    for i in order:
        x0 = seeds[int(i)]
        simplex = [x0] + [np.clip(x0 + step * (1 if x0[k] < 0.5 else -1) * np.eye(d)[k], 0, 1) for k in range(d)]
        minimize(f, x0, method="Nelder-Mead",
                 options={"initial_simplex": np.array(simplex), "xatol": 1e-3, "fatol": 1e-4, "maxfev": budget})
    raise SearchStop("every seed searched")


def cma_es(evaluate: Evaluate, space: SearchSpace, budget: int, seed: int, **_) -> None:
    try:
        import cma
    except ImportError:
        from specmon.errors import InputError

        raise InputError("method cma needs the cma package (pip install cma)", "method") from None
    es = cma.CMAEvolutionStrategy(np.full(space.dims, 0.5), 0.3,
                                  {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9, "maxfevals": budget})
    while not es.stop():
        xs = es.ask()
        es.tell(xs, evaluate([np.clip(np.asarray(x, dtype=float), 0, 1) for x in xs]))
    raise SearchStop("cma stopped")


METHODS: dict[str, Callable] = {
    "grid": grid, "corners": corners, "uniform": uniform, "sobol": sobol, "halton": halton,
    "annealing": annealing, "nelder-mead": nelder_mead, "cma": cma_es,
}
GUIDED = ("annealing", "nelder-mead", "cma")
