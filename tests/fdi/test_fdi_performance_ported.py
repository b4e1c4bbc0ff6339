"""Structure matrices and condition numbers, ported from FaultDetectionTools.jl.

Each ``test_ref_*`` test ports one case of the reference's ``test/test_fdiutils.jl``
(A. Varga, FaultDetectionTools.jl) that concerns ``fditspec``, ``fdisspec`` or
``fdscond``; the comment above it quotes the case. The test code is our own: it checks
the defining property with values derived by hand, and the values the reference
asserts. Where tvcfdi answers differently on purpose, the test is named
``test_convention_*``, shows the reason, and the difference is listed in ``docs/fdi.md``
("Differences from FaultDetectionTools.jl"). The random (``rss``) cases of that file
are ported as seeded random systems of the same sizes.

Reference conventions that matter below: ``FDGainTol`` is an absolute threshold on
``|Rf(jw)|``; ours (``fd_gain_tol``) is relative to the channel's peak gain, so the
two agree exactly where that peak is 1 (all the elementwise cases here). Without
``stabilize``/``poleshift`` the reference refuses a frequency that is a pole of
``Rf`` ("sysf has poles in Ω"); ours reports such an entry as not strongly detected.

Also here: the fixes of issue 10 (a)-(c) with hand-derivable truth: structure tests
on systems with poles on the imaginary axis, ``smarg`` inclusive, typed failures.
"""

from __future__ import annotations

import pickle

import control as ct
import numpy as np
import pytest
import scipy.optimize as so
from fdi_systems import stable_rss, tvc_case5, varga_52, varga_54

from tvcfdi.fdi import (
    FDIInfeasibleError,
    FDINumericalError,
    FDISynthesisError,
    efdisyn,
    efdsyn,
    fdichkspec,
    fdifeval,
    fdigenspec,
    fdimodset,
    fdiscond,
    fdisspec,
    fditspec,
)
from tvcfdi.lti import glcf


def tf(entries):
    """TransferFunction from rows of (num, den)."""
    return ct.tf([[list(n) for n, _ in row] for row in entries],
                 [[list(d) for _, d in row] for row in entries])


def ints(S):
    return np.asarray(S).astype(int).tolist()


# --------------------------------------------------------------------------------------
# the reference's model: Gu = [(s+1)/(s+2); (s+2)/(s+3)], Gd = [(s-1)/(s+2); 0],
# sysf = fdimodset(dss([Gu Gd]), c=1, d=2, f=1, fs=1:2), so Gf = [Gu I]:
#   Gf = [[(s+1)/(s+2), 1, 0], [(s+2)/(s+3), 0, 1]]
# Every nonzero entry of Gf has peak gain 1 (at s = inf), so our relative gain ratios
# equal the reference's absolute gains entry by entry.


@pytest.fixture(scope="module")
def ref_gf():
    G = tf([[([1, 1], [1, 2]), ([1, -1], [1, 2])], [([1, 2], [1, 3]), ([0], [1])]])
    m = fdimodset(ct.ss(G), controls=[0], disturbances=[1], faults=[0], faults_sen=[0, 1])
    A, B, C, D = m.matrices()
    return ct.ss(A, B[:, m.faults], C, D[:, m.faults])


def test_ref_fditspec_weak_block_and_elementwise(ref_gf):
    # @test fditspec_(sysf.sys[:,sysf.faults],block=true,FDtol = 1.e-3) == ([1  1  1] .> 0)
    # @test fditspec_(sysf.sys[:,sysf.faults],block=false) == ([1  1  0; 1  0  1] .> 0)
    assert ints(fditspec(ref_gf)) == [[1, 1, 0], [1, 0, 1]]
    assert ints(fditspec(ref_gf, fd_tol=1e-3, block=True)) == [[1, 1, 1]]
    # block = the OR over the rows (a column is nonzero iff one of its entries is)
    assert ints(fditspec(ref_gf, block=True)) == ints(fditspec(ref_gf).any(axis=0,
                                                                          keepdims=True))


