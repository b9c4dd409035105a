"""The paper's Table 3 with vision in the loop: mean and standard deviation of
|estimate − truth| over x < 800 m, beside the paper's, with the instruments' error models
(nominal, :mod:`specmon.sim.instruments`) and with exact instruments (ideal, for comparison).

    python -m specmon.sim.table3 [--seeds 5] [--grades nominal,ideal] [--out DIR]

Each row pools the runs of seeds 0..N−1 (the seed draws the instruments' errors and the
sensor noise); ``vision`` takes h from the frames, ``vision + h_baro`` from the barometer
(its delay compensated, its bias learnt from the frames), as the paper's two rows.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROWS = (("vision", False), ("vision + h_baro", True))


def run(use_baro: bool, grade: str, seed: int):
    from .instruments import Instruments
    from .runner import Scenario, run_approach
    from .vision.source import VisionStateSource

    src = VisionStateSource(use_baro=use_baro, instruments=Instruments.of(grade))
    return run_approach(Scenario(seed=seed), source=src, keep_samples=False)


def main(argv=None) -> int:
    import pandas as pd

    from .judge import judge
    from .vision.diagnostics import table3_beside_paper

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5, help="runs per row: seeds 0..N-1 (default 5)")
    ap.add_argument("--grades", default="nominal,ideal", help="instrument grades (default nominal,ideal)")
    ap.add_argument("--out", type=Path, default=None, help="write table3.csv and each run's trace here")
    args = ap.parse_args(argv)
    runs: dict = {}
    for grade in args.grades.split(","):
        for label, baro in ROWS:
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                r = run(baro, grade, seed)
                runs.setdefault((label, f"specmon, {grade} instruments"), []).append(r.trace)
                verdicts = " ".join(f"{v.id}:{v.status}" for v in judge(r.trace))
                print(f"{label}, {grade} instruments, seed {seed}: stop {r.stop_reason}, {verdicts} "
                      f"({time.perf_counter() - t0:.0f} s)", flush=True)
                if args.out:
                    args.out.mkdir(parents=True, exist_ok=True)
                    r.trace.to_csv(args.out / f"{label.replace(' + ', '_')}-{grade}-{seed}.csv")
    t3 = table3_beside_paper(runs)
    pd.set_option("display.width", 200)
    print(f"\nTable 3: mean and std of |estimate - truth| over x < 800 m, nominal approach, KARB 06, "
          f"{args.seeds} run(s) pooled per row")
    print(t3.round(3).to_string())
    if args.out:
        t3.to_csv(args.out / "table3.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
