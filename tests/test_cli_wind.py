"""One wind grammar for the command line: `specmon check`, `live` and `sim` read --wind alike."""

import pytest

from specmon.cli import common
from specmon.cli import sim as simcli
from specmon.errors import InputError
from specmon.units import KT


@pytest.mark.parametrize("text, want", [
    ("250/12", (250.0, 12 * KT)),  # kt by default
    ("240/10kt", (240.0, 10 * KT)),
    ("90/5m/s", (90.0, 5.0)),
    ("360/8", (0.0, 8 * KT)),  # 360 is north, as 0
    ("LFPG 071430Z 25012KT 9999 FEW020 12/08 Q1021", (250.0, 12 * KT)),  # the '/' of 12/08 is no wind
    ("EDDF 071420Z 09005MPS CAVOK", (90.0, 5.0)),
    ("LFPO 071430Z 26015G25KT", (260.0, 15 * KT)),  # gusts are not the steady wind
])
def test_wind_forms(text, want):
    assert common.parse_wind(text) == pytest.approx(want)


@pytest.mark.parametrize("text, message", [
    ("240", "--wind: expected DIR/SPEED"),
    ("banana", "--wind: expected DIR/SPEED"),
    ("240/fast", "--wind: cannot read 'fast'"),
    ("400/12", "--wind: wind direction 400° is not within 0 … 360°"),
    ("240/-5", "--wind: wind speed -5 kt is not within 0 … 194 kt"),
    ("250/12ft", "--wind: "),  # a length is no speed
    ("LFPG 071430Z VRB03KT", "--wind: variable wind (VRB) has no direction"),
])
def test_bad_wind_is_a_one_line_error(text, message):
    with pytest.raises(InputError) as exc:
        common.parse_wind(text)
    assert exc.value.one_line().startswith(message)


def test_the_simulator_reads_the_same_grammar():
    for text in ("240/10kt", "90/5m/s", "LFPG 071430Z 25012KT"):
        wind = simcli.parse_wind(text, "light")
        assert (wind.direction_deg, wind.speed_ms) == common.parse_wind(text)
        assert wind.turbulence == "light"