def test_ref_fditspec_strong_at_frequencies(ref_gf):
    # @test fditspec_(...,block=true,FDfreq=0)[:,:,1] == ([1  1  1] .> 0)
    # @test fditspec_(...,block=false,FDfreq=0)[:,:,1] == ([1  1  0; 1  0  1] .> 0)
    # @test fditspec_(...,block=false,FDfreq=[0,1,Inf])[:,:,1] == ([1  1  0; 1  0  1] .> 0)
    # (the strong structure at a frequency: tvcfdi computes it with fdisspec)
    assert ints(fdisspec(ref_gf, 0.0, block=True)) == [[1, 1, 1]]
    assert ints(fdisspec(ref_gf, 0.0)) == [[1, 1, 0], [1, 0, 1]]
    for w in (0.0, 1.0, np.inf):
        assert ints(fdisspec(ref_gf, w)) == [[1, 1, 0], [1, 0, 1]]
    assert ints(fdisspec(ref_gf, [0.0, 1.0, np.inf])) == [[1, 1, 0], [1, 0, 1]]


@pytest.mark.parametrize(("w", "gains"), [
    # gains[:,:,1] ≈ [0.5 1.0 0.0; 2/3 0.0 1.0]
    (0.0, [[0.5, 1.0, 0.0], [2 / 3, 0.0, 1.0]]),
    # gains[:,:,2] ≈ [0.6324555320336759 1.0 0.0; 0.7071067811865475 0.0 1.0]
    (1.0, [[np.sqrt(2 / 5), 1.0, 0.0], [np.sqrt(5 / 10), 0.0, 1.0]]),
    # gains[:,:,3] ≈ [1.0 1.0 0.0; 1.0 0.0 1.0]
    (np.inf, [[1.0, 1.0, 0.0], [1.0, 0.0, 1.0]]),
])
def test_ref_fdisspec_elementwise_gains(ref_gf, w, gains):
    # @time S, gains = fdisspec_(sysf.sys[:,sysf.faults],[0,1,Inf]; block=false)
    # |(jw+1)/(jw+2)| = sqrt((w^2+1)/(w^2+4)), |(jw+2)/(jw+3)| = sqrt((w^2+4)/(w^2+9)),
    # peak 1: an entry is strong exactly while fd_gain_tol stays at or below its gain
    g = np.array(gains)
    for i, j in zip(*np.nonzero(g), strict=True):
        lo, hi = g[i, j] * (1 - 1e-6), g[i, j] * (1 + 1e-6)
        assert fdisspec(ref_gf, w, fd_gain_tol=lo)[i, j]
        assert not fdisspec(ref_gf, w, fd_gain_tol=hi)[i, j]
    assert ints(fdisspec(ref_gf, w)) == ints(g > 0.01)


def test_convention_block_gain_is_relative_to_the_column_peak(ref_gf):
    # @time S1, gains1 = fdisspec_(sysf.sys[:,sysf.faults],[0,1,Inf]; block=true)
    # @test S1[:,:,1] == Bool[1 1 1] && gains1[:,:,1] ≈  [0.8333333333333334 1.0 1.0]
    assert ints(fdisspec(ref_gf, [0.0, 1.0, np.inf], block=True)) == [[1, 1, 1]]
    # column 1 at 0: ||[1/2; 2/3]|| = 5/6 (the reference's absolute gain); its peak
    # (s = inf) is ||[1; 1]|| = sqrt 2, so our ratio is (5/6)/sqrt 2 = 0.589
    ratio = (5 / 6) / np.sqrt(2)
    assert fdisspec(ref_gf, 0.0, fd_gain_tol=ratio * (1 - 1e-6), block=True)[0, 0]
    assert not fdisspec(ref_gf, 0.0, fd_gain_tol=ratio * (1 + 1e-6), block=True)[0, 0]
    # why relative: the decision must not change when the residual is rescaled (a
    # filter is defined up to a constant factor). Scaled by 1e-3, column 1 has the
    # absolute gain 5/6 * 1e-3 < 0.01 = the reference's default FDGainTol, which would
    # drop it; the relative test keeps the same answer
    small = 1e-3 * ref_gf
    assert ints(fdisspec(small, 0.0, block=True)) == [[1, 1, 1]]
    assert fdisspec(small, 0.0, fd_gain_tol=ratio * (1 - 1e-6), block=True)[0, 0]
    assert not fdisspec(small, 0.0, fd_gain_tol=ratio * (1 + 1e-6), block=True)[0, 0]


# --------------------------------------------------------------------------------------
# "some non-trivial examples for frequency values equal to poles"


