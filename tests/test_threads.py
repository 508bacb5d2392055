"""BLAS thread limits reach every BLAS library (issue 27: a batch task's
certificate bytes depended on the worker count, because scipy's own OpenBLAS,
loaded by the task's first scipy.linalg import, was not limited)."""

import os
import subprocess
import sys

import pytest

_PROBE = """
import numpy
{enter}
    import scipy.linalg
    from threadpoolctl import threadpool_info
    print(max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"))
"""


def _threads_seen(enter: str) -> int:
    out = subprocess.run([sys.executable, "-c", _PROBE.format(enter=enter)], check=True,
                         capture_output=True, text=True, env={**os.environ,
                                                              "OPENBLAS_NUM_THREADS": "2"})
    return int(out.stdout.split()[-1])


def test_single_blas_thread_limits_scipy_blas_loaded_inside_the_block():
    assert _threads_seen("from lqverify._threads import single_blas_thread\n"
                         "with single_blas_thread():") == 1


def test_a_plain_limit_misses_a_library_loaded_later():
    """The broken twin: threadpoolctl's limit alone, as batch used it."""
    seen = _threads_seen("from threadpoolctl import threadpool_limits\n"
                         "with threadpool_limits(limits=1, user_api='blas'):")
    if seen == 1:
        pytest.skip("this BLAS build shares one library between numpy and scipy")
    assert seen > 1
