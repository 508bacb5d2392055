"""Hard certificates for the exact checker: soundness holes, crashes, and
inputs whose cost grows quickly (no pytest here; the table that runs them is
``tests/test_certificate_hard_cases.py``).

Every builder returns a sealed certificate dict (fingerprints computed by
:func:`lqverify.certificates.seal` with ``max_digits = 10**8``), the same
for every call with the same arguments: random entries come from
``random.Random(seed)`` and are exact (:class:`fractions.Fraction` or
integer matrices multiplied in FLINT), written as ``"p/q"`` strings or
integers.  Each docstring says why the claim is true or false, which is what
the expected exit status of the table rests on.

Row order of a *no-attenuation* witness ``Z`` (``docs/certificates.md``):
``x`` (``d``), ``v`` (``m2``), ``x+`` (``d``), ``Q`` (``d``), ``Ru`` (``m1``).
"""

from __future__ import annotations

import json
import math
import random
from fractions import Fraction
from pathlib import Path
from typing import Any

import flint

from lqverify.certificates import CheckerLimits, seal

__all__ = [
    "WIDE",
    "write",
    "zero_weight_channel",
    "rv_zero_c_zero",
    "gamma_star_pair",
    "hex_exponent",
    "singular_q_no_attenuation",
    "singular_ru_no_attenuation",
    "big_rational_stabilizing",
    "singular_psd_nash",
    "diagonal_stabilizing",
]

#: The limits the builders seal with (numbers longer than the checker's
#: default ``max_digits`` may be built; none of the hard cases needs it).
WIDE = CheckerLimits(max_digits=10**8)

Number = int | str
Rows = list[list[Number]]


# ---------------------------------------------------------------- helpers


def _num(x: Fraction | int) -> Number:
    """An exact rational as a JSON integer or a reduced ``"p/q"`` string."""
    x = Fraction(x)
    return x.numerator if x.denominator == 1 else f"{x.numerator}/{x.denominator}"


def _zeros(r: int, c: int) -> Rows:
    return [[0] * c for _ in range(r)]


def _identity(n: int) -> Rows:
    rows = _zeros(n, n)
    for i in range(n):
        rows[i][i] = 1
    return rows


def _outer_sum(n: int, vectors: list[dict[int, int]]) -> Rows:
    """``sum_v v v^T`` for sparse integer vectors ``{index: value}``."""
    rows = _zeros(n, n)
    for v in vectors:
        for i, a in v.items():
            for j, b in v.items():
                rows[i][j] += a * b
    return rows


def _cert(claim: str, game: dict, parameters: dict, witness: dict, statement: str, *,
          twin: dict | None = None) -> dict:
    """A certificate sealed by :func:`seal` with :data:`WIDE`.

    ``twin`` (optional) holds some of ``game``, ``parameters``, ``witness``
    again with every number of the same value in a type that ``seal``
    canonicalizes faster (a float, ``Fraction`` or ``fmpq`` instead of an
    integer or a ``"p/q"`` string): the fingerprints hash canonical values,
    so they are the same, and sealing 16 million entries takes seconds
    instead of tens of seconds.  The twin is sealed without the parse that
    ``seal`` does by default (the tables run the checker on the file
    anyway); the certificate returned has the given fields.
    """
    body = {
        "format": "lqverify-certificate", "version": 1, "claim": claim,
        "statement": statement, "game": game, "parameters": parameters, "witness": witness,
        "producer": {"name": "tests/certificate_hard_cases.py"},
    }
    if twin is None:
        return seal(body, limits=WIDE)
    sealed = seal({**body, **twin}, limits=WIDE, validate=False)
    return {**sealed, "game": game, "parameters": parameters, "witness": witness}


def _game(A, B, C, Q, Ru, Rv, Sigma0) -> dict:
    return {"A": A, "B": B, "C": C, "Q": Q, "Ru": Ru, "Rv": Rv, "Sigma0": Sigma0}


def _game1() -> dict:
    """``d = m1 = m2 = 1``: ``A = 0``, ``B = C = Q = Ru = Rv = Sigma0 = 1``."""
    return _game([[0]], [[1]], [[1]], [[1]], [[1]], [[1]], [[1]])


