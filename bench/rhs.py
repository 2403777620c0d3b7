"""ns per rhs evaluation of the generated full_g C, next to CasADi's generated C, same run.

Both are compiled into one C driver (-O2 and -O3) that cycles through 1024 random states in
region G, so nothing can be hoisted out of the loop, and sums the outputs so nothing is
dead. Reported per optimisation level: lieavg_<m>_rhs (standalone ABI, thread-local cache),
lieavg_<m>_rhs_prepared (explicit cache, what an integrator calls) and CasADi's C of the
casadi.Function built from the same SymPy model. Prints one JSON object.

    python bench/rhs.py [--evals N]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from lieavg.runtime.ccompile import find_compiler
from lieavg.symbolic.emit_c import emit_c
from lieavg.symbolic.emit_casadi import casadi_functions
from lieavg.symbolic.model import full_g

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "lieavg_full_g.h"
#include "states.h"

typedef long long int casadi_int;
int full_g_rhs(const double **arg, double **res, casadi_int *iw, double *w, int mem);

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 10000000L, i;
    double out[7], sum = 0.0, t0, t_rhs, t_prep, t_ca, best[3] = {1e30, 1e30, 1e30};
    double cache[64], w[%(sz_w)d + 1], t = 0.0;
    casadi_int iw[%(sz_iw)d + 1];
    const double *arg[%(sz_arg)d + 1];
    double *res[%(sz_res)d + 1];
    int rep, j;
    lieavg_full_g_prepare(P, cache);
    for (rep = 0; rep < 5; ++rep) {
        t0 = now();
        for (i = 0; i < n; ++i) {
            lieavg_full_g_rhs(0.0, X[i & 1023], P, out);
            sum += out[1] + out[4];
        }
        t_rhs = now() - t0;
        t0 = now();
        for (i = 0; i < n; ++i) {
            lieavg_full_g_rhs_prepared(0.0, X[i & 1023], cache, out);
            sum += out[1] + out[4];
        }
        t_prep = now() - t0;
        t0 = now();
        for (i = 0; i < n; ++i) {
            arg[0] = &t; arg[1] = X[i & 1023]; arg[2] = P; res[0] = out;
            full_g_rhs(arg, res, iw, w, 0);
            sum += out[1] + out[4];
        }
        t_ca = now() - t0;
        if (t_rhs < best[0]) best[0] = t_rhs;
        if (t_prep < best[1]) best[1] = t_prep;
        if (t_ca < best[2]) best[2] = t_ca;
    }
    for (j = 0; j < 3; ++j) best[j] = 1e9 * best[j] / (double)n;
    printf("%%.3f %%.3f %%.3f %%.17g\n", best[0], best[1], best[2], sum);
    return 0;
}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=5_000_000)
    args = ap.parse_args()
    model = full_g()
    fn = casadi_functions(model)["full_g_rhs"]
    rng = np.random.default_rng(0)
    p = [np.deg2rad(45.0), 0.8, 0.036214394267882706, 1.8111843773776313,
         0.000165059747617575, 3.738547970136426e-06, 0.0008919736128940249]  # fmt: skip
    r = rng.uniform(0.8, 1.5, 1024)
    th = rng.uniform(-np.pi, np.pi, 1024)
    xs = np.column_stack([
        rng.uniform(-0.7, 0.7, 1024), rng.uniform(-0.5, 0.5, 1024), r * np.cos(th), r * np.sin(th),
        rng.uniform(-1, 1, 1024), rng.uniform(-1, 1, 1024), rng.uniform(-np.pi, np.pi, 1024),
    ])  # fmt: skip
    p_text = ", ".join(repr(float(v)) for v in p)
    rows = ",\n".join("{" + ", ".join(repr(float(v)) for v in row) + "}" for row in xs)
    states_h = (
        f"static const double P[7] = {{{p_text}}};\n"
        f"static const double X[1024][7] = {{\n{rows}\n}};\n"
    )
    cc = find_compiler()
    results: dict[str, object] = {
        "machine": platform.processor() or platform.machine(),
        "compiler": subprocess.run(
            [cc, "--version"], capture_output=True, text=True
        ).stdout.splitlines()[0],
        "evals": args.evals,
        "casadi": ca.__version__,
    }
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name, text in emit_c(model).items():
            (d / name).write_text(text)
        (d / "states.h").write_text(states_h)
        cg = ca.CodeGenerator("casadi_full_g.c", {"casadi_int": "long long int"})
        cg.add(fn)
        cg.generate(str(d) + "/")
        (d / "driver.c").write_text(DRIVER % {
            "sz_w": fn.sz_w(), "sz_iw": fn.sz_iw(), "sz_arg": fn.sz_arg(), "sz_res": fn.sz_res(),
        })  # fmt: skip
        for opt in ("-O2", "-O3"):
            exe = d / f"bench{opt}"
            subprocess.run(
                [cc, "-std=c99", opt, "-I", str(d), str(d / "driver.c"), str(d / "lieavg_full_g.c"),
                 str(d / "casadi_full_g.c"), "-o", str(exe), "-lm"],
                check=True,
            )  # fmt: skip
            out = subprocess.run([str(exe), str(args.evals)], capture_output=True, text=True,
                                 check=True).stdout.split()  # fmt: skip
            ns_rhs, ns_prep, ns_ca = (float(v) for v in out[:3])
            results[opt] = {
                "lieavg_rhs_ns": ns_rhs,
                "lieavg_rhs_prepared_ns": ns_prep,
                "casadi_rhs_ns": ns_ca,
                "speedup_rhs_vs_casadi": round(ns_ca / ns_rhs, 3),
                "speedup_prepared_vs_casadi": round(ns_ca / ns_prep, 3),
            }
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
