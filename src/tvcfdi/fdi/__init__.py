"""Generic nullspace-based fault detection and isolation (Varga's methods)."""

from .analysis import (
    detectable_faults,
    fdichkspec,
    fdigenspec,
    is_fault_detectable,
    is_strongly_detectable,
    is_strongly_isolable,
    is_weakly_isolable,
)
from .errors import FDIInfeasibleError, FDINumericalError, FDISynthesisError
from .model import FDIModel, fdimodset
from .objects import fdifeval
from .options import FDIOptions
from .performance import fdiscond, fdisspec, fditspec
from .synthesis import (
    FDIFilter,
    FDIFilterIF,
    SynthesisInfo,
    efdisyn,
    efdsyn,
)

__all__ = [
    "FDIFilter",
    "FDIFilterIF",
    "FDIInfeasibleError",
    "FDIModel",
    "FDIOptions",
    "FDINumericalError",
    "FDISynthesisError",
    "SynthesisInfo",
    "detectable_faults",
    "efdisyn",
    "efdsyn",
    "fdichkspec",
    "fdifeval",
    "fdigenspec",
    "fdimodset",
    "fdiscond",
    "fdisspec",
    "fditspec",
    "is_fault_detectable",
    "is_strongly_detectable",
    "is_strongly_isolable",
    "is_weakly_isolable",
]