def test_convention_pole_at_the_test_frequency_g1():
    # g = dss([1/(s^2+1) 1/s]); S1 = [1 0] (reference comment)
    # S1, g1 = fdisspec_(g, [0,1]; block=true,stabilize = true)
    # S2 = fditspec_(g,FDfreq = [0,1],block=true,poleshift = true); @test S1 == S2
    g = tf([[([1], [1, 0, 1]), ([1], [1, 0])]])
    # w = 0: 1/(s^2+1) -> 1 (finite, strong), 1/s has its pole there: [1 0] as the
    # reference's comment
    assert ints(fdisspec(g, 0.0)) == ints(fdisspec(g, 0.0, block=True)) == [[1, 0]]
    # w = 1: now 1/(s^2+1) has the pole and |1/j| = 1: [0 1]; the reference refuses
    # both frequencies without stabilize (error "sysf has poles in Ω")
    assert ints(fdisspec(g, 1.0)) == [[0, 1]]
    assert ints(fdisspec(g, [0.0, 1.0])) == [[0, 0]]
    assert ints(fditspec(g)) == [[1, 1]]


def test_convention_pole_at_the_test_frequency_g2():
    # g = dss([1/s 1/(s+2)]); S1 = [1 0] (reference comment, with stabilize = true)
    # S1, g1 = fdisspec_(g,block=true,stabilize = true)
    # S2 = fditspec_(g,FDfreq = 0,block=true,poleshift = true); @test S1 == S2
    g = tf([[([1], [1, 0]), ([1], [1, 2])]])
    # stabilize multiplies the row by M(s) with a zero at s = 0 (M^{-1} N = g, N
    # stable): N = [1/(s+a), M/(s+2)] has N_2(0) = 0, hence [1 0]. We judge g itself:
    # a constant fault through 1/(s+2) gives the constant residual 0.5 f (its peak,
    # ratio 1: strong); through 1/s a ramp, with no finite gain at 0 (not strong)
    assert ints(fdisspec(g, 0.0)) == ints(fdisspec(g, 0.0, block=True)) == [[0, 1]]
    assert fdisspec(g, 0.0, fd_gain_tol=1.0 - 1e-9)[0, 1]
    # what the reference's stabilised form says, computed by hand for M = s/(s+1):
    # N = M g = [1/(s+1), s/((s+1)(s+2))] has N(0) = [1, 0]
    N = tf([[([1], [1, 1]), ([1, 0], [1, 3, 2])]])
    assert ints(fdisspec(N, 0.0)) == [[1, 0]]


def test_convention_pole_at_the_test_frequency_g3():
    # g = dss([1/s 1/s/(s+2)]); S1 = [1 1] (reference comment, with stabilize = true)
    g = tf([[([1], [1, 0]), ([1], [1, 2, 0])]])
    # both entries have their pole at 0: neither is strongly detected at 0 here;
    # at 1 rad/s both are finite and strong
    assert ints(fdisspec(g, 0.0)) == [[0, 0]]
    assert ints(fdisspec(g, 1.0)) == [[1, 1]]


def test_ref_fdisspec_entries_with_zeros_at_the_frequencies():
    # Gf = [s/(s+1) 0; (s^2+4)/(s+3)^2 1]
    # smat, gains = fdisspec_(dss(Gf), [0, 2]; FDGainTol = 1.e-3)
    # @test smat[:,:,1] == Bool[0 0; 1 1] && smat[:,:,2] == Bool[1 0; 0 1] &&
    #   gains[:,:,1] ≈ [0.0 0.0; 0.4444444444444444 1.0] &&
    #   gains[:,:,2] ≈ [0.894427190999916 0.0; 0.0 1.0]
    # ssmat = fditspec_(dss(Gf), atol = 1.e-7,FDtol = 1.e-3, FDfreq = [0, 2]); smat == ssmat
    # swmat = fditspec_(dss(Gf), atol=1.e-7,FDtol = 1.e-3); @test swmat == Bool[1 0; 1 1]
    Gf = tf([[([1, 0], [1, 1]), ([0], [1])], [([1, 0, 4], [1, 6, 9]), ([1], [1])]])
    assert ints(fdisspec(Gf, 0.0, fd_gain_tol=1e-3)) == [[0, 0], [1, 1]]
    assert ints(fdisspec(Gf, 2.0, fd_gain_tol=1e-3)) == [[1, 0], [0, 1]]
    assert ints(fditspec(Gf, fd_tol=1e-3)) == [[1, 0], [1, 1]]
    # the gains: |s/(s+1)| = 2/sqrt 5 at 2j, (s^2+4)/(s+3)^2 = 4/9 at 0; both entries
    # peak at 1 (s = inf: |4 - w^2| / (9 + w^2) < 1), so the ratio is the gain
    for w, (i, j), gain in ((2.0, (0, 0), 2 / np.sqrt(5)), (0.0, (1, 0), 4 / 9)):
        assert fdisspec(Gf, w, fd_gain_tol=gain * (1 - 1e-6))[i, j]
        assert not fdisspec(Gf, w, fd_gain_tol=gain * (1 + 1e-6))[i, j]


