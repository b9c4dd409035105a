import math

import pytest

from specmon.errors import InputError
from specmon.runways import RunwayDatabase, haversine_m, runway_from_file, runway_from_threshold


@pytest.fixture(scope="module")
def db():
    return RunwayDatabase.bundled()


def test_karb_06_matches_the_paper_scenario(db):
    rw = db.get("KARB/06")
    # paper: approach heading 059° magnetic (declination ≈ 7° W in Ann Arbor), field ≈ 253 m
    assert 50 < rw.heading_deg < 58
    assert rw.elevation_m == pytest.approx(253.3, abs=0.5)
    assert rw.length_m == pytest.approx(3505 * 0.3048, rel=1e-3)


def test_displaced_threshold_moves_the_threshold_along_the_runway(db):
    rw = db.get("LFPG/26R")  # 1969 ft displaced in OurAirports
    assert rw.displaced_m == pytest.approx(1969 * 0.3048)
    # the physical end of 26R in the table is at 48.998798, 2.610180: the threshold is 600 m west
    from pymap3d.vincenty import vdist

    d, _ = vdist(48.99879837036133, 2.610179901123047, rw.lat, rw.lon)
    assert float(d) == pytest.approx(rw.displaced_m, abs=0.05)
    assert rw.lon < 2.610179901123047
    assert rw.length_m == pytest.approx(13829 * 0.3048 - rw.displaced_m, rel=1e-6)


def test_heading_comes_from_the_two_ends(db):
    a, b = db.get("LFPG/08L"), db.get("LFPG/26R")
    assert (a.heading_deg + 180) % 360 == pytest.approx(b.heading_deg, abs=0.1)


def test_unknown_runway_and_airport_are_clear_errors(db):
    with pytest.raises(InputError, match="has no runway '99X'; it has 08H, 08L"):
        db.get("LFPG/99X")
    with pytest.raises(InputError, match="not in the runway database"):
        db.get("ZZZZ/01")
    with pytest.raises(InputError, match="AIRPORT/IDENT"):
        db.get("LFPG")


def test_near_finds_the_airport(db):
    names = {r.airport for r in db.near(48.99, 2.55, 5000)}
    assert "LFPG" in names


def test_user_runways(tmp_path):
    rw = runway_from_threshold("42.22,-83.75,54.2,253.3,1068,23,6.1")
    assert (rw.lat, rw.heading_deg, rw.length_m, rw.tch_m) == (42.22, 54.2, 1068.0, 6.1)
    assert rw.ident == "05"
    with pytest.raises(InputError, match="LAT,LON,HEADING,ELEVATION"):
        runway_from_threshold("42.2,-83.7")
    with pytest.raises(InputError, match="not a number"):
        runway_from_threshold("42.2,-83.7,abc,250")
    f = tmp_path / "strip.toml"
    f.write_text('lat = 1.0\nlon = 2.0\nheading_deg = 235.0\nelevation_m = 10.0\nident = "23"\n')
    assert runway_from_file(f).name == "USER/23"
    f.write_text('lat = 1.0\nlon = 2.0\n')
    with pytest.raises(InputError, match="lacks heading_deg, elevation_m"):
        runway_from_file(f)
