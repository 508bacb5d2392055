r"""The independent certificate checker.

:func:`verify` reads a certificate (:mod:`lqverify.certificates.format`),
recomputes its fingerprints, and re-derives every claimed inequality in
exact rational arithmetic (:mod:`lqverify.certificates.exact`).  It trusts
nothing the producer computed except the witness matrices themselves, and it
imports neither numpy nor scipy nor cvxpy nor the rest of lqverify, so that
its trusted base is small: the standard library, FLINT, and this package.

Run it as ``python -m lqverify.certificates.checker CERT.json [--json]``, or
without the lqverify package on the path (no numpy at all) as
``python lqverify/certificates/checker.py CERT.json``.  Exit status: 0 the
certificate is valid, 1 a check fails (named on the last line), 2 the file
is malformed (:class:`~lqverify.certificates.format.CertificateFormatError`).

Notation: ``x+ = A x + B u + C v``, stage cost ``x'Qx + u'Ru u - v'Rv v``,
``u = -K x`` (minimizer), ``v = -L x`` (maximizer), ``Acl = A - B K - C L``,
``A_L = A - C L``, ``A_K = A - B K``, ``Q_L = Q - L'Rv L``,
``Q_K = Q + K'Ru K``, ``Q_KL = Q + K'Ru K - L'Rv L``.  Every definiteness
test is exact (:func:`~lqverify.certificates.exact.definiteness`) and every
witness matrix said to be symmetric must be exactly symmetric.  Why each
claim's checks imply its conclusion:

**stabilizing** (``X``).  Checks ``X > 0`` and ``X - Acl X Acl' > 0``.  If
``Acl' w = lambda w`` with ``w != 0``, then ``w*(X - Acl X Acl')w =
(1 - |lambda|^2) w*Xw > 0`` and ``w*Xw > 0`` force ``|lambda| < 1``, so
``rho(Acl) < 1`` (Stein's theorem).

**nash** (``P_lower``, ``P_upper``).  (a) ``Q_L > 0``; (b) ``M_lower =
[[A_L'Pl A_L - Pl + Q_L, A_L'Pl B], [B'Pl A_L, Ru + B'Pl B]] >= 0``; (c)
``Pu >= 0``; (d) ``M_upper = [[A_K'Pu A_K - Pu + Q_K, A_K'Pu C],
[C'Pu A_K, C'Pu C - Rv]] <= 0``; the game has ``Ru >= 0``, ``Sigma0 >= 0``.
Lower bound: ``[x;u]'M_lower[x;u] = V(A_L x + B u) - V(x) + x'Q_L x + u'Ru u``
with ``V = x'Pl x``, so along any input sequence of player 1 against
``v = -Lx`` the stage cost (which is ``>= 0``) satisfies ``c_t >= V(x_t) -
V(x_{t+1})``; a finite total cost forces ``sum x_t'Q_L x_t < inf``, hence
``x_t -> 0`` and ``V(x_t) -> 0``, so the cost is ``>= x_0'Pl x_0``.
Upper bound: likewise (d) gives ``c_t <= V(x_t) - V(x_{t+1})`` for
``V = x'Pu x`` along any input sequence of player 2 against ``u = -Kx``, so
every partial sum is ``<= x_0'Pu x_0 - V(x_T) <= x_0'Pu x_0`` by (c).
Taking expectations, with ``lower = tr(Pl Sigma0)`` and ``upper = tr(Pu
Sigma0)``: ``C(u, L) >= lower`` for every causal ``u``, ``C(K, v) <= upper``
for every causal ``v``, in particular ``lower <= C(K, L) <= upper``; so
with ``eps = upper - lower`` neither player gains more than ``eps`` by
deviating, and ``lower <= inf_u C(u,L) <= sup_v inf_u <= inf_u sup_v <=
sup_v C(K,v) <= upper``.  Also, ``C(K, L) < inf`` with stage cost
``x'(Q_L + K'Ru K)x``, ``Q_L > 0``, forces ``x_t -> 0``: the pair is
stabilizing.  The informational consequence ``Rv - C'Pu C > 0`` strengthens
the ``>= 0`` that (d) implies; it bounds ``Rv - C'P* C`` since ``P* <= Pu``.
With ``deviations = "stabilizing"`` (Assumption 1 (i) alone: ``Q_L`` may be
indefinite) check (a) is replaced by a Stein witness ``X`` of ``A - BK -
CL`` (as in *stabilizing*), and the lower bound covers the policies of
player 1 under which ``x_t -> 0`` against ``v = -Lx`` (every ``K'`` with
``(K', L)`` stabilizing, the paper's policy class): there ``V(x_T) -> 0``
directly, so every partial-sum bound passes to the limit; the upper bound is
unchanged (all causal ``v``).

**inner-bound** (``K, X, P_hat, P_L_lower, nash_L, P_star_lower``).  ``Q_L
> 0`` and ``Ru > 0`` make the inner problem an LQR with value ``x'P_L* x``
(``equ:Inner_Riccati``).  ``X`` proves ``Acl`` stable (as in
*stabilizing*), so ``P_{K,L}`` solves ``P = Acl'P Acl + Q_KL``
(``equ:P_KL_Sol``) and ``D = P_hat - P_{K,L}`` solves ``D - Acl'D Acl =
R >= 0`` (the checked residual), hence ``D = sum (Acl')^t R Acl^t >= 0``:
``P_hat >= P_{K,L} >= P_L*`` (``K`` is one admissible policy).  The lower
bound argument of *nash* (b) gives ``P_L_lower <= P_L*``, and for
``nash_L in Omega_underline`` it gives ``P_star_lower <= P_{nash_L}* <=
P*``, since ``x'P*x`` (the game value, ``equ:strong_duality``, under
Assumption 1) is at least what player 2 secures with any fixed ``nash_L``.
With the two checked orderings: ``Q_L <= P_L_lower <= P_L* <= P_hat <=
P_star_lower <= P*``.

**projection** (``L_hat``, ``Z = Y Y'``).  ``Omega = {L : Q - L'Rv L >=
zeta I}`` (``equ:def_Omega``) is ``{L : Phi(L) >= 0}`` with ``Phi(L) = [[Q -
zeta I, L'], [L, Rv^-1]]`` (Schur complement, ``Rv > 0``).  For the metric
``f(L) = tr(M (L - L~) S (L - L~)')`` (``M = I`` or ``W``, ``S = I`` or
``Sigma``, ``equ:def_proj_GD/_NG/_GN``) and any ``Z >= 0``, ``<Z, Phi(L)> >=
0`` on ``Omega``, so ``f* >= g(Z) = min_L f(L) - <Z, Phi(L)>``; the
minimizer is ``L = L~ + M^-1 Z21 S^-1``, giving ``g(Z) = -tr(M^-1 Z21 S^-1
Z21') - 2 tr(Z21'L~) - tr(Z11 (Q - zeta I)) - tr(Z22 Rv^-1)``.  ``f`` is
``||L - L~||^2`` in the norm ``||X||^2 = tr(M X S X')``, so with ``L* =
P_Omega(L~)`` the first-order optimality ``<grad f(L*), L - L*> >= 0`` on
the convex ``Omega`` (``lemma:convex_Omega``) gives ``f(L) - f* >= ||L -
L*||^2``; for ``L_hat in Omega``: ``||L_hat - L*||^2 <= f(L_hat) - g(Z) =
gap``.

**nonconvexity** (``G1, G2, X1, X2, Y, z``).  ``X_i`` prove ``A_i`` stable
(as in *stabilizing*).  If the midpoint closed loop ``A_m`` were stable, the
Stein equation ``Y - A_m Y A_m' = R`` with ``R > 0`` (checked) would have
the unique solution ``Y = sum A_m^t R (A_m')^t >= R > 0``, contradicting
``z'Yz < 0``; so ``rho(A_m) >= 1`` (indeed, by the discrete inertia theorem,
``A_m`` has no eigenvalue on the unit circle and as many outside it as ``Y``
has negative eigenvalues).  Two stabilizing gains with a non-stabilizing
midpoint: the set of stabilizing gains (within ``Omega_underline`` for form
L, where the checks also put ``G1, G2`` and their midpoint) is not convex,
and the cost, finite on it and infinite off it when ``Q_KL > 0``, is neither
convex in ``K`` nor concave in ``L`` (``lemma:nonconvex_nonconcave``).

**attenuation** (``K``, ``gamma``; ``P``).  With ``Rv = gamma^2 Rv0`` (``Rv0``
the certificate's ``Rv``) the checks are ``P >= 0``, ``Q > 0`` and the
nash claim's upper LMI ``M_upper(P, K) <= 0``.  For ``V = x'Px`` and ``u =
-Kx``: ``[x;v]'M_upper[x;v] = V(x+) - V(x) + x'Q_K x - gamma^2 v'Rv0 v <= 0``;
summing, ``sum x'Q_K x <= gamma^2 sum v'Rv0 v + V(x0)`` (``V >= 0``); with
``v = 0``, ``P - A_K'P A_K >= Q_K > 0`` makes ``P`` a Lyapunov matrix of
``A_K``: if ``A_K w = lambda w`` then ``(1 - |lambda|^2) w*Pw >= w*Q_K w >
0``, so ``|lambda| < 1``.  ``Rv0 > 0`` is checked so that the bound is an
H-infinity norm bound (every disturbance direction is weighted).

With a witness ``X`` (Stein: ``X > 0``, ``X - A_K X A_K' > 0``) the
stability of ``A_K`` is proven directly and ``Q >= 0`` suffices (a singular
``Q = C1'C1``, as in every H-infinity design).

**no-attenuation**, ``method = "conjugate-point"`` (``gamma``; ``horizon
N``, ``w``).  ``X_N = G^N(0)`` with the upper-value stage map ``G(X) = Q +
A'X (I + G X)^-1 A``, ``G = B Ru^-1 B' - gamma^-2 C Rv0^-1 C'``, computed by
doubling in ball arithmetic (:mod:`._hinf`), and ``w'(C'X_N C - gamma^2
Rv0) w > 0``.  If every stage ``j < N`` has ``gamma^2 Rv0 - C'X_j C > 0``,
``X_N`` is the ``N``-stage upper value (terminal cost 0) and, from ``x0 =
0``, player 2 answers any ``u_0`` with ``v_0 = s w``: the cost is at least
``u0'Ru u0 + (B u0 + s C w)'X_N (B u0 + s C w) - gamma^2 s^2 w'Rv0 w ->
inf``; afterwards ``v = 0`` and the stage costs are ``>= 0`` (``Q >= 0``).
If a stage ``j < N`` has ``gamma^2 Rv0 - C'X_j C`` indefinite, the same
argument at ``j`` applies; if it is singular and ``>= 0``, it is indefinite
at every ``gamma' < gamma`` (the iterates grow as ``gamma`` falls).  Either
way no causal controller achieves an attenuation below ``gamma``:
``gamma <= gamma*``, for static, dynamic and nonlinear controllers alike.

**norm-lower-bound** (``K``, ``gamma``, ``t``; ``v_re``, ``v_im``).  At
``z = ((1 - t^2) + 2ti) / (1 + t^2)``, ``|z| = 1``, ``x = (zI - A_K)^-1 C v``
is computed exactly in ``Q(i)`` and ``x^*(Q + K'Ru K) x >= gamma^2 v^*Rv0 v``
is checked: ``||T(z) Rv0^(-1/2)||`` is at least ``gamma`` there, so the
closed loop's H-infinity norm (the ``l2`` gain, when ``A_K`` is stable) is
at least ``gamma``.

**A cross weight** ``N`` (``game.N``, only in the three H-infinity claims
above): the stage cost is ``x'Qx + 2x'Nu + u'Ru u``; ``[[Q, N], [N', Ru]] >=
0`` replaces ``Q >= 0``; with ``u = -Kx`` the stage cost is ``x'(Q - NK -
K'N' + K'Ru K)x``, so ``Q - NK - K'N'`` replaces ``Q`` in the attenuation
LMI and the frequency gain; the conjugate point runs on ``A - B Ru^-1 N'``
and ``Q - N Ru^-1 N'``, formed exactly: ``u = u~ - Ru^-1 N'x`` is a causal
bijection of the controllers that keeps the state and the cost.

**no-attenuation** (``gamma``; ``Z``).  ``F(X, Y) = [[-X, 0, (AX-BY)', X, Y'],
[0, -gamma^2 Rv0, C', 0, 0], [AX-BY, C, -X, 0, 0], [X, 0, 0, -Q^-1, 0], [Y, 0,
0, 0, -Ru^-1]]`` is affine in ``(X, Y)``; ``F(X, Y) < 0`` is the strict
bounded-real lemma for ``u = -Kx`` (congruence by ``diag(X, I, I, I, I)``,
``X = P^-1``, ``Y = K X``, Schur complements of the last two rows).  The
checked equalities say ``tr(Z F(X, Y)) = tr(Z F0)`` for all ``(X, Y)``, and
``tr(Z F0) >= 0``; but ``tr(Z F) < 0`` for ``F < 0``, ``Z >= 0``, ``Z != 0``:
so ``F(X, Y) < 0`` has no solution, and no static state feedback achieves
an attenuation strictly below ``gamma`` (``gamma <= gamma*``).  The strict
bounded-real lemma is an equivalence only when ``Rv0 > 0`` (checked): a
disturbance direction ``v0`` with ``Rv0 v0 = 0`` and ``C v0 = 0`` would make
``F`` singular whatever the controller.  Where the same game has an
attenuation certificate at the same ``gamma``, ``gamma = gamma*``: the
attenuation claim is non-strict (``<= gamma``), this one strict.
"""

