"""Options of the synthesis (nullspace/minimal/rdim/poles/smarg/discrete) and model set-up."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from fdi_systems import decoupling_error, eval_sys, tvc_case1, varga_54

from tvcfdi.fdi import (
    FDIFilterIF,
    FDISynthesisError,
    efdisyn,
    efdsyn,
    fdichkspec,
    fdigenspec,
    fdimodset,
    fdiscond,
    fdisspec,
    fditspec,
)

LAMS = [2j, 30j, -3 + 5j, 400j]


@pytest.fixture(scope="module")
def tvc():
    return fdimodset(tvc_case1(), controls=["v_q"], disturbances=["d"],
                     faults_sen=["omega_m", "y_a", "i_q"])


def test_nullspace_false_gives_same_orders_and_structure(tvc):
    Qs, Rs, infos = efdisyn(tvc, np.eye(3), poles=[-10], fd_freq=0, nullspace=False)
    assert [i.order for i in infos] == [1, 0, 1]
    S = np.vstack([fdisspec(R, 0.0) for R in Rs]).astype(int)
    np.testing.assert_array_equal(S, np.eye(3, dtype=int))
    for Q in Qs:
        assert decoupling_error(tvc, Q, tvc.disturbances, LAMS) < 1e-8


def test_complete_detection_least_order(tvc):
    Q, R, info = efdsyn(tvc, poles=[-10], fd_freq=0)
    # degree-0 vector (y_a - Lg theta_m) sees only f_y_a, so order 1 is the least
    assert info.degs == [0, 1, 1]
    assert info.order == 1
    assert info.S.astype(int).tolist() == [[1, 1, 1]]
    assert decoupling_error(tvc, Q, tvc.disturbances, LAMS) < 1e-8


def test_full_basis_filter_is_stabilised(tvc):
    Q, R, info = efdsyn(tvc, minimal=False, poles=[-10, -20], fd_freq=0)
    assert Q.sys.noutputs == 3 and info.order == 2  # sum of the left minimal indices
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(Q.sys.A).real), [-20, -10], rtol=1e-8)
    assert decoupling_error(tvc, Q, tvc.disturbances, LAMS) < 1e-8
    assert info.S.any(axis=0).all()
    # without `poles`: only basis poles with Re >= smarg (default sdeg) are moved to sdeg
    Q1, _, info1 = efdsyn(tvc, minimal=False, rdim=1, sdeg=-5, fd_freq=0)
    assert Q1.sys.noutputs == 1
    assert np.all(np.linalg.eigvals(Q1.sys.A).real <= -5.0 * (1 - 1e-6))
    Q2, _, _ = efdsyn(tvc, minimal=False, rdim=1, sdeg=-5, smarg=-1000.0, fd_freq=0)
    np.testing.assert_allclose(np.linalg.eigvals(Q2.sys.A).real, -5.0, rtol=1e-6)


def test_rdim_two_uses_the_two_smallest_degrees(tvc):
    Q, R, info = efdsyn(tvc, rdim=2, poles=[-10], fd_freq=0)
    assert Q.sys.noutputs == 2
    # left minimal indices [0, 1, 1]: a static row plus a first-order row
    assert info.order == 1
    assert info.S.any(axis=0).all()
    assert decoupling_error(tvc, Q, tvc.disturbances, LAMS) < 1e-8
    # the two residuals are rationally independent
    assert np.linalg.matrix_rank(eval_sys(Q.sys, 3j)) == 2


def test_simple_basis(tvc):
    Q, R, info = efdsyn(tvc, minimal=False, simple=True, poles=[-10], fd_freq=0)
    assert Q.sys.noutputs == 3
    assert info.order == sum(info.degs) == 2
    assert np.linalg.matrix_rank(eval_sys(Q.sys, 3j)) == 3
    np.testing.assert_allclose(np.linalg.eigvals(Q.sys.A).real, -10.0, rtol=1e-6)
    assert decoupling_error(tvc, Q, tvc.disturbances, LAMS) < 1e-8
    with pytest.raises(FDISynthesisError, match="rdim=4 exceeds"):
        efdsyn(tvc, rdim=4)


def test_smarg_and_pole_validation(tvc):
    with pytest.raises(FDISynthesisError, match="stability margin"):
        efdsyn(tvc, poles=[-1.0], smarg=-2.0)
    with pytest.raises(FDISynthesisError, match="not stable"):
        efdsyn(tvc, poles=[0.5])
    with pytest.raises(ValueError, match="conjugate"):
        efdsyn(tvc, poles=[-1.0 + 1j, -3.0])
    Q, _, info = efdsyn(tvc, poles=[-2 + 1j, -2 - 1j], rdim=1)
    assert info.order == 1  # least order 1: only the first real-compatible pole is used
    assert np.all(np.linalg.eigvals(Q.sys.A).real < 0)


def test_discrete_time_bank(tvc):
    md = fdimodset(ct.c2d(tvc_case1(), 1e-3), controls=["v_q"], disturbances=["d"],
                   faults_sen=["omega_m", "y_a", "i_q"])
    Qs, Rs, infos = efdisyn(md, np.eye(3), poles=[0.9], fd_freq=0)
    np.testing.assert_array_equal(np.vstack([i.S for i in infos]).astype(int), np.eye(3))
    for Q, info in zip(Qs, infos, strict=True):
        assert Q.sys.dt == 1e-3
        if info.order:
            np.testing.assert_allclose(np.abs(np.linalg.eigvals(Q.sys.A)), 0.9, rtol=1e-4)
        A, B, C, D = md.matrices()
        for z in (np.exp(0.3j), 0.5 + 0.2j):
            G = C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B[:, :2]) + D[:, :2]
            Ge = np.vstack([G, [[1.0, 0.0]]])
            Qv = eval_sys(Q.sys, z)
            assert np.linalg.norm(Qv @ Ge) <= 1e-8 * np.linalg.norm(Qv) * np.linalg.norm(Ge)


def test_fdimodset_groups_names_and_errors():
    G = ct.ss([[-1.0, 0.0], [1.0, -2.0]], [[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
              [[1.0, 0.0], [0.0, 1.0]], np.zeros((2, 3)), inputs=["u", "d", "w"],
              outputs=["ya", "yb"])
    m = fdimodset(G, controls="u", disturbances=[1], faults=["u"], faults_sen=["yb"],
                  noise=["w"], aux=[0])
    assert m.sys.input_labels == ["u", "d", "f_u", "f_yb", "w", "u#1"]
    assert (m.controls, m.disturbances, m.faults, m.noise, m.aux) == ([0], [1], [2, 3], [4], [5])
    D = np.asarray(m.sys.D)
    np.testing.assert_array_equal(D[:, 3], [0.0, 1.0])
    assert m.fault_names == ["f_u", "f_yb"]
    with pytest.raises(ValueError, match="unknown control name"):
        fdimodset(G, controls=["zz"])
    with pytest.raises(ValueError, match="out of range"):
        fdimodset(G, faults_sen=[5])
    with pytest.raises(TypeError):
        fdimodset(np.eye(2))
    # a transfer-function plant becomes a minimal realisation
    m2 = fdimodset(varga_54(), controls=[0], disturbances=[1])
    assert m2.sys.nstates == 3
    with pytest.raises(FDISynthesisError, match="no fault inputs"):
        efdsyn(m2)


def test_static_plant():
    G = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((3, 0)),
              np.array([[1.0, 1.0], [1.0, 2.0], [1.0, 3.0]]))
    m = fdimodset(G, controls=[0], disturbances=[1], faults_sen=[0, 1, 2])
    Q, R, info = efdsyn(m, fd_freq=0.0)
    assert info.order == 0 and info.degs == [0, 0] and info.S.all()
    Dq = np.asarray(Q.sys.D)
    # exact decoupling: Q_y Gd = 0 and Q_u = -Q_y Gu
    assert abs(Dq[0, :3] @ [1.0, 2.0, 3.0]) < 1e-12 * np.abs(Dq).max()
    assert abs(Dq[0, :3].sum() + Dq[0, 3]) < 1e-12 * np.abs(Dq).max()
    assert fdichkspec(m, [[1, 0, 0], [1, 1, 0]])[0].tolist() == [0, 1]


def test_noise_and_aux_channels_in_internal_form():
    G = ct.ss([[-1.0]], [[1.0, 1.0, 0.5]], [[1.0], [1.0], [2.0]], np.zeros((3, 3)),
              inputs=["u", "d", "w"])
    m = fdimodset(G, controls=[0], disturbances=[1], noise=[2], faults_sen=[0, 1, 2])
    Q, R, info = efdsyn(m, sdeg=-1)
    assert isinstance(R, FDIFilterIF)
    assert R.sys.input_labels == ["f_y[0]", "f_y[1]", "f_y[2]", "w"]
    assert R.faults == [0, 1, 2] and R.noise == [3] and R.aux == []
    # noise that enters like d is decoupled as well
    np.testing.assert_allclose(np.asarray(R.sys.D)[:, 3], 0.0, atol=1e-12)


def test_analysis_on_plain_statespace_and_scond():
    R = ct.ss(ct.tf([[[1, 0], [2]]], [[[1, 1], [1, 2]]]))  # [s/(s+1), 2/(s+2)]
    assert fditspec(R).astype(int).tolist() == [[1, 1]]
    assert fdisspec(R, 0.0).astype(int).tolist() == [[0, 1]]
    assert fdisspec(R, 1.0).astype(int).tolist() == [[1, 1]]
    scond, beta, gamma = fdiscond(R)
    assert beta[0] == pytest.approx(1.0, rel=1e-6) and gamma[0] == pytest.approx(1.0, rel=1e-6)
    scond, beta, gamma = fdiscond(R, fd_freq=[0.0])
    assert beta[0] == pytest.approx(0.0, abs=1e-12) and gamma[0] == pytest.approx(1.0)


def test_chkspec_strong_and_genspec_agree(tvc):
    gen = fdigenspec(tvc, fd_freq=0.0)
    rd, orders, least = fdichkspec(tvc, gen, fd_freq=0.0)
    assert (rd > 0).all() and (least >= 0).all() and (orders >= least).all()
    # every achievable signature is synthesised with exactly that strong structure
    Qs, Rs, infos = efdisyn(tvc, gen, poles=[-10], fd_freq=0.0)
    np.testing.assert_array_equal(np.vstack([i.S for i in infos]).astype(int), gen)
    assert [i.order for i in infos] == least.tolist()


def test_combination_choice_is_structured_max_min():
    """The combination of a solution space is chosen deterministically (no random
    trials): for two faults seen along orthogonal basis directions the best
    candidate is their equal-weight sum, the max-min optimum (score 1/sqrt 2); a
    basis vector (score 0 for the other fault) or a random draw would score less."""
    from tvcfdi.fdi.selection import candidates as _candidates

    e = np.eye(3)
    blocks = [e[:, [0]] * 5.0, e[:, [1]] * 1e-3]  # unequal sizes: scores are normalised
    best = _candidates(blocks, 3, 1)[0]
    assert np.allclose(np.abs(best), [[2**-0.5, 2**-0.5, 0.0]], atol=1e-12)
    assert _candidates(blocks, 3, 1)[0].tolist() == best.tolist()  # reproducible
    # a fault with no response in the space cannot be helped: score 0, no exception
    assert _candidates([e[:, [0]], np.zeros((3, 1))], 3, 1)


def test_unknown_synthesis_option_is_rejected():
    from tvcfdi.fdi import efdisyn, efdsyn

    m = fdimodset(varga_54(), controls=[0], faults=[0], faults_sen=[1])
    with pytest.raises(TypeError, match="unexpected synthesis option.*'pole'"):
        efdsyn(m, pole=[-1.0])
    with pytest.raises(TypeError, match="unexpected synthesis option"):
        efdisyn(m, [[1, 1]], fdfreq=0.0)


def test_joint_detection_failure_names_the_weakest_fault(monkeypatch):
    """If no candidate combination passes, the error gives the reason (fault and numbers)
    instead of a bare verdict. Forced here by candidates that see nothing."""
    from tvcfdi.fdi import FDISynthesisError, efdsyn
    from tvcfdi.fdi import selection as sel
    from tvcfdi.fdi import synthesis as syn

    m = fdimodset(varga_54(), controls=[0], faults=[0], faults_sen=[1])
    efdsyn(m, sdeg=-3)  # feasible with the real candidates
    for mod in (syn, sel):
        monkeypatch.setattr(mod, "candidates", lambda blocks, q, rdim: [np.zeros((rdim, q))])
    monkeypatch.setattr(sel, "weak_candidates", lambda weak_ratio, det_f: [])  # no fallback
    with pytest.raises(FDISynthesisError,
                       match=r"detectable alone .* no combination tried detects them jointly "
                             r"\(best combination: fault '.+' has relative response 0 "
                             r"\(needs >= 1e-3\)"):
        efdsyn(m, sdeg=-3)


def test_detection_option_defaults_are_defined_once():
    """``atol``, ``rtol``, ``fd_tol``, ``fd_gain_tol``, ``fd_freq``: every public signature
    takes its defaults from ``tvcfdi.fdi.options.DEFAULTS`` (whose tolerances are those of
    ``TolerancePolicy``), and the synthesis signatures agree with ``SYNTHESIS_OPTIONS``."""
    import inspect

    from tvcfdi import fdi
    from tvcfdi.fdi.options import DEFAULTS, FDIOptions
    from tvcfdi.fdi.synthesis import SYNTHESIS_OPTIONS
    from tvcfdi.lti.tolerance import TolerancePolicy

    assert DEFAULTS == FDIOptions()
    assert DEFAULTS.tolerance() == TolerancePolicy()
    shared = DEFAULTS.as_dict()
    for name in ("efdsyn", "efdisyn", "fdigenspec", "fdichkspec", "detectable_faults",
                 "is_fault_detectable", "is_strongly_detectable", "is_weakly_isolable",
                 "is_strongly_isolable", "fditspec", "fdisspec"):
        params = inspect.signature(getattr(fdi, name)).parameters
        for opt, default in shared.items():
            if name == "fdisspec" and opt == "fd_freq":
                # the strong structure *at* a frequency: DC by default, as Varga's fdisspec;
                # None (no strong requirement, the shared default) has no meaning there
                assert params[opt].default == 0.0
                continue
            if opt in params:
                assert params[opt].default == default, (name, opt)
    for name in ("efdsyn", "efdisyn"):
        params = inspect.signature(getattr(fdi, name)).parameters
        kw = {k: p.default for k, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
        assert kw == SYNTHESIS_OPTIONS, name


def test_the_frequency_option_has_one_spelling():
    # fd_freq everywhere (efdisyn, fdichkspec, fdigenspec, fdisspec, fdiscond); the former
    # freq= of fdisspec and fdiscond still works for one release, with a DeprecationWarning
    import control as ct

    from tvcfdi.fdi import fdiscond, fdisspec

    R = ct.ss([[-1.0]], [[1.0, 2.0]], [[1.0]], [[0.0, 0.0]])
    with pytest.warns(DeprecationWarning, match="fd_freq"):
        old = fdisspec(R, freq=[0.0, 1.0])
    np.testing.assert_array_equal(old, fdisspec(R, fd_freq=[0.0, 1.0]))
    with pytest.warns(DeprecationWarning, match="fd_freq"):
        old_cond = fdiscond(R, freq=[1.0])
    np.testing.assert_array_equal(old_cond, fdiscond(R, fd_freq=[1.0]))