def test_ref_imaginary_axis_poles_weak_structure():
    # Gf = [1/s; 1/(s^2+4)]
    # swmat = fditspec_(dss(Gf), atol=1.e-7,FDtol = 1.e-3); @test swmat == trues(2,1)
    Gf = tf([[([1], [1, 0])], [([1], [1, 0, 4])]])
    assert ints(fditspec(Gf, fd_tol=1e-3)) == [[1], [1]]
    assert ints(fditspec(Gf)) == [[1], [1]]


def test_convention_imaginary_axis_poles_strong_structure():
    # Gf = [1/s; 1/(s^2+4)]
    # smat, gains = fdisspec_(dss(Gf), [0, 2]; FDGainTol = 1.e-3, stabilize = true)
    # @test smat[:,:,1] == trues(2,1) && smat[:,:,2] == trues(2,1) && ...
    Gf = tf([[([1], [1, 0])], [([1], [1, 0, 4])]])
    # without stabilize the reference refuses both frequencies (poles in Ω); we keep
    # the transfer function and report the entry whose pole is at the frequency as
    # not strongly detected, the other one as detected (1/4 at 0, 1/2 at 2j, finite)
    assert ints(fdisspec(Gf, 0.0, fd_gain_tol=1e-3)) == [[0], [1]]
    assert ints(fdisspec(Gf, 2.0, fd_gain_tol=1e-3)) == [[1], [0]]


def test_unsupported_improper_entries_are_refused():
    # Gf = [s; s^2+4] (improper): the reference handles descriptor systems; tvcfdi takes
    # proper systems only (control.StateSpace), and says so
    Gf = tf([[([1, 0], [1])], [([1, 0, 4], [1])]])
    with pytest.raises(ValueError, match="only proper transfer functions"):
        fditspec(Gf)
    with pytest.raises(ValueError, match="only proper transfer functions"):
        fdisspec(Gf, 0.0)


def test_improper_plants_are_refused_by_fdimodset():
    # issue 10, item 8: an improper (descriptor) plant is refused with a clear error, not the
    # conversion's; a proper one with the same denominator passes
    from tvcfdi.fdi import fdimodset

    with pytest.raises(ValueError, match="only proper systems are supported"):
        fdimodset(tf([[([1, 0, 1], [1, 1])]]), controls=[0])
    assert fdimodset(tf([[([1, 0], [1, 1])]]), controls=[0]).sys.nstates == 1


# --------------------------------------------------------------------------------------
# the rss cases: R = fdIFeval(Q, sysf1) with sysf1 = fdimodset(rss(3,1,6,stable=true),
# c = 1:2, d = 3, f = 4:5, n = 6, aux = 2:6) and Q = FDFilter(rss(3,1,3,stable=true),1,2)


def _internal_form(seed, q_orders=(3,)):
    """Seeded port of fdIFeval(Q, sysf1): R = Q [G; I 0] for random stable Q and G."""
    rng = np.random.default_rng(seed)
    A, B, C, D = stable_rss(rng, 3, 1, 6)
    G = ct.ss(A, B, C, D)
    sysf1 = fdimodset(G, controls=[0, 1], disturbances=[2], faults=[3, 4], noise=[5])
    Rs = []
    for nq in q_orders:
        # inputs of R: [u1 u2 d f1 f2 w]; faults 3, 4, noise 5
        Rs.append(fdifeval(ct.ss(*stable_rss(rng, nq, 1, 3)), sysf1))
    return G, Rs


