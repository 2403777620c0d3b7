"""``lieavg export``: a self-contained C bundle of one model that builds and runs without Python,
or (``--format fmu``) an FMU of it (`runtime.fmu`, `symbolic.emit_fmu`).

The bundle holds the model's source and header, an example ``main.c`` (fixed-step RK4 over the
prepared-cache ABI, printing the trajectory), the runtime's adaptive DOP853 integrator with its
events (``lieavg_<model>_dop853.c``, one translation unit with the model inlined) and its
driver ``integrate_main.c``, the Taylor integrator in SIMD lanes (``lieavg_<model>_taylor.c``)
and its driver ``taylor_main.c``, the model's CasADi Functions (``casadi/``) with
``casadi_example.py`` (a consumer that needs only casadi and numpy and checks itself against
the C example), a ``Makefile``, a ``CMakeLists.txt`` and a README. The example's parameters
are the paper's sail (alpha 45 deg by default, d = 0, eta = 0.8, constants from
`scaling.constants`); the initial orbit is circular at r = 1. Every file is written
atomically; a non-empty folder that is not an earlier bundle is refused unless ``--force``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from lieavg.runtime.commands._common import (
    add_alias,
    add_attitude_arguments,
    add_case_arguments,
    attitude_from_args,
    case_from_args,
    finite_float,
    nonnegative_int,
    warn_slow_emission,
)
from lieavg.runtime.errors import UsageError
from lieavg.symbolic.registry import FULL_KINDS, USER_NAMES, user_name_of

NAME = "export"
HELP = ("write a self-contained C bundle (sources, Makefile, CMake, example) of one model, or "
        "an FMU (--format fmu)")  # fmt: skip
ORDER = 51

MARKER = "lieavg-bundle.json"
EXAMPLE_ACTION = 0.05  # the C example's mean action when --action is not given
FORMATS = ("c", "fmu")
FULL_MODELS = FULL_KINDS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", type=nonnegative_int, help="averaging order N >= 1")
    p.add_argument("--gg", action="store_true", help="averaged model with gravity-gradient terms")
    p.add_argument(
        "--eps-order",
        type=nonnegative_int,
        default=0,
        help="with --gg: their slow-rate corrections to this order in eps (default: %(default)s)",
    )
    p.add_argument("--resonance", default="off", metavar="K:M|off",
                   help="with --order N --gg: the averaged model keeps the terms of the "
                   "attitude's K:M commensurability with the orbit (C and CasADi bundles; "
                   "default: %(default)s)")  # fmt: skip
    p.add_argument("--model", type=model_name, metavar="{" + ",".join(USER_NAMES) + "}",
                   help="the model, by the names simulate takes (averaged: with --order N; "
                   "--order N alone means averaged)")  # fmt: skip
    p.add_argument("--format", choices=FORMATS, default="c",
                   help="c: a C bundle folder; fmu: a source FMU (FMI 3.0 or 2.0, "
                   "Model Exchange and Co-Simulation) written to --out PATH.fmu "
                   "(default: %(default)s)")  # fmt: skip
    p.add_argument(
        "--fmi", type=int, choices=(3, 2), default=3, help="FMI version (fmu; default: %(default)s)"
    )
    p.add_argument("--out", type=Path, required=True, help="bundle folder, or PATH.fmu")
    add_case_arguments(p, ("alpha", "eta", "d"))
    p.add_argument("--action", type=finite_float, default=None, dest="J", metavar="J",
                   help=f"the C example's mean action J (averaged model; default "
                   f"{EXAMPLE_ACTION:g})")  # fmt: skip
    add_alias(p, "--J", dest="J", type=finite_float)
    add_attitude_arguments(p, required=False, what="fmu (default j = 0): ")
    p.add_argument(
        "--binary",
        action="store_true",
        help="fmu: add a binary for this platform, built with the system compiler",
    )
    p.add_argument("--force", action="store_true",
                   help="write into a non-bundle, non-empty dir (fmu: replace a file that is not "
                   "an earlier export)")  # fmt: skip


def example_setup(
    model, alpha_deg: float = 45.0, J: float = 0.05, case=None, orbit_from_case: bool = True
) -> dict:
    """Parameter values, initial state and span of the example driver for a model: the case's
    sail and (``orbit_from_case``) initial orbit; without a case the paper's sail at
    ``alpha_deg``; without the case's orbit a circular one at r = 1."""
    from lieavg.runtime.case import paper
    from lieavg.runtime.experiment import model_parameters

    if case is None:
        base = paper()
        case = base if alpha_deg == base.alpha_deg else base.replace(alpha_deg=alpha_deg)
        orbit_from_case = False
    orbit = case.orbit_state() if orbit_from_case else (1.0, 0.0, 0.0, 1.0)
    alpha_deg = case.alpha_deg
    p = case.sail
    c = case.constants()
    values = model_parameters(p, c) | {"J": J}
    x0 = {k: float(v) for k, v in zip(("x", "y", "vx", "vy"), orbit, strict=True)}
    x0 |= {"phi": min(0.1, 0.5 * p.alpha), "Phi": 0.0, "lam": p.lambda0, "J": J, "psi": 0.0}
    slow = model.time.name == "tau"
    # One orbit (2 pi in slow time); the full models run in fast time t = tau / eps.
    t_end = 2 * math.pi if slow else 2 * math.pi / c.eps
    return {
        "params": [(n, values[n]) for n in model.param_names],
        "x0": [(n, x0[n]) for n in model.state_names],
        "t_end": t_end,
        "n_steps": 4000 if slow else 200000,
        "n_print": 100,
        "alpha_deg": alpha_deg,
        "case": case.to_dict(),
    }


