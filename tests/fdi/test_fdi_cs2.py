"""Case studies CS2_1 and CS2_2 of FaultDetectionTools.jl (``Examples/CS2_1.jl``,
``Examples/CS2_2.jl``): air-data sensor FDI over a multiple model (Varga 2017, §8.3, Tables
8.4 and 8.5).

Setup as in the reference: the 11 aircraft models ``SYSACSM[i]`` (4 states, 8 outputs,
inputs 3 controls and 2 disturbances) for the mass variations ``massi``, additive faults of
the sensors 2 (AoA) and 4 (VCAS). Data are read by ``fdt_data`` from
``../shared/data/fdt/cs2data.jld2``; the module skips without them.

Every ``@test`` of the reference is asserted here on the same property; the reference's
scaling of the residuals (``fdt_data.reference_scale``) is applied where its numbers depend
on it.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import oracle_least_order
from fdt_data import columns, extended, read, reference_scale, skip_without
from numpy.polynomial import polynomial as npoly

from tvcfdi.fdi import efdisyn, fdigenspec, fdimodset
from tvcfdi.lti import hinfnorm

pytest.importorskip("h5py", reason="h5py is needed to read the case-study data")
pytestmark = skip_without("cs2data.jld2")

SEN = [2, 4]  # 1-based sensor indices [AoA VCAS], as in CS2_1.jl
MU, MD, MF = 3, 2, 2
N_X, P_Y = 4, 8
ATOL = 1e-6
NOM = 7  # 1-based index of the nominal model
SFDI = np.eye(MF, dtype=int)
# Part 3 of CS2_1: efdisyn(...; rdim=1, FDfreq=0, FDGainTol=1e-4, atol, sdeg=-5, smarg=-0.05)
SYN = dict(rdim=1, fd_freq=0.0, fd_gain_tol=1e-4, atol=ATOL, sdeg=-5.0, smarg=-0.05)
# [0 0 I]: the ideal internal form [Ru Rd Rf]
TARGET = np.hstack([np.zeros((MF, MU + MD)), np.eye(MF)])
# Part 7: the SYSTUNE solution rounded to two decimals, and the fixed entries
DOPT0 = np.array([
    [-0.79, 1, -0.03, 0, 0.01, -0.25, 4.2, 0.39, -0.15, -0.08, 0.03],
    [0.06, 0, -0.02, 1, -1.42, -0.01, 4.6, 0.27, -0.03, -0.10, -0.02],
])
MASK = np.ones((MF, P_Y + MU), dtype=bool)
MASK[:, [1, 3]] = False  # mask[1,2] = mask[1,4] = mask[2,2] = mask[2,4] = false


@pytest.fixture(scope="module")
def cs2():
    models, massi = read("cs2data.jld2", "SYSACSM", "massi")
    fmodels = [fdimodset(G, controls=list(range(MU)), disturbances=list(range(MU, MU + MD)),
                         faults_sen=[k - 1 for k in SEN]) for G in models]
    return fmodels, np.asarray(massi, dtype=float).ravel()


@pytest.fixture(scope="module")
def syse(cs2):
    # [Gu Gd Gf; I 0 0] of every model
    fmodels, _ = cs2
    return [extended(m) for m in fmodels]


def _norm(D, ext) -> float:
    """||D [Gu Gd Gf; I 0 0] - [0 0 I]||_inf for a constant gain D (glinfnorm)."""
    return hinfnorm(ct.ss(ext.A, ext.B, D @ ext.C, D @ ext.D - TARGET))


@pytest.fixture(scope="module")
def gains(cs2):
    """The constant filters of Part 3 (one efdisyn bank per model), with the reference's
    scaling of each residual (unit DC gain of its fault, positive sign)."""
    fmodels, _ = cs2
    out = []
    for m in fmodels:
        Qs, Rs, infos = efdisyn(m, SFDI, **SYN)
        rows = []
        for Q, R, info, row in zip(Qs, Rs, infos, SFDI, strict=True):
            assert Q.order == info.order == 0  # checked below; the gain is then Q.sys.D
            rows.append(reference_scale(R, row) * np.asarray(Q.sys.D))
        out.append((np.vstack(rows), Qs, Rs))
    return out


def test_cs2_model(cs2):
    fmodels, massi = cs2
    assert len(fmodels) == 11 and massi.shape == (11,)
    for m in fmodels:
        assert (m.sys.nstates, m.sys.noutputs, m.sys.ninputs) == (N_X, P_Y, MU + MD + MF)


def test_cs2_every_signature_is_strongly_achievable(cs2):
    # CS2_1 and CS2_2 Part 2: @test size(S_strong, 1) == 2^mf - 1 (atol, FDtol = 1e-5,
    # FDGainTol = 1e-4, FDfreq = 0, sdeg = -0.05)
    fmodels, _ = cs2
    S = fdigenspec(fmodels[NOM - 1], atol=ATOL, fd_tol=1e-5, fd_gain_tol=1e-4, fd_freq=0.0,
                   sdeg=-0.05)
    assert sorted(map(tuple, S.tolist())) == [(0, 1), (1, 0), (1, 1)]


def test_cs2_1_filters_are_constant(cs2, gains):
    # Part 3: @test all(order.(Q) .== 0); the least order is also the smallest left
    # Kronecker index (slycot ab08nd) of [Gu Gd Gf_dec; I 0 0]
    fmodels, _ = cs2
    for m, (_, Qs, _) in zip(fmodels, gains, strict=True):
        assert [Q.order for Q in Qs] == [0, 0]
        assert [oracle_least_order(m, [1 - i])[0] for i in range(MF)] == [0, 0]


def test_cs2_1_residual_normalisation(gains):
    # convention: tvcfdi scales each residual to unit largest fault peak gain with its largest
    # detected-fault DC gain positive (docs/fdi.md, Conventions); the reference to unit DC gain
    # of its weakest detected fault with a positive sign (R_i = +e_i). For a constant R of one
    # fault they coincide (before the sign was fixed, row 1 was -e_1 on models 2-11)
    for _, _, Rs in gains:
        for R, row in zip(Rs, SFDI, strict=True):
            assert hinfnorm(columns(R.sys, R.faults)) == pytest.approx(1.0, rel=1e-9)
            assert reference_scale(R, row) == pytest.approx(1.0, rel=1e-9)


def test_cs2_1_table_8_4_nref(syse, gains):
    # Part 4, Table 8.4: @test norm(Nref, Inf) < 1e-7, Nref[i] = ||Q[i] syse[i] - [0 0 I]||
    Nref = [_norm(D, ext) for (D, _, _), ext in zip(gains, syse, strict=True)]
    assert max(Nref) < 1e-7


def test_cs2_1_filters_are_the_remark_8_1_solutions(syse, gains):
    # not a @test of CS2_1: [C D] of [Gu Gd Gf; I 0 0] is square (11 x 11) and invertible,
    # so the constant filter with Q [C D] = [0 0 0 I] (Remark 8.1, used by CS2_2) is unique
    # and the synthesis must have found it
    dref = np.hstack([np.zeros((MF, N_X + MU + MD)), np.eye(MF)])
    for (D, _, _), ext in zip(gains, syse, strict=True):
        cde = np.hstack([ext.C, ext.D])
        Dsol = np.linalg.solve(cde.T, dref.T).T
        assert np.linalg.norm(D - Dsol) <= 1e-8 * np.linalg.norm(Dsol)


def test_cs2_1_table_8_4_nnom_and_n0(syse, gains):
    # Parts 5 and 6, Table 8.4: @test norm(Nnom, Inf) > 643 && norm(N0, Inf) > 504
    # (Nnom: the nominal filter on every model; N0: the mean of the 11 gains)
    Dnom = gains[NOM - 1][0]
    Nnom = [_norm(Dnom, ext) for ext in syse]
    D0 = np.mean([D for D, _, _ in gains], axis=0)
    N0 = [_norm(D0, ext) for ext in syse]
    assert max(Nnom) > 643 and max(N0) > 504
    assert Nnom[NOM - 1] < 1e-7  # ... and it is exact on its own model


def _maxerror(x, syse) -> float:
    D = DOPT0.copy()
    D[MASK] = x
    return max(_norm(D, ext) for ext in syse)


def test_cs2_1_constant_gain_start(syse):
    # Part 7 starts from the rounded SYSTUNE gain DOPT0; the reference's bound on the
    # optimum, norm(Nopt, Inf) > 0.76, bounds the start as well (Nelder-Mead only descends)
    assert _maxerror(DOPT0[MASK], syse) > 0.76


@pytest.mark.slow
def test_cs2_1_table_8_4_nopt(syse):
    # Part 7, Table 8.4: Nelder-Mead over the free entries of a constant gain for all 11
    # models (Optim.NelderMead, 20000 iterations), @test norm(Nopt, Inf) > 0.76. Here
    # scipy's Nelder-Mead (about 25000 evaluations, ~30 s); it must improve on the start
    import scipy.optimize as so

    x0 = DOPT0[MASK]
    ninit = _maxerror(x0, syse)
    res = so.minimize(_maxerror, x0, args=(syse,), method="Nelder-Mead",
                      options=dict(maxiter=20000, maxfev=40000, xatol=1e-10, fatol=1e-10))
    nopt = _maxerror(res.x, syse)
    assert nopt < ninit
    assert nopt > 0.76


# ---------------------------------------------------------------- CS2_2


def test_cs2_2_table_8_5_interpolated_gains(cs2, syse):
    # Part 3: the constant solutions D_i = Dref / [C D] of Remark 8.1 per model, each entry
    # fitted by a least-squares polynomial of degree 0..4 in the mass parameter (Polynomials'
    # fit, here numpy's polyfit); Table 8.5: @test all(maximum(Nintp, dims=1) .>
    # [545 138 16 0.88 0.12])
    _, massi = cs2
    dref = np.hstack([np.zeros((MF, N_X + MU + MD)), np.eye(MF)])
    D = np.stack([np.linalg.solve(np.hstack([e.C, e.D]).T, dref.T).T for e in syse])
    bounds = [545.0, 138.0, 16.0, 0.88, 0.12]
    for deg, bound in enumerate(bounds):
        coef = npoly.polyfit(massi, D.reshape(len(massi), -1), deg)
        Nintp = [_norm(npoly.polyval(mu, coef).reshape(D.shape[1:]), ext)
                 for mu, ext in zip(massi, syse, strict=True)]
        assert max(Nintp) > bound, deg
