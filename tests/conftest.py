"""Shared fixtures.  The paper's games come from ``lqverify.paper_case``;
tests never read ``../shared``."""

import os

import pytest

# Every definiteness decision the suite makes (every certificate it builds or
# verifies) is also made by the exact elimination; a disagreement raises.
os.environ.setdefault("LQVERIFY_DEFINITENESS_CROSS_CHECK", "1")

from lqverify import paper_case, solve_gare


@pytest.fixture(scope="session")
def case1():
    return paper_case(1)


@pytest.fixture(scope="session")
def case2():
    return paper_case(2)


@pytest.fixture(scope="session")
def sol1(case1):
    return solve_gare(case1)


@pytest.fixture(scope="session")
def sol2(case2):
    return solve_gare(case2)