def bundle_files(model, setup: dict) -> dict[str, bytes]:
    """{filename: bytes} of the bundle."""
    import json

    from lieavg.symbolic.codegen_common import GENERATOR_VERSION
    from lieavg.symbolic.emit_c import emit_c, model_input_hash, render
    from lieavg.symbolic.hashing import sha256_bytes

    files = {k: v.encode() for k, v in emit_c(model).items()}
    ctx = {
        "version": GENERATOR_VERSION,
        "input_hash": model_input_hash(model, setup),
        "model": model.name,
        "description": model.description,
        "states": list(model.state_names),
        "params": list(model.param_names),
        "n_states": len(model.states),
        "n_params": len(model.params),
        "t_end": repr(float(setup["t_end"])),
        "n_steps": int(setup["n_steps"]),
        "n_print": int(setup["n_print"]),
        "param_comment": ", ".join(f"{n} = {v!r}" for n, v in setup["params"])
        + "; x0: "
        + ", ".join(f"{n} = {v!r}" for n, v in setup["x0"])
        + (f" (alpha {setup['alpha_deg']} deg)" if "alpha_deg" in setup else ""),
    }
    ctx_values = dict(ctx)
    ctx_values["params"] = [(n, repr(float(v))) for n, v in setup["params"]]
    ctx_values["x0"] = [(n, repr(float(v))) for n, v in setup["x0"]]
    from lieavg.runtime.trajectory import record_width
    from lieavg.symbolic.codegen_common import interface_enums

    ctx_values["interface_enums"] = interface_enums()
    ctx_values["record_width"] = record_width(
        len(model.states), len(model.quadratures), tuple(c.name for c in model.crossings)
    )
    files["main.c"] = render("example_main.c.j2", **ctx_values).encode()
    # the runtime's adaptive DOP853 with events: one translation unit with the model inlined
    from lieavg.symbolic.emit_integrator import integrator_source

    integ = integrator_source(model)
    unit = f"lieavg_{model.name}_dop853.c"
    files[unit] = integ.sources[unit].encode()
    files["integrate_main.c"] = render(
        "integrate_main.c.j2", **ctx_values, n_quad=len(integ.quad_names)
    ).encode()
    # the Taylor integrator in SIMD lanes, with its driver
    from lieavg.runtime.taylor import DEFAULT_LANES
    from lieavg.symbolic.emit_taylor import taylor_source

    taylor = taylor_source(model, lanes=DEFAULT_LANES, with_coeffs=False)
    (taylor_text,) = taylor.sources.values()
    files[f"lieavg_{model.name}_taylor.c"] = taylor_text.encode()
    files["taylor_main.c"] = render(
        "taylor_main.c.j2", **ctx_values, n_quad=len(taylor.quad_names), lanes=DEFAULT_LANES
    ).encode()
    # the model's CasADi Functions and a consumer that needs only casadi and numpy
    from lieavg.symbolic.emit_casadi import casadi_functions, serialized

    for name, data in serialized(casadi_functions(model)).items():
        files[f"casadi/{name}"] = data
    files["casadi_example.py"] = render("casadi_example.py.j2", **ctx_values).encode()
    files["Makefile"] = render("Makefile.j2", **ctx).encode()
    files["CMakeLists.txt"] = render("CMakeLists.txt.j2", **ctx).encode()
    from lieavg.symbolic.emit_taylor import order_gain, taylor_order

    gain = order_gain(model)
    files["README.md"] = render(
        "README.md.j2", **ctx, taylor_gain=gain, taylor_order_1e7=taylor_order(1e-7, gain)
    ).encode()
    marker = {
        "generator": GENERATOR_VERSION,
        "model": model.name,
        "case": setup.get("case"),
        "files": {k: sha256_bytes(v) for k, v in sorted(files.items())},
    }
    files[MARKER] = (json.dumps(marker, indent=2, sort_keys=True) + "\n").encode()
    return files


