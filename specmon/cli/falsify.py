"""``specmon falsify``: search the autoland's environment for runs that violate the specification."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import InputError

HELP = "falsification campaigns on the bundled autoland (grid, random, quasi-random, optimisers; Dask)"

DESCRIPTION = """\
Search the bundled JSBSim autoland's environment for runs that violate the final-approach
specification, as Breach does, and tell why each counterexample fails.

A campaign is data: a TOML file (or a bundled name, see --list) naming the parameters to
search with their ranges (initial deviations dy, dh, speed, wind, controller gains, noise
bounds and sequences per state, a bias on what the controllers see, and with vision in the
loop the camera disturbances and the instruments' errors) and the rest held fixed; options
override the file, and --param/--fix alone declare a campaign without a file. Each run flies
the paper's approach with the online monitor attached and stops once the objective's
verdict is violated (--no-early-stop flies every run to its end, for plots of every Φi).
dy, dh deviate the approach by the paper's procedure (the shifted glideslope down to x0;
deviation=start moves the start point alone), and each run records its deviation at x0.
With vision in the loop the instruments have their error models (instruments=ideal makes
them exact, for comparison).

Methods: grid, corners, uniform, sobol, halton (scrambled quasi-random), annealing (scipy
dual annealing), nelder-mead (Breach's global Nelder-Mead: corners and quasi-random seeds,
then local Nelder-Mead from the best), cma (CMA-ES, pip install cma). The objective is the
worst normalised margin of Φ1..Φ5 (or of the chosen Φi): negative on a falsifying run.

