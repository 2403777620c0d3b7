"""``lieavg generate``: emit the models as C and CasADi into a folder, or check a folder.

Layout of the output folder (the committed ``generated/`` by default):

    c/lieavg_<model>.c, c/lieavg_<model>.h     C99 sources (see the header for the ABI)
    integrators/lieavg_full_g_{dop853,taylor}.c the runtime's two integrators for full_g, golden
                                               copies (Taylor: the 8-lane batch kernel)
    casadi/<model>_{rhs,jac,obs}.casadi        casadi.Function.save output
    manifest.json                              generator version, input hash per model,
                                               sha256 per file

Models: full_g, full_piecewise and averaged_n<N> (averaged_n<N>_gg with --gg,
averaged_n<N>_gg_k<K> with --gg --eps-order K) for each order.
The same inputs give the same bytes (CasADi's serialisation was checked to be byte-stable),
so ``--check`` compares bytes and lists every file that differs, is missing or is extra.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from lieavg.runtime.commands._common import nonnegative_int, warn_slow_emission
from lieavg.runtime.errors import UsageError

NAME = "generate"
HELP = "emit full and averaged models as C and CasADi (committed output: generated/)"
ORDER = 50

DEFAULT_ORDERS = (1, 2, 4, 8)
MANIFEST = "manifest.json"
GOLDEN_INTEGRATORS = ("full_g",)  # models whose generated integrators are committed too
BACKENDS = ("c", "casadi", "all")


def default_out() -> Path:
    import lieavg.generated

    return Path(next(iter(lieavg.generated.__path__)))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--order",
        type=nonnegative_int,
        action="append",
        help=f"averaging order N >= 1 (repeatable; default {', '.join(map(str, DEFAULT_ORDERS))})",
    )
    p.add_argument("--gg", action="store_true", help="averaged models keep gravity-gradient terms")
    p.add_argument(
        "--eps-order",
        type=int,
        default=0,
        help="with --gg: their slow-rate corrections to this order in eps (default: %(default)s)",
    )
    p.add_argument("--resonance", default="off", metavar="K:M|off",
                   help="with --gg: the averaged models keep the terms of the attitude's K:M "
                   "commensurability with the orbit (default: %(default)s)")  # fmt: skip
    p.add_argument(
        "--backend", choices=BACKENDS, default="all", help="what to emit (default: %(default)s)"
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (required; --check: generated/)"
    )
    p.add_argument("--check", action="store_true", help="regenerate and compare with --out")
    p.add_argument("--force", action="store_true", help="write into a non-lieavg, non-empty dir")
    p.add_argument("--no-full", action="store_true", help="emit only the averaged models")


def resonance_of(args: argparse.Namespace):
    """The (k, m) of --resonance K:M, None for off; auto is refused: it picks a resonance from
    a run's initial state, and a generated or exported model has none."""
    from lieavg.runtime import validate

    form = validate.resonance(args.resonance, gg=args.gg)
    if form == "auto":
        raise UsageError("--resonance auto picks the resonance from a run's initial state: "
                         "give the model's K:M (or off) here")  # fmt: skip
    return None if form == "off" else form


def models(
    orders: tuple[int, ...], gg: bool, full: bool = True, eps_order: int = 0, resonance=None
) -> list:
    """The OdeModel objects to emit, in a fixed order (``resonance`` (k, m): the averaged
    models' resonant form)."""
    from lieavg.symbolic.averaged_model import averaged_model
    from lieavg.symbolic.model import full_g, full_piecewise

    out = [full_g(), full_piecewise()] if full else []
    for n in orders:
        if n < 1:
            raise UsageError(f"--order {n}: the averaging order must be >= 1")
        if resonance is not None:
            from lieavg.symbolic.resonant_model import resonant_model

            out.append(resonant_model(n, eps_order, resonance))
        else:
            out.append(averaged_model(n, gg=gg, eps_order=eps_order))
    return out


def build_outputs(model_list: list, backend: str = "all") -> dict[str, bytes]:
    """{relative path: bytes} for every file, manifest.json included."""
    from lieavg.symbolic.codegen_common import GENERATOR_VERSION
    from lieavg.symbolic.emit_c import emit_c, model_input_hash
    from lieavg.symbolic.hashing import sha256_bytes

    files: dict[str, bytes] = {}
    entries: dict[str, dict] = {}
    for m in model_list:
        produced = []
        if backend in ("c", "all"):
            for name, text in emit_c(m).items():
                files[f"c/{name}"] = text.encode()
                produced.append(f"c/{name}")
        if backend in ("c", "all") and m.name in GOLDEN_INTEGRATORS:
            for name, text in integrator_files(m).items():
                files[f"integrators/{name}"] = text.encode()
                produced.append(f"integrators/{name}")
        if backend in ("casadi", "all"):
            from lieavg.symbolic.emit_casadi import casadi_functions, serialized

            for name, data in serialized(casadi_functions(m)).items():
                files[f"casadi/{name}"] = data
                produced.append(f"casadi/{name}")
        entries[m.name] = {
            "input_hash": model_input_hash(m),
            "states": list(m.state_names),
            "params": list(m.param_names),
            "files": sorted(produced),
        }
    manifest = {
        "generator": GENERATOR_VERSION,
        "backend": backend,
        "models": entries,
        "files": {k: sha256_bytes(v) for k, v in sorted(files.items())},
    }
    files[MANIFEST] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return dict(sorted(files.items()))


