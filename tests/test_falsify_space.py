"""Campaign declarations: what a campaign file may say, and the one-line errors when it is wrong."""

import subprocess
import sys

import pytest

from specmon.sim.falsify.space import campaign_from_dict, load_campaign, bundled_campaigns
from specmon.errors import InputError


def test_a_declaration_maps_the_unit_cube_to_named_values():
    c = campaign_from_dict({"parameters": {"dy": [-10, 10], "dh": {"range": [-5, 5], "steps": 3},
                                           "wind.turbulence": {"values": ["none", "light"]},
                                           "levels.y": {"range": [-1, 1], "count": 4}},
                            "fixed": {"noise.y": 2.0, "seed": 3}})
    assert c.space.dims == 1 + 1 + 1 + 4
    v = c.space.values([0.0, 1.0, 0.99, 0.5, 0.5, 0.0, 1.0])
    assert v["dy"] == -10.0 and v["dh"] == 5.0 and v["wind.turbulence"] == "light"
    assert v["levels.y"] == [0.0, 0.0, -1.0, 1.0]
    assert c.fixed == {"noise.y": 2.0, "seed": 3}
    assert c.space.parameters[1].grid(5) == [-5.0, 0.0, 5.0]


@pytest.mark.parametrize("doc, where, words", [
    ({"parameters": {"dz": [0, 1]}}, "parameters.dz", "unknown parameter 'dz'"),
    ({"parameters": {"noise.speed": [0, 1]}}, "parameters.noise.speed", "unknown parameter"),
    ({"parameters": {"dy": [5, -5]}}, "parameters.dy", "empty range"),
    ({"parameters": {"dy": {"values": []}}}, "parameters.dy", "empty list"),
    ({"parameters": {"dy": [1]}}, "parameters.dy", "two numbers"),
    ({"parameters": {"dy": {"range": [0, 1], "steps": 0}}}, "parameters.dy", "steps"),
    ({"parameters": {"dy": {"span": [0, 1]}}}, "parameters.dy", "unknown key"),
    ({"parameters": {}}, "parameters", "no parameters"),
    ({"parameters": {"dy": [0, 1]}, "method": "magic"}, "method", "unknown method"),
    ({"parameters": {"dy": [0, 1]}, "budget": 0}, "budget", "budget"),
    ({"parameters": {"dy": [0, 1]}, "objective": "phi9"}, "objective", "objective"),
    ({"parameters": {"camera.blur_px": [0, 3]}}, "camera.blur_px", "needs source"),
    ({"parameters": {"levels.y": {"range": [-1, 1], "count": 5}}}, "levels.y", "needs a bound noise.y"),
    ({"parameters": {"levels.y": [-2, 1]}, "fixed": {"noise.y": 1}}, "parameters.levels.y", "within [-1, 1]"),
    ({"parameters": {"dy": [0, 1]}, "fixed": {"dy": 1}}, "fixed", "both searched and fixed"),
    ({"parameters": {"wind.turbulence": {"values": ["storm"]}}}, "parameters.wind.turbulence", "not one of"),
    ({"kind": "sweep", "sweep": {"levels": {"noise.y": []}}}, "sweep.levels.noise.y", "empty list"),
    ({"parameters": {"dy": [0, 1]}, "colour": "red"}, None, "unknown key(s) colour"),
])
def test_declaration_errors_name_the_place(doc, where, words):
    with pytest.raises(InputError) as e:
        campaign_from_dict(doc, "c.toml")
    assert e.value.source == "c.toml"
    if where:
        assert e.value.where == where
    assert words in e.value.problem


def test_every_bundled_campaign_loads():
    names = bundled_campaigns()
    assert {"grid-truth", "grid-vision", "table2-truth", "table2-optimiser", "vision-camera"} <= set(names)
    for name in names:
        c = load_campaign(name)
        assert c.name == name


def test_the_command_turns_a_bad_campaign_file_into_one_line_and_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('method = "grid"\n[parameters]\ndy = [10, -10]\n')
    p = subprocess.run([sys.executable, "-m", "specmon", "falsify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1
    assert f"{f}:parameters.dy: empty range [10, -10]" in p.stderr
    p = subprocess.run([sys.executable, "-m", "specmon", "falsify", "--param", "dq=0:1"], capture_output=True, text=True)
    assert p.returncode == 2 and "unknown parameter 'dq'" in p.stderr


def test_instrument_parameters_reach_the_vision_source():
    from specmon.sim.falsify.evaluate import build_source

    src = build_source("vision", {"gyro.bias_q": 0.05, "gyro.noise": 0.02, "baro.bias_m": 8.5,
                                  "gnss.error_y": 3.0})
    ins = src.config.instruments
    assert ins.grade == "nominal" and ins.gyro.bias_dps == (0.0, 0.05, 0.0)
    assert ins.gyro.noise_density_dps_rthz == 0.02 and ins.baro.bias_m == 8.5
    assert ins.gnss.position_error_m == (0.0, 3.0)
    nominal = build_source("vision", {}).config.instruments
    assert nominal.grade == "nominal" and nominal.gyro.bias_dps is None  # drawn: the error models by default
    assert build_source("vision", {"instruments": "ideal"}).config.instruments.is_ideal


def test_gyro_parameters_need_vision_in_the_loop():
    with pytest.raises(InputError, match="gyro.noise is part of the vision loop"):
        campaign_from_dict({"name": "g", "parameters": {"gyro.noise": [0.0, 0.1]}})
