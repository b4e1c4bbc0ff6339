"""The dependency direction of the layers: lti <- fdi <- tvc <- acc <- sim <- cli."""

from __future__ import annotations

import subprocess
import sys

import pytest

# each generic layer, and the layers it must never pull in
FORBIDDEN = {
    "tvcfdi.lti": ("tvcfdi.fdi", "tvcfdi.tvc", "tvcfdi.acc", "tvcfdi.sim", "tvcfdi.cli"),
    "tvcfdi.fdi": ("tvcfdi.tvc", "tvcfdi.acc", "tvcfdi.sim", "tvcfdi.cli"),
    "tvcfdi.tvc": ("tvcfdi.acc", "tvcfdi.sim", "tvcfdi.cli"),
}


@pytest.mark.parametrize("layer", list(FORBIDDEN))
def test_layer_does_not_import_higher_layers(layer):
    # a fresh interpreter, so that modules other tests imported do not hide a violation
    code = (f"import sys, importlib, pkgutil, {layer} as pkg\n"
            "for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
            "    importlib.import_module(m.name)\n"
            "print(' '.join(sorted(n for n in sys.modules if n.startswith('tvcfdi'))))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.split()
    bad = [m for m in loaded if m.startswith(FORBIDDEN[layer])]
    assert bad == [], f"{layer} pulls in {bad}"
