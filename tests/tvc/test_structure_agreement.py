"""One filter, one structure matrix: as designed (the synthesis result), as plain python-control
``StateSpace`` objects judged by :func:`tvcfdi.fdi.fditspec`, and reloaded from a filter file
(judged by the runtime's check against the model). Issue 10 asks for this agreement."""

import control as ct
import numpy as np
import pytest

from tvcfdi.fdi import fditspec
from tvcfdi.tvc import design_bank, load_params, save_bank
from tvcfdi.tvc.filterfile import load_bank


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.mark.parametrize("case", ["case1", "case3", "case5"])
def test_designed_plain_and_reloaded_structure_agree(tmp_path, params, case):
    bank = design_bank(params, case)
    rows = []
    for r in bank.residuals:
        A, B, C, D = r.continuous
        cols = [bank.inputs.index(s) for s in bank.fault_sensors]
        # the residual's transfer from the sensor faults: f_j adds to sensor j's input
        plain = ct.ss(A, B[:, cols], C, D[:, cols]) if A.size else ct.ss([], [], [], D[:, cols])
        rows.append(fditspec(plain))
    judged = np.vstack(rows).astype(bool)
    reloaded = load_bank(save_bank(bank, tmp_path / "bank.json"), params=params)
    np.testing.assert_array_equal(judged, bank.structure_matrix)
    np.testing.assert_array_equal(reloaded.structure_matrix, bank.structure_matrix)
    # strong isolation in every case designed here: one fault per residual
    np.testing.assert_array_equal(bank.structure_matrix, np.eye(len(bank.faults), dtype=bool))