# Run as a plain script (``python path/to/checker.py``): load this directory
# as a standalone package so the relative imports below work without
# importing ``lqverify`` (whose ``__init__`` imports numpy and scipy).
if __name__ == "__main__" and not __package__:
    import importlib as _importlib
    import importlib.util as _importlib_util
    import os as _os
    import sys as _sys

    _here = _os.path.dirname(_os.path.abspath(__file__))
    if _sys.path and _os.path.abspath(_sys.path[0] or ".") == _here:
        del _sys.path[0]  # don't let the files here shadow top-level modules
    _name = "lqverify_certificates_standalone"
    _spec = _importlib_util.spec_from_file_location(
        _name, _os.path.join(_here, "__init__.py"), submodule_search_locations=[_here]
    )
    assert _spec is not None and _spec.loader is not None  # a .py file always has a source loader
    _package = _importlib_util.module_from_spec(_spec)
    _sys.modules[_name] = _package
    _spec.loader.exec_module(_package)
    raise SystemExit(_importlib.import_module(_name + ".checker").main())

# (No ``from __future__ import annotations``: it would have to precede the
# bootstrap above; Python >= 3.10 evaluates these annotations natively.)
import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from collections.abc import Mapping, Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, cast

from . import _hinf  # noqa: E402
from .exact import (  # noqa: E402
    Kind,
    Lazy,
    Method,
    asymmetry,
    block,
    definiteness,
    fmpq,
    fmpq_mat,
    identity,
    rational_str,
    sqrt_upper,
    to_float,
    trace,
    trace_product,
)
from .format import (  # noqa: E402
    DEFAULT_LIMITS,
    Certificate,
    CertificateFormatError,
    CertificateLimitError,
    CheckerLimits,
    _parse_and_drop,
)

__all__ = ["Check", "VerificationReport", "verify", "main"]


# ---------------------------------------------------------------- results