Everything goes to --out DIR: runs.jsonl (every run: parameters, robustness and verdict per
specification, stop reason, wall time, deviation at x0), counterexamples/cex-N.csv (trace
files, replayed bit for bit by `specmon sim --replay`), the figures (for a dy, dh grid: each
run at its deviation at x0, as the paper's Figures 12-13, and the acceptable region) and
report.html (summary, plots, and each counterexample's diagnosis: which perception errors
left their budget, when, every stretch without an estimate, and whether the same run with
ground truth in the loop still fails: perception, controller or both).
Running the same command again resumes from runs.jsonl without redoing finished runs.

Runs go in parallel on the local cores (--jobs), or on a Dask cluster (--scheduler); the
records are the same either way.
"""

EPILOG = """\
examples:
  specmon falsify --list
  specmon falsify grid-truth --out grid                    # the paper's 21 x 21 grid, truth in the loop
  specmon falsify table2-truth --out table2                # tolerable noise per state (Table 2)
  specmon falsify --param dy=-40:40 --param dh=-40:40 --method nelder-mead --budget 50 --stop-at-first
  specmon falsify --param noise.y=0:6 --param seed=0:100 --method uniform --budget 40 --jobs 2
  specmon falsify my_campaign.toml --scheduler tcp://10.0.0.5:8786 --out run1
  specmon sim --replay grid/counterexamples/cex-00012.csv

exit status: 0 no falsifying run, 1 a falsifying run found, 2 bad input or usage, 3 internal error
"""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("falsify", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("campaign", nargs="?", metavar="CAMPAIGN", help="campaign file (TOML) or a bundled name (--list)")
    p.add_argument("--list", action="store_true", help="list the bundled campaigns and the parameter names")
    d = p.add_argument_group("declaration (overrides the file)")
    d.add_argument("--param", action="append", default=[], metavar="NAME=LOW:HIGH[:STEPS]",
                   help="search NAME over [LOW, HIGH] (STEPS for a grid); NAME=A,B,C for a list; repeatable")
    d.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE", help="hold NAME at VALUE; repeatable")
    d.add_argument("--method", help="grid, corners, uniform, sobol, halton, annealing, nelder-mead, cma")
    d.add_argument("--budget", type=int, help="at most this many simulations")
    d.add_argument("--objective", help="phi (default) or phi1..phi5")
    d.add_argument("--source", choices=("truth", "vision"), help="what the controllers see (default truth)")
    d.add_argument("--seed", type=int, help="the method's random seed")
    d.add_argument("--stop-at-first", action="store_true", default=None, help="stop at the first falsifying run")
    d.add_argument("--no-early-stop", action="store_true", help="fly every run to its end (every Φi decided)")
    o = p.add_argument_group("running and output")
    o.add_argument("--out", type=Path, metavar="DIR", help="output directory (default falsify-NAME)")
    o.add_argument("--jobs", "-j", type=int, default=0, help="local worker processes (default: the available cores)")
    o.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this dask.distributed scheduler")
    o.add_argument("--restart", action="store_true", help="ignore the record in --out and start afresh")
    o.add_argument("--no-diagnose", action="store_true", help="skip the root-cause diagnosis of counterexamples")
    o.add_argument("--diagnose-limit", type=int, default=20, metavar="N", help="diagnose at most N (default 20)")
    o.add_argument("--budgets", default="paper", metavar="SOURCE",
                   help="perception budgets for the diagnosis: 'paper' (its Table 2, the default), "
                        "STATE=BOUND,... (x and h as fractions or 20%%), or the --out directory of a "
                        "Table 2 campaign run here (its tolerable noise per state)")
    o.add_argument("--html", type=Path, metavar="FILE", help="campaign report (default OUT/report.html)")
    o.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    return p


def _number(text: str, where: str):
    try:
        return int(text) if text.strip().lstrip("-").isdigit() else float(text)
    except ValueError:
        return text.strip()


def parse_param(item: str) -> tuple[str, dict]:
    name, sep, rest = item.partition("=")
    if not sep or not rest:
        raise InputError(f"expected NAME=LOW:HIGH[:STEPS] or NAME=A,B,C, got {item!r}", "--param")
    name = name.strip()
    if "," in rest or ":" not in rest:
        return name, {"values": [_number(v, "--param") for v in rest.split(",") if v.strip()]}
    parts = rest.split(":")
    try:
        low, high = float(parts[0]), float(parts[1])
        steps = int(parts[2]) if len(parts) > 2 else None
    except (ValueError, IndexError):
        raise InputError(f"expected NAME=LOW:HIGH[:STEPS] with numbers, got {item!r}", "--param") from None
    return name, {"range": [low, high]} | ({"steps": steps} if steps is not None else {})


def parse_fix(item: str) -> tuple[str, object]:
    name, sep, value = item.partition("=")
    if not sep:
        raise InputError(f"expected NAME=VALUE, got {item!r}", "--fix")
    if "," in value:
        return name.strip(), [float(v) for v in value.split(",")]
    return name.strip(), _number(value, "--fix")


def campaign_of(args):
    from specmon.sim.falsify.space import campaign_doc, campaign_from_dict

    doc, origin = ({}, "options")
    if args.campaign:
        doc, origin = campaign_doc(args.campaign)
    doc = dict(doc)
    if args.param:
        doc["parameters"] = dict(doc.get("parameters", {}))
        for item in args.param:
            name, spec = parse_param(item)
            doc["parameters"][name] = spec
            doc.get("fixed", {}).pop(name, None)
    if args.fix:
        doc["fixed"] = dict(doc.get("fixed", {}))
        for item in args.fix:
            name, value = parse_fix(item)
            doc["fixed"][name] = value
            doc.get("parameters", {}).pop(name, None)
    for key in ("method", "budget", "objective", "source", "seed"):
        if getattr(args, key) is not None:
            doc[key] = getattr(args, key)
    if args.stop_at_first:
        doc["stop_at_first"] = True
    if args.no_early_stop:
        doc["early_stop"] = False
    if args.campaign is None and not args.param:
        raise InputError("give a campaign file or name (see --list), or declare one with --param NAME=LOW:HIGH",
                         "specmon falsify")
    return campaign_from_dict(doc, origin if args.campaign else "options")


def _list() -> int:
    from specmon.sim.falsify.space import KNOWN, bundled_campaigns, load_campaign

    print("bundled campaigns:")
    for name in bundled_campaigns():
        c = load_campaign(name)
        print(f"  {name:24s} {c.description}")
    print("\nparameters:", ", ".join(KNOWN))
    return 0


class _Bar:
    """A rich progress bar with the time left, on stderr."""

    def __init__(self, total: int, quiet: bool):
        self.bar = None
        if quiet:
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(TextColumn("runs"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[info]}"),
                            TextColumn("left"), TimeRemainingColumn(), console=Console(stderr=True), transient=True)
        self.task = self.bar.add_task("runs", total=total, info="")
        self.bar.start()

    def __call__(self, p) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=p.done, info=f"{p.falsified} falsifying")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def run(args) -> int:
    if args.list:
        return _list()
    from specmon.sim.falsify.campaign import run_campaign
    from specmon.sim.falsify.execute import make_executor

    from specmon.sim.falsify.diagnose import load_budgets

    campaign = campaign_of(args)
    budgets = None if args.no_diagnose else load_budgets(args.budgets)  # a mistake is told before any run
    out = args.out or Path(f"falsify-{campaign.name}")
    total = campaign.budget if campaign.kind == "search" else min(
        campaign.budget, sum(len(v) for v in campaign.sweep_levels.values()) * campaign.sweep_samples)
    try:
        executor = make_executor(args.jobs, args.scheduler)
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler: {exc}", "--scheduler", args.scheduler) from None
    bar = _Bar(total, args.quiet)
    try:
        result = run_campaign(campaign, out, executor, resume=not args.restart, progress=bar)
    finally:
        bar.close()
        executor.close()
    report(result, out, args, budgets)
    return 1 if any(r.falsified for r in result.records) else 0


def _share_span(valid: dict) -> str:
    """The lowest share of frames with a pose at the first and at the last level tried."""
    if not valid:
        return ""
    shares = list(valid.values())
    return f"{shares[0] * 100:.0f} % → {shares[-1] * 100:.0f} %"


def report(result, out: Path, args, budgets=None) -> None:
    from specmon.sim.falsify.diagnose import diagnose, load_budgets, spread
    from specmon.sim.falsify.evaluate import request_of_file
    from specmon.sim.falsify.figures import acceptable_region, robustness_figure, satisfaction_figure
    from specmon.sim.falsify.report import write_campaign_html

    c = result.campaign
    n_cex = sum(r.falsified for r in result.records)
    rate = result.flown / result.wall_s * 60 if result.wall_s > 0 and result.flown else 0.0
    print(f"campaign {c.name}: {len(result.records)} runs ({result.flown} flown, {result.reused} from the record) "
          f"in {result.wall_s:.1f} s on {result.executor} ({rate:.0f} runs/min); stop: {result.stop}")
    print(f"falsifying runs: {n_cex}" + (f", first at run {result.first_falsifying}" if n_cex else ""))
    if result.records:
        best = min(result.records, key=lambda r: r.objective)
        shown = {k: v for k, v in best.params.items() if not k.startswith("levels.")}
        print(f"lowest objective {best.objective:.4g} at run {best.index + 1}: {json.dumps(shown)}")
    from specmon.sim.table2 import PAPER

    paper_sweep = {f"noise.{k}": v for k, v in PAPER.items()}
    if result.sweep:
        vision = any(row.get("valid_share") for row in result.sweep)
        corners = any("random" in row for row in result.sweep)
        if corners:
            print("  (with the corners: each level also flies the constant sequences +bound and -bound; "
                  "'random only' is what the random sequences alone gave)")
        print(f"  {'parameter':22s} {'tolerable':>9s} {'first failing':>13s}  {'fails':12s} "
              + (f"{'random only: tolerable':>22s} {'failing':>8s}  " if corners else "")
              + f"{'paper':>18s} {'paper fails':>11s}  runs" + ("  frames with a pose, first → last level" if vision else ""))
    def level(v, none: str = "—") -> str:
        return none if v is None else f"{v:g}"

    for row in result.sweep:
        paper, paper_spec = paper_sweep.get(row["parameter"], ("", ""))
        rnd = row.get("random")
        print(f"  {row['parameter']:22s} {level(row['tolerable']):>9s} {level(row['failing'], 'none'):>13s}  "
              f"{','.join(row['failed_specs']) or '—':12s} "
              + (f"{level(rnd['tolerable']):>22s} {level(rnd['failing'], 'none'):>8s}  " if rnd
                 else ("" if not corners else " " * 33))
              + f"{paper:>18s} {paper_spec:>11s}  {row['runs']:>4}"
              + (f"  {_share_span(row.get('valid_share') or {})}" if vision else "")
              + ("" if row["complete"] else " (budget spent)"))
    figures, region = [], None
    names = [p.name for p in c.space.parameters]
    if c.kind == "search" and {"dy", "dh"} <= set(names) and c.method == "grid" and result.records:
        fig = satisfaction_figure(result.records, out / "deviations.png", specs=("phi",), paper_region=c.paper_region,
                                  title=f"{c.name}: Φ over the deviations at x0 (Figure 12)")
        figures.append(fig)
        figures.append(satisfaction_figure(result.records, out / "satisfaction.png", paper_region=c.paper_region,
                                           title=f"{c.name}: each specification over the deviations at x0 "
                                                 "(Figure 13)"))
        figures.append(robustness_figure(result.records, out / "robustness.png",
                                         title=f"{c.name}: worst normalised margin over dy, dh"))
        region = acceptable_region(result.records)
        paper = c.paper_region
        if region:
            print("acceptable region here (deviations at x0): "
                  + ", ".join(f"{k} ∈ [{a:.1f}, {b:.1f}] m" for k, (a, b) in region.items())
                  + (("; the paper's: " + ", ".join(f"{k} ∈ [{a:g}, {b:g}]" for k, (a, b) in paper.items()))
                     if paper else ""))
        else:
            print("acceptable region here: none (the run nearest the origin is not satisfied)")
        for path in figures:
            print(f"figure: {path}")
    diagnoses = {}
    if not args.no_diagnose and result.counterexamples:
        budgets, notes = budgets or load_budgets(args.budgets)
        for note in notes:
            print(note)
        for index, path in sorted(result.counterexamples.items())[: args.diagnose_limit]:
            from specmon.adapters.native import read

            request = request_of_file(path)
            record = next(r for r in result.records if r.index == index)
            diagnoses[index] = diagnose(read(str(path)), record, request, budgets)
        if diagnoses:
            print("causes: " + ", ".join(f"{k} {n}" for k, n in spread(list(diagnoses.values())).items() if n))
    html = args.html or out / "report.html"
    write_campaign_html(result, html, figures, diagnoses, paper_sweep, region)
    print(f"record: {out / 'runs.jsonl'}; report: {html}")
    for index, path in sorted(result.counterexamples.items())[:3]:
        print(f"replay: specmon sim --replay {path}")


def run_replay(path: Path, out: Path | None = None) -> int:
    """``specmon sim --replay FILE``: fly a counterexample again and compare, byte for byte."""
    from specmon.sim.falsify.evaluate import replay

    r = replay(path, out)
    rec = r.outcome.record
    print(f"replayed run {rec.index + 1} of campaign {r.outcome.trace.meta['falsify'].get('campaign') or '?'}: "
          f"{json.dumps({k: v for k, v in rec.params.items() if not k.startswith('levels.')})}")
    print("verdicts: " + ", ".join(f"{k} {s}" for k, s in rec.statuses.items()) + f"; stop {rec.stop_reason}")
    if not r.identical:
        print(f"specmon: the replayed trace DIFFERS from {path} from byte {r.first_difference} on", file=sys.stderr)
        return 4
    print(f"identical to {path}, byte for byte")
    return 1 if rec.falsified else 0
