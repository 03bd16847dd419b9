"""Test-suite settings shared by all tests.

Property tests (hypothesis) run derandomized: the same examples on every run and every
machine, so a CI result never depends on which random shapes were drawn. Set
``HYPOTHESIS_PROFILE=explore`` to draw fresh random examples when hunting for new cases.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
