"""Analysis and synthesis agree (issue 10, item 2): a row that ``fdigenspec``/``fdichkspec`` call
feasible is built by ``efdisyn`` with the same options, and the filter is verified independently
(decoupling on a ``jw`` grid, the structure recomputed from ``R``).

The rows below were called feasible by the analysis and refused by the synthesis before (one
fault seen only below ``fd_tol`` of the filter's gain at every test point for every candidate
combination tried: ``FDINumericalError`` "pass a smaller fd_tol"), although combinations passing
every test exist. Root cause: the candidates maximise the fault responses *relative to the
solution space*, while the weak-structure test of the result divides by the filter's own gain
``||Q(lam)|| ||G_fj(lam)||``; when the faults are seen by different solutions of very different
filter gains (CS1_1 row ``[1 1 1 1 0 0 0 1]``: four faults by one solution, the fifth by one with
about 30 times its gain) no dominant direction mixes them. The synthesis now also tries the
directions that maximise the weak-structure ratios themselves (``selection.weak_candidates``),
and the analysis decides by the same selection, weak-structure test included.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tvcfdi.fdi import efdisyn, fdichkspec, fdigenspec, fdisspec, fditspec

from .fdi_systems import boeing747, decoupling_error

CS1 = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "fdt" / "cs1data.jld2"

# test_fdigenspec.jl: S_strong of the Boeing 747 with atol = 1e-8, FDtol = 1e-5,
# FDGainTol = 1e-5, FDfreq = [0, 1] (the reference's four rows)
B747_OPTS = dict(atol=1e-8, fd_tol=1e-5, fd_gain_tol=1e-5, fd_freq=[0.0, 1.0])
B747_STRONG = [(1, 1, 1, 1, 1), (0, 0, 1, 1, 1), (1, 1, 0, 0, 1), (1, 1, 1, 1, 0)]


def _grid(m):
    ev = np.abs(np.linalg.eigvals(m.sys.A))
    ev = ev[ev > 1e-9]
    return [1j * w for w in np.logspace(np.log10(ev.min()) - 1, np.log10(ev.max()) + 1, 9)]


def _verify(m, row, Q, R, *, fd_freq=None, fd_tol=1e-4, fd_gain_tol=1e-2, dec_tol=1e-7):
    row = np.asarray(row)
    dec = [m.faults[j] for j in range(len(row)) if row[j] == 0]
    assert decoupling_error(m, Q, list(m.disturbances) + dec, _grid(m)) <= dec_tol
    assert fditspec(R, fd_tol=fd_tol).astype(int)[0].tolist() == row.tolist()
    if fd_freq is not None:
        S = np.ones(len(row), dtype=bool)
        for w in np.atleast_1d(fd_freq):
            S &= fdisspec(R, w, fd_tol=fd_tol, fd_gain_tol=fd_gain_tol)[0]
        assert S.astype(int).tolist() == row.tolist()


@pytest.mark.parametrize("row", B747_STRONG)
def test_boeing747_reference_strong_rows_are_built(row):
    # [1 1 0 0 1] and [0 0 1 1 1] were refused with fd_tol = 1e-5 (built only with 1e-8)
    m = boeing747()
    assert fdichkspec(m, [row], **B747_OPTS)[0][0] > 0
    Qs, Rs, infos = efdisyn(m, [row], **B747_OPTS)
    assert infos[0].S.astype(int)[0].tolist() == list(row)
    _verify(m, row, Qs[0], Rs[0], fd_freq=[0.0, 1.0], fd_tol=1e-5, fd_gain_tol=1e-5)


def test_boeing747_every_strong_signature_is_built():
    m = boeing747()
    S = fdigenspec(m, **B747_OPTS)
    assert {tuple(r) for r in S.tolist()} == set(B747_STRONG)
    Qs, Rs, _ = efdisyn(m, S, **B747_OPTS)
    for row, Q, R in zip(S, Qs, Rs, strict=True):
        _verify(m, row, Q, R, fd_freq=[0.0, 1.0], fd_tol=1e-5, fd_gain_tol=1e-5)


@pytest.fixture(scope="module")
def cs1():
    pytest.importorskip("h5py")
    if not CS1.is_file():
        pytest.skip(f"case-study data not found ({CS1}; see issue 10)")
    from . import test_fdi_cs1

    return test_fdi_cs1.cs1.__wrapped__()[0]


# CS1_1 rows called feasible by fdigenspec and refused by efdisyn before this change: strong at
# DC with fd_gain_tol = 1e-3, and weak (the last one in neither SFDI nor the strong rows)
CS1_STRONG_WERE_REFUSED = [(1, 0, 0, 1, 1, 1, 1, 1), (0, 1, 0, 1, 1, 1, 1, 1),
                           (1, 0, 1, 0, 1, 1, 1, 1)]
CS1_WEAK_WERE_REFUSED = CS1_STRONG_WERE_REFUSED + [(1, 1, 1, 1, 0, 0, 0, 1)]
# called infeasible (strong at DC) before, now feasible and built
CS1_STRONG_NEW = [(1, 1, 1, 1, 0, 0, 0, 1)]


@pytest.mark.parametrize("row", CS1_STRONG_WERE_REFUSED + CS1_STRONG_NEW)
def test_cs1_1_strong_rows_are_built(cs1, row):
    m = cs1
    opts = dict(fd_freq=0.0, fd_gain_tol=1e-3)
    assert fdichkspec(m, [row], **opts)[0][0] > 0
    Qs, Rs, _ = efdisyn(m, [row], **opts)
    _verify(m, row, Qs[0], Rs[0], fd_freq=0.0, fd_gain_tol=1e-3)


@pytest.mark.parametrize("row", CS1_WEAK_WERE_REFUSED)
def test_cs1_1_weak_rows_are_built(cs1, row):
    m = cs1
    assert fdichkspec(m, [row])[0][0] > 0
    Qs, Rs, _ = efdisyn(m, [row])
    _verify(m, row, Qs[0], Rs[0])


@pytest.mark.slow
def test_cs1_1_every_signature_is_built(cs1):
    # the defining property on every row: 55 weak rows, all of them strong at DC (54 before:
    # [1 1 1 1 0 0 0 1] passes the gain test with a weak-structure direction)
    m = cs1
    opts = dict(fd_freq=0.0, fd_gain_tol=1e-3)
    strong = fdigenspec(m, **opts)
    weak = fdigenspec(m)
    assert len(weak) == 55 and {tuple(r) for r in strong.tolist()} <= {
        tuple(r) for r in weak.tolist()}
    Qs, Rs, _ = efdisyn(m, strong, **opts)
    for row, Q, R in zip(strong, Qs, Rs, strict=True):
        _verify(m, row, Q, R, fd_freq=0.0, fd_gain_tol=1e-3)
    Qs, Rs, _ = efdisyn(m, weak)
    for row, Q, R in zip(weak, Qs, Rs, strict=True):
        _verify(m, row, Q, R)