def _hinf_col(sys, j):
    """Peak of |R_0j(jw)| by a dense grid refined with a bounded search (independent of
    slycot's ab13dd that fdiscond uses)."""
    A, B, C, D = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))

    def mag(w):
        return abs(complex((C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B[:, [j]])
                            + D[:, [j]])[0, 0]))

    grid = np.concatenate([[0.0], np.logspace(-4, 4, 4000)])
    vals = np.array([mag(w) for w in grid])
    k = int(np.argmax(vals))
    best = max(vals[k], abs(float(D[0, j])))
    if 0 < k < grid.size - 1:
        res = so.minimize_scalar(lambda w: -mag(w), bounds=(grid[k - 1], grid[k + 1]),
                                 method="bounded", options={"xatol": 1e-12})
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ref_fdscond_on_random_internal_forms(seed):
    # @test fditspec(R) == fditspec_(R.sys[:,R.faults])
    # @time scond, β, γ = fdscond(R)
    # @test β == fdhinfminus(R.sys[:,R.faults])[1] && γ == fdhinfmax(R.sys[:,R.faults])[1]
    # freq = 0 and freq = [0, 3, 5]: the same with the column gains at those frequencies
    _, (R,) = _internal_form(seed)
    Rf = ct.ss(R.sys.A, R.sys.B[:, R.faults], R.sys.C, R.sys.D[:, R.faults])
    assert ints(fditspec(R)) == ints(fditspec(Rf)) == [[1, 1]]  # generic: both nonzero
    scond, beta, gamma = fdiscond(R)
    h = [_hinf_col(Rf, j) for j in range(2)]
    assert beta[0] == pytest.approx(min(h), rel=1e-6)
    assert gamma[0] == pytest.approx(max(h), rel=1e-6)
    assert scond[0] == pytest.approx(min(h) / max(h), rel=1e-6)
    for freq in ([0.0], [0.0, 3.0, 5.0]):
        g = [abs(complex(Rf(1j * w)[0, j])) for w in freq for j in range(2)]
        scond, beta, gamma = fdiscond(R, fd_freq=freq)
        # beta and gamma over the faults AND the frequencies (fdhinfminus/fdhinfmax)
        assert beta[0] == pytest.approx(min(g), rel=1e-10)
        assert gamma[0] == pytest.approx(max(g), rel=1e-10)


def test_ref_fdisspec_random_bank():
    # Q = FDIFilter([rss(3,1,3,stable=true),rss(2,2,3,stable=true)],1,2); R = fdIFeval(Q, sysf1)
    # @time S = fdisspec(R,[0,1]; FDGainTol = 1.e-5); @test S ==  ([1  1 ; 1  1] .> 0)
    # @time S1 = fditspec(R; FDfreq = [0,1], FDtol = 1.e-5); @test S == S1
    # @time S2 = fditspec(R); @test S2 == ([1  1 ; 1  1] .> 0)
    # (a bank: one structure row per filter, i.e. block = true per filter)
    rng = np.random.default_rng(7)
    sysf1 = fdimodset(ct.ss(*stable_rss(rng, 3, 1, 6)), controls=[0, 1], disturbances=[2],
                      faults=[3, 4], aux=[5])
    rows_s, rows_w = [], []
    Q = [ct.ss(*stable_rss(rng, nq, q, 3)) for nq, q in ((3, 1), (2, 2))]
    for R in fdifeval(Q, sysf1):
        rows_s.append(fdisspec(R, [0.0, 1.0], fd_gain_tol=1e-5, block=True)[0])
        rows_w.append(fditspec(R, block=True)[0])
    assert ints(rows_s) == ints(rows_w) == [[1, 1], [1, 1]]


# --------------------------------------------------------------------------------------
# issue 10 (a): structure tests on systems with poles on the imaginary axis


def test_axis_poles_are_judged_on_the_transfer_function():
    # Gf = [1/s; 1/(s^2+4)]: both entries are nonzero; at 1 rad/s (no pole of either)
    # |1/j| = 1 and 1/|4 - 1| = 1/3 are finite and not negligible
    Gf = tf([[([1], [1, 0])], [([1], [1, 0, 4])]])
    assert ints(fditspec(Gf)) == [[1], [1]]
    assert ints(fdisspec(Gf, 1.0)) == [[1], [1]]
    # an integrator beside a stable entry hides nothing
    g = tf([[([1], [1, 0]), ([1], [1, 1])]])
    assert ints(fditspec(g)) == [[1, 1]]
    assert ints(fdisspec(g, 1.0)) == [[1, 1]]
    # a structural zero next to an integrator is still a zero
    z = ct.ss(np.diag([0.0, -1.0]), [[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0]], [[0.0, 0.0]])
    assert ints(fditspec(z)) == [[1, 0]]


