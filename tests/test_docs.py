"""Public functions document their parameters (the README's example is a doctest:
tests/test_readme.py)."""

import inspect
import re
from pathlib import Path

import pytest
from hypothesis import Phase, settings

import lqverify
from lqverify import (algorithms, engineer_games, game, generators, gradcheck, plots, policy,
                      projections, reproduce, riccati)
from lqverify.algorithms import inner, nested, simultaneous

ROOT = Path(__file__).resolve().parents[1]


PUBLIC_MODULES = [game, policy, riccati, generators, engineer_games, gradcheck, projections, algorithms,
                  inner, nested, simultaneous, plots, reproduce]


def _public_functions():
    for mod in PUBLIC_MODULES:
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj


@pytest.mark.parametrize("qualname, func", list(_public_functions()),
                         ids=[q for q, _ in _public_functions()])
def test_public_functions_have_docstrings(qualname, func):
    doc = inspect.getdoc(func)
    assert doc and len(doc) > 20, f"{qualname} has no docstring"


def test_version_is_exposed():
    assert re.fullmatch(r"\d+\.\d+\.\d+", lqverify.__version__)


def test_strategies_doc_example_runs():
    text = (ROOT / "docs" / "strategies.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/strategies.md has no Python example"
    exec(compile(blocks[0], "docs/strategies.md", "exec"), {})


def test_strategies_doc_example_catches_a_wrong_gradient():
    """The doc's property test must be able to fail: with the sign of F flipped
    in the user's function it raises."""
    text = (ROOT / "docs" / "strategies.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    broken = code.replace("return 2 * F @ S", "return -2 * F @ S")
    assert broken != code
    # Without hypothesis' shrink and explain phases (they only make the
    # failure report smaller, and took 40 s of the suite): the example's own
    # settings inherit the default profile's phases when the code is run.
    settings.register_profile("_before_doc_example", settings.default)
    settings.register_profile("_doc_example_no_shrink", settings.default,
                              phases=[Phase.explicit, Phase.reuse, Phase.generate])
    settings.load_profile("_doc_example_no_shrink")
    try:
        with pytest.raises(AssertionError):
            exec(compile(broken, "docs/strategies.md (broken)", "exec"), {})
    finally:
        settings.load_profile("_before_doc_example")
