"""Test-wide settings.

CI (the environment sets CI=true) runs the property-based tests derandomised, so that a red
run can be reproduced; locally every run draws new examples.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")
