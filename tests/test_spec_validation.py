"""The specification-file validator: a file is checked whole when it is loaded, before any
flight is read; each rule below has its test, and each refusal is one InputError naming the
file, the key and the problem."""

from __future__ import annotations

import os
import re
import threading
from importlib import resources

import numpy as np
import pytest

from specmon.errors import InputError
from specmon.spec import load_spec, parse_spec

PAPER = resources.files("specmon.specs").joinpath("paper.toml").read_text()
FSF = resources.files("specmon.specs").joinpath("fsf.toml").read_text()


def refused(text: str, tmp_path, name="spec.toml") -> InputError:
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    with pytest.raises(InputError) as err:
        load_spec(path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(path)), message
    return err.value


def edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def bound(text: str, new: str) -> str:
    """Φ2's lower bound replaced by ``new``."""
    return edit(text, 'lower = "-delta_v"', f"lower = {new}")


# --- the file ------------------------------------------------------------------------------
def test_toml_syntax(tmp_path):
    assert "not a valid TOML" in refused(edit(PAPER, "\n[formula]\n", "\n[formula\n"), tmp_path).problem


def test_not_utf8_names_the_line(tmp_path):
    err = refused(PAPER.encode().replace(b"lateral speed bound", b"lateral \xff bound"), tmp_path)
    assert "not UTF-8" in err.problem and err.where == "line 18"


def test_nesting_too_deep(tmp_path):
    err = refused('format = "specmon-spec/1"\nx = ' + "[" * 50000 + "]" * 50000 + "\n", tmp_path)
    assert "nested too deeply" in err.problem


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)
    outcome = []
    worker = threading.Thread(target=lambda: outcome.append(pytest.raises(InputError, load_spec, fifo)))
    worker.start()
    worker.join(10)
    if worker.is_alive():  # unblock the reader before failing
        with open(fifo, "w"):
            pass
        pytest.fail("load_spec blocked on a FIFO")
    assert "not a regular file" in outcome[0].value.problem


def test_too_large(tmp_path):
    assert "at most 1024 KiB" in refused(PAPER + "#" * (1 << 20), tmp_path).problem


def test_format(tmp_path):
    assert "format must be" in refused(edit(PAPER, 'format = "specmon-spec/1"', 'format = "x"'), tmp_path).problem


def test_unknown_top_level_key(tmp_path):
    err = refused(edit(PAPER, 'name = "paper"', 'name = "paper"\nspecifications = 1'), tmp_path)
    assert "unknown key 'specifications'" in err.problem


def test_text_fields_are_strings(tmp_path):
    assert "name must be a string" in refused(edit(PAPER, 'name = "paper"', "name = 5"), tmp_path).problem


def test_nothing_to_check(tmp_path):
    text = 'format = "specmon-spec/1"\n[parameters]\na = 1.0\n'
    assert "no specification" in refused(text, tmp_path).problem


# --- parameters ------------------------------------------------------------------------------
def test_parameters_must_be_a_table(tmp_path):
    err = refused('format = "specmon-spec/1"\nparameters = 5\n', tmp_path)
    assert "[parameters] must be a table" in err.problem


def test_parameter_names(tmp_path):
    err = refused(edit(PAPER, "u_c     = {", '"u c"   = {'), tmp_path)
    assert "cannot be used in an expression" in err.problem
    err = refused(edit(PAPER, "u_c     = {", "h       = {"), tmp_path)
    assert "has the name of a signal" in err.problem


def test_misspelled_parameter_key(tmp_path):
    err = refused(edit(PAPER, "delta_v = { value = 1.543", "delta_v = { vaule = 1.543"), tmp_path)
    assert "unknown key 'vaule'" in err.problem and err.where == "[parameters] delta_v"


def test_parameter_without_a_value(tmp_path):
    text = edit(PAPER, 'V_so    = { unit = "m/s", from = "aircraft",', 'V_so    = { unit = "m/s",')
    assert "has no value" in refused(text, tmp_path).problem


@pytest.mark.parametrize("value", ['"3"', "true", "[1.0]"])
def test_parameter_value_is_a_number(tmp_path, value):
    err = refused(edit(PAPER, "value = 1.543", f"value = {value}"), tmp_path)
    assert "must be a number" in err.problem and err.where == "[parameters] delta_v"


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_parameter_value_is_finite(tmp_path, value):
    assert "finite" in refused(edit(PAPER, "value = 1.543", f"value = {value}"), tmp_path).problem


