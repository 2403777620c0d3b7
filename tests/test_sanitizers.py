"""The generated integrator built with -fsanitize=address,undefined runs a short integration
cleanly (a standalone C driver, so no Python is involved)."""

import shutil
import subprocess

import numpy as np
import pytest
from bounds import agree, gamma

from lieavg.runtime import experiment as xp
from lieavg.symbolic import emit_integrator, model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

DRIVER = r"""
#include <stdio.h>
int lieavg_full_g_integrate(const double *, const double *, double *, double *,
                            const double *, long, double *, long *, double *);
int main(void)
{
    double opts[8] = {0.0, %(t1)r, 1e-12, 1e-12, 0.0, 0.0, 1e7, 64};
    double p[7] = {%(p)s};
    double y[10] = {%(y0)s, 0.0, 0.0, 0.0};
    double records[64 * 14], t_out[1] = {1.0}, y_out[10];
    long counts[8];
    double times[3 + 2 * 3];
    int rc = lieavg_full_g_integrate(opts, p, y, records, t_out, 1, y_out, counts, times);
    printf("%%d %%ld %%ld %%.17g\n", rc, counts[0], counts[3], y[2]);
    return rc != 0;
}
"""


def test_integrator_under_address_and_undefined_sanitizers(tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    src = emit_integrator.integrator_source(model.full_g())
    for name, text in src.sources.items():
        (tmp_path / name).write_text(text)
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.2)
    (tmp_path / "main.c").write_text(DRIVER % {
        "t1": 60.0,
        "p": ", ".join(repr(pars[n]) for n in src.param_names),
        "y0": ", ".join(repr(float(v)) for v in y0),
    })  # fmt: skip
    exe = tmp_path / "run"
    cmd = [cc, "-std=c99", "-g", "-O1", "-fsanitize=address,undefined",
           "-fno-sanitize-recover=all", "-Wall", "-Wextra", "-Werror", "-pedantic",
           "-I", str(tmp_path), str(tmp_path / "lieavg_full_g_dop853.c"),
           str(tmp_path / "main.c"), "-o", str(exe), "-lm"]  # fmt: skip
    build = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if build.returncode != 0 and "asan" in build.stderr.lower():
        pytest.skip(f"sanitizer runtime not available: {build.stderr[:200]}")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, check=False, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
    rc, steps, crossings, x_end = run.stdout.split()
    assert rc == "0" and int(steps) > 100 and int(crossings) >= 1
    # the same integration through the runtime (ctypes, -O2) gives the same end state
    from lieavg.runtime.integrate import integrator

    tr = integrator("full_g").run(y0, pars, 60.0)
    assert tr.steps == int(steps)
    # the same C at the same steps, built apart (-O1 with sanitizers vs -O3): at most every
    # step's rounding differs (gamma_4 per step at the state's size)
    bound = tr.steps * gamma(4) * np.abs(tr.y_end[:7]).max()
    agree(float(x_end) - tr.state("x"), 10 * bound, bound=bound,
          why="same steps, other build: rounding floor steps x gamma_4 x |y|",
          label="x_end sanitizer build vs runtime")  # fmt: skip
