"""The certificate schema (private; re-exported by
:mod:`lqverify.certificates.format`): the format's name and version, the
claim names, the top-level and game keys, and per claim the required and
optional fields of ``parameters`` and ``witness`` with their shapes (the
table in :mod:`lqverify.certificates.format`'s docstring).  Standard library
only.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from ._errors import _describe, _fail

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CLAIMS",
    "GAME_CLAIMS",
    "HINF_CLAIMS",
    "GAME_KEYS",
    "GAME_OPTIONAL_KEYS",
    "CROSS_WEIGHT_CLAIMS",
    "TOP_LEVEL_KEYS",
    "PROJECTION_KINDS",
    "NONCONVEXITY_FORMS",
    "NASH_DEVIATIONS",
    "NO_ATTENUATION_METHODS",
]

FORMAT_NAME = "lqverify-certificate"
FORMAT_VERSION = 1
#: The one registry of claims: the checker reads every one; the claims about
#: the paper's game (:data:`GAME_CLAIMS`) are what ``certify_claim``, ``lqverify
#: certify`` and ``lqverify batch certify`` make; the H-infinity ones
#: (:data:`HINF_CLAIMS`) come from ``gamma``, ``hinfnorm`` and ``certify --claim
#: attenuation``.
GAME_CLAIMS = ("stabilizing", "nash", "inner-bound", "projection", "nonconvexity")
HINF_CLAIMS = ("attenuation", "no-attenuation", "norm-lower-bound")
CLAIMS = GAME_CLAIMS + HINF_CLAIMS
GAME_KEYS = ("A", "B", "C", "Q", "Ru", "Rv", "Sigma0")
#: A cross weight ``N`` (d x m1): stage cost ``x'Qx + 2x'Nu + u'Ru u - v'Rv v``.
#: Fingerprinted only when present, so files without it keep their hashes.
GAME_OPTIONAL_KEYS = ("N",)
#: The claims whose checks model a cross weight (the H-infinity ones; the
#: no-attenuation claim by its conjugate-point method only).
CROSS_WEIGHT_CLAIMS = HINF_CLAIMS
TOP_LEVEL_KEYS = (
    "format",
    "version",
    "claim",
    "statement",
    "game",
    "game_sha256",
    "parameters",
    "witness",
    "producer",
    "content_sha256",
)
PROJECTION_KINDS = ("gd", "ng", "gn")
NONCONVEXITY_FORMS = ("K", "L")
#: The nash claim's deviation classes: every causal policy of the deviating
#: player (needs ``Q - L'Rv L > 0``), or those under which the state tends
#: to zero (``(K', L)`` stabilizing; Assumption 1 (i) suffices).
NASH_DEVIATIONS = ("all-causal", "stabilizing")
#: How a no-attenuation certificate proves ``gamma <= gamma*``.
NO_ATTENUATION_METHODS = ("farkas", "conjugate-point")


_HEX64 = re.compile(r"[0-9a-f]{64}")  # a fingerprint


def _check_keys(obj: Mapping[str, Any], path: str, *, required, optional, context: str) -> None:
    missing = [k for k in required if k not in obj]
    if missing:
        names = ", ".join(f"{path}.{k}" for k in missing)
        raise _fail(f"missing field{'s' if len(missing) > 1 else ''} {names} (required for {context})", path)
    allowed = set(required) | set(optional)
    extra = sorted(str(k) for k in obj if k not in allowed)
    if extra:
        raise _fail(
            f"{path} has unexpected field{'s' if len(extra) > 1 else ''} "
            f"{', '.join(repr(k) for k in extra)}; {context} allows: {', '.join(sorted(allowed))}",
            path,
        )


def _parse_choice(value: Any, path: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise _fail(
            f"{path} must be one of {', '.join(repr(c) for c in choices)}; found {_describe(value)}",
            path,
        )
    return value


# Field specifications: ("matrix", rows, cols, text) | ("factor", rows, text)
# | ("vector", n, text) | ("scalar",) | ("choice", choices).
def _field_specs(claim: str, params: Mapping[str, Any], d: int, m1: int, m2: int):
    """Required and optional fields of ``parameters`` and ``witness``.

    Returns ``(param_required, param_optional, witness_required,
    witness_optional, context)`` where each is a dict name -> spec; the
    choice fields (``kind``, ``form``, ``deviations``, ``method``) are
    parsed first because other fields depend on them.
    """
    sq = ("matrix", d, d, "d x d")
    gain_K = ("matrix", m1, d, "m1 x d")
    gain_L = ("matrix", m2, d, "m2 x d")
    scalar = ("scalar",)
    context = f"claim {claim!r}"
    if claim == "stabilizing":
        return {"K": gain_K, "L": gain_L}, {}, {"X": sq}, {}, context
    if claim == "nash":
        deviations = (_parse_choice(params["deviations"], "parameters.deviations", NASH_DEVIATIONS)
                      if "deviations" in params else "all-causal")
        witness: dict[str, tuple[Any, ...]] = {"P_lower": sq, "P_upper": sq}
        if deviations == "stabilizing":
            witness["X"] = sq
        return (
            {"K": gain_K, "L": gain_L},
            {"eps_bound": scalar, "deviations": ("choice", NASH_DEVIATIONS)},
            witness,
            {},
            f"{context} with deviations {deviations!r}",
        )
    if claim == "inner-bound":
        return (
            {"L": gain_L},
            {},
            {"K": gain_K, "X": sq, "P_hat": sq, "P_L_lower": sq, "nash_L": gain_L, "P_star_lower": sq},
            {},
            context,
        )
    if claim == "projection":
        if "kind" not in params:
            raise _fail(f"missing field parameters.kind (required for {context})", "parameters")
        kind = _parse_choice(params["kind"], "parameters.kind", PROJECTION_KINDS)
        required = {"L_tilde": gain_L, "zeta": scalar, "kind": ("choice", PROJECTION_KINDS)}
        if kind in ("ng", "gn"):
            required["Sigma"] = sq
        if kind == "gn":
            required["W"] = ("matrix", m2, m2, "m2 x m2")
        witness = {"L_hat": gain_L, "Z_factor": ("factor", d + m2, "(d+m2) x r, r >= 0")}
        return required, {"eps_sq_bound": scalar}, witness, {}, f"{context} with kind {kind!r}"
    if claim == "nonconvexity":
        if "form" not in params:
            raise _fail(f"missing field parameters.form (required for {context})", "parameters")
        form = _parse_choice(params["form"], "parameters.form", NONCONVEXITY_FORMS)
        fixed, varying = (gain_L, gain_K) if form == "K" else (gain_K, gain_L)
        return (
            {"form": ("choice", NONCONVEXITY_FORMS), "fixed": fixed},
            {},
            {"G1": varying, "G2": varying, "X1": sq, "X2": sq, "Y": sq, "z": ("vector", d, "d")},
            {},
            f"{context} with form {form!r}",
        )
    if claim == "attenuation":
        # X: a Stein witness of A - B K (needed when Q is singular)
        return {"K": gain_K, "gamma": scalar}, {}, {"P": sq}, {"X": sq}, context
    if claim == "no-attenuation":
        method = (_parse_choice(params["method"], "parameters.method", NO_ATTENUATION_METHODS)
                  if "method" in params else "farkas")
        optional = {"method": ("choice", NO_ATTENUATION_METHODS)}
        if method == "conjugate-point":
            witness = {"horizon": scalar, "w": ("vector", m2, "m2")}
        else:
            n = 3 * d + m2 + m1
            witness = {"Z": ("matrix", n, n, "(3 d + m2 + m1) square")}
        return {"gamma": scalar}, optional, witness, {}, f"{context} with method {method!r}"
    if claim == "norm-lower-bound":
        vec = ("vector", m2, "m2")
        return ({"K": gain_K, "gamma": scalar, "t": scalar}, {}, {"v_re": vec, "v_im": vec}, {},
                context)
    raise AssertionError(claim)  # pragma: no cover - claim validated before


def _row_width(rows: Any, path: str) -> int:
    """The common length of the rows of a non-empty matrix ``rows``; raises
    naming ``path`` when a row is not a list or the rows are ragged.  (The
    one row check of both the parser and the canonical encoding.)"""
    ncols: int | None = None
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)):
            raise _fail(f"{path}[{i}] must be a row (a list of numbers); found {_describe(row)}", path)
        if ncols is None:
            ncols = len(row)
        elif len(row) != ncols:
            raise _fail(
                f"{path} is not rectangular: row {i} has {len(row)} entries but row 0 has {ncols}",
                path,
            )
    assert ncols is not None  # rows is non-empty (both callers check first)
    return ncols
