"""HTML report: one self-contained page, the paper's plots, escaped text."""

import base64
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np

import report_fixtures as F

from specmon.report import write_html
from specmon.report import html as H

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """Collects the tags, images, table cells and text of a page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.images, self.cells, self.text = [], [], [], []
        self._cell = None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src", ""))
        for key in ("src", "href"):
            if key in a and not (a[key].startswith("data:") or a[key].startswith("#")):
                raise AssertionError(f"external reference {key}={a[key]!r}")
        if tag == "td":
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.cells.append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def test_page_is_self_contained_with_plots_and_verdicts(tmp_path):
    flight = F.make_flight(bump_h=40)
    path = tmp_path / "r.html"
    write_html(flight, path)
    page = parse(path)
    assert "script" not in page.tags and "link" not in page.tags  # no scripts, no external CSS
    assert len(page.images) == 2  # specifications; profiles (no attitude, no truth in this trace)
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == PNG_MAGIC
    statuses = {v.id: v.status for v in flight.approaches[0].verdicts}
    assert statuses["phi5"] == "violated"
    assert page.cells.count("violated") == sum(s == "violated" for s in statuses.values())
    text = " ".join(page.text)
    assert "x < 800 m" in text and "touchdown: -12.0 m ± 6.0 m" in text and "Φ1 judged on ground speed" in text
    assert path.stat().st_size < 400_000


def test_text_from_input_files_is_escaped(tmp_path):
    evil = "<script>alert('x')</script>"
    flight = F.make_flight(label=evil, source=f"flights/{evil}.csv")
    flight.approaches[0].notes.append("note with <b>markup</b> & ampersand")
    flight.approaches[0].verdicts[1].reason = "<img src=x onerror=alert(1)>"
    failed = F.failed_flight(source="<i>bad</i>.csv", error="<i>bad</i>.csv:line 1: <oops>")
    path = tmp_path / "r.html"
    write_html([flight, failed], path, plot_limit=0,
               extra_sections=[("<Perception> & truth", "<p id=\"mine\">trusted</p>")])
    raw = path.read_text(encoding="utf-8")
    assert "<script>" not in raw and "<img src=x" not in raw and "<b>markup" not in raw and "<i>bad" not in raw
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;" in raw
    assert "&lt;Perception&gt; &amp; truth" in raw
    assert "<p id=\"mine\">trusted</p>" in raw  # the caller's own HTML goes in as is
    page = parse(path)
    text = " ".join(page.text)
    assert evil in text and "<oops>" in text and "note with <b>markup</b> & ampersand" in text


def test_attitude_and_truth_plots_only_when_the_trace_has_them():
    plain, full = F.make_approach(), F.make_approach(attitude=True, truth=True)
    with _matplotlib():
        assert H.attitude_figure(plain) is None and H.truth_figure(plain) is None
        att, truth = H.attitude_figure(full), H.truth_figure(full)
    assert [ax.get_title(loc="left") for ax in att.axes] == ["attitude", "angular rates"]
    assert len(truth.axes) == 6  # x, y, h: value and error
    err_titles = [ax.get_title(loc="left") for ax in truth.axes[1::2]]
    assert [t.split()[0] for t in err_titles] == ["x", "y", "h"]
    err = full.trace["est_h"] - full.trace["true_h"]
    assert f"mean |e| {np.mean(np.abs(err)):.3g}" in err_titles[2]


def test_fleet_page_links_each_flight_and_lists_errors(tmp_path):
    flights = [F.make_flight("A1", bump_h=40), F.make_flight("A2"), F.failed_flight()]
    path = tmp_path / "r.html"
    write_html(flights, path, plot_limit=1)
    raw = path.read_text(encoding="utf-8")
    assert all(f'href="#flight-{i}"' in raw and f'id="flight-{i}"' in raw for i in (1, 2, 3))
    assert len(parse(path).images) == 2  # the first flight only
    assert "Plots are drawn for the first 1 flights only" in raw
    assert "not judged: flights/broken.csv:line 3: not a number" in " ".join(parse(path).text)


def _matplotlib():
    import matplotlib

    return matplotlib.rc_context(H._RC)


def test_spec_figure_follows_the_paper():
    a = F.make_approach(bump_h=40)
    with _matplotlib():
        fig = H.spec_figure(a)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 6  # Φ1..Φ5 and Φ's normalised margin
    for ax in axes:
        left, right = ax.get_xlim()
        assert left > right  # x decreasing to the right, towards the threshold
    phi5_ax = next(ax for ax in axes if ax.get_title(loc="left").startswith("Φ5"))
    assert "violated" in phi5_ax.get_title(loc="left")
    phi5 = next(v for v in a.verdicts if v.id == "phi5")
    red = [c for c in phi5_ax.collections if c.get_offsets().shape[0] and
           np.allclose(c.get_facecolor()[0][:3], (0xcf / 255, 0x22 / 255, 0x2e / 255))]
    assert len(red) == 1 and red[0].get_offsets().shape[0] == int((phi5.margin < 0).sum())
    # the envelope is shaded between Φ5's bounds
    shaded = phi5_ax.collections[0].get_paths()[0].vertices
    lo, hi = phi5.envelope
    assert np.isclose(shaded[:, 1].min(), lo.min()) and np.isclose(shaded[:, 1].max(), hi.max())
    phi1_ax = next(ax for ax in axes if ax.get_title(loc="left").startswith("Φ1"))
    assert "satisfied" in phi1_ax.get_title(loc="left") and not any(
        c.get_offsets().shape[0] and np.allclose(c.get_facecolor()[0][:3], (0xcf / 255, 0x22 / 255, 0x2e / 255))
        for c in phi1_ax.collections)


def test_profiles_show_the_glidepath_and_the_cones():
    a = F.make_approach()
    with _matplotlib():
        fig = H.profile_figure(a)
    vertical, horizontal = fig.axes[0], fig.axes[2] if len(fig.axes) > 2 else fig.axes[1]
    labels = [t.get_text() for t in vertical.get_legend().get_texts()]
    assert "Φ5 cone" in labels and any("3° glidepath" in s for s in labels) and "judged window" in labels
    glide = next(line for line in vertical.get_lines() if "glidepath" in line.get_label())
    x, h = glide.get_data()
    far = np.argmax(x)
    assert np.isclose(h[far], (x[far] + 304.8) * np.tan(np.radians(3.0)))
    hlabels = [t.get_text() for t in horizontal.get_legend().get_texts()]
    assert "centreline" in hlabels and any(s.startswith("Φ4 cone") for s in hlabels)
    assert vertical.get_xlim()[0] > vertical.get_xlim()[1]


def test_gaps_are_shaded_and_lines_broken():
    a = F.make_approach(gap=True)
    spans = H.gap_spans(a.trace)
    assert len(spans) == 1 and spans[0][0] >= 450.0 and spans[0][1] <= 300.0
    with _matplotlib():
        fig = H.spec_figure(a)
    ax = fig.axes[0]
    line = next(line for line in ax.get_lines() if line.get_label() == "u")
    assert np.isnan(line.get_ydata()).sum() == 1
    assert "gap in the data" in [p.get_label() for p in ax.patches]


def test_matplotlib_is_imported_only_when_drawing():
    import subprocess

    code = ("import sys, specmon.report, specmon.report.html; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported at import time'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[1])


def test_every_plot_of_an_approach_in_a_small_page(tmp_path):
    path = tmp_path / "r.html"
    write_html(F.make_flight(attitude=True, truth=True), path)
    assert len(parse(path).images) == 4  # specifications, profiles, attitude/rates, estimate vs truth
    assert path.stat().st_size < 300_000


def test_truth_plots_only_for_estimates_that_differ(tmp_path):
    a = F.make_approach(truth=True)
    a.trace.data["est_x"] = a.trace.data["true_x"]  # as a run with noise on y and h only
    differing, same = H.split_truth_pairs(a.trace)
    assert differing == ["y", "h"] and same == ["x"]
    flight = F.make_flight()
    flight.approaches[0] = a
    path = tmp_path / "r.html"
    write_html(flight, path)
    raw = path.read_text(encoding="utf-8")
    assert "The estimate equals the truth for x." in raw and len(parse(path).images) == 3


def test_a_plot_that_cannot_be_drawn_is_reported_in_the_page(tmp_path, monkeypatch):
    def broken(a):
        raise ValueError("x has no finite values")

    monkeypatch.setattr(H, "profile_figure", broken)
    path = tmp_path / "r.html"
    write_html(F.make_flight(), path)
    page = parse(path)
    assert len(page.images) == 1  # the specifications still drawn
    assert "not drawn (ValueError: x has no finite values)" in " ".join(page.text)


def test_dollar_signs_in_names_do_not_start_mathtext():
    a = F.make_approach(bump_h=40)
    a.verdicts[1].name = "cost $5 and $x$ $"
    with _matplotlib():
        fig = H.spec_figure(a)
        fig.canvas.draw()
    assert fig.axes[0].get_title(loc="left").startswith("Φ1 cost \\$5 and \\$x\\$ \\$")
