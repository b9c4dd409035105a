"""Specification files: the five final-approach specifications (and users' own) as data.

A specification file (TOML, ``format = "specmon-spec/1"``) holds parameters, bound
specifications (conjunctions of ``lower <= signal <= upper`` with expressions over
parameters and signals), the until formula Φ, and optional ``[[stl]]`` specifications in
rtamt's syntax.  ``load_spec("paper")`` reads a bundled file; a path reads a user's file.

Expressions are parsed with :mod:`ast` and restricted to arithmetic, parameters, signals and
a few functions; parameters are substituted and constant sub-expressions folded once, so
that the numpy evaluator and the rtamt text evaluate the same floating-point expression.
"""

from __future__ import annotations

import ast
import keyword
import math
import operator
import re
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import signals as S
from .errors import InputError
from .files import parse_toml, read_text
from .units import SI, unit

BUNDLED = ("paper", "fsf")
SPEC_FORMAT = "specmon-spec/1"

_FUNCTIONS = {
    "tand": (lambda a: np.tan(np.radians(a))),
    "sind": (lambda a: np.sin(np.radians(a))),
    "cosd": (lambda a: np.cos(np.radians(a))),
    "tan": np.tan, "sin": np.sin, "cos": np.cos, "radians": np.radians,
    "abs": np.abs, "sqrt": np.sqrt,
}
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float | None  # SI; None when it comes from elsewhere (V_so from the aircraft)
    unit: str = ""
    aviation: str = ""
    description: str = ""
    source: str = ""  # "aircraft" for V_so

    def display(self) -> str:
        if self.value is None:
            return f"from {self.source or 'the command line'}"
        return f"{self.value:g} {self.unit}".strip()


class Expression:
    """A bound expression: parsed once, parameters folded in, evaluated on arrays or floats."""

    def __init__(self, text: str, where: str):
        self.text = text
        self.where = where
        try:
            self.tree = ast.parse(text, mode="eval").body
        except SyntaxError as exc:
            raise InputError(f"cannot parse expression {text!r}: {exc.msg}", where) from None
        self._check(self.tree)
        self._names: frozenset[str] | None = None
        self._bound: dict[tuple, BoundExpression] = {}

    def _check(self, node: ast.AST) -> None:
        allowed = (ast.BinOp, ast.UnaryOp, ast.Name, ast.Constant, ast.Call, ast.Load,
                   ast.operator, ast.unaryop)
        for sub in ast.walk(node):
            if not isinstance(sub, allowed) or isinstance(sub, (ast.MatMult, ast.Mod, ast.FloorDiv, ast.LShift,
                                                                 ast.RShift, ast.BitOr, ast.BitXor, ast.BitAnd,
                                                                 ast.Invert, ast.Not)):
                raise InputError(f"{type(sub).__name__} is not allowed in {self.text!r} (arithmetic +, -, *, /, "
                                 "** on numbers, parameters and signals)", self.where)
            if isinstance(sub, ast.Constant) and (isinstance(sub.value, bool)
                                                  or not isinstance(sub.value, (int, float))):
                raise InputError(f"{sub.value!r} in {self.text!r} is not a real number", self.where)
            if isinstance(sub, ast.Call):
                if not (isinstance(sub.func, ast.Name) and sub.func.id in _FUNCTIONS):
                    raise InputError(f"unknown function in {self.text!r}; allowed: {', '.join(_FUNCTIONS)}",
                                     self.where)
                if len(sub.args) != 1 or sub.keywords:
                    raise InputError(f"{sub.func.id}() takes one argument, in {self.text!r}", self.where)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_bound": {}}  # compiled code does not pickle (fleet workers)

    def names(self) -> set[str]:
        if self._names is None:  # the tree never changes; walking it costs more than a short trace's monitor
            self._names = frozenset({n.id for n in ast.walk(self.tree) if isinstance(n, ast.Name)} - set(_FUNCTIONS))
        return set(self._names)

    def bind(self, params: Mapping[str, float]) -> "BoundExpression":
        # the same parameter values give the same folded expression: kept (a few per expression)
        key = tuple((k, params[k]) for k in sorted(self.names()) if k in params)
        return _kept(self._bound, key, lambda: BoundExpression(self._folded(params), self.text))

    def _folded(self, params: Mapping[str, float]) -> ast.AST:
        """The tree with ``params`` substituted and its constant parts folded; a part that is
        not a finite number (a division by zero, an overflow, tand(90)) is an InputError."""
        shown = ", ".join(f"{k} = {params[k]:g}" for k in sorted(self.names()) if k in params)
        try:
            tree = _fold(self.tree, params)
        except (ArithmeticError, ValueError) as exc:
            why = {ZeroDivisionError: "division by zero", OverflowError: "overflow"}.get(type(exc), str(exc))
            raise InputError(f"{self.text!r} cannot be evaluated ({why}){f' with {shown}' if shown else ''}",
                             self.where) from None
        for sub in ast.walk(tree):
            if isinstance(sub, ast.Constant) and not math.isfinite(sub.value):
                raise InputError(f"{self.text!r} is {sub.value} (not a finite number)"
                                 f"{f' with {shown}' if shown else ''}", self.where)
        return tree


