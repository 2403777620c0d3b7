"""Derived results as plain JSON, and numeric functions built from them without eval.

The disk cache (`derived_cache`) stores what the derivation produced: SymPy expressions, exact
Poisson series, and the dataclasses that hold them. Reading a file must not run code from it, so
the format is data only: a SymPy expression is its tree (class name from a fixed list, its
arguments), a series its exact rational terms, a dataclass its fields (class from a fixed list).
An unknown class name is an error, not an import. `numeric_function` turns an encoded
expression into a Python function of named arguments (nested closures over ``math``), which is
how the series' numbers are evaluated without importing SymPy or executing generated text.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

# SymPy classes an expression may contain (what the derivation produces)
SYMPY_CLASSES = (
    "Add", "Mul", "Pow", "Symbol", "Integer", "Rational", "Float", "sin", "cos", "tan",
    "asin", "acos", "atan", "atan2", "Abs", "sign", "exp", "log", "Piecewise", "ExprCondPair",
    "And", "Or", "Not", "StrictGreaterThan", "StrictLessThan", "GreaterThan", "LessThan",
    "Equality", "Unequality",
)  # fmt: skip
SYMPY_SINGLETONS = ("Zero", "One", "NegativeOne", "Half", "Pi", "BooleanTrue", "BooleanFalse",
                    "Exp1", "ImaginaryUnit")  # fmt: skip


class CodecError(ValueError):
    """A cache file that is not a valid encoding (it is then derived again)."""


@dataclasses.dataclass(frozen=True)
class RawJSON:
    """A value that is already JSON data (encoded expression trees): stored as is, and read
    back as the plain data, so that its reader needs no SymPy."""

    data: object


def tree(expr) -> dict:
    """The encoded tree of one SymPy expression (what `numeric_function` evaluates)."""
    return _encode_sympy(expr)


_DATACLASSES: dict[str, type] = {}


def cacheable(cls: type) -> type:
    """Class decorator: a dataclass whose instances the cache may store and rebuild (the
    whitelist lives with the classes; decoding any other class name is an error)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls.__name__} is not a dataclass")
    _DATACLASSES[cls.__name__] = cls
    return cls


def _dataclasses() -> dict[str, type]:
    return _DATACLASSES


# --- encoding ---------------------------------------------------------------------------------


def encode(value):
    """A JSON-able form of ``value`` (see the module docstring)."""
    from .series import PoissonSeries, SeriesRing

    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, RawJSON):
        return {"t": "raw", "v": value.data}
    if isinstance(value, int):
        return {"t": "int", "v": str(value)}
    if isinstance(value, float):
        return {"t": "float", "v": value.hex()}
    if isinstance(value, Fraction):
        return {"t": "frac", "v": [str(value.numerator), str(value.denominator)]}
    if isinstance(value, tuple | list):
        return {"t": type(value).__name__, "v": [encode(v) for v in value]}
    if isinstance(value, dict):
        return {"t": "dict", "v": [[encode(k), encode(v)] for k, v in value.items()]}
    if isinstance(value, SeriesRing):
        out = {"t": "ring", "params": list(value.params), "weights": encode(value.weights)}
        if value.eps_max is not None:  # (a ring without eps orders keeps its earlier form)
            out |= {"eps_degrees": list(value.eps_degrees), "eps_max": value.eps_max}
        if value.relations:
            out["relations"] = [[p, n, str(r)] for p, n, r in value.relations]
        return out
    if isinstance(value, PoissonSeries):
        return {"t": "series", "ring": encode(value.ring), "shift": value.shift,
                "comps": [[g, _poly_terms(re), _poly_terms(im)]
                          for g, (re, im) in value.comps.items()]}  # fmt: skip
    if dataclasses.is_dataclass(value) and _dataclasses().get(type(value).__name__) is type(value):
        fields = {f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"t": "dc", "cls": type(value).__name__, "v": fields}
    import sympy as sp

    if isinstance(value, sp.Basic):
        return _encode_sympy(value)
    raise CodecError(f"cannot encode a {type(value).__name__}")


def _poly_terms(poly) -> list:
    return [[[int(k) for k in m], str(c.p), str(c.q)] for m, c in poly.to_dict().items()]


def _encode_sympy(e):
    name = type(e).__name__
    if name in SYMPY_SINGLETONS:
        return {"t": "sp", "f": name}
    if name == "Symbol":
        given = getattr(e, "_assumptions_orig", None)  # the keywords it was made with
        if given is None:
            given = e.assumptions0
        return {"t": "sp", "f": name, "name": e.name,
                "assume": {k: v for k, v in given.items() if v is not None}}  # fmt: skip
    if name == "Integer":
        return {"t": "sp", "f": name, "v": str(e.p)}
    if name == "Rational":
        return {"t": "sp", "f": name, "v": [str(e.p), str(e.q)]}
    if name == "Float":
        return {"t": "sp", "f": name, "v": float(e).hex()}
    if name not in SYMPY_CLASSES:
        raise CodecError(f"cannot encode SymPy {name}")
    return {"t": "sp", "f": name, "a": [_encode_sympy(a) for a in e.args]}


# --- decoding ---------------------------------------------------------------------------------


