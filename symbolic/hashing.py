"""Stable hashes of expressions, models and plain values: the keys of every cache of generated
code, and each model's fingerprint (`model.OdeModel.fingerprint`)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import fields, is_dataclass

import sympy as sp


def canonical_text(obj: object) -> str:
    """A stable text form of expressions, tuples, dicts and plain values, for hashing."""
    if isinstance(obj, sp.Basic):
        return sp.srepr(obj)
    if isinstance(obj, dict):
        items = sorted((str(k), canonical_text(v)) for k, v in obj.items())
        return "{" + ",".join(f"{k}:{v}" for k, v in items) + "}"
    if isinstance(obj, list | tuple):
        return "[" + ",".join(canonical_text(v) for v in obj) + "]"
    if is_dataclass(obj) and not isinstance(obj, type):
        fields_ = {f.name: getattr(obj, f.name) for f in fields(obj)}
        return type(obj).__name__ + canonical_text(fields_)
    return json.dumps(obj, sort_keys=True)


def sha256_text(*parts: object) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(canonical_text(part).encode())
        h.update(b"\0")
    return h.hexdigest()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()