@dataclass(frozen=True)
class Check:
    """One exact check of a certificate.

    Attributes
    ----------
    name : str
        A stable identifier (``"X_pd"``, ``"lower_lmi"``).
    description : str
        The mathematical condition, in words and symbols.
    passed : bool
        Whether it holds exactly.
    margin_exact : str or None
        A reduced ``"p/q"`` margin.  For a definiteness test decided by the
        rounding-error bound (``method == "bound"``), a proven lower bound on
        the smallest eigenvalue (positive); by the exact elimination
        (``"ldl"``), the smallest LDL^T pivot (positive when a definite test
        passes, the offending pivot when it fails); by a diagonal entry
        (``"diagonal"``), that entry.  For a scalar inequality, its slack.
        ``None`` when not applicable.
    margin_float : float or None
        ``margin_exact`` rounded to a float.
    informational : bool
        Reported but not required for validity.
    detail : str
        Why it failed (or a note), one line.
    method : str
        For a definiteness test, what decided it (``"bound"``, ``"ldl"``,
        ``"diagonal"``, ``"none"``); empty for other checks.
    kind : str
        For a definiteness test, the property (``"pd"``, ``"psd"``,
        ``"nd"``, ``"nsd"``); empty for other checks.
    """

    name: str
    description: str
    passed: bool
    margin_exact: str | None = None
    margin_float: float | None = None
    informational: bool = False
    detail: str = ""
    method: str = ""
    kind: str = ""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of the fields (a float beyond the binary64
        range is ``None``: strict JSON has no infinity; the exact value is
        ``margin_exact``).

        Returns
        -------
        dict
            One key per attribute.
        """
        return {
            "name": self.name,
            "description": self.description,
            "passed": self.passed,
            "margin_exact": self.margin_exact,
            "margin_float": _json_float(self.margin_float),
            "informational": self.informational,
            "detail": self.detail,
            "method": self.method,
            "kind": self.kind,
        }


@dataclass(frozen=True)
class VerificationReport:
    """The outcome of :func:`verify`.

    A failing check is an outcome, not an exception: ``valid`` is False and
    :meth:`failed_checks` names it.

    Attributes
    ----------
    valid : bool
        All non-informational checks passed.
    claim : str
        The claim verified.
    statement : str
        The producer's statement, as written in the file (not checked).
    checks : tuple of Check
        Every check, in order.
    derived : dict
        Exact derived quantities as ``"p/q"`` strings, each with a
        ``<name>_float`` companion (e.g. ``lower``, ``upper``, ``eps`` for
        *nash*; ``gap`` and the rigorous upper bound ``eps_upper_float`` for
        *projection*).
    conclusion : str
        What the certificate proves, written by the checker from the claim;
        prefixed by ``NOT CERTIFIED`` when ``valid`` is False.
    game_sha256, content_sha256 : str
        The verified fingerprints.
    """

    valid: bool
    claim: str
    statement: str
    checks: tuple[Check, ...]
    derived: Mapping[str, Any]
    conclusion: str
    game_sha256: str = ""
    content_sha256: str = ""

    def failed_checks(self) -> tuple[Check, ...]:
        """The non-informational checks that failed.

        Returns
        -------
        tuple of Check
            In the order of :attr:`checks`; empty when ``valid``.
        """
        return tuple(c for c in self.checks if not c.passed and not c.informational)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (what ``--json`` prints).

        Returns
        -------
        dict
            The attributes, the checks as :meth:`Check.to_dict`, the names
            of the failed checks, and non-finite derived floats as ``None``.
        """
        return {
            "valid": self.valid,
            "claim": self.claim,
            "statement": self.statement,
            "conclusion": self.conclusion,
            "checks": [c.to_dict() for c in self.checks],
            "failed_checks": [c.name for c in self.failed_checks()],
            "derived": {k: _json_float(v) if isinstance(v, float) else v
                        for k, v in self.derived.items()},
            "game_sha256": self.game_sha256,
            "content_sha256": self.content_sha256,
        }

    def format_text(self) -> str:
        """A human-readable report; the last line is the verdict.

        Returns
        -------
        str
            The claim, the statement (control characters escaped), one line
            per check with its margin, the derived quantities, the
            conclusion and ``VALID: ...`` or ``INVALID: ...``.
        """
        lines = [
            f"claim: {self.claim}",
            f"statement (from the producer, not checked): {_printable(self.statement)}",
            "checks:",
        ]
        width = max((len(c.name) for c in self.checks), default=0)
        for c in self.checks:
            tag = (("PASS" if c.passed else "FAIL") if not c.informational
                   else ("info" if c.passed else "INFO"))
            margin = ""
            if c.margin_float is not None:
                margin = _margin_text(c)
                if c.margin_exact is not None and "/" in c.margin_exact and len(c.margin_exact) <= 40:
                    margin += f" (= {c.margin_exact})"
            note = " (informational, not required)" if c.informational else ""
            line = f"  {tag} {c.name:<{width}}  {c.description}{note}{margin}"
            if c.detail and not c.passed:
                line += f"  [{c.detail}]"
            lines.append(line)
        floats = {k: v for k, v in self.derived.items() if not k.endswith("_float")}
        if self.derived:
            lines.append("derived:")
            for key, value in self.derived.items():
                if key.endswith("_float") and key[: -len("_float")] in floats:
                    continue
                if key in floats and f"{key}_float" in self.derived:
                    shown = f"{self.derived[key + '_float']:.12g}"
                    if len(str(value)) <= 60:
                        shown += f" (exactly {value})"
                    lines.append(f"  {key} = {shown}")
                else:
                    lines.append(f"  {key} = {value}")
        lines.append(f"conclusion: {self.conclusion}")
        failed = self.failed_checks()
        if self.valid:
            lines.append(f"VALID: all {sum(not c.informational for c in self.checks)} required checks passed")
        else:
            lines.append("INVALID: failed check(s): " + ", ".join(c.name for c in failed))
        return "\n".join(lines)


def _margin_text(c: Check) -> str:
    """What a check's number is: for a definiteness test it depends on the
    method that decided it (a proven lower bound of the extreme eigenvalue,
    the smallest exact pivot, or a diagonal entry), never "the margin"."""
    m = f"{c.margin_float:.6g}"
    of = "-M" if c.kind in ("nd", "nsd") else "M"
    if c.method == "bound":
        return (f"  lambda_min({of}) >= {m} (proven by the rounding-error bound; the "
                "eigenvalue itself may be larger)")
    if c.method == "ldl":
        return f"  smallest exact LDL^T pivot of {of} = {m} (an upper bound of lambda_min({of}))"
    if c.method == "diagonal":
        return f"  diagonal entry of {of} = {m}"
    return f"  margin {m}"


def _json_float(x: float | None) -> float | None:
    """``x``, or None when it is not finite (strict JSON has no Infinity)."""
    return x if x is None or math.isfinite(x) else None


