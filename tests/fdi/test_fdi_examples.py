"""Varga's book examples 5.2, 5.4, 5.10 and the TVC case 1 of the paper (Sec. 4.3)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import (
    decoupling_error,
    eval_sys,
    triplex,
    tvc_case1,
    tvc_case5,
    varga_52,
    varga_54,
)

from tvcfdi.fdi import (
    FDISynthesisError,
    efdisyn,
    efdsyn,
    fdichkspec,
    fdigenspec,
    fdimodset,
    fdiscond,
    fdisspec,
    fditspec,
    is_fault_detectable,
    is_strongly_detectable,
    is_strongly_isolable,
    is_weakly_isolable,
)

LAMS = [0.3j, 1.0 + 2.0j, 7.0j, -0.4 + 0.1j]


@pytest.fixture(scope="module")
def ex54():
    m = fdimodset(varga_54(), controls=[0], disturbances=[1], faults=[0], faults_sen=[1])
    return m, efdsyn(m, sdeg=-3, rdim=1)


def test_ex54_filter_matches_book(ex54):
    m, (Q, R, info) = ex54
    assert Q.sys.input_labels == ["y[0]", "y[1]", "u[0]"]
    assert info.order == 1 and info.degs == [1]
    np.testing.assert_allclose(np.linalg.eigvals(Q.sys.A), [-3.0], atol=1e-10)
    # normalise Rf[0,0](inf) = 1
    scale = float(np.asarray(R.sys.D)[0, 0])
    for lam in LAMS:
        Qv = eval_sys(Q.sys, lam)[0] / scale
        Rv = eval_sys(R.sys, lam)[0] / scale
        expected_q = [0.0, (lam - 3) / (lam + 3), -(lam + 2) / (lam + 3)]
        expected_r = [(lam + 2) / (lam + 3), (lam - 3) / (lam + 3)]
        np.testing.assert_allclose(Qv, expected_q, atol=1e-10)
        np.testing.assert_allclose(Rv, expected_r, atol=1e-10)
    assert info.S.astype(int).tolist() == [[1, 1]]
    assert fdisspec(R, 0.0).astype(int).tolist() == [[1, 1]]
    assert decoupling_error(m, Q, m.disturbances, LAMS) < 1e-12


def test_ex54_chkspec_and_names(ex54):
    m, (Q, R, info) = ex54
    rdims, orders, least = fdichkspec(m, [[0, 1], [1, 0], [1, 1]])
    assert rdims.tolist() == [0, 0, 1]
    assert orders.tolist() == [-1, -1, 1]
    assert least.tolist() == [-1, -1, 1]
    assert m.sys.input_labels == ["u[0]", "u[1]", "f_u[0]", "f_y[1]"]
    assert R.fault_names == ["f_u[0]", "f_y[1]"]
    assert fdigenspec(m).tolist() == [[1, 1]]
    with pytest.raises(FDISynthesisError, match=r"SFDI row 0 \[0, 1\]"):
        efdisyn(m, [[0, 1]])


def test_ex52_infeasible():
    m = fdimodset(varga_52(), controls=[0], disturbances=[1], faults=[2, 3])
    with pytest.raises(FDISynthesisError, match="fault 'u\\[2\\]' is not detectable"):
        efdsyn(m)
    assert fdigenspec(m).tolist() == [[0, 1]]
    assert not is_fault_detectable(m)
    # the second fault alone is detectable and isolable from the first
    Qs, Rs, infos = efdisyn(m, [[0, 1]], sdeg=-1)
    assert infos[0].S.astype(int).tolist() == [[0, 1]]


def test_ex510_triplex():
    G = triplex(7)
    m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2])
    S = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]])
    Qs, Rs, infos = efdisyn(m, S)
    assert [i.order for i in infos] == [0, 0, 0]
    Sres = np.vstack([fditspec(R) for R in Rs]).astype(int)
    np.testing.assert_array_equal(Sres, S)
    gen = {tuple(r) for r in fdigenspec(m).tolist()}
    assert gen == {(1, 1, 1), (0, 1, 1), (1, 0, 1), (1, 1, 0)}
    for Q, row in zip(Qs, S, strict=True):
        dec = [m.faults[j] for j in range(3) if row[j] == 0]
        assert decoupling_error(m, Q, m.disturbances + dec, LAMS) < 1e-10
    assert is_strongly_isolable(m, S, freqs=[0.0])
    assert not is_weakly_isolable(m)  # identity structure impossible with one redundancy


@pytest.fixture(scope="module")
def tvc1():
    m = fdimodset(tvc_case1(), controls=["v_q"], disturbances=["d"],
                  faults_sen=["omega_m", "y_a", "i_q"])
    return m, efdisyn(m, np.eye(3), poles=[-10], fd_freq=0)


def test_tvc_case1_orders_structure_decoupling(tvc1):
    m, (Qs, Rs, infos) = tvc1
    assert m.sys.input_labels == ["v_q", "d", "f_omega_m", "f_y_a", "f_i_q"]
    assert [i.order for i in infos] == [1, 0, 1]
    assert sum(i.order for i in infos) == 2
    S = np.vstack([fdisspec(R, 0.0) for R in Rs]).astype(int)
    np.testing.assert_array_equal(S, np.eye(3, dtype=int))
    lams = [1j, 30j, 400j, 2000j, -3 + 5j]
    for Q in Qs:
        assert decoupling_error(m, Q, m.disturbances, lams) < 1e-8
    # poles: the dynamic filters have their single pole at -10 (see docs/fdi.md)
    for Q, info in zip(Qs, infos, strict=True):
        if info.order:
            np.testing.assert_allclose(np.linalg.eigvals(Q.sys.A), [-10.0], rtol=1e-9)


def test_tvc_case1_filter_shapes(tvc1):
    """r1 compares s*theta_m with omega_m (zero at s=0 on theta_m), r2 is static."""
    m, (Qs, Rs, infos) = tvc1
    q1_0 = eval_sys(Qs[0].sys, 0.0)[0]
    assert abs(q1_0[0]) < 1e-9 * np.abs(q1_0).max()  # theta_m channel vanishes at DC
    q2 = np.asarray(Qs[1].sys.D)[0]
    A, B, C = (np.asarray(x) for x in (m.sys.A, m.sys.B, m.sys.C))
    Lg = C[2, 2] / C[0, 2]  # y_a = L_g theta_m (real parameter set)
    Lm = 1.0 / B[4, 0]  # i_q' = (v_q - R_m i_q) / L_m
    Rm = -A[4, 4] * Lm
    # r2 = y_a - Lg theta_m (up to scale); no omega_m, i_q, v_q
    assert q2[0] / q2[2] == pytest.approx(-Lg, rel=1e-9)
    assert np.abs(q2[[1, 3, 4]]).max() < 1e-9 * abs(q2[2])
    # r3 uses only i_q and v_q: ((Lm s + Rm) i_q - v_q) / (s + 10) up to scale
    for lam in (2j, 50j):
        q3 = eval_sys(Qs[2].sys, lam)[0]
        assert np.abs(q3[:3]).max() < 1e-8 * np.abs(q3).max()
        assert q3[3] / q3[4] == pytest.approx(-(Lm * lam + Rm), rel=1e-8)
    scond, beta, gamma = fdiscond(Rs[2], SFDI=[[0, 0, 1]], fd_freq=[0.0])
    assert scond[0] == pytest.approx(1.0)
    assert is_strongly_detectable(m, [0.0])
    assert is_strongly_isolable(m, freqs=[0.0])


def test_strong_detection_failure_message():
    # x' = -x + u + f, y_a = d, y_b = f - x: the fault reaches the only d-free output
    # through s/(s+1) (after removing u), which vanishes at DC.
    G = ct.ss([[-1.0]], [[1.0, 1.0, 0.0]], [[0.0], [-1.0]],
              [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], inputs=["u", "f", "d"],
              outputs=["y_a", "y_b"])
    m = fdimodset(G, controls=["u"], faults=["f"], disturbances=["d"])
    with pytest.raises(FDISynthesisError,
                       match=r"fault 'f' is not strongly detectable at frequency 0: "
                             r"rank\[Gd Gf_j\]\(0\) = rank Gd\(0\)"):
        efdsyn(m, fd_freq=0.0, sdeg=-1)
    assert not is_strongly_detectable(m, [0.0])
    assert is_strongly_detectable(m, [1.0])
    Q, R, info = efdsyn(m, sdeg=-1)  # weak detection is possible
    assert info.S.astype(int).tolist() == [[1]]
    assert fdisspec(R, 0.0).astype(int).tolist() == [[0]]
    assert fdigenspec(m, fd_freq=0.0).shape == (0, 1)
    assert fdigenspec(m).tolist() == [[1]]


def test_tvc_case1_in_other_units_gives_the_same_bank():
    """Outputs in mrad, mrad/s, micrometre, mA and the input in kV: same orders and structure."""
    G = tvc_case1()
    sy = np.diag([1e3, 1e3, 1e6, 1e3])
    su = np.diag([1e-3, 1.0])  # v_q in kV, d unchanged
    G2 = ct.ss(G.A, G.B @ np.linalg.inv(su), sy @ G.C, sy @ G.D @ np.linalg.inv(su),
               inputs=G.input_labels, outputs=G.output_labels)
    m2 = fdimodset(G2, controls=["v_q"], disturbances=["d"], faults_sen=["omega_m", "y_a", "i_q"])
    Qs, Rs, infos = efdisyn(m2, np.eye(3), poles=[-10], fd_freq=0)
    assert [i.order for i in infos] == [1, 0, 1]
    S = np.vstack([fdisspec(R, 0.0) for R in Rs]).astype(int)
    np.testing.assert_array_equal(S, np.eye(3, dtype=int))
    for Q in Qs:
        assert decoupling_error(m2, Q, m2.disturbances, [1j, 30j, 400j, -3 + 5j]) < 1e-8


def test_tvc_case5_signatures():
    m = fdimodset(tvc_case5(), controls=["v_q"], disturbances=["d"],
                  faults_sen=["omega_m", "y_a", "i_q", "F_e"])
    S = fdigenspec(m, fd_freq=0.0, poles=[-10])
    assert S.shape == (15, 4)  # every nonzero signature: strong isolation (Table 1, #5)
    assert is_strongly_isolable(m, freqs=[0.0], poles=[-10])


def test_states_excited_only_by_faults_do_not_raise_the_order():
    # x1' = -x1 + u, x2' = -2 x2 + f, y = [x1, x2]: r = y2 is a static residual
    G = ct.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0, 0.0], [0.0, 1.0]], np.eye(2), np.zeros((2, 2)),
              inputs=["u", "f"])
    m = fdimodset(G, controls=["u"], faults=["f"])
    Q, R, info = efdsyn(m, sdeg=-1.0)
    assert info.order == 0 and info.degs == [0, 1]
    Dq = np.asarray(Q.sys.D)[0]
    assert abs(Dq[0]) < 1e-12 * np.abs(Dq).max() and abs(Dq[2]) < 1e-12 * np.abs(Dq).max()
    # the internal form carries the plant pole that only the fault excites
    np.testing.assert_allclose(np.linalg.eigvals(R.sys.A), [-2.0], atol=1e-10)
    assert abs(complex(eval_sys(R.sys, 1j)[0, 0])) == pytest.approx(
        abs(1 / (1j + 2)) / 0.5, rel=1e-9)  # normalised to unit peak gain
    assert fdichkspec(m, [[1]])[2].tolist() == [0]
    # no control, no disturbance: the measurements themselves are residuals
    G2 = ct.ss(-np.eye(3) + np.diag([0.5, 0.5], 1), np.ones((3, 1)), [[1.0, 0, 0], [0, 1.0, 0]],
               np.zeros((2, 1)), inputs=["w"])
    m2 = fdimodset(G2, faults_sen=[0, 1], noise=["w"])
    Qs, Rs, infos = efdisyn(m2, [[1, 1], [1, 0]], sdeg=-1.0)
    assert [i.order for i in infos] == [0, 0]


def test_tvc_case2_strong_signatures_are_achievable_specifications():
    """Without theta_m, a y_a bias is only weakly detectable (omega_m = s y_a / L_g)."""
    A, B, C, D = tvc_case1().A, tvc_case1().B, tvc_case1().C, tvc_case1().D
    G = ct.ss(A, B, C[1:], D[1:], inputs=["v_q", "d"], outputs=["omega_m", "y_a", "i_q"])
    m = fdimodset(G, controls=["v_q"], disturbances=["d"], faults_sen=[0, 1, 2])
    weak = {tuple(r) for r in fdigenspec(m).tolist()}
    strong = {tuple(r) for r in fdigenspec(m, fd_freq=0.0).tolist()}
    assert weak == {(1, 1, 1), (1, 1, 0), (0, 0, 1)}
    assert strong == {(0, 0, 1)} and strong <= weak
    # each strong row is exactly what efdisyn achieves with strong detection
    Qs, Rs, infos = efdisyn(m, [[0, 0, 1]], poles=[-10], fd_freq=0.0)
    assert infos[0].S.astype(int).tolist() == [[0, 0, 1]]
    with pytest.raises(FDISynthesisError, match="not strongly detectable at frequency 0"):
        efdisyn(m, [[1, 1, 0]], poles=[-10], fd_freq=0.0)
    # per fault: omega_m and i_q can be seen at DC (by different filters), y_a cannot
    from tvcfdi.fdi import detectable_faults

    assert detectable_faults(m).tolist() == [True, True, True]
    assert detectable_faults(m, fd_freq=0.0).tolist() == [True, False, True]


def test_fault_through_an_integrator_is_not_strongly_detected_at_its_pole():
    # x1' = u, x2' = f, y = x: r = y2 sees f through 1/s. At w = 0 that gain is infinite
    # (a constant fault gives a ramp): not strong detection, as in Varga's fdisspec (it
    # refuses a frequency that is a pole of Rf). Weakly, and strongly at 1 rad/s
    # (|1/j| = 1, finite), the same filter detects it.
    from tvcfdi.fdi import FDIInfeasibleError

    G = ct.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)), inputs=["u", "f"])
    m = fdimodset(G, controls=["u"], faults=["f"])
    with pytest.raises(FDIInfeasibleError, match="its channel has a pole there") as exc:
        efdsyn(m, fd_freq=0.0, sdeg=-1.0)
    assert exc.value.faults == ("f",) and exc.value.frequency == 0.0
    assert fdigenspec(m, fd_freq=0.0).shape == (0, 1)
    assert fdigenspec(m).tolist() == [[1]]
    Q, R, info = efdsyn(m, fd_freq=1.0, sdeg=-1.0)
    assert info.order == 0 and info.S.astype(int).tolist() == [[1]]
    np.testing.assert_allclose(np.linalg.eigvals(R.sys.A), [0.0], atol=1e-12)
    assert not fdisspec(R, 0.0)[0, 0] and fdisspec(R, 1.0)[0, 0]
    assert fdigenspec(m, fd_freq=1.0).tolist() == [[1]]