def test_peak_of_a_channel_with_axis_poles_is_finite_and_documented():
    # 1/s: its peak is taken on Re s = 0.1 (BOUNDARY_SHIFT x frequency scale 1): 1/0.1 =
    # 10. The ratio at w is |1/jw| / 10 = 1/(10 w): 0.1 at 1 rad/s (strong with the
    # default fd_gain_tol = 1e-2), 0.005 at 20 rad/s (not strong)
    g = tf([[([1], [1, 0])]])
    assert fdisspec(g, 1.0, fd_gain_tol=0.1 * (1 - 1e-9))[0, 0]
    assert not fdisspec(g, 1.0, fd_gain_tol=0.1 * (1 + 1e-9))[0, 0]
    assert not fdisspec(g, 20.0)[0, 0]


def test_model_without_u_and_d_keeps_its_fault_signature():
    # y = f1/(s+2) + f2/(s+1): no u, no d, one output sees both faults, so [1 1] is the
    # only signature (decoupling either fault leaves an empty nullspace). The plant
    # equilibration used to balance the states on C alone here and lost it.
    for den in ([1, 2], [1, 0]):
        m = fdimodset(ct.ss(tf([[([1], den), ([1], [1, 1])]])), faults=[0, 1])
        assert fdigenspec(m).tolist() == [[1, 1]]
        assert fdichkspec(m, [[1, 1], [0, 1], [1, 0]])[0].tolist() == [1, 0, 0]


@pytest.fixture(scope="module")
def axis_synthesis():
    # one output y = f1/s + f2/(s+1): no u, no d, so Q is a constant and
    # R = q [1/s, 1/(s+1)] (an integrator that only the fault excites stays in R)
    G = ct.ss(tf([[([1], [1, 0]), ([1], [1, 1])]]))
    m = fdimodset(G, faults=[0, 1])
    return m, efdsyn(m)


def test_synthesis_result_structure_agrees_with_its_fault_channels(axis_synthesis):
    m, (Q, R, info) = axis_synthesis
    Rf = ct.ss(R.sys.A, R.sys.B[:, R.faults], R.sys.C, R.sys.D[:, R.faults])
    assert ints(fditspec(R)) == ints(fditspec(Rf)) == ints(info.S) == [[1, 1]]
    assert ints(fdisspec(Rf, 1.0)) == [[1, 1]]


@pytest.mark.parametrize("seed", range(8))
def test_synthesis_structure_agrees_with_fault_channels_on_random_plants(seed):
    # seeded random stable plants (5 outputs, u, d, one actuator and three sensor
    # faults), the isolation bank of the sensor faults: the structure judged on the
    # fault columns of R.sys is the one judged with the synthesis' reference gains
    rng = np.random.default_rng(100 + seed)
    A, B, C, D = stable_rss(rng, 5, 5, 3)
    m = fdimodset(ct.ss(A, B, C, D), controls=[0], disturbances=[1], faults=[2],
                  faults_sen=[0, 1, 2])
    S = np.hstack([np.zeros((3, 1), dtype=int), np.eye(3, dtype=int)])
    S[0, 0] = 1  # the first row also detects the actuator fault
    Qs, Rs, infos = efdisyn(m, S, poles=[-1.0, -2.0, -3.0])
    for R, row in zip(Rs, S, strict=True):
        Rf = ct.ss(R.sys.A, R.sys.B[:, R.faults], R.sys.C, R.sys.D[:, R.faults])
        assert ints(fditspec(R))[0] == ints(fditspec(Rf))[0] == row.tolist()


def test_fdiscond_with_axis_poles(axis_synthesis):
    _, (Q, R, _) = axis_synthesis
    # at 1 rad/s: |q/j| = |q| and |q/(1+j)| = |q|/sqrt 2, whatever q: scond = 1/sqrt 2
    scond, beta, gamma = fdiscond(R, fd_freq=[1.0])
    assert scond[0] == pytest.approx(2**-0.5, rel=1e-9)
    assert gamma[0] == pytest.approx(beta[0] * 2**0.5, rel=1e-9) and beta[0] > 0
    # over frequency the integrator's gain is unbounded: an error, never (0, 0, 0)
    with pytest.raises(ValueError, match="pole on the stability boundary"):
        fdiscond(R)
    with pytest.raises(ValueError, match="pole at frequency 0"):
        fdiscond(R, fd_freq=[0.0, 1.0])


