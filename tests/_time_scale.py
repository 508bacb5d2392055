"""``LQVERIFY_TEST_TIME_SCALE``: the factor by which the few wall-clock limits
in the tests (issue 10's "under 10 s") stretch under instrumentation; ``make
mutation`` sets 10, since mutmut's tracing and a loaded machine slow every
test.  1 otherwise."""

import os

TIME_SCALE = float(os.environ.get("LQVERIFY_TEST_TIME_SCALE", "1"))
