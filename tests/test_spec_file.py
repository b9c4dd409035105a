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


@pytest.mark.parametrize("text", [
    "-(x + 3048.0) * tand(2.0)", "(x + 304.8 - 304.8) * tand(3.7)", "2.0 * tand(3.0) * u",
    "x * u - u / (x + 1.0)", "abs(y - x) + -u", "-(-(x)) * 1.5", "x", "sqrt(abs(x)) ** 2.0 - x"])
def test_array_evaluation_is_eval_exactly_and_never_writes_a_signal(text):
    """Bounds over arrays are evaluated in place into their own temporaries: the values are
    eval's, bit for bit, and the trace's columns are untouched."""
    from specmon.spec import _FUNCTIONS, Expression

    rng = np.random.default_rng(1)
    cols = {k: rng.normal(0, 500, 1000) for k in ("x", "y", "u")}
    before = {k: v.copy() for k, v in cols.items()}
    bound = Expression(text, "test").bind({})
    fast = bound(cols)
    slow = np.asarray(eval(bound._code, {"__builtins__": {}}, {**_FUNCTIONS, **cols}), dtype=float)
    with np.errstate(invalid="ignore"):
        assert np.array_equal(np.asarray(fast, dtype=float), slow, equal_nan=True)
    for k in cols:
        assert np.array_equal(cols[k], before[k]), f"{k} was overwritten"
    # scalars still go through the plain path and agree
    one = {k: float(v[3]) for k, v in cols.items()}
    with np.errstate(invalid="ignore"):
        assert np.array_equal(np.float64(bound(one)), slow[3], equal_nan=True)


def test_user_copy_with_edits_and_window(tmp_path):
    text = (resources.files("specmon.specs").joinpath("paper.toml").read_text()
            .replace("beta    = { value = 2.0,", "beta    = { value = 5.0,"))
    text += "\n[window]\ngate_height = 30.0\n"
    spec = load_spec(write(tmp_path, text))
    assert spec.parameters["beta"].value == 5.0
    assert spec.window == {"gate_height": 30.0}


@pytest.mark.parametrize("text, message", [
    ('format = "other/1"\n', "format must be"),
    ('format = "specmon-spec/1"\n[[specification]]\nname = "x"\n', "needs an id"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "__import__(1)"}]\n',
     "unknown function"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "u.real"}]\n',
     "Attribute is not allowed"),
    ('format = "specmon-spec/1"\n[[specification]]\nid = "a"\nbounds = [{signal = "u", lower = "1 +"}]\n',
     "cannot parse"),
    ('format = "specmon-spec/1"\n[formula]\nall = ["nope"]\nuntil = {signal = "h", upper = "1"}\n',
     "unknown specifications"),
    ('format = "specmon-spec/1"\n[window]\ngate = 3\n', "unknown key 'gate'"),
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
