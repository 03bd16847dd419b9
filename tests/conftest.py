"""Test-suite settings shared by all tests.

Property tests (hypothesis) run derandomized: the same examples on every run and every
machine, so a CI result never depends on which random shapes were drawn. Set
``HYPOTHESIS_PROFILE=explore`` to draw fresh random examples when hunting for new cases.

Designed gains and reference lines are stored in a fresh directory per test session
(``SUMO_PF_CACHE_DIR``, inherited by the subprocesses tests start), never in the user's
cache: a stored design or line from an earlier run cannot stand in for the computation a
test means to exercise.
"""

import os
import tempfile

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

if "SUMO_PF_CACHE_DIR" not in os.environ:
    os.environ["SUMO_PF_CACHE_DIR"] = tempfile.mkdtemp(prefix="sumo_pf-test-cache-")
