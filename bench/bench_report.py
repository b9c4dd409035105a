"""How fast the report writers are, on the real OpenSky flights judged by `specmon check`'s
pipeline: seconds per approach for the HTML page (plots included), the JSON, the JUnit XML
and the terminal table, and the size of the HTML per approach.

Target (issue 2, Reports): the HTML page in about a second per approach, a few hundred KB.
Peer in the same run: matplotlib's own ``savefig(format="png")`` of the same figures, the
least any writer drawing them with matplotlib pays, so the ratio is the cost of the page
around them (tables, escaping, palette PNG, base64).

    .venv/bin/python bench/bench_report.py [--flights 20]
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rich.console import Console  # noqa: E402

from specmon.adapters import read_tracks  # noqa: E402
from specmon.aircraft import profile  # noqa: E402
from specmon.checker import CheckOptions, check_trace  # noqa: E402
from specmon.errors import InputError  # noqa: E402
from specmon.report import html as H  # noqa: E402
from specmon.report import render_flight, to_json, write_html, write_junit  # noqa: E402
from specmon.spec import load_spec  # noqa: E402

OPENSKY = ROOT.parent / "shared" / "flights" / "opensky"


def judged(limit: int):
    spec = load_spec("paper")
    opts = CheckOptions(spec=spec, aircraft=profile("A320"))
    out = []
    for f in sorted(OPENSKY.glob("*.csv"))[:limit]:
        try:
            for tr in read_tracks(f):
                r = check_trace(tr, opts)
                if r.approaches:
                    out.append(r)
        except InputError:
            pass  # a file the pipeline rejects has no approach to draw
    return out, spec


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", type=int, default=20)
    args = ap.parse_args()
    results, spec = judged(args.flights)
    n = sum(len(r.approaches) for r in results)
    print(f"{len(results)} flights, {n} approaches judged")

    import matplotlib

    write_html(results[0], Path(tempfile.gettempdir()) / "warm.html")  # import matplotlib, fonts
    with tempfile.TemporaryDirectory() as d:
        t, c = time.perf_counter(), time.process_time()
        sizes = []
        for i, r in enumerate(results):
            p = Path(d) / f"{i}.html"
            write_html(r, p, spec)
            sizes.append(p.stat().st_size / len(r.approaches))
        html_s, html_cpu = (time.perf_counter() - t) / n, (time.process_time() - c) / n

        t, c = time.perf_counter(), time.process_time()
        with matplotlib.rc_context(H._RC):
            for r in results:
                for a in r.approaches:
                    for fig in (H.spec_figure(a), H.profile_figure(a)):
                        if fig is not None:
                            fig.savefig(io.BytesIO(), format="png")
        peer_s, peer_cpu = (time.perf_counter() - t) / n, (time.process_time() - c) / n

        t = time.perf_counter()
        to_json(results, spec)
        json_s = (time.perf_counter() - t) / n
        t = time.perf_counter()
        write_junit(results, Path(d) / "r.xml")
        junit_s = (time.perf_counter() - t) / n
        t = time.perf_counter()
        console = Console(file=io.StringIO(), width=120)
        for r in results:
            render_flight(r, console)
        term_s = (time.perf_counter() - t) / n

    # CPU time beside wall time: on a shared machine the wall time grows with the load
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"HTML page        {html_s * 1000:8.1f} ms/approach wall, {html_cpu * 1000:.1f} ms CPU   (target ≤ ~1000)")
    print(f"  matplotlib savefig of the same figures (peer) {peer_s * 1000:8.1f} ms/approach wall, "
          f"{peer_cpu * 1000:.1f} ms CPU; page/peer = {html_cpu / peer_cpu:.2f} (CPU)")
    print(f"  size           {sum(sizes) / len(sizes) / 1024:8.1f} KB/approach (max {max(sizes) / 1024:.1f})")
    print(f"JSON (to_json)   {json_s * 1000:8.2f} ms/approach")
    print(f"JUnit XML        {junit_s * 1000:8.2f} ms/approach")
    print(f"terminal table   {term_s * 1000:8.2f} ms/approach")


if __name__ == "__main__":
    main()
