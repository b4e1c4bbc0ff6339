"""The batched plant steps give every run the bits of the scalar step, whatever the batch.

``step_batch_vector`` (the closed-loop simulator's plant step) integrates the rigid-nut sliding
runs in vectorised stages and the others with the scalar code. It must equal ``step_prepared``
run by run, bit for bit, for a batch that mixes every path: sliding both ways, stuck,
stopping and breaking away within the step, the smooth-friction variant, backlash, a linear
plant, a cogging argument beyond the sine's reduction, and for any batch size (a run's lane
in the vector loop or the scalar remainder).
"""

from __future__ import annotations

import numpy as np
import pytest

from tvcfdi.plant import kernels as K
from tvcfdi.plant import layout as L
from tvcfdi.plant.parameters import PlantSwitches, pack_plant

TICK = 5e-5


def _batch(params, n, seed):
    rng = np.random.default_rng(seed)
    variants = [pack_plant(params, load_at="nozzle")] * 6 + [
        pack_plant(params, load_at="nozzle", switches=PlantSwitches(smooth_friction=True)),
        pack_plant(params, load_at="motor", switches=PlantSwitches.linear()),
        pack_plant(params, load_at="nozzle", switches=PlantSwitches(cogging=False))]
    backlash = pack_plant(params, load_at="nozzle")
    backlash[L.P_BACKLASH] = 40e-6
    variants.append(backlash)
    P = np.stack([variants[i % len(variants)] for i in rng.permutation(n)])
    X = np.zeros((n, L.N_STATES))
    lg = params.L_g
    X[:, L.THETA_M] = rng.normal(size=n) * 5.0
    X[:, L.OMEGA_M] = rng.normal(size=n) * np.where(rng.random(n) < 0.5, 40.0, 0.05)
    X[rng.random(n) < 0.15, L.OMEGA_M] = 0.0
    X[:, L.BETA] = lg * X[:, L.THETA_M] / params.nozzle.L_a + rng.normal(size=n) * 1e-7
    X[:, L.BETA_DOT] = rng.normal(size=n) * 0.01
    X[:, L.I_D] = rng.normal(size=n) * 0.1
    X[:, L.I_Q] = rng.normal(size=n) * 2.0
    X[:, L.X_NUT] = lg * X[:, L.THETA_M]
    X[:, L.V_NUT] = lg * X[:, L.OMEGA_M]
    X[:, L.SLIP] = np.sign(X[:, L.OMEGA_M])
    X[n // 2, L.THETA_M] = 1e5   # 24 x 1e5: beyond the vectorised sine's reduction
    vd = rng.normal(size=n) * 5.0
    vq = rng.normal(size=n) * 20.0
    vq[rng.random(n) < 0.2] = 400.0   # beyond the inverter's limit
    load = rng.normal(size=n) * 50.0
    return X, P, vd, vq, load


@pytest.mark.parametrize("n", [1, 7, 37])
def test_batched_steps_equal_the_scalar_step(callisto, n):
    X, P, vd, vq, load = _batch(callisto, n, seed=n)
    C = np.stack([K.prepare(p) for p in P])
    CTF = np.zeros(K.vector_tiles(n) * K.N_DERIVED * K.LANES)
    K.transpose_constants(C, CTF)
    W = np.zeros((n, K.BATCH_WORK))
    VF = np.zeros(K.vector_tiles(n) * K.VROWS * K.LANES)
    ref, vec = X.copy(), X.copy()
    paths = set()
    for _ in range(200):
        for b in range(n):
            K.step_prepared(ref[b], vd[b], vq[b], load[b], C[b], TICK, 1)
        K.step_batch_vector(vec, vd, vq, load, C, CTF, TICK, 1, W, VF)
        paths.update(W[:, K.BW_PATH].tolist())
        np.testing.assert_array_equal(vec, ref)
        vq = -vq   # reversals: stops, sticking and breakaways
    assert n < 37 or paths == {K.PATH_SCALAR, K.PATH_VECTOR}   # both paths taken


def test_a_run_does_not_depend_on_its_batch(callisto):
    X, P, vd, vq, load = _batch(callisto, 37, seed=4)
    C = np.stack([K.prepare(p) for p in P])

    def run(idx):
        m = len(idx)
        x = X[idx].copy()
        c = C[idx].copy()
        ctf = np.zeros(K.vector_tiles(m) * K.N_DERIVED * K.LANES)
        K.transpose_constants(c, ctf)
        w, vf = np.zeros((m, K.BATCH_WORK)), np.zeros(K.vector_tiles(m) * K.VROWS * K.LANES)
        for _ in range(100):
            K.step_batch_vector(x, vd[idx], vq[idx], load[idx], c, ctf, TICK, 1, w, vf)
        return x

    whole = run(np.arange(37))
    for b in (0, 5, 17, 36):
        np.testing.assert_array_equal(run(np.array([b])), whole[b:b + 1])
    np.testing.assert_array_equal(run(np.arange(3, 29)), whole[3:29])
