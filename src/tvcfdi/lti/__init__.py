"""Generic LTI numerics: pencils, nullspaces, zeros, gains and norms."""

from .nullspace import (
    PoleNullspace,
    PolyNullspace,
    observable_pair,
    pole_nullspace,
    poly_constraint,
    poly_nullspace,
)
from .pencil import (
    LeftNullspace,
    glnull,
    left_kronecker_indices,
    normal_rank,
    pencil_rank,
    pencil_right_part,
)
from .ss import (
    ab08nd_kronecker,
    as_ss,
    balance,
    dcgain,
    entry_is_zero,
    eval_ss,
    glcf,
    gzero,
    hinfminus,
    hinfnorm,
    minreal,
)
from .tolerance import TolerancePolicy, default_rtol, policy

__all__ = [
    "LeftNullspace",
    "PoleNullspace",
    "PolyNullspace",
    "TolerancePolicy",
    "ab08nd_kronecker",
    "as_ss",
    "balance",
    "dcgain",
    "default_rtol",
    "entry_is_zero",
    "eval_ss",
    "glcf",
    "glnull",
    "gzero",
    "hinfminus",
    "hinfnorm",
    "left_kronecker_indices",
    "minreal",
    "normal_rank",
    "observable_pair",
    "pencil_rank",
    "pencil_right_part",
    "pole_nullspace",
    "policy",
    "poly_constraint",
    "poly_nullspace",
]
