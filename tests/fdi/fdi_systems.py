"""Shared plant builders for the FDI tests (TVC models from ``tvcfdi.tvc``)."""

from __future__ import annotations

import control as ct
import numpy as np

from tvcfdi.lti import ab08nd_kronecker, minreal
from tvcfdi.tvc import load_params, synthesis_model


def tvc_plant(case: str, disturbance: str = "motor") -> ct.StateSpace:
    """Plant part ``[v_q, d] -> outputs`` of a Table 1 case of the real TVC model.

    Built by ``tvcfdi.tvc.synthesis_model(load_params(), case=...)`` (tests may import
    ``tvcfdi.tvc``; the library may not), so the tests see the real parameter set,
    ``c_s != 0`` included, and not a hand copy of the physics.
    """
    G = synthesis_model(load_params(), case=case, disturbance=disturbance)
    cols = [list(G.input_labels).index(n) for n in ("v_q", "d")]
    return ct.ss(G.A, G.B[:, cols], G.C, G.D[:, cols], inputs=["v_q", "d"],
                 outputs=list(G.output_labels))


def tvc_case1():
    return tvc_plant("case1")


def tvc_case5():
    return tvc_plant("case5")


def tf_matrix(entries):
    """TransferFunction from a nested list of (num, den) tuples."""
    num = [[list(e[0]) for e in row] for row in entries]
    den = [[list(e[1]) for e in row] for row in entries]
    return ct.tf(num, den)


def varga_54():
    """Book Example 5.4: Gu, Gd with f1 actuator (like u) and f2 on output 2."""
    return tf_matrix([
        [([1, 1], [1, -2]), ([1, -1], [1, 2])],
        [([1, 2], [1, -3]), ([0], [1])],
    ])


def varga_52():
    """Book Example 5.2 with inputs [u d f1 f2]."""
    return tf_matrix([
        [([1, 1], [1, 2]), ([1], [1, 2]), ([1, 1], [1, 2]), ([0], [1])],
        [([1, 2], [1, 3]), ([0], [1]), ([0], [1]), ([1], [1])],
    ])


def stable_rss(rng, n, p, m, feedthrough=True):
    """Random stable (A, B, C, D) drawn from a numpy Generator."""
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5 + rng.random()) * np.eye(n)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if feedthrough else np.zeros((p, m))
    return A, B, C, D


def triplex(seed: int = 0):
    """Book Example 5.10: three identical sensors of one stable signal."""
    rng = np.random.default_rng(seed)
    Au, Bu, Cu, Du = stable_rss(rng, 2, 1, 1)
    Ad, Bd, Cd, Dd = stable_rss(rng, 2, 1, 1)
    A = np.block([[Au, np.zeros((2, 2))], [np.zeros((2, 2)), Ad]])
    B = np.block([[Bu, np.zeros((2, 1))], [np.zeros((2, 1)), Bd]])
    C1 = np.hstack([Cu, Cd])
    D1 = np.hstack([Du, Dd])
    return ct.ss(A, B, np.vstack([C1] * 3), np.vstack([D1] * 3))


def eval_model(model, lam, cols):
    A, B, C, D = model.matrices()
    n = A.shape[0]
    return C @ np.linalg.solve(lam * np.eye(n) - A, B[:, cols]) + D[:, cols]


def eval_sys(sys, lam):
    A, B, C, D = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if n == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(lam * np.eye(n) - A, B) + D


def decoupling_error(model, Q, cols, lams):
    """max_lam ||Q(lam) [G_cols; I_u 0](lam)|| / (||Q|| ||Ge||)."""
    mu = len(model.controls)
    worst = 0.0
    if mu + len(cols) == 0:
        return worst
    for lam in lams:
        G = eval_model(model, lam, list(model.controls) + cols)
        Ge = np.vstack([G, np.hstack([np.eye(mu), np.zeros((mu, len(cols)))])])
        Qv = eval_sys(Q.sys, lam)
        worst = max(worst, np.linalg.norm(Qv @ Ge) / (np.linalg.norm(Qv) * np.linalg.norm(Ge)))
    return worst


def boeing747():
    """Linearised Boeing 747 (Varga 2007; FaultDetectionTools.jl ``test/test_fdigenspec.jl``):
    n = 5, p = 6, nine control surfaces as controls, the first five also as actuator
    faults, no disturbance. Returns the :class:`~tvcfdi.fdi.FDIModel`."""
    from tvcfdi.fdi import fdimodset

    A = np.array([[-0.4861, 0.000317, -0.5588, 0, -2.04e-6],
                  [0, -0.0199, 3.0796, -9.8048, 8.98e-5],
                  [1.0053, -0.0021, -0.5211, 0, 9.30e-6],
                  [1, 0, 0, 0, 0],
                  [0, 0, -92.6, 92.6, 0]])
    Bu = np.array([[-0.1455, -0.1455, -0.1494, -0.1494, -1.2860, 0.0013, 0.0035, 0.0035, 0.0013],
                   [0, 0, 0, 0, -0.3122, 0.1999, 0.1999, 0.1999, 0.1999],
                   [-0.0071, -0.0071, -0.0074, -0.0074, -0.0676, -0.0004, -0.0004, -0.0004,
                    -0.0004],
                   [0.0] * 9, [0.0] * 9])
    C = np.array([[0, 0, 1, 0, 0], [0, -0.0199, 3.0796, -9.8048, 8.98e-5], [0, 0, 0, 1, 0],
                  [1, 0, 0, 0, 0], [0, 0, -92.6, 92.6, 0], [0, 0, 0, 0, 1]])
    Du = np.zeros((6, 9))
    Du[1] = [0, 0, 0, 0, -0.3122, 0.1999, 0.1999, 0.1999, 0.1999]
    sys = ct.ss(A, np.hstack([Bu, Bu[:, :5]]), C, np.hstack([Du, Du[:, :5]]))
    return fdimodset(sys, controls=list(range(9)), faults=list(range(9, 14)))


def oracle_least_order(m, dec_faults, tol: float = 0.0):
    """Least-order oracle from slycot ``ab08nd``: ``(min(kronl), kronl)``, the left Kronecker
    indices of the system pencil of ``[Gd Gf_dec]`` on a minimal realisation (``tb01pd``)
    of ``[Gu Gd Gf_dec]`` (= the left minimal indices of ``[[Gu, Gd, Gf_dec], [I, 0, 0]]``);
    ``tol`` is ab08nd's relative rank tolerance (0: its default, about ``n eps``)."""
    A, B, C, D = m.matrices()
    cols = list(m.disturbances) + [m.faults[j] for j in dec_faults]
    allc = list(m.controls) + cols
    p = C.shape[0]
    if allc:
        Am, Bm, Cm, _ = minreal(A, B[:, allc], C, D[:, allc])
        Bm = Bm[:, len(m.controls):]
    else:
        Am, Bm, Cm = np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((p, 0))
    n = Am.shape[0]
    Bx = np.hstack([Bm.reshape(n, len(cols)), np.zeros((n, 1))])
    Dx = np.hstack([D[:, cols], np.zeros((p, 1))])
    if n == 0:
        # static: left indices are all 0, one per dimension of the left nullspace of Dx
        k = p - np.linalg.matrix_rank(Dx)
        kronl = [0] * k
    else:
        kronl, _, _ = ab08nd_kronecker(Am, Bx, Cm, Dx, tol)
    return min(kronl) if kronl else None, kronl