def export_bundle(model, out: Path, setup: dict, force: bool = False) -> list[str]:
    """Write the bundle of ``model`` into ``out``; returns the file names."""
    from lieavg.runtime.commands.generate import ensure_writable
    from lieavg.symbolic.codegen_common import write_atomic

    out = Path(out)
    ensure_writable(out, force, marker=MARKER)
    files = bundle_files(model, setup)
    for name, data in files.items():
        if name != MARKER:
            write_atomic(out / name, data)
    write_atomic(out / MARKER, files[MARKER])
    return sorted(files)


def model_name(text: str) -> str:
    """--model: a user's name (full, piecewise, averaged), or a kind's (full_g, full_piecewise,
    the names this command took before), as its kind."""
    if text in USER_NAMES:
        return USER_NAMES[text]
    if text in FULL_MODELS:
        return text
    raise argparse.ArgumentTypeError(f"invalid choice {text!r} (choose from "
                                     f"{', '.join(USER_NAMES)})")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    if args.model == "averaged":
        if args.order is None:
            raise UsageError("--model averaged needs its averaging order: --order N")
        args.model = None  # the averaged model is named by its order
    elif args.model is not None and args.order is not None:
        raise UsageError(f"--order N is the averaged model's; --model "
                         f"{user_name_of(args.model)} takes none")  # fmt: skip
    elif args.model is None and args.order is None:
        raise UsageError("give --model NAME (full, piecewise; averaged with --order N) or "
                         "--order N (the averaged model)")  # fmt: skip
    args.phi0 = attitude_from_args(args)
    from lieavg.runtime import validate
    from lieavg.symbolic.series_numeric import libration_action_limit

    case = case_from_args(args)  # validated before any model is built or file written
    if args.order is not None:
        validate.order(args.order, minimum=1)
    validate.eps_order(args.eps_order, gg=args.gg and args.order is not None,
                       fix="use it with --order N --gg (the averaged model's terms)")  # fmt: skip
    from lieavg.runtime.commands.generate import resonance_of

    args.resonance = resonance_of(args)
    if args.resonance is not None and args.order is None:
        raise UsageError("--resonance is the averaged model's: use it with --order N --gg")
    if args.format == "fmu":
        if args.resonance is not None:
            raise UsageError("--resonance: no FMU of a resonant model yet (the FMU's start "
                             "state has no J, psi); --format c or casadi")  # fmt: skip
        return _run_fmu(args, case)
    for flag in ("j", "phi0"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} sets an FMU's start attitude: it needs --format fmu "
                             "(the C bundle's example takes --action)")  # fmt: skip
    if args.binary:
        raise UsageError("--binary needs --format fmu")
    if args.J is None:
        args.J = EXAMPLE_ACTION
    validate.out_folder(args.out, force=args.force, marker=MARKER)
    jmax = libration_action_limit(case.sail.alpha)
    if not 0 <= args.J < jmax:
        raise UsageError(f"--action {args.J}: allowed 0 <= J < {jmax:.10g} (the libration "
                         f"domain of G for alpha = {case.alpha_deg:g} deg)")  # fmt: skip
    warn_slow_emission(args.eps_order)
    model = _model(args)
    # a resonant model needs an eccentric orbit (its forcing's harmonics vanish, and its
    # anomaly is undefined, at e = 0): the case's, not the circular default
    from_case = args.case is not None or args.resonance is not None
    setup = example_setup(model, J=args.J, case=case, orbit_from_case=from_case)
    export_bundle(model, args.out, setup, force=args.force)
    return 0


def _model(args: argparse.Namespace):
    """The model object of --model, or of --order [--gg] (validated before)."""
    from lieavg.symbolic.registry import model_key, model_object

    if args.model is not None:
        return model_object(model_key(args.model))
    return model_object(model_key("averaged", args.order, args.gg, args.eps_order,
                                  args.resonance))  # fmt: skip


def _run_fmu(args: argparse.Namespace, case) -> int:
    from lieavg.runtime import fmu, validate
    from lieavg.runtime.api import make_task

    if args.J is not None:
        raise UsageError("--action sets the C example's J: an FMU's start attitude is --j or "
                         "--phi0 (its J parameter follows from it)")  # fmt: skip
    validate.out_file(args.out, suffix=".fmu",
                      ours=lambda path: args.force or fmu.is_lieavg_fmu(path))  # fmt: skip
    kind = "averaged" if args.order is not None else user_name_of(args.model)
    j = 0 if args.j is None and args.phi0 is None else args.j
    task = make_task(case, kind, order=args.order or 1, phi0=args.phi0, j=j, years=0.01)
    warn_slow_emission(args.eps_order)
    model = _model(args)
    start = fmu.setup(model, case, task.phi0, order=args.order, averaged_gg=args.gg,
                      eps_order=args.eps_order)  # fmt: skip
    fmu.export_fmu(model, args.out, start, fmi=args.fmi, binary=args.binary)
    return 0
