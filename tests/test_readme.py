"""The README's Python example runs and prints what it says (issue 27: its
comment said the residual is 7e-17 where it prints 1.3e-16)."""

import doctest
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_prints_what_it_shows():
    result = doctest.testfile(str(README), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8, result     # the example is a doctest, not a comment
    assert result.failed == 0, result