def test_synthesis_keeps_axis_poles_out_of_strong_detection():
    # y1 = u/(s+1) + f/s, y2 = u/(s+2) + f/(s^2+4): the fault's modes at 0 and +-2j are
    # not excited by u, so every filter found keeps them in R_f
    G = ct.ss(tf([[([1], [1, 1]), ([1], [1, 0])], [([1], [1, 2]), ([1], [1, 0, 4])]]))
    m = fdimodset(G, controls=[0], faults=[1])
    Q, R, info = efdsyn(m)
    assert ints(fditspec(R)) == ints(info.S) == [[1]]
    for w in (0.0, 2.0):
        with pytest.raises(FDIInfeasibleError, match="its channel has a pole there") as exc:
            efdsyn(m, fd_freq=w)
        assert exc.value.faults == ("u[1]",) and exc.value.frequency == w
        assert not fdisspec(R, w)[0, 0]
        assert fdigenspec(m, fd_freq=w).shape == (0, 1)
        assert fdichkspec(m, [[1]], fd_freq=w)[0].tolist() == [0]
    Q, R, info = efdsyn(m, fd_freq=1.0)
    assert ints(info.S) == ints(fdisspec(R, 1.0)) == [[1]]


# --------------------------------------------------------------------------------------
# issue 10 (b): smarg is inclusive (the reference accepts Re p = smarg)


def test_smarg_is_inclusive():
    m = fdimodset(varga_54(), controls=[0], faults=[0], faults_sen=[1])
    Q, R, info = efdsyn(m, sdeg=-3, smarg=-3)  # the pole sits exactly on the margin
    np.testing.assert_allclose(info.poles, [-3.0], rtol=1e-12)
    Q, R, info = efdsyn(m, poles=[-2.0], smarg=-2.0)
    np.testing.assert_allclose(info.poles, [-2.0], rtol=1e-12)
    with pytest.raises(FDISynthesisError, match="stability margin") as exc:
        efdsyn(m, sdeg=-3, smarg=-3.5)
    assert type(exc.value) is FDISynthesisError  # an invalid request, not infeasibility
    # discrete time: |p| <= smarg
    Gd = ct.c2d(ct.ss(varga_54()), 0.1)
    md = fdimodset(Gd, controls=[0], faults=[0], faults_sen=[1])
    Q, R, info = efdsyn(md, sdeg=0.5, smarg=0.5)
    np.testing.assert_allclose(np.abs(info.poles), [0.5], rtol=1e-12)


def test_glcf_leaves_a_pole_on_the_margin_alone():
    one = np.ones((1, 1))
    (AN, *_), _, K = glcf(-one, one, one, 0 * one, smarg=-1.0, sdeg=-5.0)
    assert K.tolist() == [[0.0]] and AN.tolist() == [[-1.0]]
    (AN, *_), _, K = glcf(-0.5 * one, one, one, 0 * one, smarg=-1.0, sdeg=-5.0)
    np.testing.assert_allclose(AN, [[-5.0]], rtol=1e-12)


# --------------------------------------------------------------------------------------
# issue 10 (c): typed failures


def test_infeasible_failures_name_row_faults_and_frequency():
    # Book Example 5.4: the bank row [1, 0] (see f_u, decouple f_y) has no residual
    # generator: with f_y decoupled, [Gd Gf_y] has full row rank 2
    m = fdimodset(varga_54(), controls=[0], disturbances=[1], faults=[0], faults_sen=[1])
    with pytest.raises(FDIInfeasibleError, match="no residual generator exists") as exc:
        efdisyn(m, [[1, 1], [1, 0]])
    e = exc.value
    assert (e.row, e.spec, e.faults, e.frequency) == (1, (1, 0), ("f_u[0]",), None)
    assert isinstance(e, FDISynthesisError) and isinstance(e, ValueError)
    assert str(e).startswith("SFDI row 1 [1, 0]: ")
    # Book Example 5.2: f2 = u[2] is not detectable at all (rank [Gd Gf_j] = rank Gd)
    m2 = fdimodset(varga_52(), controls=[0], disturbances=[1], faults=[2, 3])
    with pytest.raises(FDIInfeasibleError, match="is not detectable") as exc:
        efdisyn(m2, [[1, 1]])
    assert (exc.value.row, exc.value.faults) == (0, ("u[2]",))
    with pytest.raises(FDIInfeasibleError) as exc:
        efdsyn(m2)
    assert exc.value.row is None and exc.value.faults == ("u[2]",)


