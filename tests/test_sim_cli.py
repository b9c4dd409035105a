"""``specmon sim``: options, one-line errors, trace and figures."""

import argparse

import pytest

pytest.importorskip("jsbsim")

from specmon.cli import sim as simcli  # noqa: E402
from specmon.errors import InputError  # noqa: E402


def parse(*argv):
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="command")
    simcli.add_parser(sub)
    return p.parse_args(["sim", *argv])


@pytest.mark.parametrize("argv, message", [
    (["--aircraft", "baron58"], "--aircraft: unknown aircraft 'baron58'"),
    (["--runway", "KARB/99"], "--runway: airport KARB has no runway '99'"),
    (["--runway", "ZZZZ/01"], "--runway: airport 'ZZZZ' is not in the runway database"),
    (["--noise", "altitude=3"], "--noise: unknown state 'altitude'"),
    (["--wind", "240"], "--wind: expected DIR/SPEED"),
    (["--wind", "240/fast"], "--wind: cannot read"),
    (["--noise", "y=1", "--vision"], "--vision: cannot be combined with --noise"),
    (["--aircraft", "J3Cub"], "--aircraft: no aircraft profile (V_so) for JSBSim model 'J3Cub'"),
    (["--speed", "fast"], "--speed: cannot read 'fast'"),
    (["--x-far", "-5"], "--x-far: x_far must be in (0, 20000]"),
    (["--aircraft", "ball", "--vso", "40kt"], "--aircraft: JSBSim could not trim ball at 50.0 m/s"),
    (["--instruments", "ideal"], "--instruments: --camera and --instruments are for the vision loop"),
    (["--vision", "--camera", "fog=3"], "--camera: expected FIELD=VALUE with FIELD one of"),
    (["--vision", "--camera", "drop_prob=lots"], "--camera: drop_prob: 'lots' is not a number"),
])
def test_bad_options_are_one_line_errors(argv, message):
    with pytest.raises(InputError) as exc:
        simcli.run(parse(*argv, "--timeout", "1"))
    text = str(exc.value)
    assert text.startswith(message) and "\n" not in text


def test_vision_is_imported_lazily_from_sim_vision():
    try:
        from specmon.sim.vision.source import VisionStateSource
    except ImportError:  # before the vision estimator exists: a clear one-line error
        with pytest.raises(InputError, match="--vision: the vision estimator is not available"):
            simcli.run(parse("--vision", "--timeout", "1"))
    else:
        assert isinstance(simcli.state_source(parse("--vision")), VisionStateSource)


def test_a_run_too_short_for_the_window_is_a_clear_error():
    with pytest.raises(InputError, match="before the monitored window x < 800 m: nothing to judge"):
        simcli.run(parse("--timeout", "2"))


def test_wind_parsing():
    w = simcli.parse_wind("240/10kt", "light")
    assert w.direction_deg == 240.0 and w.speed_ms == pytest.approx(5.144, abs=1e-3)
    assert w.turbulence == "light"
    assert simcli.parse_wind("90/5m/s").speed_ms == 5.0


def test_short_run_writes_trace_and_figures(tmp_path, capsys):
    out = tmp_path / "run.csv"
    rc = simcli.run(parse("--x-far", "850", "--timeout", "3", "--out", str(out),
                          "--figures", str(tmp_path / "fig"), "--noise", "y=2"))
    text = capsys.readouterr().out
    assert rc in (0, 1)
    assert out.read_text().startswith("# specmon-trace/1 ")
    assert (tmp_path / "fig" / "landing-vertical.png").stat().st_size > 10_000
    assert (tmp_path / "fig" / "landing-horizontal.png").stat().st_size > 10_000
    assert "stop: timeout" in text


def test_through_specmon_main_bad_input_is_exit_2_with_one_line(capsys):
    from specmon.cli import main

    rc = main(["sim", "--noise", "altitude=3"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "unknown state 'altitude'" in err


def test_through_specmon_main_a_violation_is_exit_1(capsys, tmp_path):
    from specmon.cli import main

    rc = main(["sim", "--x-far", "850", "--noise", "y=20", "--seed", "1",
               "--json", str(tmp_path / "r.json"), "--junit", str(tmp_path / "r.xml")])
    out = capsys.readouterr().out
    assert rc == 1 and "violated" in out
    import json

    report = json.loads((tmp_path / "r.json").read_text())
    assert "violated" in json.dumps(report)
    assert (tmp_path / "r.xml").read_text().count("<failure") >= 1
