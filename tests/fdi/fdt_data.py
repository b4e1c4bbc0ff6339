"""Shared loader and helpers for the FaultDetectionTools.jl case studies (issue 10).

The case-study data of FaultDetectionTools.jl (``cs1data.jld2``, ``cs2data.jld2``) are read
from ``../shared/data/fdt/`` next to the project (HDF5 written by JLD2, read with ``h5py``);
the project keeps no copy of them. A JLD2 ``DescriptorStateSpace`` is a compound record
``(A, E, B, C, D, Ts)`` whose matrices are object references to column-major datasets (so
they are transposed here) and whose ``E`` is a ``UniformScaling`` (``E = lambda I``).

Besides the loader, the few system operations of the reference scripts that
``python-control`` spells differently are here (stacking filters, the extended plant
``[G; I_u 0]``, feedback on index sets, the reference's residual scaling).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np
import pytest

DATA_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "fdt"


def data_file(name: str) -> Path:
    """Path of a case-study data file (it may be absent; see :func:`skip_without`)."""
    return DATA_DIR / name


def skip_without(name: str):
    """``pytest.mark.skipif`` for a module whose data file ``name`` is absent."""
    path = data_file(name)
    return pytest.mark.skipif(not path.is_file(),
                              reason=f"case-study data not found ({path}; see issue 10)")


def _system(f, rec) -> ct.StateSpace:
    A, B, C, D = (np.atleast_2d(np.asarray(f[rec[k]], dtype=float)).T for k in "ABCD")
    lam = rec["E"]["λ"] if rec["E"].dtype.names else rec["E"]
    # every system of these files is a standard continuous-time one: E = I (UniformScaling)
    assert float(np.asarray(lam).ravel()[0]) == 1.0
    assert float(rec["Ts"]) == 0.0
    return ct.ss(A, B, C, D)


def read(name: str, *keys: str):
    """Read the named variables of a data file: systems (or vectors of systems) as
    ``control.StateSpace`` (lists), arrays transposed to row-major."""
    import h5py

    out = []
    with h5py.File(data_file(name), "r") as f:
        for key in keys:
            ds = f[key]
            if ds.dtype.names:  # one system
                out.append(_system(f, ds[()]))
            elif ds.dtype.kind == "O":  # a vector of references to systems
                out.append([_system(f, f[r][()]) for r in ds[()]])
            else:
                out.append(np.asarray(ds, dtype=float).T)
    return out


def static(D) -> ct.StateSpace:
    """A static gain as a state-space system with no states."""
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    return ct.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D)


def vstack(systems) -> ct.StateSpace:
    """Stack systems with the same inputs (Julia's ``vcat`` of systems): block-diagonal
    states, outputs one under the other."""
    A = np.zeros((0, 0))
    B = np.zeros((0, systems[0].ninputs))
    C = np.zeros((0, 0))
    Ds = []
    for s in systems:
        n = s.nstates
        A = np.block([[A, np.zeros((A.shape[0], n))], [np.zeros((n, A.shape[1])), s.A]])
        B = np.vstack([B, s.B])
        C = np.block([[C, np.zeros((C.shape[0], n))], [np.zeros((s.noutputs, C.shape[1])), s.C]])
        Ds.append(np.asarray(s.D))
    return ct.ss(A, B, C, np.vstack(Ds))


def extended(model) -> ct.StateSpace:
    """``[G; I_u 0]`` of an ``FDIModel`` (outputs ``[y; u]``, the inputs of a filter)."""
    G = model.sys
    mu, n, m = len(model.controls), G.nstates, G.ninputs
    sel = np.zeros((mu, m))
    sel[np.arange(mu), list(model.controls)] = 1.0
    return ct.ss(G.A, G.B, np.vstack([G.C, np.zeros((mu, n))]), np.vstack([G.D, sel]))


def positive_feedback(sys: ct.StateSpace, K, inputs, outputs) -> ct.StateSpace:
    """Close ``u[inputs] = K y[outputs] + v`` (DescriptorSystems' ``feedback(sys, K, inputs,
    outputs; negative = false)``); the closed loop keeps all inputs ``v`` and outputs."""
    Kf = np.zeros((sys.ninputs, sys.noutputs))
    Kf[np.ix_(list(inputs), list(outputs))] = K
    return ct.feedback(sys, static(Kf), sign=1)


def columns(sys: ct.StateSpace, cols) -> ct.StateSpace:
    """The input columns ``cols`` of a system."""
    cols = list(cols)
    return ct.ss(sys.A, np.asarray(sys.B)[:, cols], sys.C, np.asarray(sys.D)[:, cols])


def reference_scale(R, row) -> float:
    """The factor the reference's ``efdsyn`` applies to a residual designed for strong
    detection at DC: over the detected fault columns (``row``), the column whose largest
    ``|DC gain|`` is smallest has that gain scaled to 1, with a positive sign of its largest
    entry. tvcfdi normalises instead the largest fault-channel peak gain to 1, with the
    detected-fault entry of largest modulus at the first detection frequency positive
    (docs/fdi.md, Conventions), so a residual of tvcfdi times this factor is the reference's
    residual."""
    from tvcfdi.lti import dcgain

    g = np.atleast_2d(dcgain(R.sys))[:, list(R.faults)][:, np.asarray(row) != 0]
    big = np.abs(g).max(axis=0)
    j = int(np.argmin(big))
    i = int(np.argmax(np.abs(g[:, j])))
    return float(np.sign(g[i, j]) / big[j])