def test_units_are_converted_through_the_units_table(tmp_path):
    path = tmp_path / "kt.toml"
    path.write_text(edit(PAPER, 'delta_v = { value = 1.543,  unit = "m/s"', 'delta_v = { value = 3.0,  unit = "kt"'))
    p = load_spec(path).parameters["delta_v"]
    assert p.value == pytest.approx(3.0 * 1852 / 3600) and p.unit == "m/s" and p.aviation == "3 kt"
    path.write_text(edit(PAPER, 'alpha   = { value = 3.0,    unit = "deg"', 'alpha   = { value = 0.05,   unit = "rad"'))
    assert load_spec(path).parameters["alpha"].value == pytest.approx(np.degrees(0.05))


@pytest.mark.parametrize("unit", ["furlongs/fortnight", "hPa", ""])
def test_unknown_units_are_refused(tmp_path, unit):
    text = edit(PAPER, 'delta_v = { value = 1.543,  unit = "m/s"', f'delta_v = {{ value = 1.543,  unit = "{unit}x"')
    err = refused(text, tmp_path)
    assert "unknown unit" in err.problem and err.where == "[parameters] delta_v"


# --- bound specifications ------------------------------------------------------------------------
def test_specification_must_be_an_array_of_tables(tmp_path):
    text = 'format = "specmon-spec/1"\nspecification = 5\n'
    assert "array of tables" in refused(text, tmp_path).problem


def test_specification_id(tmp_path):
    assert "needs an id" in refused(edit(PAPER, 'id = "phi2"\n', ""), tmp_path).problem
    assert "needs an id" in refused(edit(PAPER, 'id = "phi2"', 'id = "phi 2"'), tmp_path).problem


def test_duplicate_ids(tmp_path):
    assert "duplicate" in refused(edit(PAPER, 'id = "phi2"', 'id = "phi1"'), tmp_path).problem


def test_bounds(tmp_path):
    err = refused(edit(PAPER, 'bounds = [ { signal = "v", lower = "-delta_v", upper = "delta_v" } ]',
                       "bounds = []"), tmp_path)
    assert "has no bounds" in err.problem
    err = refused(edit(PAPER, '{ signal = "v", lower = "-delta_v", upper = "delta_v" }',
                       '{ lower = "-delta_v", upper = "delta_v" }'), tmp_path)
    assert "needs a signal" in err.problem
    err = refused(edit(PAPER, '{ signal = "v", lower = "-delta_v", upper = "delta_v" }',
                       '{ signal = "v", lower = "-delta_v", uper = "delta_v" }'), tmp_path)
    assert "unknown key 'uper'" in err.problem


def test_bound_on_an_unknown_signal(tmp_path):
    err = refused(edit(PAPER, 'signal = "v", lower', 'signal = "vv", lower'), tmp_path)
    assert "unknown signal 'vv'" in err.problem and err.where == "[[specification]] phi2 bound 1 signal"


def test_expression_syntax(tmp_path):
    assert "cannot parse expression" in refused(bound(PAPER, '"-delta_v +"'), tmp_path).problem


@pytest.mark.parametrize("text", ['"x if y else 1"', '"x < 1"', '"x.real"', '"[x]"', '"x % 2"', '"lambda: 1"'])
def test_only_arithmetic(tmp_path, text):
    assert "is not allowed" in refused(bound(PAPER, text), tmp_path).problem


@pytest.mark.parametrize("text", ['"\'abc\'"', '"1j"', '"True"', '"b\'x\'"'])
def test_constants_are_real_numbers(tmp_path, text):
    assert "not a real number" in refused(bound(PAPER, text), tmp_path).problem


def test_functions_and_their_arity(tmp_path):
    assert "unknown function" in refused(bound(PAPER, '"exp(delta_v)"'), tmp_path).problem
    for text in ('"tand()"', '"tand(1, 2)"', '"tand(a=1)"'):
        assert "takes one argument" in refused(bound(PAPER, text), tmp_path).problem


def test_every_name_is_defined(tmp_path):
    err = refused(bound(PAPER, '"-delta_vv"'), tmp_path)
    assert "names 'delta_vv'" in err.problem and err.where == "[[specification]] phi2 bound 1 lower"


@pytest.mark.parametrize("text, why", [('"-delta_v/0"', "division by zero"), ('"delta_v**100000"', "overflow"),
                                       ('"sqrt(-delta_v)"', "not a finite number"),
                                       ('"(-delta_v) ** 0.5"', "not a real number")])
def test_constant_parts_are_finite(tmp_path, text, why):
    assert why in refused(bound(PAPER, text), tmp_path).problem


