"""Hypothesis settings for the property tests.

Profiles:

* ``ci`` (default): few examples and a generous deadline, so ``make test``
  stays within its budget on a 2-core machine;
* ``mutation``: ``ci`` without shrinking, for ``make mutation``;
* ``thorough``: many more examples, for runs on demand:
  ``HYPOTHESIS_PROFILE=thorough .venv/bin/python -m pytest property_tests``.

``ci`` is derandomized (every run draws the same examples), and hypothesis
then keeps no example database.  Under ``thorough`` the database lives in
``.hypothesis/examples/`` at the project root (git ignores it) and failing
examples are replayed from it first.  On a failure both print the minimal
failing example and a ``@reproduce_failure`` blob (``print_blob=True``).
"""

import os

# As in tests/conftest.py: every definiteness decision is made both ways.
os.environ.setdefault("LQVERIFY_DEFINITENESS_CROSS_CHECK", "1")

from hypothesis import HealthCheck, Phase, settings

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
# ``make mutation``: the ci profile's examples (derandomized, so a mutant is
# killed exactly when ci would fail on it) without shrinking, which only
# makes the failure report smaller and took minutes per killed mutant.
settings.register_profile(
    "mutation",
    parent=settings.get_profile("ci"),
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