def _kept(store: dict, key, make):
    """``store[key]``, made on first use: what is derived from a set of parameter values,
    asked on every evaluation; at most 32 kept (a run uses a few sets)."""
    value = store.get(key)
    if value is None:
        if len(store) >= 32:
            store.clear()
        value = store[key] = make()
    return value


class BoundExpression:
    """An expression with its parameters substituted: constants folded, only signals left."""

    def __init__(self, tree: ast.AST, text: str):
        self.tree = tree
        self.text = text
        self.signals = sorted({n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(_FUNCTIONS))
        self.constant = tree.value if isinstance(tree, ast.Constant) else None
        self._code = compile(ast.fix_missing_locations(ast.Expression(body=tree)), "<bound>", "eval")
        self._on_arrays = None  # compiled on first use over arrays (ArrayCode)

    def __call__(self, signals: Mapping[str, Any]):
        if self.constant is not None:
            return self.constant
        if any(isinstance(signals[s], np.ndarray) for s in self.signals):
            if self._on_arrays is None:
                code = ArrayCode()
                self._on_arrays = code.function(code.emit(self.tree)[0])
            return self._on_arrays(signals)
        return eval(self._code, {"__builtins__": {}}, {**_FUNCTIONS, **{s: signals[s] for s in self.signals}})

    def rtamt(self) -> str:
        """The expression in rtamt's syntax (numbers written exactly, with repr)."""
        return _to_rtamt(self.tree)


def _fold(node: ast.AST, params: Mapping[str, float]) -> ast.AST:
    if isinstance(node, ast.Name):
        if node.id in params:
            return ast.Constant(float(params[node.id]))
        return node
    if isinstance(node, ast.Constant):
        return ast.Constant(float(node.value))
    if isinstance(node, ast.UnaryOp):
        operand = _fold(node.operand, params)
        if isinstance(operand, ast.Constant):
            return ast.Constant(-operand.value if isinstance(node.op, ast.USub) else operand.value)
        return ast.UnaryOp(op=node.op, operand=operand)
    if isinstance(node, ast.BinOp):
        left, right = _fold(node.left, params), _fold(node.right, params)
        if isinstance(left, ast.Constant) and isinstance(right, ast.Constant):
            value = _BINOPS[type(node.op)](left.value, right.value)
            if isinstance(value, complex):  # (-8) ** 0.5
                raise ValueError(f"{left.value:g} ** {right.value:g} is not a real number")
            return ast.Constant(float(value))
        return ast.BinOp(left=left, op=node.op, right=right)
    if isinstance(node, ast.Call):
        args = [_fold(a, params) for a in node.args]
        if all(isinstance(a, ast.Constant) for a in args):
            with np.errstate(all="ignore"):  # sqrt(-1) is NaN, refused by the caller
                return ast.Constant(float(_FUNCTIONS[node.func.id](*[a.value for a in args])))
        return ast.Call(func=node.func, args=args, keywords=[])
    raise TypeError(type(node).__name__)


_UFUNCS = {ast.Add: "add", ast.Sub: "subtract", ast.Mult: "multiply", ast.Div: "true_divide", ast.Pow: "power"}
_OPERATORS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class ArrayCode:
    """Straight-line numpy code being written for folded trees over same-length signal arrays.

    Each operation writes into an array an inner operation made (one it owns) instead of a
    new one, as far as the tree allows: the same IEEE operations in the same order as
    ``eval``, so the same values, without the temporaries, which on a 10⁴-sample trace cost
    more than the arithmetic (first-touch page faults), and without walking the tree on every
    evaluation, which costs more than the arithmetic on a short trace (bench/bench_offline.py).
    """

    def __init__(self):
        self.lines: list[str] = []
        self.namespace: dict[str, Any] = {"np": np}
        self.signals: dict[str, str] = {}  # signal name -> variable holding its array
        self._count = 0

    def name(self, prefix: str) -> str:
        self._count += 1
        return f"{prefix}{self._count}"

    def constant(self, value: float) -> str:
        ref = self.name("c")
        self.namespace[ref] = value  # not written as text: inf and NaN have no literal
        return ref

    def signal(self, name: str) -> str:
        if name not in self.signals:
            self.signals[name] = self.name("s")
        return self.signals[name]

    def emit(self, node: ast.AST) -> tuple[str, bool, bool]:
        """(variable, owned, array) of a folded tree: owned when this code made the array."""
        if isinstance(node, ast.Constant):
            return self.constant(float(node.value)), False, False
        if isinstance(node, ast.Name):
            return self.signal(node.id), False, True
        if isinstance(node, ast.UnaryOp):
            ref, owned, array = self.emit(node.operand)
            if isinstance(node.op, ast.UAdd):
                return ref, owned, array
            if owned:
                self.lines.append(f"np.negative({ref}, out={ref})")
                return ref, True, True
            out = self.name("t")
            self.lines.append(f"{out} = -{ref}")
            return out, array, array
        if isinstance(node, ast.BinOp):
            (a, a_own, a_arr), (b, b_own, b_arr) = self.emit(node.left), self.emit(node.right)
            op = type(node.op)
            if a_own or b_own:  # every array has the trace's length: in place always fits
                out = a if a_own else b
                self.lines.append(f"np.{_UFUNCS[op]}({a}, {b}, out={out})")
                return out, True, True
            out = self.name("t")
            self.lines.append(f"{out} = {a} {_OPERATORS[op]} {b}")
            return out, a_arr or b_arr, a_arr or b_arr
        if isinstance(node, ast.Call):
            args = [self.emit(a) for a in node.args]
            fn = self.name("f")
            self.namespace[fn] = _FUNCTIONS[node.func.id]
            out = self.name("t")
            self.lines.append(f"{out} = {fn}({', '.join(a for a, _, _ in args)})")
            array = any(arr for _, _, arr in args)
            return out, array, array
        raise TypeError(type(node).__name__)

    def function(self, result: str, where: str = "<bound>"):
        """A function of a dict of signal arrays that runs the lines and returns ``result``."""
        reads = [f"    {ref} = signals[{name!r}]" for name, ref in self.signals.items()]
        body = reads + [f"    {line}" for line in self.lines] + [f"    return {result}"]
        text = "def evaluate(signals):\n" + "\n".join(body) + "\n"
        namespace = dict(self.namespace)
        exec(compile(text, where, "exec"), namespace)
        return namespace["evaluate"]


def _to_rtamt(node: ast.AST) -> str:
    if isinstance(node, ast.Constant):
        return f"({node.value!r})" if node.value < 0 else repr(node.value)
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.UnaryOp):
        # rtamt's grammar has '-' only before a literal; -1.0 * a is -a exactly
        return f"(-1.0 * {_to_rtamt(node.operand)})" if isinstance(node.op, ast.USub) else _to_rtamt(node.operand)
    if isinstance(node, ast.BinOp):
        sym = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}.get(type(node.op))
        if sym is None:
            raise ValueError("rtamt has no power operator")
        return f"({_to_rtamt(node.left)} {sym} {_to_rtamt(node.right)})"
    if isinstance(node, ast.Call) and node.func.id == "abs":
        return f"abs({_to_rtamt(node.args[0])})"
    raise ValueError(f"{ast.unparse(node)} has no rtamt form")