def decode(obj):
    """The value `encode` gave ``obj`` for; raises CodecError on anything else."""
    if obj is None or isinstance(obj, bool | str):
        return obj
    if not isinstance(obj, dict) or "t" not in obj:
        raise CodecError(f"not an encoded value: {type(obj).__name__}")
    t = obj["t"]
    if t == "raw":
        return obj["v"]
    if t == "int":
        return int(obj["v"])
    if t == "float":
        return float.fromhex(obj["v"])
    if t == "frac":
        return Fraction(int(obj["v"][0]), int(obj["v"][1]))
    if t in ("tuple", "list"):
        items = [decode(v) for v in obj["v"]]
        return tuple(items) if t == "tuple" else items
    if t == "dict":
        return {decode(k): decode(v) for k, v in obj["v"]}
    if t == "ring":
        from .series import SeriesRing

        params = tuple(obj["params"])
        weights = dict(zip(params, decode(obj["weights"]), strict=True))
        relations = {p: (int(n), Fraction(r)) for p, n, r in obj.get("relations", [])}
        if "eps_max" not in obj:
            return SeriesRing(params, weights, relations=relations)
        degrees = dict(zip(params, obj["eps_degrees"], strict=True))
        return SeriesRing(params, weights, degrees, obj["eps_max"], relations)
    if t == "series":
        import flint

        from .series import PoissonSeries

        ring = decode(obj["ring"])

        def poly(terms):
            return ring.ctx.from_dict({tuple(m): flint.fmpq(int(p), int(q)) for m, p, q in terms})

        comps = {int(g): (poly(re), poly(im)) for g, re, im in obj["comps"]}
        return PoissonSeries(ring, comps, int(obj["shift"]))
    if t == "dc":
        classes = _dataclasses()
        if obj["cls"] not in classes:
            raise CodecError(f"unknown class {obj['cls']!r}")
        fields = {k: decode(v) for k, v in obj["v"].items()}
        if "name" in fields:  # model and region names become C identifiers and file names
            _identifier(fields["name"])
        return classes[obj["cls"]](**fields)
    if t == "sp":
        return _decode_sympy(obj)
    raise CodecError(f"unknown tag {t!r}")


def _identifier(name) -> str:
    """A name that goes into generated C must be a C identifier (so no code can ride in it)."""
    import re

    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise CodecError(f"not an identifier: {name!r}")
    return name


def _decode_sympy(obj):
    import sympy as sp

    f = obj["f"]
    if f in SYMPY_SINGLETONS:
        return getattr(sp.S, f)
    if f == "Symbol":
        return sp.Symbol(_identifier(obj["name"]), **{k: bool(v) for k, v in obj["assume"].items()})
    if f == "Integer":
        return sp.Integer(int(obj["v"]))
    if f == "Rational":
        return sp.Rational(int(obj["v"][0]), int(obj["v"][1]))
    if f == "Float":
        return sp.Float(float.fromhex(obj["v"]))
    if f not in SYMPY_CLASSES:
        raise CodecError(f"unknown SymPy class {f!r}")
    from sympy.functions.elementary.piecewise import ExprCondPair

    cls = ExprCondPair if f == "ExprCondPair" else getattr(sp, f)
    args = [_decode_sympy(a) for a in obj["a"]]
    if f in ("Add", "Mul", "Pow"):  # the stored tree is already in canonical form
        return cls(*args, evaluate=False)
    return cls(*args)


# --- numeric functions from encoded expressions ----------------------------------------------

_UNARY = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
          "atan": math.atan, "exp": math.exp, "log": math.log,
          "Abs": abs, "sign": lambda v: math.copysign(1.0, v) if v else 0.0}  # fmt: skip
_CONSTANTS = {"Zero": 0.0, "One": 1.0, "NegativeOne": -1.0, "Half": 0.5, "Pi": math.pi,
              "Exp1": math.e}  # fmt: skip


def numeric_function(tree: dict, args: tuple[str, ...]):
    """f(*values) evaluating the encoded expression ``tree`` in double precision, its symbols
    bound to ``args`` by name (a symbol outside them is an error when building)."""
    index = {name: i for i, name in enumerate(args)}
    node = _compile(tree, index)
    return lambda *values: node(values)


def _compile(tree: dict, index: dict):
    f = tree.get("f")
    if f in _CONSTANTS:
        c = _CONSTANTS[f]
        return lambda v: c
    if f == "Integer":
        c = float(int(tree["v"]))
        return lambda v: c
    if f == "Rational":
        c = int(tree["v"][0]) / int(tree["v"][1])
        return lambda v: c
    if f == "Float":
        c = float.fromhex(tree["v"])
        return lambda v: c
    if f == "Symbol":
        if tree["name"] not in index:
            raise CodecError(f"symbol {tree['name']!r} is not an argument")
        i = index[tree["name"]]
        return lambda v: v[i]
    kids = [_compile(a, index) for a in tree.get("a", [])]
    if f == "Add":
        return lambda v: _sum(kids, v)
    if f == "Mul":
        return lambda v: _prod(kids, v)
    if f == "Pow":
        base, ex = kids
        e = tree["a"][1]
        if e.get("f") == "Half":
            return lambda v: math.sqrt(base(v))
        if e.get("f") == "Rational" and e["v"] == ["-1", "2"]:
            return lambda v: 1.0 / math.sqrt(base(v))
        if e.get("f") in ("Integer", "NegativeOne", "One"):
            n = int(e["v"]) if e.get("f") == "Integer" else (-1 if e["f"] == "NegativeOne" else 1)
            return lambda v: base(v) ** n
        return lambda v: base(v) ** ex(v)
    if f in _UNARY:
        (k,) = kids
        fn = _UNARY[f]
        return lambda v: fn(k(v))
    if f == "atan2":
        y, x = kids
        return lambda v: math.atan2(y(v), x(v))
    raise CodecError(f"no numeric form for {f!r}")


def _sum(kids, v) -> float:
    total = 0.0
    for k in kids:
        total += k(v)
    return total


def _prod(kids, v) -> float:
    out = 1.0
    for k in kids:
        out *= k(v)
    return out