class _Rationals:
    """Random non-zero rationals ``p/q`` in lowest terms with ``|p/q| < bound``
    and ``q`` an odd ``digits``-digit integer never drawn before (so no two
    values drawn by one instance are equal)."""

    def __init__(self, seed: int, digits: int):
        self.rng = random.Random(seed)
        self.lo, self.hi = 10 ** (digits - 1), 10**digits - 1
        self.used: set[int] = set()

    def __call__(self, bound: Fraction) -> Fraction:
        rng = self.rng
        while True:
            q = rng.randint(self.lo, self.hi) | 1
            if q in self.used:
                continue
            top = (q * bound.numerator - 1) // bound.denominator  # largest p with p/q < bound
            p = rng.randint(-top, top)
            if p != 0 and math.gcd(p, q) == 1:
                self.used.add(q)
                return Fraction(p, q)

    def matrix(self, r: int, c: int, bound: Fraction) -> list[list[Fraction]]:
        """An ``r x c`` matrix of fresh draws."""
        return [[self(bound) for _ in range(c)] for _ in range(r)]

    def symmetric(self, n: int, bound: Fraction, diagonal: Fraction = Fraction(0)) -> list[list[Fraction]]:
        """``diagonal * I + E``, ``E`` exactly symmetric with fresh draws on
        and above the diagonal (each mirrored below it)."""
        rows = [[Fraction(0)] * n for _ in range(n)]
        for i in range(n):
            for j in range(i, n):
                rows[i][j] = rows[j][i] = self(bound)
            rows[i][i] += diagonal
        return rows


def _rows(M: list[list[Fraction]]) -> Rows:
    return [[_num(x) for x in row] for row in M]


def _fmpq_rows(M: flint.fmpq_mat) -> Rows:
    """The entries of an ``fmpq_mat`` as integers or reduced ``"p/q"`` strings
    (FLINT's conversion: fast, no int-to-str digit limit)."""
    c = M.ncols()
    flat = [int(x.p) if x.q == 1 and abs(x.p) < 2**63 else str(x) for x in M.entries()]
    return [flat[i:i + c] for i in range(0, len(flat), c)]