@dataclass(frozen=True)
class Bound:
    signal: str
    lower: Expression | None
    upper: Expression | None


class Bounds(tuple):
    """A bound specification's (signal, lower, upper) per bound, parameter values substituted.
    ``derived`` keeps what an evaluator compiles from them, once per set of values."""

    def __init__(self, items):
        super().__init__()
        self.derived: dict[str, Any] = {}


@dataclass(frozen=True)
class BoundSpec:
    """Φi: a conjunction of bounds; robustness = smallest signed margin."""

    id: str
    name: str
    formula: str
    bounds: tuple[Bound, ...]

    def parameters(self) -> set[str]:
        return set(self._names)

    @cached_property
    def _names(self) -> frozenset[str]:  # asked for on every evaluation: walked once
        names: set[str] = set()
        for b in self.bounds:
            for e in (b.lower, b.upper):
                if e is not None:
                    names |= e.names()
        return frozenset(names)

    def signals(self, known_params: set[str]) -> set[str]:
        return {b.signal for b in self.bounds} | (self.parameters() - known_params)

    def bind(self, values: Mapping[str, float]) -> "Bounds":
        """(signal, lower, upper) per bound with these parameter values substituted; asked on
        every evaluation, so kept per set of values of the parameters the bounds name."""
        return _kept(self._bound, tuple(map(values.get, self._sorted_names)), lambda: Bounds(
            (b.signal, b.lower.bind(values) if b.lower is not None else None,
             b.upper.bind(values) if b.upper is not None else None) for b in self.bounds))

    @cached_property
    def _sorted_names(self) -> tuple[str, ...]:
        return tuple(sorted(self._names))

    @cached_property
    def _bound(self) -> dict:
        return {}

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_bound"}  # compiled code does not pickle


