"""Specification files: the bundled ones load, users' mistakes get a clear one-line error."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from specmon.errors import InputError
from specmon.spec import load_spec, parse_spec

PAPER = load_spec("paper")


def write(tmp_path, text):
    f = tmp_path / "s.toml"
    f.write_text(text)
    return f


def test_bundled_files():
    assert [s.id for s in PAPER.specs] == ["phi1", "phi2", "phi3", "phi4", "phi5"]
    assert PAPER.formula.conjuncts == ("phi1", "phi2", "phi3", "phi4", "phi5")
    assert PAPER.parameters["V_so"].value is None  # from the aircraft
    fsf = load_spec("fsf")
    assert fsf.formula is None and len(fsf.stl) == 5


def test_bound_expressions_fold_parameters_exactly():
    values = PAPER.values({"V_so": 40.0})
    b = PAPER.spec("phi4").bounds[0]
    hi = b.upper.bind(values)
    x = np.array([0.0, 1000.0])
    assert np.allclose(hi({"x": x}), (x + 3048.0) * np.tan(np.radians(2.0)))
    assert "0.0349207694917477" in hi.rtamt()
    assert PAPER.spec("phi1").bounds[0].lower.bind(values).constant == pytest.approx(1.3 * 40.0 - 2.572)


def test_user_copy_with_edits_and_window(tmp_path):
    text = (resources.files("specmon.specs").joinpath("paper.toml").read_text()
            .replace("beta    = { value = 2.0,", "beta    = { value = 5.0,"))
    text += "\n[window]\ngate_height = 30.0\n"
    spec = load_spec(write(tmp_path, text))
    assert spec.parameters["beta"].value == 5.0
    assert spec.window == {"gate_height": 30.0}


@pytest.mark.parametrize("text, message", [
    ('format = "other/1"\n', "format must be"),
    ('format = "specmon-spec/1"\n[[specification]]\nname = "x"\n', "without an id"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "__import__(1)"}]\n',
     "unknown function"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "u.real"}]\n',
     "Attribute is not allowed"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "1 +"}]\n',
     "cannot parse"),
    ('format = "specmon-spec/1"\n[formula]\nall = ["nope"]\nuntil = {signal = "h", upper = "1"}\n',
     "unknown specifications"),
    ('format = "specmon-spec/1"\n[window]\ngate = 3\n', "[window] knows"),
    ('format = "specmon-spec/1"\n[parameters]\na = { value = "x" }\n', "value must be a number"),
    ("this is = not toml [", "not a valid TOML"),
])
def test_mistakes_are_one_line_errors(tmp_path, text, message):
    with pytest.raises(InputError) as err:
        load_spec(write(tmp_path, text))
    assert message in str(err.value) and str(tmp_path) in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_file_names_the_bundled_ones(tmp_path):
    with pytest.raises(InputError, match="bundled ones: paper, fsf"):
        load_spec(tmp_path / "missing.toml")
