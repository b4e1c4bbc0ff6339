"""EMA-TVC physics: parameter sets, linear synthesis models and the paper's Table 1 cases."""

from tvcfdi.tvc.consistency import Budget, budgets
from tvcfdi.tvc.model import (
    CASES,
    SENSORS,
    STATES,
    Case,
    dc_gains,
    state_matrices,
    structural_mode,
    synthesis_model,
)
from tvcfdi.tvc.params import DEFAULT_PARAMS, ParameterSet, load_params, parse_params, shipped_sets

__all__ = [
    "CASES", "DEFAULT_PARAMS", "SENSORS", "STATES", "Budget", "Case", "ParameterSet", "budgets",
    "dc_gains", "load_params", "parse_params", "shipped_sets", "state_matrices",
    "structural_mode", "synthesis_model",
]