def integrator_files(m) -> dict[str, str]:
    """{name: text} of the model's DOP853 unit and its Taylor integrator (8 lanes, as the
    export bundle ships it)."""
    from lieavg.runtime.taylor import DEFAULT_LANES
    from lieavg.symbolic.emit_integrator import integrator_source
    from lieavg.symbolic.emit_taylor import taylor_source

    out = dict(integrator_source(m).sources)
    (taylor_text,) = taylor_source(m, lanes=DEFAULT_LANES, with_coeffs=False).sources.values()
    out[f"lieavg_{m.name}_taylor.c"] = taylor_text
    return out


def is_lieavg_output(out: Path) -> bool:
    try:
        manifest = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(manifest, dict) and str(manifest.get("generator", "")).startswith("lieavg")


def ensure_writable(out: Path, force: bool, marker: str = MANIFEST) -> None:
    """Refuse a non-empty folder that no earlier lieavg run wrote, unless force."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    ours = (out / marker).exists() and (marker != MANIFEST or is_lieavg_output(out))
    if out.is_dir() and any(out.iterdir()) and not force and not ours:
        raise UsageError(
            f"--out {out}: folder is not empty and holds no lieavg {marker}; "
            "pass --force to write into it"
        )


def write_outputs(files: dict[str, bytes], out: Path, force: bool = False) -> list[str]:
    """Write every file atomically; remove files an earlier manifest listed and this one lacks."""
    from lieavg.symbolic.codegen_common import write_atomic

    ensure_writable(out, force)
    stale = stale_files(out, files)
    for rel, data in files.items():
        if rel != MANIFEST:
            write_atomic(out / rel, data)
    for path in stale:
        path.unlink(missing_ok=True)
    write_atomic(out / MANIFEST, files[MANIFEST])  # last: it vouches for the rest
    return sorted(files)


def stale_files(out: Path, files: dict[str, bytes]) -> list[Path]:
    """Files an earlier manifest in ``out`` lists, this generation lacks, and that are provably
    the earlier generation's: a relative path that stays inside ``out`` (no ``..``, no link
    out), a regular file, with the content hash the manifest recorded. Anything else a manifest
    names is left alone: a manifest is input, and may have been edited."""
    from lieavg.symbolic.hashing import sha256_bytes

    if not is_lieavg_output(out):
        return []
    try:
        old = json.loads((out / MANIFEST).read_text()).get("files", {})
    except (OSError, ValueError):
        return []
    if not isinstance(old, dict):
        return []
    root = out.resolve()
    stale = []
    for rel, digest in sorted(old.items()):
        if rel in files or not isinstance(rel, str) or not isinstance(digest, str):
            continue
        path = out / rel
        if Path(rel).is_absolute() or ".." in Path(rel).parts or path.is_symlink():
            continue
        try:
            inside = path.resolve().is_relative_to(root)
        except OSError:
            continue
        if inside and path.is_file() and sha256_bytes(path.read_bytes()) == digest:
            stale.append(path)
    return stale


def differences(files: dict[str, bytes], out: Path) -> list[str]:
    """'changed|missing|extra: path' for each difference between files and the folder out."""
    diffs = []
    for rel, data in files.items():
        path = out / rel
        if not path.is_file():
            diffs.append(f"missing: {rel}")
        elif path.read_bytes() != data:
            diffs.append(f"changed: {rel}")
    present = set()
    for sub in ("c", "casadi", "integrators"):
        if (out / sub).is_dir():
            present |= {f"{sub}/{p.name}" for p in (out / sub).iterdir() if p.is_file()}
    diffs += [f"extra: {rel}" for rel in sorted(present - set(files))]
    return diffs


def run(args: argparse.Namespace) -> int:
    orders = tuple(args.order) if args.order else DEFAULT_ORDERS
    if args.out is None and not args.check:
        raise UsageError("--out DIR is required (the committed output: --out generated)")
    from lieavg.runtime import validate

    for n in orders:
        validate.order(n, minimum=1)
    validate.eps_order(args.eps_order, gg=args.gg)
    resonance = resonance_of(args)
    out = args.out if args.out is not None else default_out()
    if not args.check:
        validate.out_folder(out, force=args.force, marker=MANIFEST)
    warn_slow_emission(args.eps_order)
    model_list = models(orders, args.gg, full=not args.no_full, eps_order=args.eps_order,
                        resonance=resonance)  # fmt: skip
    files = build_outputs(model_list, args.backend)
    if args.check:
        with tempfile.TemporaryDirectory(prefix="lieavg-check-") as tmp:
            write_outputs(files, Path(tmp))  # the regenerated tree, as it would be written
            regenerated = {rel: (Path(tmp) / rel).read_bytes() for rel in files}
        diffs = differences(regenerated, out)
        if diffs:
            print(f"lieavg generate --check: {len(diffs)} file(s) differ from {out}:")
            for d in diffs:
                print(f"  {d}")
            return 1
        print(f"lieavg generate --check: {len(files)} files in {out} are up to date")
        return 0
    write_outputs(files, out, force=args.force)
    if sys.stdout.isatty() or os.environ.get("LIEAVG_VERBOSE"):
        print(f"wrote {len(files)} files to {out}")
    return 0
