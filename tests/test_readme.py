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


def test_readme_says_which_extra_batch_and_report_need_after_make_reproduce():
    """After `make reproduce` (the core only), `batch` and `report` needed an
    extra that nothing mentioned (issue 27)."""
    text = README.read_text()
    first = text[:text.index("## Python in ten lines")]
    assert "make reproduce" in first and "'.[dask]'" in first and "'.[test]'" in first
    # and the commands themselves name the install line when it is missing
    from lqverify import batch, report

    src = Path(batch.__file__).read_text() + Path(report.__file__).read_text()
    assert "pip install 'lqverify[dask]'" in src and "pip install 'lqverify[test]'" in src
