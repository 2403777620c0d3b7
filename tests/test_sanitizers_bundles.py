"""Every kind of generated code under -fsanitize=address,undefined: the exported bundles'
standalone drivers (the DOP853 integrator with its events, the Taylor integrator in SIMD lanes,
any order and compiled for one order) for the piecewise model, an averaged model and full_g."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from lieavg.runtime.commands.export import example_setup, export_bundle
from lieavg.symbolic.averaged_model import averaged_model
from lieavg.symbolic.emit_taylor import order_gain, taylor_order
from lieavg.symbolic.model import full_g, full_piecewise

SAN = ["-std=c99", "-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
       "-Wall", "-Wextra", "-Werror", "-pedantic"]  # fmt: skip
# the sanitizer matrix: the long suite (tests/test_sanitizers.py keeps one sanitized run and
# tests/test_export.py the bundles' builds and runs in the default suite)
pytestmark = pytest.mark.slow

MODELS = {"full_piecewise": full_piecewise, "averaged_n2": lambda: averaged_model(2),
          "full_g": full_g}  # fmt: skip


def _build(cc, folder, exe, sources, extra=()):
    cmd = [cc, *SAN, *extra, "-I", str(folder), *[str(folder / s) for s in sources],
           "-o", str(folder / exe), "-lm"]  # fmt: skip
    build = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if build.returncode != 0 and "asan" in build.stderr.lower():
        pytest.skip(f"sanitizer runtime not available: {build.stderr[:200]}")
    assert build.returncode == 0, build.stderr[-3000:]
    return folder / exe


@pytest.mark.parametrize("name", list(MODELS))
def test_bundle_drivers_under_sanitizers(tmp_path, name):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    m = MODELS[name]()
    out = tmp_path / "bundle"
    export_bundle(m, out, example_setup(m))
    t_end = "0.5" if m.time.name == "tau" else "20"  # a few orbits' worth of events, quickly
    runs = [
        (_build(cc, out, "integrate", ["integrate_main.c", f"lieavg_{m.name}_dop853.c"]), []),
        (_build(cc, out, "taylor", ["taylor_main.c", f"lieavg_{m.name}_taylor.c"]), []),
        (_build(cc, out, "taylor_fixed", ["taylor_main.c", f"lieavg_{m.name}_taylor.c"],
                [f"-DLIEAVG_FIXED_ORDER={taylor_order(1e-12, order_gain(m))}"]), ["1e-12"]),
    ]  # fmt: skip
    for exe, extra in runs:
        run = subprocess.run([str(exe), t_end, *extra], capture_output=True, text=True,
                             check=False, timeout=300)  # fmt: skip
        assert run.returncode == 0, (exe.name, run.stderr[-3000:])
        assert "ERROR: AddressSanitizer" not in run.stderr and "runtime error" not in run.stderr
        assert run.stdout.strip(), exe.name