def test_an_expression_that_fails_with_the_runtime_values_is_an_input_error(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(bound(PAPER, '"1 / (V_so - 30)"'))
    spec = load_spec(path)  # V_so has no value when the file is loaded
    with pytest.raises(InputError, match="division by zero"):
        spec.spec("phi2").bind(spec.values({"V_so": 30.0}))


def test_expressions_are_strings_or_numbers(tmp_path):
    assert "must be a string or a number" in refused(bound(PAPER, "[1]"), tmp_path).problem
    path = tmp_path / "n.toml"
    path.write_text(bound(PAPER, "-1.5"))
    assert load_spec(path).spec("phi2").bounds[0].lower.bind({}).constant == -1.5


# --- the until formula --------------------------------------------------------------------------
def test_formula_must_be_a_table(tmp_path):
    text = PAPER[:PAPER.index("\n[formula]\n")].replace('name = "paper"', 'name = "paper"\nformula = 5')
    assert "[formula] must be a table" in refused(text, tmp_path).problem


def test_formula_conjuncts(tmp_path):
    err = refused(edit(PAPER, 'all = ["phi1", "phi2"', 'all = ["phi1", "phi9"'), tmp_path)
    assert "unknown specifications ['phi9']" in err.problem


@pytest.mark.parametrize("until, what", [('{ signal = "h" }', "needs a table"),
                                         ('{ signal = "hh", upper = "h_f" }', "unknown signal 'hh'"),
                                         ('{ signal = "h", upper = "h_ff" }', "names 'h_ff'")])
def test_until(tmp_path, until, what):
    assert what in refused(edit(PAPER, 'until = { signal = "h", upper = "h_f" }', f"until = {until}"),
                           tmp_path).problem


# --- STL specifications ----------------------------------------------------------------------------
def test_stl_needs_id_and_formula(tmp_path):
    assert "needs id and formula" in refused(edit(FSF, 'id = "fsf_sink_1000"\n', ""), tmp_path).problem


def test_stl_placeholders_name_parameters(tmp_path):
    err = refused(edit(FSF, "{max_sink}", "{no_such_param}"), tmp_path)
    assert "{no_such_param} names no parameter" in err.problem and err.where == "[[stl]] fsf_sink_1000"
    assert "placeholder" in refused(edit(FSF, "{max_sink}", "{max sink}"), tmp_path).problem


def test_stl_names_known_signals(tmp_path):
    err = refused(edit(FSF, "(w <= {max_sink})", "(ww <= {max_sink})"), tmp_path)
    assert "names 'ww', which is not a signal" in err.problem
    err = refused(edit(FSF, "(w <= {max_sink})", "(w <= max_sink)"), tmp_path)
    assert "a parameter is written {max_sink}" in err.problem


def test_stl_is_parsed_by_rtamt_at_load_time(tmp_path, capfd):
    err = refused(edit(FSF, "(w <= {max_sink})", "(w <=< {max_sink})"), tmp_path)
    assert "rtamt cannot parse" in err.problem
    assert capfd.readouterr().err == ""  # rtamt's own logging stays off the terminal


def test_stl_horizons_beyond_an_hour_are_refused(tmp_path):
    text = edit(FSF, "always(((h <= {gate_imc}) and (h > {h_f})) implies (w",
                "always[0:100000000](((h <= {gate_imc}) and (h > {h_f})) implies (w")
    assert "longer than an hour" in refused(text, tmp_path).problem
    text = edit(FSF, "always(((h <= {gate_imc}) and (h > {h_f})) implies (w",
                "always[0:7200000ms](((h <= {gate_imc}) and (h > {h_f})) implies (w")
    assert "7200 s" in refused(text, tmp_path).problem


def test_stl_ids_are_unique(tmp_path):
    assert "used twice" in refused(edit(FSF, 'id = "fsf_sink_1000"', 'id = "fsf_speed_1000"'), tmp_path).problem


# --- the window ------------------------------------------------------------------------------------
@pytest.mark.parametrize("window, what", [("gate_hieght = 30.0", "unknown key"), ("gate_height = -3.0", "positive"),
                                          ("gate_height = nan", "positive"), ('gate_height = "30"', "positive"),
                                          ("from_x = true", "positive")])
def test_window(tmp_path, window, what):
    assert what in refused(PAPER + f"\n[window]\n{window}\n", tmp_path).problem


def test_bundled_and_example_files_pass():
    for name in ("paper", "fsf"):
        load_spec(name)
    from datapaths import REPO

    spec = load_spec(REPO / "flights" / "f3a_spec.toml")
    assert spec.window == {"gate_height": 30.0}
    assert re.fullmatch(r"\d+(\.\d+)?", parse_spec(PAPER, "paper.toml").version)
