"""Packing a model into a .fmu: start values from a case, the zip written atomically, and
(optionally) a binary for this platform built with the system compiler."""

from __future__ import annotations

import io
import platform
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from lieavg.runtime.case import Case
from lieavg.runtime.errors import UsageError
from lieavg.symbolic.files import write_atomic
from lieavg.symbolic.names import has_attitude

YEAR_FRACTION_DEFAULT = 0.01  # the DefaultExperiment's stop time, in years
# rtol = atol inside doStep: DOP853's global error on the averaged systems is ~1e4 x tol (large
# slow-time steps), so they get a tighter tolerance than the full systems for the same accuracy
TOLERANCE = {"full": 1e-12, "averaged": 1e-14}
ME_TOLERANCE = 1e-10


def setup(
    model,
    case: Case,
    phi0: float,
    order: int | None = None,
    averaged_gg: bool = False,
    eps_order: int = 0,
) -> dict:
    """Start values of the FMU of ``model`` for ``case`` and the initial attitude ``phi0``
    (for an averaged model: its averaged state and mean action J of that full state)."""
    from lieavg.runtime import experiment as xp
    from lieavg.runtime.case import SAIL_DOC
    from lieavg.runtime.ensemble import Task
    from lieavg.runtime.simulate import averaged_initial_state
    from lieavg.symbolic.emit_fmu import PHYSICAL
    from lieavg.symbolic.parameters import YEAR_S

    p = case.sail
    c = case.constants()
    physical = {name: float(getattr(p, name)) for name, _, _, _ in PHYSICAL}
    physical["n_sun"] = float(p.n_sun)
    doc = {name: SAIL_DOC[name] for name in physical if name in SAIL_DOC}
    doc["alpha"] = "aperture angle of each panel, in (0, pi/2) rad"
    out: dict = {
        "physical": physical,
        "gg": True,
        "doc": doc,
        "constants": {"T_s": c.T_s, "time_unit_s": c.time_unit_s},
        "experiment": {"stop_time": YEAR_FRACTION_DEFAULT * YEAR_S},
    }
    if has_attitude(model.state_names):
        x0 = xp.full_initial_state(p, phi0, case=case)
        out["tolerance"] = TOLERANCE["full"]
    else:  # the averaged state and mean action of that full state, as `simulate` takes them
        task = Task(model="averaged", phi0=phi0, case=case, order=order or 1,
                    averaged_gg=averaged_gg, eps_order=eps_order)  # fmt: skip
        x0, pars = averaged_initial_state(task, p, xp.model_parameters(p, c))
        out["J"] = float(pars["J"])
        # the mean action of the libration that reaches the edge of G, |phi| = alpha
        from lieavg.symbolic.series_numeric import osculating_to_mean

        J_edge = osculating_to_mean(float(p.alpha), 0.0, order or 1)[0]
        out["ranges"] = {"J": (0.0, J_edge, False)}
        out["tolerance"] = TOLERANCE["averaged"]
    out["x0"] = dict(zip(model.state_names, map(float, x0), strict=True))
    # an importer's own solver tolerance (FMPy's CVode picks it up): one for Model Exchange;
    # doStep keeps the `tolerance` parameter
    out["experiment"]["tolerance"] = ME_TOLERANCE
    return out


def is_lieavg_fmu(path: Path) -> bool:
    """Whether ``path`` is a .fmu that lieavg wrote (its modelDescription says so)."""
    try:
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return False
    return root.get("generationTool", "").startswith("lieavg ")


def platform_folder(fmi: int) -> str:
    """binaries/<this folder> of the FMI standard for this machine."""
    machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(
        platform.machine().lower(), platform.machine().lower()
    )
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "windows"}[platform.system()]
    if fmi == 2:
        return {"linux": "linux64", "darwin": "darwin64", "windows": "win64"}[system]
    return f"{machine}-{system}"


def build_binary(
    files: dict[str, bytes], identifier: str, fmi: int, workdir: Path
) -> tuple[str, bytes]:
    """(path inside the .fmu, bytes) of the shared library built from the FMU's sources with
    the system compiler, in a temporary folder inside ``workdir`` (removed)."""
    from lieavg.runtime.ccompile import find_compiler

    cc = find_compiler()
    ext = {"Linux": ".so", "Darwin": ".dylib", "Windows": ".dll"}[platform.system()]
    with tempfile.TemporaryDirectory(prefix=".lieavg-fmu-", dir=workdir) as tmp:
        for name, data in files.items():
            if name.startswith("sources/"):
                target = Path(tmp) / Path(name).name
                target.write_bytes(data)
        lib = Path(tmp) / f"{identifier}{ext}"
        cmd = [
            cc,
            "-std=c99",
            "-O2",
            "-fPIC",
            "-shared",
            "-fvisibility=hidden",
            str(Path(tmp) / "lieavg_fmu.c"),
            "-o",
            str(lib),
            "-lm",
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            from lieavg.runtime.ccompile import CompilerError

            raise CompilerError(f"building the FMU's binary failed: {proc.stderr.strip()[:400]}")
        return f"binaries/{platform_folder(fmi)}/{lib.name}", lib.read_bytes()


def write_fmu(path: Path, files: dict[str, bytes]) -> None:
    """The .fmu (a zip, entries sorted, fixed timestamps: the same inputs give the same
    bytes) written atomically."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, files[name])
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, buf.getvalue())


def export_fmu(model, out: Path, start: dict, fmi: int = 3, binary: bool = False) -> list[str]:
    """Write the FMU of ``model`` to ``out``; returns the paths inside it."""
    from lieavg.symbolic.emit_fmu import FMI_VERSIONS, fmu_files

    if fmi not in FMI_VERSIONS:
        raise UsageError(f"--fmi {fmi}: offered {', '.join(map(str, FMI_VERSIONS))}")
    files = fmu_files(model, start, fmi=fmi)
    if binary:
        out.parent.mkdir(parents=True, exist_ok=True)
        name, data = build_binary(files, f"lieavg_{model.name}", fmi, out.parent)
        files[name] = data
    write_fmu(Path(out), files)
    return sorted(files)
