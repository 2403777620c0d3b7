"""Symbolic stage of lieavg: parameters, model derivation, series, Lie averaging, emitters.

SymPy lives only in this subpackage; the runtime never imports it on a hot path.
"""

__version__ = "0.1.0"
