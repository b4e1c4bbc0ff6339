"""Shared plant builders for the FDI tests (plain matrices, no tvcfdi.tvc import)."""

from __future__ import annotations

import control as ct
import numpy as np

TVC = dict(Jg=20.0, ke=1000.0, be=30.0, ks=3e7, La=0.25, Lg=7.96e-4, eta=0.9, Ja=2.2e-4,
           ba=1e-4, kt=0.6, Rm=0.5, Lm=1e-3)


def tvc_matrices(force_sensor: bool = False):
    """Linear TVC/EMA model (paper Eqs. 17-18, 29) from the physical constants."""
    P = TVC
    a = 1.0 / P["Jg"]
    ks, La, Lg, eta, Ja = P["ks"], P["La"], P["Lg"], P["eta"], P["Ja"]
    A = np.array([
        [0, 1, 0, 0, 0],
        [-a * (P["ke"] + La**2 * ks), -a * P["be"], a * ks * Lg * La, 0, 0],
        [0, 0, 0, 1, 0],
        [Lg * ks * La / (eta * Ja), 0, -(Lg**2) * ks / (eta * Ja), -P["ba"] / Ja, P["kt"] / Ja],
        [0, 0, 0, 0, -P["Rm"] / P["Lm"]],
    ])
    Bu = np.array([[0], [0], [0], [0], [1 / P["Lm"]]])
    Bd = np.array([[0], [0], [0], [1 / Ja], [0]])
    C = np.array([[0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, Lg, 0, 0], [0, 0, 0, 0, 1.0]])
    outputs = ["theta_m", "omega_m", "y_a", "i_q"]
    if force_sensor:
        C = np.vstack([C, [-La * ks, 0, Lg * ks, 0, 0]])
        outputs = outputs + ["F_e"]
    return A, np.hstack([Bu, Bd]), C, np.zeros((C.shape[0], 2)), outputs


def tvc_case1():
    A, B, C, D, outs = tvc_matrices()
    return ct.ss(A, B, C, D, inputs=["v_q", "d"], outputs=outs)


def tvc_case5():
    A, B, C, D, outs = tvc_matrices(force_sensor=True)
    return ct.ss(A, B, C, D, inputs=["v_q", "d"], outputs=outs)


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
