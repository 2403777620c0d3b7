"""Checks shared by the FMU tests: the directional derivatives against central differences."""

from __future__ import annotations

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

# the issue's floor for d(unknown)/d(state) against central differences; the differences'
# own error is their truncation (h^2 f''' / 6, h = 1e-6 |x|) plus the rounding of outputs that
# are differences of larger terms (the SRP acceleration: gravity minus the orbit's dv/dt)
DIRECTIONAL_RTOL = 1e-6


def directional_errors(folder, fmi: int) -> tuple[float, float]:
    """(largest relative error of the directional derivatives of every derivative and output
    by each state against central differences, largest |adjoint - transposed directional|
    relative; FMI 2 has no adjoint: 0) at the FMU's start, in Model Exchange."""
    md = read_model_description(str(folder))
    kw = {"guid": md.guid, "unzipDirectory": str(folder), "instanceName": "dd",
          "modelIdentifier": md.modelExchange.modelIdentifier}  # fmt: skip
    fmu = FMU3Model(**kw) if fmi == 3 else FMU2Model(**kw)
    fmu.instantiate()
    if fmi == 2:
        fmu.setupExperiment()
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    derivs = [v for v in md.modelVariables if v.derivative is not None]
    states = [v.derivative.valueReference for v in derivs]
    unknowns = [v.valueReference for v in derivs] + [
        v.valueReference for v in md.modelVariables
        if v.causality == "output" and v.type in ("Float64", "Real")
    ]  # fmt: skip
    get, put = (fmu.getFloat64, fmu.setFloat64) if fmi == 3 else (fmu.getReal, fmu.setReal)
    x0 = np.array(get(states))
    G = np.zeros((len(unknowns), len(states)))
    worst = 0.0
    for j, k in enumerate(states):
        G[:, j] = fmu.getDirectionalDerivative(unknowns, [k], [1.0])
        h = 1e-6 * max(1.0, abs(x0[j]))
        side = []
        for s in (1, -1):
            x = x0.copy()
            x[j] += s * h
            put(states, list(x))
            side.append(np.array(get(unknowns)))
        put(states, list(x0))
        fd = (side[0] - side[1]) / (2 * h)
        scale = np.maximum(np.abs(fd), 1e-3 * np.max(np.abs(fd)) + 1e-300)
        worst = max(worst, float(np.max(np.abs(G[:, j] - fd) / scale)))
    # the declared dependencies hold every nonzero of the gradient (ModelStructure)
    declared = {u.variable.valueReference: {d.valueReference for d in u.dependencies}
                for u in (*md.derivatives, *md.outputs) if u.dependencies is not None}  # fmt: skip
    for r, u in enumerate(unknowns):
        if u in declared:
            nonzero = {states[j] for j in range(len(states)) if G[r, j] != 0}
            assert nonzero <= declared[u], (u, nonzero, declared[u])
    adjoint = 0.0
    if fmi == 3:
        seed = np.linspace(0.5, 1.5, len(unknowns))
        # (FMPy sizes the sensitivity by the unknowns unless told: the standard's is the
        # knowns')
        got = np.array(fmu.getAdjointDerivative(unknowns, states, list(seed),
                                                nSensitivity=len(states)))  # fmt: skip
        want = seed @ G
        adjoint = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
    fmu.terminate()
    fmu.freeInstance()
    return worst, adjoint