def test_strong_detection_failure_names_the_frequency():
    # y_a = f sensed through s/(s+1) after removing u: R_f(0) = 0 for every filter
    G = ct.ss(-np.eye(2), [[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [1.0, -1.0]],
              [[0.0, 0.0], [0.0, 1.0]], inputs=["u", "f"], outputs=["y1", "y2"])
    m = fdimodset(G, controls=["u"], faults=["f"])
    with pytest.raises(FDIInfeasibleError, match="not strongly detectable at frequency 0") as e:
        efdsyn(m, fd_freq=[1.0, 0.0])
    assert e.value.faults == ("f",) and e.value.frequency == 0.0 and e.value.row is None


def test_numerical_failures_are_typed(monkeypatch):
    from tvcfdi.fdi import pencils
    from tvcfdi.fdi import selection as sel
    from tvcfdi.fdi import synthesis as syn

    m = fdimodset(varga_54(), controls=[0], faults=[0], faults_sen=[1])
    # each fault is detectable alone; candidates that see nothing cannot combine them:
    # a weak joint failure is numerical (a generic combination would do)
    for mod in (syn, sel):
        monkeypatch.setattr(mod, "candidates", lambda blocks, q, rdim: [np.zeros((rdim, q))])
    monkeypatch.setattr(sel, "weak_candidates", lambda weak_ratio, det_f: [])  # no fallback
    with pytest.raises(FDINumericalError, match="no combination tried") as exc:
        efdsyn(m, sdeg=-3)
    assert set(exc.value.faults) == set(m.fault_names)
    monkeypatch.undo()

    # a reduction that breaks down is reported as numerical, the cause chained
    def broken(*args, **kwargs):
        raise RuntimeError("inconsistent Kronecker structure in staircase reduction")

    monkeypatch.setattr(pencils, "glnull", broken)
    with pytest.raises(FDINumericalError, match="RuntimeError: inconsistent Kronecker") as exc:
        efdisyn(m, [[1, 1]], sdeg=-3)
    assert isinstance(exc.value.__cause__.__cause__, RuntimeError) and exc.value.row == 0


def test_decoupling_check_failure_is_numerical():
    # TVC case 5, row f_F_e (order 3, plant scale ~74 rad/s) with all poles at -1e5:
    # D of the filter carries the leading numerator coefficient, |Q(jw)| near the plant
    # scale is (1e5/74)^3 smaller, so rounding alone gives eps * 1350^3 ~ 5e-7 > 1e-7
    G = tvc_case5()
    m = fdimodset(G, controls=["v_q"], disturbances=["d"], faults_sen=[1, 2, 3, 4])
    with pytest.raises(FDINumericalError, match="decoupling residual") as exc:
        efdisyn(m, np.eye(4, dtype=int)[[3]], poles=[-1e5] * 3, fd_freq=0.0)
    assert exc.value.row == 0 and exc.value.spec == (0, 0, 0, 1)


def test_invalid_requests_are_the_base_class():
    m = fdimodset(varga_54(), controls=[0], faults=[0], faults_sen=[1])
    for kw in ({"poles": [1.0]}, {"sdeg": -1.0, "smarg": -2.0}):
        with pytest.raises(FDISynthesisError) as exc:
            efdsyn(m, **kw)
        assert type(exc.value) is FDISynthesisError
    with pytest.raises(FDISynthesisError, match="requests no fault") as exc:
        efdisyn(m, [[0, 0]])
    assert type(exc.value) is FDISynthesisError


def test_typed_failures_survive_pickling():
    e = FDIInfeasibleError("x", row=3, spec=[1, 0], faults=["f1"], frequency=2.0)
    e2 = pickle.loads(pickle.dumps(e))
    assert type(e2) is FDIInfeasibleError and str(e2) == "x"
    assert (e2.row, e2.spec, e2.faults, e2.frequency) == (3, (1, 0), ("f1",), 2.0)