def _printable(text: str) -> str:
    """``text`` with control characters escaped, so that a statement cannot
    forge report lines (``"\\nVALID"``) or terminal escape sequences."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


class _Checks:
    """Accumulates :class:`Check` objects."""

    def __init__(self, method: Method = "auto", max_work: int | None = None) -> None:
        self.items: list[Check] = []
        self.method = method
        self.max_work = max_work
        self.cheap: dict[int, bool] = {}  # id(leaf) -> short common denominator (the leaves outlive it)
        self.refused: list[CertificateLimitError] = []  # checks beyond max_exact_work

    def add(self, name: str, description: str, passed: bool, margin: fmpq | None = None, *,
            informational: bool = False, detail: str = "", method: str = "",
            kind: str = "") -> bool:
        self.items.append(
            Check(
                name,
                description,
                bool(passed),
                None if margin is None else rational_str(margin),
                None if margin is None else to_float(margin),
                informational,
                detail,
                method,
                kind,
            )
        )
        return bool(passed)

    def definite(self, name: str, description: str, M: "fmpq_mat | Lazy", kind: Kind, *,
                 informational: bool = False) -> bool:
        try:
            result = definiteness(M, kind, method=self.method, max_work=self.max_work, cache=self.cheap)
        except CertificateLimitError as exc:
            # not decided: the certificate is refused at once (exit 2), unless
            # a check before this one has failed, which decides it (exit 1)
            refused = CertificateLimitError(f"{name}: {exc}", limit=exc.limit, path=name)
            if not any(not c.passed and not c.informational for c in self.items):
                raise refused from None
            self.refused.append(refused)
            return self.add(name, description, False, informational=informational,
                            detail=f"not evaluated: {exc}")
        return self.add(name, description, result.holds, result.margin,
                        informational=informational, detail=result.detail, method=result.method,
                        kind=kind)

    def within_budget(self, name: str, description: str, work: int, what: str) -> bool:
        """Whether ``work`` (estimated word operations) is within
        ``max_exact_work``; beyond it the certificate is refused at once
        (as in :meth:`definite`), or the check is "not evaluated" when an
        earlier check has already failed."""
        if self.max_work is None or work <= self.max_work:
            return True
        exc = CertificateLimitError(
            f"{name}: beyond the checker's limits ({what}: about {work:.2g} word operations, more "
            f"than max_exact_work = {self.max_work}); raise with --max-exact-work",
            limit="max_exact_work", path=name)
        if not any(not c.passed and not c.informational for c in self.items):
            raise exc
        self.refused.append(exc)
        self.add(name, description, False, detail=f"not evaluated: {exc}")
        return False

    def symmetric(self, label: str, M: fmpq_mat) -> bool:
        bad = asymmetry(M)
        detail = ""
        if bad is not None:
            i, j = bad
            detail = (f"{label}[{i}][{j}] = {rational_str(M[i, j])} but "
                      f"{label}[{j}][{i}] = {rational_str(M[j, i])}")
        return self.add(f"{label}_symmetric", f"{label} is exactly symmetric", bad is None, detail=detail)

    def not_evaluated(self, name: str, description: str, reason: str) -> bool:
        return self.add(name, description, False, detail=f"not evaluated: {reason}")


def _derive(derived: dict[str, Any], name: str, value: fmpq) -> None:
    derived[name] = rational_str(value)
    derived[f"{name}_float"] = to_float(value)


def _T(M: fmpq_mat) -> fmpq_mat:
    return M.transpose()


def _rows(M: fmpq_mat, start: int, stop: int) -> fmpq_mat:
    rows = M.tolist()[start:stop]
    return fmpq_mat(stop - start, M.ncols(), [x for row in rows for x in row])


_GAME6 = ("A", "B", "C", "Q", "Ru", "Rv")


def _m_lower(A, B, C, Q, Ru, Rv, P, L):  # (fmpq_mat or arb_mat)
    """``[[A_L'P A_L - P + Q_L, A_L'P B], [B'P A_L, Ru + B'P B]]``.

    Expanded around ``A`` (``A_L = A - C L``): the two ``d x d x d``
    products use the game's ``A``, whose entries are shorter than those of
    ``A_L``; the terms in ``L`` are of rank ``m2``.  Symmetric when ``P``,
    ``Q``, ``Ru`` and ``Rv`` are (the off-diagonal blocks are each other's
    transposes)."""
    At, Lt = _T(A), _T(L)
    PA, PB, PC = P * A, P * B, P * C
    # (no symmetry of P assumed: a non-symmetric witness fails its own check,
    # and these are the matrices of the definition for any P)
    A_L_PB = At * PB - Lt * (_T(C) * PB)
    A_L_P_A_L = At * PA - (At * PC) * L - Lt * (_T(C) * PA) + Lt * (_T(C) * PC) * L
    return block(
        A_L_P_A_L - P + Q - Lt * Rv * L,
        A_L_PB,
        _T(B) * PA - (_T(B) * PC) * L,
        Ru + _T(B) * PB,
    )


def _m_upper(A, B, C, Q, Ru, Rv, P, K):  # (fmpq_mat or arb_mat)
    """``[[A_K'P A_K - P + Q + K'Ru K, A_K'P C], [C'P A_K, C'P C - Rv]]``,
    expanded around ``A`` as :func:`_m_lower` (symmetric when ``P``, ``Q``,
    ``Ru`` and ``Rv`` are)."""
    At, Kt = _T(A), _T(K)
    PA, PB, PC = P * A, P * B, P * C
    A_K_PC = At * PC - Kt * (_T(B) * PC)
    A_K_P_A_K = At * PA - (At * PB) * K - Kt * (_T(B) * PA) + Kt * (_T(B) * PB) * K
    return block(
        A_K_P_A_K - P + Q + Kt * Ru * K,
        A_K_PC,
        _T(C) * PA - (_T(C) * PB) * K,
        _T(C) * PC - Rv,
    )


def _lower_lmi(game: Mapping[str, fmpq_mat], P: fmpq_mat, L: fmpq_mat) -> Lazy:
    """:func:`_m_lower` as a :class:`Lazy` matrix."""
    leaves = [game[k] for k in _GAME6]
    return Lazy(_m_lower, (*leaves, P, L), symmetric=(P, game["Q"], game["Ru"], game["Rv"]))


def _upper_lmi(game: Mapping[str, fmpq_mat], P: fmpq_mat, K: fmpq_mat) -> Lazy:
    """:func:`_m_upper` as a :class:`Lazy` matrix."""
    leaves = [game[k] for k in _GAME6]
    return Lazy(_m_upper, (*leaves, P, K), symmetric=(P, game["Q"], game["Ru"], game["Rv"]))


def _q_minus(Q: fmpq_mat, L: fmpq_mat, Rv: fmpq_mat, zeta: fmpq | None = None) -> Lazy:
    """``Q - L'Rv L`` (``- zeta I`` when given), symmetric when ``Q`` and ``Rv`` are."""
    def formula(Q, L, Rv):
        out = Q - _T(L) * Rv * L
        return out if zeta is None else out - zeta * identity(Q.nrows())
    return Lazy(formula, (Q, L, Rv), symmetric=(Q, Rv))


def _is_zero(M) -> bool:
    """Whether an exact matrix is zero (one comparison in FLINT; an enclosure
    is never taken for zero)."""
    return isinstance(M, fmpq_mat) and M == fmpq_mat(M.nrows(), M.ncols())


def _closed_loop(A, B, C, K, L):
    """``A - B K - C L``, skipping the product of a zero gain (the
    ``d x m x d`` products are the cost at large ``d``)."""
    out = A
    if not _is_zero(K):
        out = out - B * K
    if not _is_zero(L):
        out = out - C * L
    return out


def _stein(X: fmpq_mat, A: fmpq_mat, B: fmpq_mat, C: fmpq_mat, K: fmpq_mat, L: fmpq_mat) -> Lazy:
    """``X - Acl X Acl'`` with ``Acl = A - B K - C L``, symmetric when ``X`` is."""
    def formula(X, A, B, C, K, L):
        Acl = _closed_loop(A, B, C, K, L)
        return X - Acl * X * _T(Acl)
    return Lazy(formula, (X, A, B, C, K, L), symmetric=(X,))


def _difference(P: fmpq_mat, Q: fmpq_mat) -> Lazy:
    """``P - Q``, symmetric when both are."""
    return Lazy(lambda P, Q: P - Q, (P, Q), symmetric=(P, Q))


# ---------------------------------------------------------------- the claims


def _verify_stabilizing(cert: Certificate, out: _Checks, derived: dict) -> str:
    """``X > 0`` and ``X - Acl X Acl' > 0`` imply ``rho(Acl) < 1``."""
    g, p, w = cert.game, cert.parameters, cert.witness
    K, L, X = p["K"], p["L"], w["X"]
    out.symmetric("X", X)
    out.definite("X_pd", "X > 0", X, "pd")
    out.definite("stein_X", "X - Acl X Acl^T > 0 (Acl = A - B K - C L)",
                 _stein(X, g["A"], g["B"], g["C"], K, L), "pd")
    return (
        "rho(A - B K - C L) < 1: the pair (K, L) is stabilizing "
        "(Stein: X > 0 and X - Acl X Acl^T > 0)."
    )


def _verify_nash(cert: Certificate, out: _Checks, derived: dict) -> str:
    """The lower/upper value bounds and eps-Nash property; see the module
    docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    K, L = p["K"], p["L"]
    Pl, Pu = w["P_lower"], w["P_upper"]
    out.definite("game_Ru_psd", "Ru >= 0 (player 1's stage cost is non-negative)", g["Ru"], "psd")
    out.definite("game_Sigma0_psd", "Sigma0 >= 0 (a second-moment matrix)", g["Sigma0"], "psd")
    out.symmetric("P_lower", Pl)
    out.symmetric("P_upper", Pu)
    stabilizing = p.get("deviations") == "stabilizing"
    if stabilizing:  # Assumption 1 (i) alone: (K, L) stabilizing, deviations that stabilize
        X = w["X"]
        out.symmetric("X", X)
        out.definite("X_pd", "X > 0", X, "pd")
        out.definite("stein_X", "X - Acl X Acl^T > 0 (Acl = A - B K - C L: (K, L) stabilizing)",
                     _stein(X, g["A"], g["B"], g["C"], K, L), "pd")
    else:
        out.definite("L_in_Omega_underline", "Q - L^T Rv L > 0 (L in Omega_underline)",
                     _q_minus(g["Q"], L, g["Rv"]), "pd")
    out.definite(
        "lower_lmi",
        "[[A_L^T Pl A_L - Pl + Q - L^T Rv L, A_L^T Pl B], [B^T Pl A_L, Ru + B^T Pl B]] >= 0 (A_L = A - C L)",
        _lower_lmi(g, Pl, L), "psd",
    )
    out.definite("P_upper_psd", "P_upper >= 0", Pu, "psd")
    out.definite(
        "upper_lmi",
        "[[A_K^T Pu A_K - Pu + Q + K^T Ru K, A_K^T Pu C], [C^T Pu A_K, C^T Pu C - Rv]] <= 0 (A_K = A - B K)",
        _upper_lmi(g, Pu, K), "nsd",
    )
    lower = trace_product(Pl, g["Sigma0"])
    upper = trace_product(Pu, g["Sigma0"])
    eps = upper - lower
    _derive(derived, "lower", lower)
    _derive(derived, "upper", upper)
    _derive(derived, "eps", eps)
    # The checks give x'Pl x <= (lower and upper value from x) <= x'Pu x for
    # every x, so Pu - Pl >= 0 and its trace bounds its spectral norm: the
    # width of the Loewner enclosure Pl <= P* <= Pu.
    _derive(derived, "enclosure_width", trace(Pu - Pl))
    out.add("eps_nonnegative",
            "eps = tr(P_upper Sigma0) - tr(P_lower Sigma0) >= 0 (implied by the checks above)",
            eps >= 0, eps)
    if "eps_bound" in p:
        bound = p["eps_bound"]
        _derive(derived, "eps_bound", bound)
        out.add("eps_bound", f"eps <= eps_bound = {to_float(bound):.6g}", eps <= bound, bound - eps)
    out.definite("Rv_minus_CPuC_pd",
                 "Rv - C^T P_upper C > 0 (then Rv - C^T P* C > 0 since P* <= P_upper)",
                 Lazy(lambda Rv, C, Pu: Rv - _T(C) * Pu * C, (g["Rv"], g["C"], Pu), symmetric=(g["Rv"], Pu)),
                 "pd", informational=True)
    bound_text = " <= eps_bound" if "eps_bound" in p else ""
    over = ("over the paper's policy class: C(u, L) >= lower for every causal u under which the "
            "state tends to 0 against v = -L x (every K' with (K', L) stabilizing), and C(K, v) <= "
            "upper for every causal v" if stabilizing else
            "over all causal opponent policies: C(u, L) >= lower for every causal u and C(K, v) <= "
            "upper for every causal v")
    return (
        f"(K, L) is stabilizing and an eps-Nash equilibrium with eps = {to_float(eps):.6g}{bound_text} "
        f"{over}, so lower <= C(K, L) <= upper; the lower and upper values of the game lie "
        f"in [lower, upper] = [{to_float(lower):.12g}, {to_float(upper):.12g}].  The same holds from "
        f"every initial state x0 (lower and upper value functions between x0^T P_lower x0 and "
        f"x0^T P_upper x0), so when the game has a value with value matrix P* (Assumption 1): "
        f"P_lower <= P* <= P_upper in the Loewner order, an enclosure of width "
        f"||P_upper - P_lower||_2 <= tr(P_upper - P_lower) = {to_float(trace(Pu - Pl)):.6g}."
    )


def _verify_inner_bound(cert: Certificate, out: _Checks, derived: dict) -> str:
    """The ordering ``Q_L <= P_L_lower <= P_L* <= P_hat <= P_star_lower <=
    P*``; see the module docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    L = p["L"]
    K, X, P_hat, P_L_lower, nash_L, P_star_lower = (
        w[k] for k in ("K", "X", "P_hat", "P_L_lower", "nash_L", "P_star_lower")
    )
    Q, Ru, Rv = g["Q"], g["Ru"], g["Rv"]
    A, B, C = g["A"], g["B"], g["C"]
    out.definite("game_Ru_pd", "Ru > 0 (the inner problem is an LQR)", Ru, "pd")
    out.definite("L_in_Omega_underline", "Q - L^T Rv L > 0 (L in Omega_underline)", _q_minus(Q, L, Rv), "pd")
    out.symmetric("X", X)
    out.definite("X_pd", "X > 0", X, "pd")
    out.definite("stein_X", "X - Acl X Acl^T > 0 (Acl = A - B K - C L: K stabilizes)",
                 _stein(X, A, B, C, K, L), "pd")
    out.symmetric("P_hat", P_hat)

    def lyapunov(P_hat, A, B, C, K, L, Q, Ru, Rv):
        Acl = A - B * K - C * L
        return P_hat - _T(Acl) * P_hat * Acl - (Q + _T(K) * Ru * K - _T(L) * Rv * L)

    out.definite("P_hat_lyapunov",
                 "P_hat - Acl^T P_hat Acl - (Q + K^T Ru K - L^T Rv L) >= 0 (so P_hat >= P_{K,L} >= P_L*)",
                 Lazy(lyapunov, (P_hat, A, B, C, K, L, Q, Ru, Rv), symmetric=(P_hat, Q, Ru, Rv)), "psd")
    out.symmetric("P_L_lower", P_L_lower)
    out.definite("P_L_lower_lmi", "M_lower(P_L_lower; L) >= 0 (so P_L_lower <= P_L*)",
                 _lower_lmi(g, P_L_lower, L), "psd")
    out.definite("P_L_lower_above_Q_L", "P_L_lower - (Q - L^T Rv L) >= 0",
                 Lazy(lambda P, Q, L, Rv: P - (Q - _T(L) * Rv * L), (P_L_lower, Q, L, Rv),
                      symmetric=(P_L_lower, Q, Rv)), "psd")
    out.definite("nash_L_in_Omega_underline", "Q - nash_L^T Rv nash_L > 0", _q_minus(Q, nash_L, Rv), "pd")
    out.symmetric("P_star_lower", P_star_lower)
    out.definite("P_star_lower_lmi", "M_lower(P_star_lower; nash_L) >= 0 (so P_star_lower <= P*)",
                 _lower_lmi(g, P_star_lower, nash_L), "psd")
    out.definite("P_star_lower_above_P_hat", "P_star_lower - P_hat >= 0",
                 _difference(P_star_lower, P_hat), "psd")
    return (
        "Q - L^T Rv L <= P_L_lower <= P_L* <= P_hat <= P_star_lower <= P* (Loewner order), where P_L* is "
        "the inner LQR solution for L (equ:Inner_Riccati) and P* the game's value matrix (under "
        "Assumption 1)."
    )


def _verify_projection(cert: Certificate, out: _Checks, derived: dict) -> str:
    """``||L_hat - P_Omega(L_tilde)||^2 <= f(L_hat) - g(Z)``; see the
    module docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    d, m2 = cert.d, cert.m2
    L_t, zeta, kind = p["L_tilde"], p["zeta"], p["kind"]
    L_hat, Y = w["L_hat"], w["Z_factor"]
    Q, Rv = g["Q"], g["Rv"]
    ok_inverses = out.definite("game_Rv_pd", "Rv > 0 (Omega = {L : Phi(L) >= 0} by a Schur complement)",
                               Rv, "pd")
    out.add("zeta_positive", "zeta > 0", zeta > 0, zeta)
    S = identity(d)
    M = identity(m2)
    if kind in ("ng", "gn"):
        S = p["Sigma"]
        ok_inverses &= out.definite("Sigma_pd", "Sigma > 0 (metric S = Sigma)", S, "pd")
    if kind == "gn":
        M = p["W"]
        ok_inverses &= out.definite("W_pd", "W > 0 (metric M = W)", M, "pd")
    Q_zeta = Q - zeta * identity(d)
    out.definite("L_hat_in_Omega", "Q - zeta I - L_hat^T Rv L_hat >= 0 (L_hat in Omega)",
                 _q_minus(Q, L_hat, Rv, zeta), "psd")
    metric = {"gd": "M = I, S = I", "ng": "M = I, S = Sigma", "gn": "M = W, S = Sigma"}[kind]
    gap_text = "gap = f(L_hat) - g(Z) >= 0 (weak duality)"
    if not ok_inverses:
        reason = "Rv, Sigma and W must be positive definite to evaluate the dual"
        out.not_evaluated("duality_gap_nonnegative", gap_text, reason)
        if "eps_sq_bound" in p:
            out.not_evaluated("gap_bound", "gap <= eps_sq_bound", reason)
        return f"||L_hat - P_Omega(L_tilde)||^2 <= gap in the metric {metric} (not established)."
    D = L_hat - L_t
    f_hat = trace(M * D * S * _T(D))
    Y1, Y2 = _rows(Y, 0, d), _rows(Y, d, d + m2)
    Z11, Z21, Z22 = Y1 * _T(Y1), Y2 * _T(Y1), Y2 * _T(Y2)
    dual = (
        -trace(M.inv() * Z21 * S.inv() * _T(Z21))
        - 2 * trace(_T(Z21) * L_t)
        - trace(Z11 * Q_zeta)
        - trace(Z22 * Rv.inv())
    )
    gap = f_hat - dual
    _derive(derived, "f_L_hat", f_hat)
    _derive(derived, "dual_value", dual)
    _derive(derived, "gap", gap)
    out.add("duality_gap_nonnegative", gap_text, gap >= 0, gap,
            detail="" if gap >= 0 else "a negative gap contradicts weak duality: the witness is inconsistent")
    eps_text = ""
    if gap >= 0:
        eps_up = sqrt_upper(gap)
        derived["eps_upper_float"] = eps_up
        eps_text = f", so ||L_hat - P_Omega(L_tilde)||_{{M,S}} <= {eps_up!r} (sqrt(gap) rounded up)"
    if "eps_sq_bound" in p:
        bound = p["eps_sq_bound"]
        _derive(derived, "eps_sq_bound", bound)
        out.add("gap_bound", f"gap <= eps_sq_bound = {to_float(bound):.6g}", gap <= bound, bound - gap)
    return (
        f"||L_hat - P_Omega(L_tilde)||_{{M,S}}^2 <= gap = {to_float(gap):.6g}{eps_text}, where "
        f"||X||_{{M,S}}^2 = tr(M X S X^T) with {metric} (projection kind {kind!r}) and "
        f"Omega = {{L : Q - L^T Rv L >= zeta I}}, zeta = {to_float(zeta):.6g}."
    )


def _verify_nonconvexity(cert: Certificate, out: _Checks, derived: dict) -> str:
    """Two stabilizing gains whose midpoint is not stabilizing; see the
    module docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    form, F = p["form"], p["fixed"]
    G1, G2 = w["G1"], w["G2"]
    Gm = (G1 + G2) * fmpq(1, 2)
    A, B, C = g["A"], g["B"], g["C"]

    def stein(X: fmpq_mat, G: fmpq_mat) -> Lazy:
        return _stein(X, A, B, C, G, F) if form == "K" else _stein(X, A, B, C, F, G)

    loop = "A - B G - C L" if form == "K" else "A - B K - C G"
    for i, (G, X) in enumerate(((G1, w["X1"]), (G2, w["X2"])), start=1):
        out.symmetric(f"X{i}", X)
        out.definite(f"X{i}_pd", f"X{i} > 0", X, "pd")
        out.definite(f"stein_X{i}",
                     f"X{i} - A{i} X{i} A{i}^T > 0 (A{i} = {loop} with G = G{i}: G{i} stabilizes)",
                     stein(X, G), "pd")
    Y, z = w["Y"], w["z"]
    out.symmetric("Y", Y)
    out.definite("stein_Y_midpoint", "Y - Am Y Am^T > 0 (Am with the midpoint G = (G1 + G2)/2)",
                 stein(Y, Gm), "pd")
    zYz = (_T(z) * Y * z)[0, 0]
    _derive(derived, "zYz", zYz)
    out.add("z_Y_negative", "z^T Y z < 0 (so Am is not stable)", zYz < 0, -zYz)
    Q, Rv = g["Q"], g["Rv"]
    if form == "L":
        for label, G in (("G1", G1), ("G2", G2), ("Gm", Gm)):
            out.definite(f"{label}_in_Omega_underline", f"Q - {label}^T Rv {label} > 0",
                         _q_minus(Q, G, Rv), "pd")
        return (
            "G1 and G2 are stabilizing maximizer gains in Omega_underline (for the fixed K) whose midpoint, "
            "also in Omega_underline, is not stabilizing: the set of stabilizing L in Omega_underline is not "
            "convex, so max over L in Omega_underline of C(K, L) is a nonconcave maximization "
            "(lemma:nonconvex_nonconcave)."
        )
    out.definite("fixed_L_in_Omega_underline", "Q - L^T Rv L > 0 for the fixed L (as in Lemma 2)",
                 _q_minus(Q, F, Rv), "pd", informational=True)
    return (
        "G1 and G2 are stabilizing minimizer gains (for the fixed L) whose midpoint is not stabilizing: the "
        "set of stabilizing K is not convex, so min over K of C(K, L) is a nonconvex minimization "
        "(lemma:nonconvex_nonconcave; when the fixed L is in Omega_underline, see the informational check, "
        "the cost C(K, L) is finite exactly on that set)."
    )


def _scaled_game(game: Mapping[str, fmpq_mat], gamma: fmpq) -> dict:
    """The game with ``Rv = gamma^2 Rv0`` (``Rv0``: the certificate's ``Rv``)."""
    return {**game, "Rv": game["Rv"] * (gamma * gamma)}


_CROSS_TEXT = ("; the stage cost is x'Qx + 2x'Nu + u'Ru u with the certificate's cross weight N "
               "(z = C1 x + D12 u)")


def _stage_weight_psd(out: _Checks, g: Mapping[str, fmpq_mat], text: str) -> bool:
    """``Q >= 0``, or with a cross weight the joint weight ``[[Q, N], [N',
    Ru]] >= 0`` (the stage cost is non-negative)."""
    if "N" not in g:
        return out.definite("game_Q_psd", text, g["Q"], "psd")
    N = g["N"]
    return out.definite("game_weight_psd", "[[Q, N], [N^T, Ru]] >= 0 (the stage cost x'Qx + "
                        "2x'Nu + u'Ru u is non-negative)", block(g["Q"], N, _T(N), g["Ru"]), "psd")


def _state_weight(g: Mapping[str, fmpq_mat], K: fmpq_mat) -> fmpq_mat:
    """``Q - N K - K'N'`` (``Q`` without a cross weight): with ``u = -K x``
    the stage cost is ``x'(Q - N K - K'N' + K'Ru K)x``."""
    if "N" not in g:
        return g["Q"]
    NK = g["N"] * K
    return g["Q"] - NK - _T(NK)


def _verify_attenuation(cert: Certificate, out: _Checks, derived: dict) -> str:
    """Dissipation with storage ``V = x'Px``: see the module docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    K, gamma, P = p["K"], p["gamma"], w["P"]
    out.add("gamma_positive", "gamma > 0", gamma > 0, gamma)
    if "X" not in w and "N" in g:
        out.add("stein_X", "a Stein witness X of A - B K (required with a cross weight N)", False)
        stability = "no Stein witness"
    elif "X" in w:  # a Stein witness of A - B K: Q may be singular
        _stage_weight_psd(out, g, "Q >= 0")
        out.symmetric("X", w["X"])
        out.definite("X_pd", "X > 0", w["X"], "pd")
        zero_L = fmpq_mat(g["C"].ncols(), g["A"].nrows())
        out.definite("stein_X", "X - A_K X A_K^T > 0 (A_K = A - B K: stable)",
                     _stein(w["X"], g["A"], g["B"], g["C"], K, zero_L), "pd")
        stability = "X > 0 and X - A_K X A_K^T > 0 make A - B K stable"
    else:
        out.definite("game_Q_pd", "Q > 0 (P is then a Lyapunov matrix of A - B K)", g["Q"], "pd")
        stability = "Q > 0 makes P a Lyapunov matrix of A - B K"
    out.definite("game_Ru_psd", "Ru >= 0", g["Ru"], "psd")
    out.definite("game_Rv_pd", "Rv0 > 0 (the disturbance weight is a norm: every v counts)", g["Rv"], "pd")
    out.symmetric("P", P)
    out.definite("P_psd", "P >= 0", P, "psd")
    out.definite(
        "bounded_real_lmi",
        "[[A_K^T P A_K - P + Q + K^T Ru K, A_K^T P C], [C^T P A_K, C^T P C - gamma^2 Rv0]] <= 0 "
        "(A_K = A - B K, Rv0 the certificate's Rv"
        + (", Q - N K - K^T N^T in place of Q)" if "N" in g else ")"),
        _upper_lmi({**_scaled_game(g, gamma), "Q": _state_weight(g, K)}, P, K), "nsd",
    )
    _derive(derived, "gamma", gamma)
    return (
        "u = -K x makes A - B K stable and, for every disturbance sequence v and initial state x0, "
        "sum_t (x_t'Q x_t + u_t'Ru u_t) <= gamma^2 sum_t v_t'Rv0 v_t + x0'P x0 (attenuation gamma, "
        "non-strict: the closed-loop H-infinity norm from Rv0^(1/2) v to (Q^(1/2) x, Ru^(1/2) u) is "
        f"at most gamma, so gamma* <= gamma; Rv0 is the certificate's Rv; {stability}"
        f"{_CROSS_TEXT if 'N' in g else ''}).  So the "
        "game with Rv = gamma^2 Rv0 has upper value at most tr(P Sigma0) against u = -K x."
    )


def _no_attenuation_blocks(Z: fmpq_mat, d: int, m1: int, m2: int) -> dict:
    """The blocks of ``Z`` in the order of the synthesis LMI's rows
    ``(x, v, x+, Q, Ru)`` = sizes ``(d, m2, d, d, m1)``."""
    sizes = (d, m2, d, d, m1)
    starts = [sum(sizes[:k]) for k in range(5)]
    rows = Z.tolist()

    def blk(a: int, b: int) -> fmpq_mat:
        ra, rb = sizes[a], sizes[b]
        vals = [rows[starts[a] + i][starts[b] + j] for i in range(ra) for j in range(rb)]
        return fmpq_mat(ra, rb, vals)

    return {(a, b): blk(a, b) for a in range(5) for b in range(5)}


def _horizon(value: fmpq) -> int | None:
    """The integer ``value`` if it is one in ``1 .. MAX_HORIZON``."""
    if value.q != 1 or not 1 <= int(value.p) <= _hinf.MAX_HORIZON:
        return None
    return int(value.p)


def _verify_conjugate_point(cert: Certificate, out: _Checks, derived: dict) -> str:
    """The finite-horizon game at ``gamma`` has no finite upper value: see
    the module docstring (**no-attenuation**, conjugate point)."""
    g, p, w = cert.game, cert.parameters, cert.witness
    gamma, vec = p["gamma"], w["w"]
    A, B, C, Q, Ru, Rv0 = (g[k] for k in ("A", "B", "C", "Q", "Ru", "Rv"))
    out.add("gamma_positive", "gamma > 0", gamma > 0, gamma)
    ok = out.definite("game_Ru_pd", "Ru > 0 (the recursion uses Ru^-1)", Ru, "pd")
    ok &= out.definite("game_Rv_pd", "Rv0 > 0 (the recursion uses Rv0^-1; every disturbance "
                       "direction is weighted)", Rv0, "pd")
    _stage_weight_psd(out, g, "Q >= 0 (stage costs after the horizon are non-negative)")
    if "N" in g and ok:
        # u = u~ - Ru^-1 N' x, a causal bijection of the controllers: the game
        # with A - B Ru^-1 N', Q - N Ru^-1 N' and no cross weight (exactly)
        F = Ru.solve(_T(g["N"]))
        A, Q = A - B * F, Q - g["N"] * F
    N = _horizon(w["horizon"])
    ok &= out.add("horizon_integer", "the horizon N is an integer in 1 .. 2^62",
                  N is not None, w["horizon"])
    text = ("w^T (C^T X_N C - gamma^2 Rv0) w > 0, X_N = G^N(0) the N-stage upper value of the game "
            "(G(X) = Q + A^T X (I + G X)^-1 A, G = B Ru^-1 B^T - gamma^-2 C Rv0^-1 C^T), by doubling "
            "in ball arithmetic")
    _derive(derived, "gamma", gamma)
    if not (ok and gamma > 0):
        out.not_evaluated("conjugate_point", text, "needs gamma > 0, Ru > 0, Rv0 > 0 and an "
                          "integer horizon")
    else:
        assert N is not None
        d = A.nrows()
        levels = N.bit_length()
        if out.within_budget("conjugate_point", text, 12 * (2 * levels) * d ** 3 * 25,
                             f"{2 * levels} doubling steps on {d} x {d} balls"):
            Rv = Rv0 * (gamma * gamma)
            G = _hinf.riccati_g(B, C, Ru, Rv)
            low, prec_used = None, 0
            for prec in _hinf.DOUBLING_PRECISIONS:
                X = _hinf.doubling_iterate(A, G, Q, N, prec)
                if X is None:
                    continue
                low, prec_used = _hinf.quadratic_lower(X, C, Rv, vec), prec
                if low > 0:
                    break
            if low is None:
                out.add("conjugate_point", text, False,
                        detail="an inverse of the doubling recursion cannot be proven to exist "
                               f"(ball arithmetic at {_hinf.DOUBLING_PRECISIONS[-1]} bits)")
            else:
                out.add("conjugate_point", text, low > 0, low, method=f"ball{prec_used}",
                        detail="" if low > 0 else "the ball's lower end is not positive")
        derived["horizon"] = N
    return (
        f"The {'N' if N is None else N + 1}-stage game at gamma (Rv = gamma^2 Rv0, Rv0 the "
        "certificate's Rv), from x0 = 0, has no finite upper value: against every causal "
        "controller, player 2 plays v_0 = s w (s large) and then its N-stage best response, and "
        "the cost sum (x'Qx + u'Ru u) - gamma^2 sum v'Rv0 v exceeds every bound.  So no causal "
        "controller that measures the state (static, dynamic or nonlinear) achieves an "
        "attenuation below gamma: gamma <= gamma* (conjugate-point argument, Basar & Bernhard, "
        "ch. 3; a stage before N without a strictly concave maximization gives the same "
        "conclusion).  Needs no inverse of Q, which may be singular."
        + (" The stage cost is x'Qx + 2x'Nu + u'Ru u (the certificate's cross weight N): the "
           "recursion runs on A - B Ru^-1 N^T and Q - N Ru^-1 N^T, the same game after the causal "
           "change of input u = u~ - Ru^-1 N^T x." if "N" in g else "")
    )


def _verify_no_attenuation(cert: Certificate, out: _Checks, derived: dict) -> str:
    """A Farkas certificate of the synthesis LMI's infeasibility, or the
    conjugate-point certificate (``method``)."""
    if cert.parameters.get("method") == "conjugate-point":
        return _verify_conjugate_point(cert, out, derived)
    g, p, w = cert.game, cert.parameters, cert.witness
    gamma, Z = p["gamma"], w["Z"]
    A, B, C, Q, Ru, Rv0 = (g[k] for k in ("A", "B", "C", "Q", "Ru", "Rv"))
    d, m1, m2 = A.nrows(), B.ncols(), C.ncols()
    out.add("gamma_positive", "gamma > 0", gamma > 0, gamma)
    if "N" in g:
        out.add("no_cross_weight", "the game has no cross weight N (the Farkas method's LMI "
                "does not model it; the conjugate-point method does)", False)
    inverses = out.definite("game_Q_pd", "Q > 0 (the LMI uses Q^-1)", Q, "pd")
    inverses &= out.definite("game_Ru_pd", "Ru > 0 (the LMI uses Ru^-1)", Ru, "pd")
    out.definite("game_Rv_pd", "Rv0 > 0 (the strict bounded-real lemma needs every disturbance "
                 "direction weighted)", Rv0, "pd")
    out.symmetric("Z", Z)
    out.definite("Z_psd", "Z >= 0", Z, "psd")
    trace_Z = trace(Z)
    out.add("Z_nonzero", "tr Z > 0 (Z != 0)", trace_Z > 0, trace_Z)
    b = _no_attenuation_blocks(Z, d, m1, m2)
    # tr(Z F(X, Y)) is affine in (X, Y); its linear part vanishes exactly:
    M_X = -b[0, 0] - b[2, 2] + b[0, 2] * A * 2 + b[0, 3] * 2
    sym_X = M_X + _T(M_X)
    out.add("adjoint_X_zero", "sym(-Z11 - Z33 + 2 Z13 A + 2 Z14) = 0 (no dependence on X)",
            all(x == 0 for x in sym_X.entries()))
    N_Y = b[0, 4] - b[0, 2] * B
    out.add("adjoint_Y_zero", "Z15 - Z13 B = 0 (no dependence on Y)",
            all(x == 0 for x in N_Y.entries()))
    sign_text = "tr(Z F0) = -gamma^2 tr(Z22 Rv0) + 2 tr(Z23 C) - tr(Z44 Q^-1) - tr(Z55 Ru^-1) >= 0"
    _derive(derived, "gamma", gamma)
    if not inverses:  # no arithmetic on an object whose precondition failed
        out.not_evaluated("sign", sign_text, "Q and Ru must be positive definite to form Q^-1 and Ru^-1")
    else:
        value = (-(gamma * gamma) * trace_product(b[1, 1], Rv0) + 2 * trace_product(b[1, 2], C)
                 - trace_product(b[3, 3], Q.inv()) - trace_product(b[4, 4], Ru.inv()))
        out.add("sign", sign_text, value >= 0, value)
        _derive(derived, "dual_value", value)
    return (
        "No X > 0 and Y satisfy the synthesis LMI F_gamma(X, Y) < 0 (rows x, v, x+, Q, Ru: "
        "[[-X, 0, (AX - BY)', X, Y'], [0, -gamma^2 Rv0, C', 0, 0], [AX - BY, C, -X, 0, 0], "
        "[X, 0, 0, -Q^-1, 0], [Y, 0, 0, 0, -Ru^-1]]): Z >= 0, Z != 0 annihilates its linear part "
        "and tr(Z F_gamma) = tr(Z F0) >= 0, while tr(Z F) < 0 for every F < 0.  By the strict "
        "bounded-real lemma (P = X^-1, K = Y X^-1; it needs Rv0 > 0, checked) no static state "
        "feedback u = -K x makes A - B K stable with sum (x'Qx + u'Ru u) <= (gamma^2 - e) sum "
        "v'Rv0 v for some e > 0 (Rv0 the certificate's Rv): no attenuation strictly below gamma is "
        "achievable, so gamma <= gamma* (at gamma = gamma* an attenuation certificate at gamma "
        "can hold too: it is non-strict)."
    )


def _verify_norm_lower_bound(cert: Certificate, out: _Checks, derived: dict) -> str:
    """A frequency witness of the closed-loop H-infinity norm of ``u = -K x``:
    see the module docstring."""
    g, p, w = cert.game, cert.parameters, cert.witness
    K, gamma, t = p["K"], p["gamma"], p["t"]
    v_re, v_im = w["v_re"], w["v_im"]
    A, B, C, Q, Ru, Rv0 = (g[k] for k in ("A", "B", "C", "Q", "Ru", "Rv"))
    out.add("gamma_positive", "gamma > 0", gamma > 0, gamma)
    _stage_weight_psd(out, g, "Q >= 0")
    out.definite("game_Ru_psd", "Ru >= 0", Ru, "psd")
    out.definite("game_Rv_pd", "Rv0 > 0 (the disturbance weight is a norm)", Rv0, "pd")
    energy_v = _hinf.hermitian_form(Rv0, v_re, v_im)
    out.add("v_nonzero", "v^* Rv0 v > 0 (v != 0)", energy_v > 0, energy_v)
    text = ("x^* (Q - N K - K^T N^T + K^T Ru K) x >= gamma^2 v^* Rv0 v" if "N" in g else
            "x^* (Q + K^T Ru K) x >= gamma^2 v^* Rv0 v")
    text += (" for x = (z I - A_K)^-1 C v, z = ((1 - t^2) "
             "+ 2 t i) / (1 + t^2) on the unit circle (A_K = A - B K, exact rationals in Q(i))")
    x = _hinf.frequency_response(A - B * K, C, t, v_re, v_im)
    if x is None:
        out.add("frequency_gain", text, False, detail="z is an eigenvalue of A - B K: no response")
    else:
        gain = _hinf.hermitian_form(_state_weight(g, K) + _T(K) * Ru * K, *x)
        margin = gain - gamma * gamma * energy_v
        out.add("frequency_gain", text, margin >= 0, margin)
        if energy_v > 0:
            _derive(derived, "gain_sq", gain / energy_v)
    _derive(derived, "gamma", gamma)
    _derive(derived, "t", t)
    return (
        "At the point z = ((1 - t^2) + 2 t i) / (1 + t^2) of the unit circle the closed-loop "
        "transfer matrix T(z) from Rv0^(1/2) v to (Q^(1/2) x, Ru^(1/2) u) of u = -K x has "
        "sigma_max(T(z)) >= gamma: if A - B K is stable its H-infinity norm is at least gamma "
        "(no attenuation below gamma by this controller); if not, its l2 gain is infinite."
        + (_CROSS_TEXT.replace("; the", " The", 1) + "." if "N" in g else "")
    )


_CLAIM_CHECKERS = {
    "stabilizing": _verify_stabilizing,
    "nash": _verify_nash,
    "inner-bound": _verify_inner_bound,
    "projection": _verify_projection,
    "nonconvexity": _verify_nonconvexity,
    "attenuation": _verify_attenuation,
    "no-attenuation": _verify_no_attenuation,
    "norm-lower-bound": _verify_norm_lower_bound,
}


def verify(cert: Any, *, method: str = "auto", limits: CheckerLimits | None = None) -> VerificationReport:
    """Verify a certificate exactly.

    Parameters
    ----------
    cert : dict, str, bytes, os.PathLike, Certificate or Certified
        The certificate object, its JSON text, a path to the file, a
        parsed :class:`~lqverify.certificates.format.Certificate` (the
        same report as its JSON object), or a producer's result (its
        ``certificate`` is verified afresh).
    method : {"auto", "bound", "ldl"}, default "auto"
        (Keyword-only.)  How the definiteness tests are decided
        (:func:`~lqverify.certificates.exact.definiteness`): ``"auto"``
        (the rounding-error bound, the exact elimination when it is
        inconclusive), or one method alone.  Every method is exact; they
        give the same verdicts (``"bound"`` alone may fail to prove a
        singular or nearly singular matrix definite).
    limits : CheckerLimits, optional, keyword-only
        The most bytes, the largest dimension and the longest number read
        (default :data:`~lqverify.certificates.format.DEFAULT_LIMITS`);
        beyond them the certificate is refused unread.

    Returns
    -------
    VerificationReport
        ``valid`` is True iff every non-informational check holds exactly.

    Raises
    ------
    CertificateFormatError
        If the input is not a structurally valid version-1 certificate or
        a fingerprint does not match (:class:`CertificateLimitError`, a
        subclass, if it is beyond ``limits``).
    ValueError
        ``method`` is not ``"auto"``, ``"bound"`` or ``"ldl"``.

    Examples
    --------
    >>> report = verify("certificate.json")  # doctest: +SKIP
    >>> report.valid, [c.name for c in report.failed_checks()]  # doctest: +SKIP
    (True, [])
    """
    if method not in ("auto", "bound", "ldl"):
        raise ValueError(f"method must be 'auto', 'bound' or 'ldl'; got {method!r}")
    inner = getattr(cert, "certificate", None)  # a producer's Certified (duck-typed:
    if isinstance(inner, dict):                 # the checker does not import the producer)
        cert = inner
    # the JSON tree is not needed by the checks: dropped while parsing (not
    # a caller's mapping), it does not add to the peak memory
    parsed = cert if isinstance(cert, Certificate) else _parse_and_drop(cert, limits=limits)
    out = _Checks(cast(Method, method), (limits or DEFAULT_LIMITS).max_exact_work)  # checked above
    out.cheap.update(parsed.short_denominators)
    derived: dict[str, Any] = {}
    conclusion = _CLAIM_CHECKERS[parsed.claim](parsed, out, derived)
    checks = tuple(out.items)
    refused = {str(exc).split(":", 1)[0] for exc in out.refused}
    if out.refused and not any(not c.passed and not c.informational and c.name not in refused
                               for c in checks):
        raise out.refused[0]  # nothing else decides the certificate: not checked (exit 2)
    valid = all(c.passed for c in checks if not c.informational)
    if not valid:
        failed = ", ".join(c.name for c in checks if not c.passed and not c.informational)
        conclusion = (f"NOT CERTIFIED (failed: {failed}). A valid certificate of this claim would "
                      f"show: {conclusion}")
    return VerificationReport(
        valid=valid,
        claim=parsed.claim,
        statement=parsed.statement,
        checks=checks,
        derived=derived,
        conclusion=conclusion,
        game_sha256=parsed.game_sha256,
        content_sha256=parsed.content_sha256,
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, found {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, found {text!r}")
    return value


def add_limit_options(parser: argparse.ArgumentParser) -> None:
    """``--max-bytes``, ``--max-dim``, ``--max-digits`` (the fields of
    :class:`~lqverify.certificates.format.CheckerLimits`), shared with
    ``lqverify verify``."""
    parser.add_argument("--max-bytes", type=_positive_int, default=DEFAULT_LIMITS.max_bytes, metavar="N",
                        help=f"read at most N bytes (default {DEFAULT_LIMITS.max_bytes}, 64 MiB)")
    parser.add_argument("--max-dim", type=_positive_int, default=DEFAULT_LIMITS.max_dim, metavar="N",
                        help=f"largest d, m1, m2 and Z_factor width (default {DEFAULT_LIMITS.max_dim})")
    parser.add_argument("--max-digits", type=_positive_int, default=DEFAULT_LIMITS.max_digits, metavar="N",
                        help=f"longest number, in characters (default {DEFAULT_LIMITS.max_digits})")
    parser.add_argument("--max-exact-work", type=_positive_int, default=DEFAULT_LIMITS.max_exact_work,
                        metavar="N",
                        help="most estimated word operations of one exact definiteness decision "
                             f"(default {DEFAULT_LIMITS.max_exact_work})")


def limits_from_args(args: argparse.Namespace) -> CheckerLimits:
    """The :class:`CheckerLimits` of parsed :func:`add_limit_options`."""
    return CheckerLimits(max_bytes=args.max_bytes, max_dim=args.max_dim, max_digits=args.max_digits,
                         max_exact_work=args.max_exact_work)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point:
    ``checker CERT.json [--json] [--max-bytes N] [--max-dim N] [--max-digits N]``.

    Prints the statement, every check with its margin, the derived
    quantities and the conclusion (or, with ``--json``, the report as JSON).

    Parameters
    ----------
    argv : sequence of str or None, default None
        The arguments after the program name; ``None`` reads
        ``sys.argv[1:]``.

    Returns
    -------
    int
        0 valid, 1 a check fails, 2 malformed certificate or beyond the
        limits (one line on stderr), 3 an internal error (one line, never a
        traceback).

    Raises
    ------
    SystemExit
        From argparse: status 2 for bad usage, 0 for ``--help``.
    """
    parser = argparse.ArgumentParser(
        prog="lqverify-check",
        description="Verify an lqverify certificate in exact rational arithmetic.",
    )
    parser.add_argument("certificate", help="certificate JSON file ('-' reads standard input)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    add_limit_options(parser)
    args = parser.parse_args(argv)
    limits = limits_from_args(args)
    try:
        source: Any = (sys.stdin.buffer.read(limits.max_bytes + 1) if args.certificate == "-"
                       else Path(args.certificate))
        report = verify(source, limits=limits)
    except CertificateLimitError as exc:
        print(f"lqverify-check: not checked: {exc}", file=sys.stderr)
        return 2
    except CertificateFormatError as exc:
        print(f"lqverify-check: malformed certificate: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print("lqverify-check: not checked: beyond the checker's limits (out of memory); "
              "lower --max-bytes / --max-dim / --max-digits or free memory", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - one line, never a traceback
        text = " ".join(str(exc).split())[:300]
        print(f"lqverify-check: internal error ({type(exc).__name__}: {text}); please report it",
              file=sys.stderr)
        return 3
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(report.format_text())
    return 0 if report.valid else 1


if __name__ == "__main__":
    raise SystemExit(main())
