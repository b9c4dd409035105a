"""The Python API: specmon.check and specmon.stats, as the README documents them."""

from __future__ import annotations

import doctest
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import specmon

ROOT = Path(__file__).resolve().parents[1]
OPENSKY = ROOT.parent / "shared" / "flights" / "opensky"


def test_the_readme_python_examples_run_as_documented(monkeypatch):
    """Every ```pycon block of the README, run by doctest from the repository's root."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```pycon\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(ROOT)
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    globs: dict = {}
    for i, block in enumerate(blocks):
        runner.run(parser.get_doctest(block, globs, f"README pycon block {i + 1}", "README.md", 0))
    result = runner.summarize(verbose=False)
    assert result.attempted >= 8 and result.failed == 0


def test_import_specmon_is_cheap():
    out = subprocess.run([sys.executable, "-c", "import sys, specmon; print(sorted(m for m in sys.modules "
                          "if m.startswith(('specmon.', 'pandas', 'pyarrow', 'matplotlib'))))"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _frame(name: str) -> pd.DataFrame:
    df = pd.read_csv(OPENSKY / name, dtype={"icao24": str})
    df["timestamp"] = pd.to_datetime(df["timestamp"], utc=True)  # as traffic holds it
    return df


def test_a_dataframe_gives_the_file_verdicts():
    by_file = specmon.check(str(OPENSKY / "VLG8030_20211007.csv"), aircraft="A320").to_pandas()
    by_frame = specmon.check(_frame("VLG8030_20211007.csv"), aircraft="A320").to_pandas()
    cols = ["runway", "status", "phi_status", "phi1_robustness", "phi5_normalised", "datum_offset_m"]
    pd.testing.assert_frame_equal(by_file[cols], by_frame[cols])


def test_an_iterable_of_frames_and_traffics_data(tmp_path):
    a, b = _frame("EJU186H_20211007.csv"), _frame("AFR26TR_20211007.csv")
    one = specmon.check([a, b], aircraft="A320")
    both = specmon.check(pd.concat([a, b]), aircraft="A320")  # a Traffic's .data: many aircraft
    assert len(one) == len(both) == 2
    assert sorted(one.to_pandas()["callsign"]) == sorted(both.to_pandas()["callsign"]) == ["AFR26TR", "EJU186H"]

    class Flight:  # what specmon reads of a traffic Flight: its .data
        data = a

    assert specmon.check(Flight(), aircraft="A320").to_pandas()["callsign"].tolist() == ["EJU186H"]


def test_results_show_the_report_in_a_notebook():
    r = specmon.check(_frame("VLG8018_20211007.csv"), aircraft="A320")
    page = r._repr_html_()
    assert page.startswith('<div class="specmon">') and "<html" not in page
    assert "VLG8018" in page and "data:image/png;base64," in page  # the report's table and plots
    st = specmon.stats(r)
    assert 'id="rates-runway"' in st._repr_html_()


def test_bad_sources_are_one_line_errors():
    with pytest.raises(specmon.api.InputError, match="not state vectors"):
        specmon.check(pd.DataFrame({"a": [1, 2]}))
    with pytest.raises(specmon.api.InputError, match="cannot judge a int"):
        specmon.check(3)


@pytest.mark.long
def test_traffic_flight_and_traffic_straight_in(tmp_path):
    """The `traffic` extra in a fresh virtualenv: a Flight and a Traffic passed to specmon.checker.

    Long: it installs traffic and its dependencies (pandas below 3, which traffic 2.13 needs)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = str(venv / "bin" / "python")
    subprocess.run([py, "-m", "pip", "install", "-q", f"{ROOT}[traffic]"], check=True, timeout=3000)
    probe = f"""
import pandas as pd, specmon
from traffic.core import Flight, Traffic
frames = [pd.read_csv(p) for p in ({str(OPENSKY / 'VLG8018_20211007.csv')!r}, {str(OPENSKY / 'EJU186H_20211007.csv')!r})]
df = pd.concat(frames)
df["timestamp"] = pd.to_datetime(df["timestamp"], utc=True)
t = Traffic(df)
f = t["VLG8018"]
print(specmon.check(f, aircraft="A320").to_pandas()["status"].tolist())
print(sorted(specmon.check(t, aircraft="A320").to_pandas()["callsign"]))
"""
    out = subprocess.run([py, "-c", probe], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.splitlines() == ["['satisfied']", "['EJU186H', 'VLG8018']"]
