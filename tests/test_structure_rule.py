"""One structure rule (issue 10, item 6): the FDI layer's ``fditspec`` on a plain system and the
runtime layer's filter-file check (``tvcfdi.runtime.structure.structure_of``) judge a filter's
entries by the same function, ``tvcfdi.transfer.structure_rows``; the file check uses the
threshold ``STRUCTURE_ZERO`` (1e-9) instead of ``fd_tol`` (1e-4) because a file's inputs carry
physical units (the TVC case-2 joint residual weighs omega_m at 7.9e-5 of y_a)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvcfdi.fdi import efdisyn, fdimodset, fditspec
from tvcfdi.lti import TolerancePolicy
from tvcfdi.runtime.structure import STRUCTURE_ZERO, structure_of
from tvcfdi.transfer import STRUCTURE_TOL, entry_sizes, structure_rows


def _filter(seed: int, scale: float):
    """A stable 2-row filter on 3 inputs whose (0, 2) entry is ``scale / (s + 3)``."""
    rng = np.random.default_rng(seed)
    n = 3
    A = np.block([[-np.diag(rng.uniform(0.5, 50.0, n)), np.zeros((n, 1))],
                  [np.zeros((1, n)), -np.array([[3.0]])]])
    B = np.vstack([np.hstack([rng.standard_normal((n, 2)), np.zeros((n, 1))]), [[0.0, 0.0, 1.0]]])
    C = np.hstack([rng.standard_normal((2, n)), [[scale], [1.0]]])
    D = rng.standard_normal((2, 3))
    D[0, 2] = 0.0
    return A, B, C, D


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), exponent=st.floats(-14.0, 0.0))
def test_fditspec_at_the_file_threshold_and_the_filter_file_check_agree(seed, exponent):
    A, B, C, D = _filter(seed, 10.0**exponent)
    by_fdi = fditspec(ct.ss(A, B, C, D), fd_tol=STRUCTURE_ZERO)
    by_file = structure_of((A, B, C, D), [0, 1, 2])
    assert by_fdi.tolist() == by_file.tolist()


@pytest.mark.parametrize("exponent, by_fd_tol, by_file", [(-2.0, True, True),
                                                           (-6.0, False, True),
                                                           (-13.0, False, False)])
def test_the_thresholds_decide_where_they_say(exponent, by_fd_tol, by_file):
    A, B, C, D = _filter(1, 10.0**exponent)
    g = entry_sizes(A, B, C, D)
    ratio = g[0, 2] / g[0].max()
    assert bool(ratio > STRUCTURE_TOL) is by_fd_tol and bool(ratio > STRUCTURE_ZERO) is by_file
    assert bool(fditspec(ct.ss(A, B, C, D))[0, 2]) is by_fd_tol
    assert bool(structure_of((A, B, C, D), [0, 1, 2])[0, 2]) is by_file


def test_physical_units_are_why_files_use_their_own_threshold():
    # TVC case 2, joint residual [1 1 0] with a pole at -10: the synthesis sees omega_m (judged in
    # equilibrated coordinates); the filter's own omega_m column is 7.9e-5 of its y_a column
    # (rad/s against m), so fd_tol on the plain transfer function would call it zero
    from tvcfdi.tvc import load_params, synthesis_model

    G = synthesis_model(load_params(), case="case2")
    m = fdimodset(G, controls=["v_q"], disturbances=["d"],
                  faults=[n for n in G.input_labels if n.startswith("f_")])
    Qs, Rs, _ = efdisyn(m, [[1, 1, 0]], poles=[-10.0])
    assert fditspec(Rs[0]).astype(int).tolist() == [[1, 1, 0]]
    Q = Qs[0].sys
    cols = [Q.input_labels.index(y) for y in ("omega_m", "y_a", "i_q")]
    g = entry_sizes(Q.A, np.asarray(Q.B)[:, cols], Q.C, np.asarray(Q.D)[:, cols])[0]
    assert STRUCTURE_ZERO < g[0] / g[1] < STRUCTURE_TOL
    assert structure_of((Q.A, Q.B, Q.C, Q.D), cols).astype(int).tolist() == [[1, 1, 0]]


def test_one_default_fd_tol():
    assert TolerancePolicy().fd_tol == STRUCTURE_TOL
    A, B, C, D = _filter(2, 1e-3)
    assert not structure_rows(A, B, C, D, fd_tol=1e-2)[0, 2]
    assert structure_rows(A, B, C, D, fd_tol=1e-6)[0, 2]
