"""Helpers of the property tests of certificate claims: matrices to and from
the certificate's number format, and the checks a re-sealed twin fails."""

from fractions import Fraction

import numpy as np

from lqverify.certificates import seal, verify


def to_hex(M):
    """A matrix as the certificate's rows of hexadecimal floats."""
    return [[float(x).hex() for x in row] for row in np.atleast_2d(M)]


def to_float(rows):
    """A certificate's rows (hexadecimal floats, integers or ``p/q``) as floats."""
    def num(x):
        if isinstance(x, str) and ("p" in x or x.lower().startswith(("0x", "-0x"))):
            return float.fromhex(x)
        return float(Fraction(x))

    return np.array([[num(x) for x in r] for r in rows])


def failed_checks(cert):
    """The names of the checks that ``cert``, re-sealed, fails."""
    return [c.name for c in verify(seal(cert)).failed_checks()]


def assert_checks_named(report):
    """Every check of ``report`` says what it checked: a unique identifier
    (the name other tools and the docs refer to) and the condition in words.
    A check without either cannot be audited, whatever its outcome."""
    names = [c.name for c in report.checks]
    assert all(isinstance(n, str) and n.isidentifier() for n in names), names
    assert len(set(names)) == len(names), names
    for c in report.checks:
        assert isinstance(c.description, str) and c.description.strip(), c.name
    return names
