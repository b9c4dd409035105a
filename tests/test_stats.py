"""specmon stats: rates with Wilson intervals, unknowns beside every rate, first failures,
margins; JSON/CSV/HTML; the page in a real headless browser (Debian's chromium)."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from specmon import api
from specmon.fleet_stats import Stats, reason_class, wilson

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from fleet_data import write_parquet_dataset  # noqa: E402


def test_wilson_interval_matches_the_closed_form():
    # Wilson (1927): (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)
    z = 1.959963984540054
    for k, n in ((0, 10), (3, 10), (10, 10), (37, 1000)):
        p = k / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        lo, hi = wilson(k, n)
        assert lo == pytest.approx(max(0.0, centre - half), abs=1e-9)
        assert hi == pytest.approx(min(1.0, centre + half), abs=1e-9)
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_reasons_count_together_without_their_numbers():
    assert reason_class("gap of 32 s in the data at x = 1546 m") == reason_class("gap of 8 s in the data at x = -3 m")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("stats")
    write_parquet_dataset(root / "ds", 60, per_day=20, row_group=20000, seed=11)
    return api.check_dataset([str(root / "ds")], api.options(aircraft="A320"), results=root / "res", jobs=1)


def test_rates_add_up_and_unknowns_are_never_stable(results):
    st = api.stats(results)
    t = results.approaches
    o = st.overall()
    assert o["approaches"] == len(t)
    assert o["violated"] == (t["status"] == "violated").sum() and o["unknown"] == (t["status"] == "unknown").sum()
    assert o["unstable_rate"] == pytest.approx(o["violated"] / (o["violated"] + o["satisfied"]))
    assert o["if_unknown_stable"] <= o["unstable_rate"] <= o["if_unknown_unstable"] or o["unknown"] == 0
    for by in ("runway", "operator", "aircraft_type", "hour", "day"):
        r = st.rates(by)
        assert r["approaches"].sum() == len(t), by
        assert (r["ci_low"].fillna(0) <= r["unstable_rate"].fillna(0)).all()
        assert (r["unstable_rate"].fillna(1) <= r["ci_high"].fillna(1)).all()
    days = st.rates("day")
    assert len(days) == 3
    # every unknown approach has its reason, and the reason is that of an unknown specification
    unknown = st.approaches[st.approaches["status"] == "unknown"]
    assert len(unknown) and unknown["unknown_reason"].str.match(r"Φ\d?: ").all()


def test_first_failing_and_margins(results):
    st = api.stats(results)
    ff = st.first_failing()
    assert ff["total"].sum() == (results.approaches["status"] == "violated").sum()
    assert "Φ1" in set(ff["spec"])  # ground speed against 1.3 V_so: the real flights' commonest failure
    m = st.margins().set_index("spec")
    assert m.loc["Φ1", "below_zero"] == (results.approaches["phi1_normalised"] < 0).sum()
    assert m.loc["Φ4", "median"] > 0  # the real flights hold the centreline


def test_cli_writes_json_csv_html(results, tmp_path, capsys):
    from specmon.cli import main

    out = tmp_path
    assert main(["stats", results.path, "--html", str(out / "s.html"), "--json", str(out / "s.json"),
                 "--csv", str(out / "s.csv"), "--by", "operator"]) == 0
    text = capsys.readouterr().out
    assert "unstable rate" in text and "AFR" in text
    doc = json.loads((out / "s.json").read_text())
    assert doc["interval"]["method"] == "Wilson score interval"
    assert {r["runway"] for r in doc["rates"]["runway"]} == set(results.approaches["runway"])
    csv = pd.read_csv(out / "s.csv")
    assert set(csv["dimension"]) == {"all", "runway", "operator", "aircraft_type", "hour", "day"}
    assert main(["stats", str(tmp_path / "nothing")]) == 2
    assert "no such results directory" in capsys.readouterr().err


@pytest.fixture(scope="module")
def page(results, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("page") / "stats.html"
    api.stats(results).to_html(path)
    return path


def test_page_is_self_contained(page):
    text = page.read_text()
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", text)  # nothing fetched from elsewhere
    assert text.count("data:image/png;base64,") == 4


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed (.ci/run installs Debian's chromium: apt-get install -y chromium)")
    return exe


def test_page_in_a_headless_browser(page, tmp_path):
    """Rendered by Debian's chromium: the DOM after the script ran has every section, table
    and figure; the console shows no script error; the screenshot is a page, not blank."""
    exe = _chromium()
    args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0"]
    dom = subprocess.run(args + ["--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    shot = tmp_path / "shot.png"
    subprocess.run(args + [f"--screenshot={shot}", "--window-size=1200,3000", page.as_uri()],
                   capture_output=True, text=True, timeout=120)
    console = [l for l in dom.stderr.splitlines() if "CONSOLE" in l]
    assert not [l for l in console if re.search(r"Uncaught|Error", l)], console
    html = dom.stdout
    for section in ("summary", "plots", "rates-runway", "rates-operator", "rates-aircraft_type", "rates-hour",
                    "rates-day", "first-failing", "margins", "unknown-reasons"):
        assert f'id="{section}"' in html, section
    for fig in ("plot-runways", "plot-heights", "plot-margins", "plot-days"):
        assert re.search(rf'<figure id="{fig}"><img [^>]*src="data:image/png', html), fig
    # the script ran: every sortable table marked ready
    assert html.count('data-sortable="ready"') == html.count('class="sortable') >= 8
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("L"))
    assert img.std() > 10  # text and plots, not a blank page


def test_page_shows_a_script_error_to_the_browser_test(tmp_path):
    """The console check above can fail: a page with a broken script is caught."""
    exe = _chromium()
    bad = tmp_path / "bad.html"
    bad.write_text("<html><body><script>undefinedFunction();</script></body></html>")
    dom = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path / 'p'}",
                          "--enable-logging=stderr", "--v=0", "--dump-dom", bad.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert any("Uncaught ReferenceError" in l for l in dom.stderr.splitlines())
