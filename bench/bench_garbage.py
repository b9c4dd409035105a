"""Garbage in flight files: how long `specmon check` takes, how much memory it needs and how
many lines it prints when a real file is followed by gigabytes of NUL bytes or random bytes,
or when random bytes are forced through a binary reader.

Peer in the same run: the same real file without the garbage (its time and peak memory are
the floor any reader of the file pays).  Each case runs `specmon check` in a child process
(peak memory = the child's maximum resident set, from ``getrusage``), with a time limit.

    .venv/bin/python bench/bench_garbage.py [--gb 2] [--limit 600] [--only NAME ...]

The files are written to a temporary folder one at a time (``--gb`` GB each) and removed.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "flights"
VLG8018 = ROOT / "flights" / "VLG8018_20211007.csv"
F3A = ["--runway-file", str(ROOT / "flights" / "f3a_strip.toml"), "--spec", str(ROOT / "flights" / "f3a_spec.toml")]
BIN = SHARED / "mavlink" / "f3a_landing.bin"
TLOG = SHARED / "mavlink" / "f3a_landing.tlog"
ULG = ROOT / "tests" / "fixtures" / "logs" / "f3a_final.ulg"

# name: (the real file, what follows it, suffix, extra options)
CASES = {
    "csv+nul": (VLG8018, "nul", ".csv", ["--aircraft", "A320"]),
    "csv+random": (VLG8018, "random", ".csv", ["--aircraft", "A320"]),
    "bin+nul": (BIN, "nul", ".bin", F3A),
    "bin+random": (BIN, "random", ".bin", F3A),
    "ulg+nul": (ULG, "nul", ".ulg", F3A),
    "ulg+random": (ULG, "random", ".ulg", F3A),
    "tlog+nul": (TLOG, "nul", ".tlog", F3A),
    "tlog+random": (TLOG, "random", ".tlog", F3A),
    "random as tlog": (None, "random", ".dat", [*F3A, "--format", "tlog"]),
    "random as bin": (None, "random", ".dat", [*F3A, "--format", "bin"]),
}


def write(path: Path, head: Path | None, tail: str, size: int) -> None:
    chunk = 1 << 24
    with path.open("wb") as out:
        if head is not None:
            out.write(head.read_bytes())
        left = size
        zeros = bytes(chunk)
        while left > 0:
            n = min(chunk, left)
            out.write(zeros[:n] if tail == "nul" else os.urandom(n))
            left -= n


def run(path: Path, options: list[str], limit: float) -> tuple[float, float, int, int, str]:
    """(seconds, peak MB, exit status, lines printed, last stderr line) of `specmon check`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    try:
        r = subprocess.run([sys.executable, "-m", "specmon", "check", str(path), *options], capture_output=True,
                           text=True, timeout=limit, env=dict(os.environ, COLUMNS="120"))
        rc, out, err = r.returncode, r.stdout, r.stderr
    except subprocess.TimeoutExpired as exc:
        rc, out, err = -1, exc.stdout or "", (exc.stderr or "") + f" (stopped after {limit:.0f} s)"
        out = out.decode(errors="replace") if isinstance(out, bytes) else out
        err = err.decode(errors="replace") if isinstance(err, bytes) else err
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    peak_mb = max(peak, before) / 1024  # kB on Linux; the maximum over all children so far
    lines = len(out.splitlines()) + len(err.splitlines())
    return seconds, peak_mb, rc, lines, (err.strip().splitlines() or [""])[-1][:110]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gb", type=float, default=2.0, help="garbage per file, GB (default 2)")
    parser.add_argument("--limit", type=float, default=600.0, help="seconds before a case is stopped")
    parser.add_argument("--only", nargs="*", help="case names to run (default: all)")
    args = parser.parse_args()
    size = int(args.gb * 1e9)
    print(f"{'case':16} {'garbage':>8} {'s':>7} {'peak MB':>8} {'exit':>4} {'lines':>5}  last line of stderr")
    with tempfile.TemporaryDirectory() as folder:
        done_peers = set()
        for name, (head, tail, suffix, options) in CASES.items():
            if args.only and name not in args.only:
                continue
            if head is not None and head not in done_peers:
                # the peer: the real file alone (a fresh child: its peak is its own)
                s, mb, rc, lines, last = _fresh(head, options, args.limit)
                print(f"{head.name[:16]:16} {'none':>8} {s:7.1f} {mb:8.0f} {rc:4d} {lines:5d}  {last}")
                done_peers.add(head)
            path = Path(folder) / f"garbage{suffix}"
            write(path, head, tail, size)
            s, mb, rc, lines, last = _fresh(path, options, args.limit)
            print(f"{name:16} {args.gb:6.1f}GB {s:7.1f} {mb:8.0f} {rc:4d} {lines:5d}  {last}")
            path.unlink()


def _fresh(path: Path, options: list[str], limit: float):
    """``run`` in a child of a fresh interpreter, so that each peak is the case's own."""
    code = ("import sys, json; sys.path.insert(0, %r); from bench_garbage import run; "
            "print(json.dumps(run(__import__('pathlib').Path(%r), %r, %r)))") % (
        str(Path(__file__).parent), str(path), options, limit)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    import json

    return tuple(json.loads(r.stdout.strip().splitlines()[-1]))


if __name__ == "__main__":
    main()
