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
import operator
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import signals as S
from .errors import InputError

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
            if not isinstance(sub, allowed):
                raise InputError(f"{type(sub).__name__} is not allowed in {self.text!r}", self.where)
            if isinstance(sub, ast.Call) and not (isinstance(sub.func, ast.Name) and sub.func.id in _FUNCTIONS):
                raise InputError(f"unknown function in {self.text!r}; allowed: {', '.join(_FUNCTIONS)}", self.where)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_bound": {}}  # compiled code does not pickle (fleet workers)

    def names(self) -> set[str]:
        if self._names is None:  # the tree never changes; walking it costs more than a short trace's monitor
            self._names = frozenset({n.id for n in ast.walk(self.tree) if isinstance(n, ast.Name)} - set(_FUNCTIONS))
        return set(self._names)

    def bind(self, params: Mapping[str, float]) -> "BoundExpression":
        # the same parameter values give the same folded expression: kept (a few per expression)
        key = tuple((k, params[k]) for k in sorted(self.names()) if k in params)
        return _kept(self._bound, key, lambda: BoundExpression(_fold(self.tree, params), self.text))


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
            return ast.Constant(float(_BINOPS[type(node.op)](left.value, right.value)))
        return ast.BinOp(left=left, op=node.op, right=right)
    if isinstance(node, ast.Call):
        args = [_fold(a, params) for a in node.args]
        if all(isinstance(a, ast.Constant) for a in args):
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
    """``'paper'`` / ``'fsf'`` (bundled) or a path to a user's specification file."""
    text_name = str(name_or_path)
    if text_name in BUNDLED:
        res = resources.files("specmon.specs").joinpath(f"{text_name}.toml")
        return parse_spec(res.read_text(), f"specmon/specs/{text_name}.toml")
    path = Path(name_or_path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read specification file: {exc.strerror}; bundled ones: "
                         f"{', '.join(BUNDLED)}", str(path)) from None
    return parse_spec(text, str(path))


def parse_spec(text: str, where: str) -> Spec:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a valid TOML specification file: {exc}", where) from None
    if doc.get("format") != SPEC_FORMAT:
        raise InputError(f"format must be {SPEC_FORMAT!r}, found {doc.get('format')!r}", where)
    params: dict[str, Parameter] = {}
    for pname, pdef in (doc.get("parameters") or {}).items():
        if not isinstance(pdef, dict):
            pdef = {"value": pdef}
        value = pdef.get("value")
        if value is not None and not isinstance(value, (int, float)):
            raise InputError(f"parameter {pname}: value must be a number", where, f"[parameters] {pname}")
        params[pname] = Parameter(pname, None if value is None else float(value), pdef.get("unit", ""),
                                  pdef.get("aviation", ""), pdef.get("description", ""), pdef.get("from", ""))
    specs: list[BoundSpec] = []
    for i, sdef in enumerate(doc.get("specification") or []):
        loc = f"[[specification]] #{i + 1}"
        sid = sdef.get("id")
        if not sid:
            raise InputError("specification without an id", where, loc)
        bounds = []
        for j, bdef in enumerate(sdef.get("bounds") or []):
            bloc = f"{loc} ({sid}) bound {j + 1}"
            if "signal" not in bdef or not ({"lower", "upper"} & set(bdef)):
                raise InputError("a bound needs a signal and a lower and/or upper expression", where, bloc)
            bounds.append(Bound(bdef["signal"],
                                Expression(str(bdef["lower"]), f"{where}:{bloc}") if "lower" in bdef else None,
                                Expression(str(bdef["upper"]), f"{where}:{bloc}") if "upper" in bdef else None))
        if not bounds:
            raise InputError(f"specification {sid} has no bounds", where, loc)
        specs.append(BoundSpec(sid, sdef.get("name", sid), sdef.get("formula", ""), tuple(bounds)))
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        raise InputError(f"duplicate specification ids in {ids}", where)
    formula = None
    if "formula" in doc:
        fdef = doc["formula"]
        conj = tuple(fdef.get("all", ids))
        unknown = [c for c in conj if c not in ids]
        if unknown:
            raise InputError(f"[formula] names unknown specifications {unknown}", where, "[formula]")
        until = fdef.get("until") or {}
        if "signal" not in until or "upper" not in until:
            raise InputError("[formula] until needs signal and upper", where, "[formula]")
        formula = UntilFormula(fdef.get("id", "phi"), fdef.get("name", "final approach"), fdef.get("text", ""),
                               conj, until["signal"], Expression(str(until["upper"]), f"{where}:[formula]"))
    stl = []
    for i, sdef in enumerate(doc.get("stl") or []):
        if "id" not in sdef or "formula" not in sdef:
            raise InputError("an [[stl]] specification needs id and formula", where, f"[[stl]] #{i + 1}")
        stl.append(StlSpec(sdef["id"], sdef.get("name", sdef["id"]), sdef["formula"], sdef.get("description", "")))
    window = doc.get("window") or {}
    bad = sorted(set(window) - {"gate_height", "from_x"})
    if bad:
        raise InputError(f"[window] knows gate_height and from_x (metres), not {', '.join(bad)}", where, "[window]")
    for k, v in window.items():
        if not isinstance(v, (int, float)) or v <= 0:
            raise InputError(f"[window] {k} must be a positive number of metres", where, "[window]")
    return Spec(doc.get("name", Path(where).stem), doc.get("title", ""), str(doc.get("version", "")), where,
                params, specs, formula, stl, {k: float(v) for k, v in window.items()})