def write(cert: dict, path: str | Path) -> Path:
    """Write a certificate as compact JSON.

    The builders' certificates hold only integers, strings and floats, so
    :func:`json.dumps` writes them exactly; ``dumps_certificate`` would parse
    the whole certificate once more and indent it (both costly for the large
    cases).

    Parameters
    ----------
    cert : dict
        A sealed certificate from one of the builders.
    path : str or Path
        The file to write.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.write_text(json.dumps(cert, separators=(",", ":"), allow_nan=False) + "\n")
    return path


# ---------------------------------------------------------------- no-attenuation: soundness


def zero_weight_channel(gamma: int = 1000) -> dict:
    """*no-attenuation* on Case 1 with a second, unweighted disturbance.

    The paper's Case 1 game (``d = 3``, ``m1 = 1``) with a zero column
    appended to ``C`` (``m2 = 2``) and ``Rv0 = diag(Rv, 0)``, at ``gamma``
    (default 1000, far above Case 1's optimal attenuation).  Witness
    ``Z = e_k e_k^T`` of order ``3d + m2 + m1 = 12`` with ``k = d + 1 = 4``,
    the row of the new disturbance.

    **False claim, accepted today.**  ``Z`` passes every check: it is PSD
    with trace 1, its ``x``, ``x+``, ``Q`` and ``Ru`` blocks vanish (both
    adjoint equalities hold) and ``tr(Z F0) = -gamma^2 (Rv0)_{22} =
    -gamma^2 * 0 = 0 >= 0``.  But the new channel enters nothing
    (its column of ``C`` is zero) and costs nothing, so the game attenuates
    as Case 1 does: ``K`` from Case 1's Riccati solution achieves ``gamma``.
    The flaw: with ``Rv0`` singular, the row ``v_2`` of the synthesis LMI
    ``F_gamma`` is identically zero, so ``F_gamma < 0`` is infeasible for a
    trivial reason that says nothing about attenuation.  A sound checker
    requires ``Rv0 > 0`` (``game_Rv_pd``) and exits 1.

    Parameters
    ----------
    gamma : int, default 1000
        The attenuation level claimed impossible.

    Returns
    -------
    dict
        The sealed certificate.
    """
    from lqverify import paper_case

    g = paper_case(1)
    d, m1 = g.A.shape[0], g.B.shape[1]
    C = [row + [0.0] for row in g.C.tolist()]
    Rv0 = [[float(g.Rv[0, 0]), 0], [0, 0]]
    m2 = 2
    n = 3 * d + m2 + m1
    k = d + 1
    Z = _outer_sum(n, [{k: 1}])
    game = _game(g.A.tolist(), g.B.tolist(), C, g.Q.tolist(), g.Ru.tolist(), Rv0, g.Sigma0.tolist())
    return _cert("no-attenuation", game, {"gamma": gamma}, {"Z": Z},
                 "hard case: Case 1 with an unweighted, unused second disturbance (a false claim)")


def rv_zero_c_zero(gamma: int = 1000) -> dict:
    """*no-attenuation* on a scalar game whose disturbance does nothing.

    ``d = m1 = m2 = 1``, ``A = 0``, ``B = 1``, ``C = 0``, ``Q = Ru = 1``,
    ``Rv = 0``, ``Sigma0 = 1``, at ``gamma`` (default 1000); ``Z = e_1 e_1^T``
    (order 5; index 1 is the ``v`` row).

    **False claim, accepted today.**  The disturbance enters nothing, so
    ``K = 0`` gives ``x+ = 0`` and ``sum x'Qx = x0^2``: attenuation holds for
    every ``gamma`` (with ``x0 = 0`` nothing is ever paid).  ``Z`` passes every
    check: ``tr(Z F0) = -gamma^2 * Rv * 1 = 0``.  As in
    :func:`zero_weight_channel`, the ``v`` row of ``F_gamma`` is zero because
    ``Rv0 = 0``; a sound checker requires ``Rv0 > 0`` and exits 1.

    Parameters
    ----------
    gamma : int, default 1000
        The attenuation level claimed impossible.

    Returns
    -------
    dict
        The sealed certificate.
    """
    game = _game([[0]], [[1]], [[0]], [[1]], [[1]], [[0]], [[1]])
    return _cert("no-attenuation", game, {"gamma": gamma}, {"Z": _outer_sum(5, [{1: 1}])},
                 "hard case: Rv = 0 and C = 0 (a false claim)")


def gamma_star_pair() -> dict[str, dict]:
    """Both sides of ``gamma* = 1`` on the scalar game ``A = 0``,
    ``B = C = Q = Ru = Rv = Sigma0 = 1``, and their false neighbours.

    With ``u = -k x``: ``x+ = -k x + v``; the bounded-real LMI of the
    attenuation claim with ``P = p`` is ``[[k^2 p - p + 1 + k^2, -k p],
    [-k p, p - gamma^2]] <= 0``.  At ``k = 0``, ``p = 1``, ``gamma = 1`` it
    is the zero matrix; ``gamma < 1`` forces ``p < 1`` and then
    ``1 - p + k^2 (1 + p) > 0``: the optimal static attenuation is exactly
    ``gamma* = 1`` (``k = 0``).

    The four certificates, by key:

    ``attenuation``
        ``K = 0``, ``gamma = 1``, ``P = 1``: the LMI is ``0 <= 0``, valid.
    ``no_attenuation``
        ``gamma = 1``, ``Z = (e0 + e3)(e0 + e3)^T + (e1 + e2)(e1 + e2)^T``
        (rows ``x, v, x+, Q, Ru``).  ``Z >= 0``, ``tr Z = 4``;
        ``-Z11 - Z33 + 2 Z13 A + 2 Z14 = -1 - 1 + 0 + 2 = 0``;
        ``Z15 - Z13 B = 0``; ``tr(Z F0) = -gamma^2 + 2 - 1 - 0 = 1 - gamma^2``,
        which is ``0 >= 0``: valid (no *strict* attenuation at ``gamma* = 1``,
        consistent with the attenuation certificate, which is not strict).
    ``no_attenuation_above``
        The same ``Z`` at ``gamma = 1001/1000``: ``tr(Z F0) < 0``, the check
        ``sign`` fails (and the claim is false: ``gamma > gamma*``).
    ``attenuation_below``
        ``K = 0``, ``P = 1`` at ``gamma = 999/1000``: the LMI has
        ``p - gamma^2 > 0``, ``bounded_real_lmi`` fails (and the claim is
        false: ``gamma < gamma*``).

    Returns
    -------
    dict of str to dict
        The four sealed certificates.
    """
    Z = _outer_sum(5, [{0: 1, 3: 1}, {1: 1, 2: 1}])

    def att(gamma: Number) -> dict:
        return _cert("attenuation", _game1(), {"K": [[0]], "gamma": gamma}, {"P": [[1]]},
                     f"hard case: attenuation at gamma = {gamma} (gamma* = 1)")

    def noatt(gamma: Number) -> dict:
        return _cert("no-attenuation", _game1(), {"gamma": gamma}, {"Z": Z},
                     f"hard case: no attenuation at gamma = {gamma} (gamma* = 1)")

    return {
        "attenuation": att(1),
        "no_attenuation": noatt(1),
        "no_attenuation_above": noatt("1001/1000"),
        "attenuation_below": att("999/1000"),
    }


# ---------------------------------------------------------------- numbers


def hex_exponent(zeros: int = 5000, exponent: str = "+1") -> dict:
    """A *stabilizing* certificate whose one witness entry is a hex float
    with ``zeros`` leading zeros in its exponent.

    The game of ``d = m1 = m2 = 1`` with ``A = 0`` and ``K = L = 0``
    (``stabilizing_x`` of ``tests/test_certificate_limits.py``): the checks
    are ``X > 0`` and ``X - 0 X 0 = X > 0``, so the claim is true iff
    ``X > 0``.  ``X`` is the string ``"0x1p" + sign + "0" * zeros + digits``
    for ``exponent = sign + digits``.

    * ``"+1"`` (default): ``X = 2``, valid (exit 0).
    * ``"-1"``: ``X = 1/2``, valid (exit 0).
    * ``"+2000"`` (any power outside ``[-1074, 1023]``): beyond the binary64
      range, which a hex number must lie in: malformed (exit 2).  The
      certificate is then sealed for ``X = 1`` (no fingerprint can be
      computed for a text that is not a number), so the number itself must
      be what is rejected; were it read, the stale fingerprint would be
      exit 2 as well.

    Parameters
    ----------
    zeros : int, default 5000
        Leading zeros of the exponent.
    exponent : str, default "+1"
        Sign and significant digits of the exponent.

    Returns
    -------
    dict
        The sealed certificate, with the hex text as the entry of ``X``.
    """
    sign, digits = exponent[0], exponent[1:]
    text = f"0x1p{sign}{'0' * zeros}{digits}"
    statement = f"hard case: X = 0x1p{sign}<{zeros} zeros>{digits}"
    parameters = {"K": [[0]], "L": [[0]]}
    if -1074 <= int(exponent) <= 1023:
        return _cert("stabilizing", _game1(), parameters, {"X": [[text]]}, statement)
    cert = _cert("stabilizing", _game1(), parameters, {"X": [[1]]}, statement)
    cert["witness"] = {"X": [[text]]}
    return cert


# ---------------------------------------------------------------- no-attenuation: singular weights


def _singular_weight_no_attenuation(Q: Rows, Ru: Rows, which: str) -> dict:
    d, m1, m2 = 2, 1, 1
    game = _game(_zeros(2, 2), [[1], [0]], [[0], [1]], Q, Ru, [[1]], _identity(2))
    return _cert("no-attenuation", game, {"gamma": 1}, {"Z": _identity(3 * d + m2 + m1)},
                 f"hard case: singular {which} in a no-attenuation certificate")


def singular_q_no_attenuation() -> dict:
    """*no-attenuation* with a singular ``Q``: must fail, not crash.

    ``d = 2``, ``m1 = m2 = 1``: ``A = 0``, ``B = e_0``, ``C = e_1``,
    ``Q = diag(1, 0)``, ``Ru = Rv = 1``, ``Sigma0 = I``, ``gamma = 1``;
    ``Z = I_8``.

    **Not a valid certificate**: ``game_Q_pd`` fails (the synthesis LMI
    uses ``Q^-1``), and ``adjoint_X_zero`` too (``-Z11 - Z33 = -2 I``).
    Today the checker then evaluates ``Q^-1`` anyway and ends in an
    internal error (exit 3); it must report the failed checks (exit 1).

    Returns
    -------
    dict
        The sealed certificate.
    """
    return _singular_weight_no_attenuation([[1, 0], [0, 0]], [[1]], "Q")


def singular_ru_no_attenuation() -> dict:
    """*no-attenuation* with ``Ru = 0``: must fail, not crash.

    As :func:`singular_q_no_attenuation` with ``Q = I`` and ``Ru = 0``:
    ``game_Ru_pd`` and ``adjoint_X_zero`` fail; today ``Ru^-1`` is formed
    anyway (exit 3); it must be exit 1.

    Returns
    -------
    dict
        The sealed certificate.
    """
    return _singular_weight_no_attenuation(_identity(2), [[0]], "Ru")


# ---------------------------------------------------------------- long denominators


def big_rational_stabilizing(n: int, digits: int = 40, seed: int = 0, valid: bool = True) -> dict:
    """*stabilizing* with ``d = m1 = m2 = n`` and every entry a distinct
    rational with a ``digits``-digit denominator.

    ``A = A0 + S`` (``A0 = 0``, or ``(3/2) I`` when not ``valid``) with
    ``|S_ij| < 1/(2n)``; ``B``, ``C`` with entries in ``(-1, 1)``;
    ``K = L = 0`` (``n x n``); ``X = I + E``, ``Q = I + E_Q``,
    ``Sigma0 = I + E_S``, ``Ru = I + E_u``, ``Rv = I + E_v`` with each ``E``
    exactly symmetric, ``|E_ij| < 1/(4n)``.  Every entry off ``K``, ``L``
    is a fresh draw: odd, pairwise different ``digits``-digit denominators,
    so the common denominator of ``X - A X A^T`` has hundreds of thousands
    of digits at ``n = 40``.  (``Q``, ``Ru``, ``Rv``, ``Sigma0`` and ``B``,
    ``C`` play no part in the checks; they make the file the size of a real
    multiprecision certificate.)

    **Valid** (``valid=True``): ``||E||_2 <= ||E||_F < n / (4n) = 1/4``, so
    ``X >= (3/4) I > 0`` and ``||X||_2 < 5/4``; ``||A||_2 <= ||A||_F < 1/2``,
    so ``X - A X A^T >= (3/4 - (1/4)(5/4)) I = (7/16) I > 0``.  Both checks
    hold: exit 0.

    **False** (``valid=False``): every eigenvalue of ``A = (3/2) I + S`` has
    modulus ``> 3/2 - ||S||_2 > 1``, so ``A`` is not stable and, by Stein's
    theorem, ``X - A X A^T > 0`` cannot hold with ``X > 0`` (indeed its
    diagonal is about ``1 - 9/4 < 0``): ``stein_X`` fails, exit 1.

    Parameters
    ----------
    n : int
        ``d = m1 = m2``.
    digits : int, default 40
        Digits of every denominator.
    seed : int, default 0
        Seed of the draws.
    valid : bool, default True
        Build the true claim, or the false one.

    Returns
    -------
    dict
        The sealed certificate (about 1.1 MB of JSON at ``n = 40``, 2.4 MB
        at ``n = 60``).
    """
    draw = _Rationals(seed, digits)
    small_a, small_e, unit = Fraction(1, 2 * n), Fraction(1, 4 * n), Fraction(1)
    A = draw.matrix(n, n, small_a)
    if not valid:
        for i in range(n):
            A[i][i] += Fraction(3, 2)
    B, C = draw.matrix(n, n, unit), draw.matrix(n, n, unit)
    Q, Ru, Rv, Sigma0, X = (draw.symmetric(n, small_e, diagonal=unit) for _ in range(5))
    game = _game(_rows(A), _rows(B), _rows(C), _rows(Q), _rows(Ru), _rows(Rv), _rows(Sigma0))
    kind = "valid" if valid else "false: A = 3/2 I + small"
    return _cert("stabilizing", game, {"K": _zeros(n, n), "L": _zeros(n, n)}, {"X": _rows(X)},
                 f"hard case: n = {n}, {digits}-digit denominators ({kind})")


# ---------------------------------------------------------------- singular PSD matrices


def _dyadic_rows(M: flint.fmpq_mat) -> tuple[Rows, list[list[Any]]]:
    """The rows of a matrix with a power-of-two common denominator, as
    integers and reduced ``"p/q"`` strings, and as the same values in floats
    (``Fraction`` where a value is not a binary64 number) for :func:`_cert`'s
    twin.  One conversion per distinct value: fast for ``600 x 600``."""
    N, den = M.numer_denom()
    den = int(den)
    m = den.bit_length() - 1
    if den != 1 << m:
        raise ValueError("the common denominator is not a power of two")
    ints = [int(x) for x in N.entries()]
    text: dict[int, Number] = {}
    fast: dict[int, Any] = {}
    for v in set(ints):
        if v == 0:
            text[v], fast[v] = 0, 0.0
            continue
        tz = min((v & -v).bit_length() - 1, m)
        p, q = v >> tz, den >> tz
        text[v] = p if q == 1 else f"{p}/{q}"
        f = v / den  # correctly rounded
        fast[v] = f if Fraction(f) == Fraction(p, q) else Fraction(p, q)
    c = M.ncols()
    t = [text[v] for v in ints]
    f = [fast[v] for v in ints]
    return ([t[i:i + c] for i in range(0, len(t), c)], [f[i:i + c] for i in range(0, len(f), c)])


def _factor(rng: random.Random, draw: _Rationals | None, n: int, r: int) -> flint.fmpq_mat:
    """An ``n x r`` matrix with entries in ``(-1, 1)``: fresh draws of
    ``draw``, or ``h / 8`` with integers ``|h| <= 7`` when ``draw`` is None."""
    if draw is not None:
        return flint.fmpq_mat(n, r, [flint.fmpq(x.numerator, x.denominator)
                                     for x in (draw(Fraction(1)) for _ in range(n * r))])
    ints = flint.fmpz_mat(n, r, [rng.randint(-7, 7) for _ in range(n * r)])
    return flint.fmpq_mat(ints) / 8


def singular_psd_nash(n: int, big_denominators: bool = True, rank: int | None = None,
                      seed: int = 0, valid: bool = True, rational_factor: bool = False,
                      tiny: bool = False) -> dict:
    """A *nash* certificate whose PSD checks are all on singular matrices.

    The game ``A = 0`` (``n x n``), ``B = C = 0`` (``n x 1``), ``Q = I_n``,
    ``Ru = Rv = 1``, ``Sigma0 = D G G^T D``; ``K = L = 0`` (``1 x n``);
    ``P_lower = I - S``, ``P_upper = I + S`` with ``S = D H H^T D / 2^k``,
    ``2^k >= 2 n r``.  ``G``, ``H`` are ``n x r`` (``r = rank``, default
    ``n // 2``) with entries integers over 8 in ``(-1, 1)``, row ``n - 1`` of
    ``G`` a copy of row 0; ``D`` is diagonal: ``I`` (dyadic entries), or with
    ``big_denominators`` distinct rationals in ``(1/2, 1)`` with 40-digit
    denominators, so that every entry of the matrices is a rational with a
    denominator of about 80 digits, distinct from entry to entry (a
    congruence of a dyadic matrix: singular PSD with large denominators).
    With ``rational_factor`` (and ``big_denominators``), instead ``D = I``
    and the entries of ``G`` and ``H`` themselves are distinct 40-digit
    rationals: the products' entries then have some ``80 r`` digits (a
    ``15 MB`` file at ``n = 40``).  So ``||S||_2 <= ||H||_F^2 / 2^k <
    n r / (2 n r) = 1/2``.  The products are exact (FLINT).

    With ``A_L = A_K = 0`` and ``B = C = 0`` the checker's ``_m_lower`` and
    ``_m_upper`` are ``[[Q - P_lower, 0], [0, Ru]] = diag(S, 1)`` and
    ``[[Q - P_upper, 0], [0, -Rv]] = diag(-S, -1)``.

    **Valid** (``valid=True``): ``game_Ru_psd`` (``1``);
    ``game_Sigma0_psd`` (``G G^T``, rank ``r < n``); ``L_in_Omega_underline``
    (``Q = I``); ``lower_lmi`` (``diag(S, 1)``, rank ``r + 1``);
    ``P_upper_psd`` (``I + S >= I``); ``upper_lmi`` (``diag(-S, -1) <= 0``,
    singular); ``eps = tr(2 S G G^T) = 2 ||H^T G||_F^2 / 2^k >= 0``.  Every
    PSD test but ``P_upper_psd`` is of a singular matrix, which no rounding
    bound decides: the exact elimination must.  Exit 0.

    **False** (``valid=False``): ``Sigma0 = D G G^T D - t e_0 e_0^T`` with
    a small ``t > 0`` (``10^-30``; when dyadic ``2^-30``, or ``2^-100`` with
    ``tiny``: below what a floating-point factorization resolves), its
    diagonal still positive.  For ``z = e_0 - e_{n-1}``, ``G^T z = 0`` (the rows are
    equal), so with ``D = I`` ``z^T Sigma0 z = -t < 0`` (with ``D``, take
    ``D^-1 z``): ``game_Sigma0_psd`` fails, exit 1.

    Parameters
    ----------
    n : int
        ``d``; ``m1 = m2 = 1``.
    big_denominators : bool, default True
        40-digit denominators in ``G`` and ``H``, or dyadic entries.
    rank : int or None, default None
        ``r`` (``None``: ``n // 2``).
    seed : int, default 0
        Seed of the draws.
    valid : bool, default True
        Build the true claim, or the false one.

    Returns
    -------
    dict
        The sealed certificate.

    Raises
    ------
    ValueError
        ``rank`` is not in ``[1, n)``.
    """
    r = n // 2 if rank is None else rank
    if not 1 <= r < n:
        raise ValueError(f"rank must be in [1, n); got {r} for n = {n}")
    rng = random.Random(seed)
    draw = _Rationals(seed, 40) if big_denominators and rational_factor else None
    G, H = _factor(rng, draw, n, r), _factor(rng, draw, n, r)
    for j in range(r):
        G[n - 1, j] = G[0, j]
    k = (2 * n * r - 1).bit_length()  # 2^k >= 2 n r
    S = H * H.transpose() / (2**k)
    Sigma0 = G * G.transpose()
    if big_denominators and not rational_factor:
        scale = _Rationals(seed + 1, 40)
        d = [(1 + abs(flint.fmpq(x.numerator, x.denominator))) / 2      # in (1/2, 1)
             for x in (scale(Fraction(1)) for _ in range(n))]
        D = flint.fmpq_mat(n, n)
        for i in range(n):
            D[i, i] = d[i]
        S, Sigma0 = D * S * D, D * Sigma0 * D
    if not valid:
        t = flint.fmpq(1, 10**30) if big_denominators else flint.fmpq(1, 2 ** (100 if tiny else 30))
        assert Sigma0[0, 0] > t
        Sigma0[0, 0] -= t
    I = flint.fmpq_mat(n, n)
    for i in range(n):
        I[i, i] = 1
    game = _game(_zeros(n, n), _zeros(n, 1), _zeros(n, 1), _identity(n), [[1]], [[1]], None)
    parameters = {"K": _zeros(1, n), "L": _zeros(1, n)}
    kind = ("40-digit factor" if rational_factor else "40-digit congruence") if big_denominators else "dyadic"
    statement = f"hard case: singular PSD checks, n = {n}, rank {r} ({kind}; {'valid' if valid else 'false'})"
    if big_denominators:
        game["Sigma0"] = _fmpq_rows(Sigma0)
        witness = {"P_lower": _fmpq_rows(I - S), "P_upper": _fmpq_rows(I + S)}
        return _cert("nash", game, parameters, witness, statement)
    (game["Sigma0"], Sigma0_fast), (Pl, Pl_fast), (Pu, Pu_fast) = map(_dyadic_rows, (Sigma0, I - S, I + S))
    zeros = [[0.0] * n for _ in range(n)]
    eye = [[float(x) for x in row] for row in _identity(n)]
    twin = {
        "game": {**game, "A": zeros, "Q": eye, "Sigma0": Sigma0_fast},
        "witness": {"P_lower": Pl_fast, "P_upper": Pu_fast},
    }
    return _cert("nash", game, parameters, {"P_lower": Pl, "P_upper": Pu}, statement, twin=twin)


# ---------------------------------------------------------------- size


def diagonal_stabilizing(n: int = 2000, wide: bool = False) -> dict:
    """*stabilizing* at the largest default dimension, every matrix diagonal.

    ``d = n`` (default 2000 = the default ``max_dim``), ``m1 = m2 = 1``:
    ``A = (1/2) I``, ``B = C = e_0``, ``K = L = 0`` (``1 x n``),
    ``Q = Sigma0 = X = I``, ``Ru = Rv = 1``, written as integers and
    ``"1/2"`` (about 32 MB: four ``n x n`` matrices of one-digit entries;
    with ``B = C = I`` the ten square matrices would exceed the default
    ``max_bytes``).

    **Valid**: ``X = I > 0`` and ``X - A X A^T = (3/4) I > 0``; both are
    diagonal, so the diagonal decides them.  Exit 0.  The cost is in
    parsing 16 million entries and forming ``A X A^T`` (two products of
    ``2000 x 2000`` rational matrices) exactly.

    Parameters
    ----------
    n : int, default 2000
        ``d``.
    wide : bool, default False
        Also ``m1 = n``: ``B = Ru = I`` and ``K = 0`` square (56 MB, the
        most square matrices of one-digit entries the byte limit admits).

    Returns
    -------
    dict
        The sealed certificate.
    """
    def diagonal(value: Number, fast: float) -> tuple[Rows, list[list[float]]]:
        rows, twin = _zeros(n, n), [[0.0] * n for _ in range(n)]
        for i in range(n):
            rows[i][i], twin[i][i] = value, fast
        return rows, twin

    (A, A_fast), (I, I_fast) = diagonal("1/2", 0.5), diagonal(1, 1.0)
    e0 = _zeros(n, 1)
    e0[0][0] = 1
    if wide:
        # m1 = n: B = Ru = I and K = 0 are n x n too (seven square matrices,
        # 56 MB: as many as the byte limit admits)
        K, K_fast = _zeros(n, n), [[0.0] * n for _ in range(n)]
        game = _game(A, I, e0, I, I, [[1]], I)
        twin = {"game": {**game, "A": A_fast, "B": I_fast, "Q": I_fast, "Ru": I_fast, "Sigma0": I_fast},
                "parameters": {"K": K_fast, "L": [[0.0] * n]}, "witness": {"X": I_fast}}
        return _cert("stabilizing", game, {"K": K, "L": _zeros(1, n)}, {"X": I},
                     f"hard case: diagonal, d = m1 = {n}", twin=twin)
    game = _game(A, e0, e0, I, [[1]], [[1]], I)
    twin = {"game": {**game, "A": A_fast, "Q": I_fast, "Sigma0": I_fast}, "witness": {"X": I_fast}}
    return _cert("stabilizing", game, {"K": _zeros(1, n), "L": _zeros(1, n)}, {"X": I},
                 f"hard case: diagonal, d = {n}", twin=twin)


def dense_stabilizing(n: int = 840, seed: int = 0) -> dict:
    """A *stabilizing* certificate of JSON floats at the byte limit: ``d = n``
    (``840``: a 63 MB file), ``m1 = m2 = 1``, ``A`` with ``||A||_2 < 1/2``
    (normal entries over ``4 sqrt(n)``, a bound that holds with
    overwhelming probability and is checked here in floats), ``K = L = 0``,
    ``X = I + E`` with ``||E||_2 < 1/4`` (symmetric normal entries over
    ``20 sqrt(n)``), ``Q = Sigma0 = X``.  So ``X - A X A^T >= (3/4 - (5/4)(1/4)) I > 0``:
    the claim is true (exit 0); the checker proves it by the rounding-error
    bound on dense ``840 x 840`` matrices.  Numbers are binary64 values, read
    exactly."""
    import numpy as np

    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / (4 * np.sqrt(n))
    G = rng.standard_normal((n, n)) / (20 * np.sqrt(n))
    X = np.eye(n) + (G + G.T) / 2
    assert np.linalg.norm(A, 2) < 0.5 and np.linalg.norm(X - np.eye(n), 2) < 0.25
    game = _game(A.tolist(), [[0.0]] * n, [[0.0]] * n, X.tolist(), [[1.0]], [[1.0]], X.tolist())
    return _cert("stabilizing", game, {"K": [[0.0] * n], "L": [[0.0] * n]}, {"X": X.tolist()},
                 f"hard case: dense binary64 stabilizing at the byte limit, n = {n}")
