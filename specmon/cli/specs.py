"""``specmon specs``: the specifications of a specification file, with their parameters."""

from __future__ import annotations

import argparse

from ..spec import load_spec

HELP = "print the specifications and their parameters (SI and aviation units)"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("specs", help=HELP, description=HELP + ". Specification files are TOML; copy "
                       "specmon/specs/paper.toml, edit it, and pass it with --spec FILE.",
                       epilog="examples:\n  specmon specs\n  specmon specs --spec fsf\n  specmon specs --aircraft",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spec", default="paper", metavar="NAME|FILE", help="'paper' (default), 'fsf', or a file")
    p.add_argument("--aircraft", action="store_true", help="list the aircraft profiles (V_so and its source)")
    return p


def run(args) -> int:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if args.aircraft:
        from ..aircraft import profiles

        t = Table(title="aircraft profiles", title_justify="left")
        for c in ("type", "name", "V_so kt", "V_so m/s", "source"):
            t.add_column(c)
        seen = set()
        for prof in profiles().values():
            if prof.type in seen:
                continue
            seen.add(prof.type)
            t.add_row(prof.type, prof.name, f"{prof.vso_mps / 0.514444:.1f}", f"{prof.vso_mps:.2f}", prof.source)
        console.print(t)
        return 0
    spec = load_spec(args.spec)
    console.print(f"[bold]{spec.title or spec.name}[/bold]  ({spec.path}, version {spec.version})")
    if spec.formula is not None:
        console.print(f"{spec.formula.id}: {spec.formula.text}")
    if spec.specs:
        t = Table(title="specifications", title_justify="left")
        for c in ("id", "name", "bound"):
            t.add_column(c)
        for s in spec.specs:
            bounds = "; ".join(f"{b.lower.text if b.lower else '−∞'} ≤ {b.signal} ≤ {b.upper.text if b.upper else '∞'}"
                               for b in s.bounds)
            t.add_row(s.id, s.name, s.formula or bounds)
        console.print(t)
    for s in spec.stl:
        console.print(f"[bold]{s.id}[/bold] {s.name}\n    {s.formula}")
    t = Table(title="parameters", title_justify="left")
    for c in ("name", "SI", "aviation", "description"):
        t.add_column(c)
    for p in spec.parameters.values():
        t.add_row(p.name, p.display(), p.aviation, p.description)
    console.print(t)
    return 0
