"""Hypothesis settings for the property tests.

Profiles:

* ``ci`` (default): few examples and a generous deadline, so ``make test``
  stays within its budget on a 2-core machine;
* ``thorough``: many more examples, for runs on demand:
  ``HYPOTHESIS_PROFILE=thorough .venv/bin/python -m pytest property_tests``.

The example database lives in ``.hypothesis/`` at the project root (git
ignores it); failing examples are replayed from it first, and hypothesis
prints the seed and the minimal failing example on failure.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    max_examples=15,
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "thorough",
    max_examples=300,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
