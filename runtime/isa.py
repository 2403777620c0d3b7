"""The instruction set the generated Taylor kernels are compiled for.

``LIEAVG_MARCH`` names the compiler's ``-march`` target (default ``native``: this machine's);
``x86-64-v2`` forces the baseline path (SSE4.2, no AVX, no FMA) that any x86-64 machine of the
last decade runs, so that CI can run on one machine the code another one takes. The features
are what the compiler predefines for that target, so flags and lane counts follow the code that
is actually built, not the processor's name.
"""

from __future__ import annotations

import os
import platform
import re
import subprocess
from functools import cache

from lieavg.runtime import ccompile

MARCH_ENV = "LIEAVG_MARCH"
# macros that decide the generated kernels' code paths (vector width, fused multiply-add)
_FEATURES = ("__AVX512F__", "__AVX2__", "__AVX__", "__FMA__", "__SSE4_2__", "__SSE2__",
             "__ARM_NEON", "__ARM_FEATURE_FMA")  # fmt: skip


def march() -> str:
    """The -march target: $LIEAVG_MARCH, or native."""
    value = os.environ.get(MARCH_ENV, "native").strip() or "native"
    if not re.fullmatch(r"[A-Za-z0-9_.+-]+", value):
        raise ccompile.CompilerError(f"{MARCH_ENV}={value!r}: not a -march name")
    return value


@cache
def _features(march_name: str, compiler: str) -> frozenset[str]:
    cmd = [compiler, f"-march={march_name}", "-dM", "-E", "-x", "c", os.devnull]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        ccompile.raise_if_interrupted(proc)  # Ctrl-C, not a refused -march
        lines = proc.stderr.strip().splitlines() or ["no message"]
        why = next((ln for ln in lines if "error" in ln), lines[0])
        raise ccompile.CompilerError(f"{MARCH_ENV}={march_name}: the compiler refuses it: {why}")
    defined = {ln.split()[1] for ln in proc.stdout.splitlines() if ln.startswith("#define ")}
    return frozenset(f.strip("_").lower() for f in _FEATURES if f in defined)


def features() -> frozenset[str]:
    """Features of the target (``avx512f``, ``avx2``, ``fma``, ...), as the compiler sees it."""
    return _features(march(), ccompile.find_compiler())


def vector_doubles() -> int:
    """Doubles in one SIMD register of the target: 8 (AVX-512), 4 (AVX), 2 (SSE2, NEON), 1."""
    f = features()
    if "avx512f" in f:
        return 8
    if "avx" in f:
        return 4
    return 2 if {"sse2", "arm_neon"} & f else 1


def describe() -> dict:
    """What a benchmark or a run report records: CPU, -march target and its features."""
    return {
        "cpu": cpu_model(),
        "machine": platform.machine(),
        "march": march(),
        "features": sorted(features()),
        "vector_doubles": vector_doubles(),
        "compiler": ccompile.find_compiler(),
    }


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for ln in fh:
                if ln.startswith("model name"):
                    return ln.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    import json

    print(json.dumps(describe(), indent=1))