@dataclass(frozen=True)
class UntilFormula:
    """Φ = (all of ``conjuncts``) U (signal ≤ upper)."""

    id: str
    name: str
    text: str
    conjuncts: tuple[str, ...]
    signal: str
    upper: Expression


@dataclass(frozen=True)
class StlSpec:
    """A user's STL specification in rtamt's syntax, parameters written as {name}."""

    id: str
    name: str
    formula: str
    description: str = ""


@dataclass
class Spec:
    name: str
    title: str
    version: str
    path: str
    parameters: dict[str, Parameter]
    specs: list[BoundSpec]
    formula: UntilFormula | None
    stl: list[StlSpec] = field(default_factory=list)
    # the final-approach window this file is written for: gate_height (m) or from_x (m);
    # command-line options win (a model aircraft's file gates at 30 m, not 1000 ft)
    window: dict[str, float] = field(default_factory=dict)
    _names: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def spec(self, spec_id: str) -> BoundSpec:
        for s in self.specs:
            if s.id == spec_id:
                return s
        raise KeyError(spec_id)

    def values(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Parameter values in SI; ``overrides`` (V_so from the aircraft, --set) win."""
        vals = {n: p.value for n, p in self.parameters.items() if p.value is not None}
        vals.update({k: v for k, v in (overrides or {}).items() if v is not None})
        return vals

    def missing(self, values: Mapping[str, float]) -> set[str]:
        return {n for n in self.parameters if n not in values}

    def names(self, values: Mapping[str, float]) -> "SpecNames":
        """The names the bound specifications and Φ read with these parameter values
        (asked on every evaluation: kept per set of parameter names)."""
        key = frozenset(values)
        return _kept(self._names, key, lambda: SpecNames.of(self, key))


@dataclass(frozen=True)
class SpecNames:
    """What a specification file reads from a trace, given the names that have values."""

    signals: tuple[str, ...]  # bounded signals, x and h, and expression names without a value
    needs: dict[str, tuple[str, ...]]  # per bound specification: the signals it needs, sorted
    missing: tuple[str, ...]  # parameters of the file without a value

    @classmethod
    def of(cls, spec: "Spec", known: frozenset[str]) -> "SpecNames":
        wanted = {S.X, S.H}
        needs = {}
        for sp in spec.specs:
            needs[sp.id] = tuple(sorted(sp.signals(set(known))))
            wanted |= set(needs[sp.id])
        if spec.formula is not None:
            wanted |= {spec.formula.signal} | (spec.formula.upper.names() - known)
        return cls(tuple(sorted(wanted - {S.TIME})), needs,
                   tuple(sorted(spec.missing(known))))


def load_spec(name_or_path: str | Path) -> Spec:
    """``'paper'`` / ``'fsf'`` (bundled) or a path to a user's specification file, validated
    whole (see :func:`parse_spec`) before any flight is read."""
    text_name = str(name_or_path)
    if text_name in BUNDLED:
        res = resources.files("specmon.specs").joinpath(f"{text_name}.toml")
        return parse_spec(res.read_text(), f"specmon/specs/{text_name}.toml")
    if not Path(text_name).exists():
        raise InputError(f"no such specification file; bundled ones: {', '.join(BUNDLED)}", text_name)
    return parse_spec(read_text(text_name, "specification file"), text_name)


# the keys each table of a specification file may hold: anything else is a typo, refused
_TOP_KEYS = ("format", "name", "title", "version", "parameters", "specification", "formula", "stl", "window")
_PARAMETER_KEYS = ("value", "unit", "aviation", "description", "from")
_SPEC_KEYS = ("id", "name", "formula", "bounds")
_BOUND_KEYS = ("signal", "lower", "upper")
_FORMULA_KEYS = ("id", "name", "text", "all", "until")
_UNTIL_KEYS = ("signal", "upper")
_STL_KEYS = ("id", "name", "formula", "description")
_WINDOW_KEYS = ("gate_height", "from_x")
_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def parse_spec(text: str, where: str) -> Spec:
    """A specification file's text, validated whole: the structure (known keys, the right
    types), every parameter a finite number in a known unit (converted to SI), every name a
    parameter or a known signal, every expression parsed and its constant parts finite, every
    STL formula parsed by rtamt with its time bounds within reason.  The first problem is an
    InputError naming the file, the key and the problem."""
    doc = parse_toml(text, where, "specification file")
    if doc.get("format") != SPEC_FORMAT:
        raise InputError(f"format must be {SPEC_FORMAT!r}, found {doc.get('format')!r}", where)
    _known_keys(doc, _TOP_KEYS, where, "")
    params = _parameters(_table(doc, "parameters", where, "[parameters]"), where)
    names = _Names(params, where)
    specs: list[BoundSpec] = []
    for i, sdef in enumerate(_tables(doc, "specification", where)):
        specs.append(_bound_spec(sdef, f"[[specification]] #{i + 1}", names, where))
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        raise InputError(f"duplicate specification ids in {ids}", where, "[[specification]]")
    formula = None
    if "formula" in doc:
        formula = _until_formula(_table(doc, "formula", where, "[formula]"), ids, names, where)
    stl = [_stl_spec(sdef, f"[[stl]] #{i + 1}", params, where) for i, sdef in enumerate(_tables(doc, "stl", where))]
    taken = set(ids) | ({formula.id} if formula else set())
    for sp in stl:
        if sp.id in taken:
            raise InputError(f"id {sp.id!r} is used twice", where, f"[[stl]] {sp.id}")
        taken.add(sp.id)
    window = _window(_table(doc, "window", where, "[window]"), where)
    if not specs and not stl:
        raise InputError("no specification: the file needs [[specification]] or [[stl]] entries", where)
    return Spec(_text(doc, "name", where, "name", Path(where).stem), _text(doc, "title", where, "title"),
                _text(doc, "version", where, "version", number_ok=True), where, params, specs, formula, stl, window)


def _known_keys(table: dict, known: tuple[str, ...], where: str, place: str) -> None:
    unknown = [k for k in table if k not in known]
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r}; known: {', '.join(known)}", where, place or None)


def _table(doc: dict, key: str, where: str, place: str) -> dict:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise InputError(f"{place} must be a table, not {_kind(value)}", where, place)
    return value


def _tables(doc: dict, key: str, where: str) -> list[dict]:
    value = doc.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise InputError(f"{key} must be an array of tables ([[{key}]]), not {_kind(value)}", where, f"[[{key}]]")
    return value


def _text(table: dict, key: str, where: str, place: str, default: str = "", number_ok: bool = False) -> str:
    value = table.get(key, default)
    if isinstance(value, str) or (number_ok and isinstance(value, (int, float)) and not isinstance(value, bool)):
        return str(value)
    raise InputError(f"{key} must be a string, not {_kind(value)}", where, place)


def _kind(value) -> str:
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string", list: "an array",
            dict: "a table"}.get(type(value), type(value).__name__)


def _number(value, where: str, place: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{what} must be a number, not {_kind(value)}", where, place)
    if not math.isfinite(value):
        raise InputError(f"{what} must be a finite number, not {value}", where, place)
    return float(value)


def _parameters(table: dict, where: str) -> dict[str, Parameter]:
    params: dict[str, Parameter] = {}
    for name, pdef in table.items():
        place = f"[parameters] {name}"
        if not _ID.fullmatch(name) or keyword.iskeyword(name) or name in _FUNCTIONS:
            raise InputError(f"parameter name {name!r} cannot be used in an expression (letters, digits and _, "
                             "not a function name)", where, place)
        if S.known(name):
            raise InputError(f"parameter {name} has the name of a signal: rename it", where, place)
        if not isinstance(pdef, dict):
            pdef = {"value": pdef}
        _known_keys(pdef, _PARAMETER_KEYS, where, place)
        if "value" not in pdef and "from" not in pdef:
            raise InputError(f"parameter {name} has no value (value = NUMBER, or from = \"aircraft\" for one "
                             "given by the aircraft or the command line)", where, place)
        value = None if "value" not in pdef else _number(pdef["value"], where, place, "the value")
        unit_text = _text(pdef, "unit", where, place)
        si_unit, aviation = unit_text, _text(pdef, "aviation", where, place)
        if unit_text:
            try:
                u = unit(unit_text)
            except ValueError as exc:
                raise InputError(str(exc), where, place) from None
            si_unit = SI[u.dimension]
            if value is not None and u.factor != 1.0:  # written in another unit than SI: converted
                aviation = aviation or f"{value:g} {unit_text}"
                value = value * u.factor
        if value is not None and not math.isfinite(value):
            raise InputError(f"{pdef['value']} {unit_text} is not a finite value in SI", where, place)
        params[name] = Parameter(name, value, si_unit, aviation, _text(pdef, "description", where, place),
                                 _text(pdef, "from", where, place))
    return params


class _Names:
    """What an expression of one file may name: its parameters and the known signals; a
    trial fold with the parameters that have values finds divisions by zero and overflows."""

    def __init__(self, params: dict[str, Parameter], where: str):
        self.params, self.where = params, where
        self.values = {n: p.value for n, p in params.items() if p.value is not None}

    def expression(self, value, where_key: str) -> "Expression":
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise InputError(f"an expression must be a string or a number, not {_kind(value)}", self.where,
                             where_key)
        e = Expression(str(value), f"{self.where}:{where_key}")
        for n in sorted(e.names()):
            if n not in self.params and not S.known(n):
                raise InputError(f"{e.text!r} names {n!r}, which is neither a parameter of the file nor a "
                                 f"signal ({_signal_hint()})", self.where, where_key)
        e.bind(self.values)  # folds the constant parts: an InputError if one is not a finite number
        return e

    def signal(self, value, where_key: str) -> str:
        if not isinstance(value, str) or not S.known(value):
            raise InputError(f"unknown signal {value!r} ({_signal_hint()})", self.where, where_key)
        return value


def _signal_hint() -> str:
    return f"signals: {', '.join(S.SCHEMA)}, and the sim's true_*, est_*, cmd_*"


def _bound_spec(sdef: dict, loc: str, names: _Names, where: str) -> BoundSpec:
    _known_keys(sdef, _SPEC_KEYS, where, loc)
    sid = sdef.get("id")
    if not isinstance(sid, str) or not _ID.fullmatch(sid):
        raise InputError(f"a specification needs an id (letters, digits and _), found {sid!r}", where, loc)
    loc = f"[[specification]] {sid}"
    bdefs = sdef.get("bounds") or []
    if not isinstance(bdefs, list) or not all(isinstance(b, dict) for b in bdefs):
        raise InputError("bounds must be an array of tables {signal, lower, upper}", where, loc)
    bounds = []
    for j, bdef in enumerate(bdefs):
        bloc = f"{loc} bound {j + 1}"
        _known_keys(bdef, _BOUND_KEYS, where, bloc)
        if "signal" not in bdef or not ({"lower", "upper"} & set(bdef)):
            raise InputError("a bound needs a signal and a lower and/or upper expression", where, bloc)
        bounds.append(Bound(names.signal(bdef["signal"], f"{bloc} signal"),
                            names.expression(bdef["lower"], f"{bloc} lower") if "lower" in bdef else None,
                            names.expression(bdef["upper"], f"{bloc} upper") if "upper" in bdef else None))
    if not bounds:
        raise InputError(f"specification {sid} has no bounds", where, loc)
    return BoundSpec(sid, _text(sdef, "name", where, loc, sid), _text(sdef, "formula", where, loc), tuple(bounds))


def _until_formula(fdef: dict, ids: list[str], names: _Names, where: str) -> UntilFormula:
    _known_keys(fdef, _FORMULA_KEYS, where, "[formula]")
    conj = fdef.get("all", ids)
    if not isinstance(conj, list) or not all(isinstance(c, str) for c in conj):
        raise InputError("[formula] all must be an array of specification ids", where, "[formula] all")
    unknown = [c for c in conj if c not in ids]
    if unknown:
        raise InputError(f"[formula] names unknown specifications {unknown}", where, "[formula] all")
    until = fdef.get("until")
    if not isinstance(until, dict) or "signal" not in until or "upper" not in until:
        raise InputError("[formula] until needs a table {signal, upper}", where, "[formula] until")
    _known_keys(until, _UNTIL_KEYS, where, "[formula] until")
    fid = _text(fdef, "id", where, "[formula]", "phi")
    if not _ID.fullmatch(fid) or fid in ids:
        raise InputError(f"[formula] id {fid!r} must be a new id (letters, digits and _)", where, "[formula] id")
    return UntilFormula(fid, _text(fdef, "name", where, "[formula]", "final approach"),
                        _text(fdef, "text", where, "[formula]"), tuple(conj),
                        names.signal(until["signal"], "[formula] until signal"),
                        names.expression(until["upper"], "[formula] until upper"))


def _stl_spec(sdef: dict, loc: str, params: dict[str, Parameter], where: str) -> StlSpec:
    _known_keys(sdef, _STL_KEYS, where, loc)
    if "id" not in sdef or "formula" not in sdef:
        raise InputError("an [[stl]] specification needs id and formula", where, loc)
    sid = _text(sdef, "id", where, loc)
    if not _ID.fullmatch(sid):
        raise InputError(f"id {sid!r}: letters, digits and _", where, loc)
    loc = f"[[stl]] {sid}"
    spec = StlSpec(sid, _text(sdef, "name", where, loc, sid), _text(sdef, "formula", where, loc),
                   _text(sdef, "description", where, loc))
    from .stl import check_formula  # rtamt parses it now, not when a flight is judged

    check_formula(spec, params, where, loc)
    return spec


def _window(window: dict, where: str) -> dict[str, float]:
    _known_keys(window, _WINDOW_KEYS, where, "[window]")
    out = {}
    for k, v in window.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise InputError(f"[window] {k} must be a positive number of metres, not {v!r}", where, f"[window] {k}")
        out[k] = float(v)
    return out
