"""Mutation testing of the mathematical core, per suite (``make mutation``).

mutmut (configured in ``[tool.mutmut]`` of ``pyproject.toml``) mutates the
core one change at a time and runs, per mutant, only the tests that reach
the mutated function.  To score each suite, this script runs it twice, each
in its own clean clone of the committed project under ``WORKDIR``:

``run property``
    the mutants against ``property_tests/`` alone;
``run tests``
    the mutants that ``property_tests/`` did not kill, against ``tests/``
    (so "both suites" = killed by either);
``table``
    reads both runs' verdicts and writes ``docs/mutation.md`` (the score
    per module and suite, and every surviving mutant with its change and
    its reason) and the summary between the ``<!-- mutation:begin -->`` and
    ``<!-- mutation:end -->`` markers of ``docs/theorem-checks.md``.

Runs are resumable (mutmut keeps its verdicts in the clone's ``mutants/``):
rerunning after new commits re-tests only what the changes affect -- but a
test file that changed resets every function its tests reached (a weaker
test could un-kill), so a new test in a module that reaches the whole core
re-runs most of it.  Each mutant's tests (mutmut's: those that reach the
mutated function) run fastest first (the project's ``conftest.py``), so a
killed mutant costs its cheapest failing test; a survivor costs all of them.
The hypothesis profile is ``mutation`` (the ci profile's derandomized
examples, without shrinking).  The functions of the program's interface
(``INTERFACE``: game files, the checker's command line, text and JSON
output, python-control interop) are scored in a table of their own.  Verdicts: ``killed`` (a test failed), ``timeout``
(the tests took more than ``timeout_multiplier`` times their usual time;
counted as caught, shown apart), ``survived``, ``no tests`` (no test of the
suite reaches the function).

A surviving mutant is *equivalent* when no input can tell it from the
original; ``EQUIVALENT`` below lists those with the reason, and the score is
killed / (mutants - equivalent).  Every other survivor is listed as such.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import fnmatch
import json
import math
import os
import re
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITES = {"property": "property_tests/", "tests": "tests/"}
BEGIN, END = "<!-- mutation:begin -->", "<!-- mutation:end -->"

#: Surviving mutants no input can distinguish from the original, with why.
#: Keys are mutmut's mutant names; see docs/mutation.md for each change.
_DT = ("the continuous-time test `dt is False or dt == 0 or (dt is not True and not dt > 0)` "
       "decides every dt the same way: ")
_ASFLOAT = ("the constructor converts every matrix with np.array(..., dtype=float) "
            "(game._as_matrix), so the game of a real system is the same")
_DISCARDED = ("np.where(close, ...) discards the divided difference wherever `close` holds, and "
              "only there is the denominator changed")
_FITMAX = ("the line runs only for 2 <= k <= m2 = Y.shape[0] (k = 1 takes the `continue`; "
           "Y = Rv L X_k has m2 rows), where k (k + 1) / 2 <= m2 k, and so is each mutated "
           "second argument: max(...) is m2 k either way")
EQUIVALENT: dict[str, str] = {
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_23":
        _DT + "`dt is False and dt == 0` is dt is False, already the first clause's case",
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_30":
        _DT + "`dt is not False` differs from `dt is not True` only at dt True (then `not dt > 0` "
        "is False either way) and dt False (caught by the first clause)",
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_32":
        _DT + "`not dt >= 0` differs from `not dt > 0` only at dt == 0, caught by `dt == 0`",
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_37": _ASFLOAT,
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_39": _ASFLOAT,
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_68": _ASFLOAT,
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace__mutmut_70": _ASFLOAT,
    "lqverify.certificates.checker.xǁ_Checksǁnot_evaluated__mutmut_3":
        "_Checks.add stores bool(passed), and bool(None) is False",
    **{f"lqverify.stein.x__quasi_triangular_eigenvalues__mutmut_{i}":
       "LAPACK's real Schur form is standardized (dgees): a 2x2 block has equal diagonal "
       "entries, so a == dd and any change of the (a - dd) term is multiplied by 0"
       for i in (28, 29, 31, 32)},
    **{f"lqverify.projections.x__project_sdp__mutmut_{i}":
       "_certify recomputes the margin when it is not given: the same number"
       for i in (82, 86)},
    "lqverify.stein.xǁSteinSolverǁ_cayley__mutmut_4":
        "LAPACK getrs' trans = 2 is the conjugate transpose, the transpose (trans = 1) for real "
        "matrices",
    "lqverify.projections.x__ball_jacobian__mutmut_18":
        "h(lam) = min(1, lam^-1/2): at lam = 1 both branches give 1",
    **{f"lqverify.validation.x__definiteness_floor__mutmut_{i}":
       "||M||_2 without -lambda_min (or with max(lambda_min, lambda_max)) differs only when "
       "lambda_min < 0 and |lambda_min| > lambda_max; then M is not PD either way, and PSD needs "
       "lambda_min >= -floor, false for a normal |lambda_min| (>= 2^52 spacings > PD_ULPS n "
       "spacings) under both floors, and for a subnormal one both floors are PD_ULPS n 2^-1074"
       for i in (5, 8)},
    **{f"lqverify.projections.x_project__mutmut_{i}":
       "_certify recomputes the margin when it is not given: _margin of the same L, the number "
       "_into_omega returned (its margin(t) is _margin(t L), and it returns that t L)"
       for i in (103, 107, 157, 161, 203, 207)},
    **{f"lqverify.projections.x__certify__mutmut_{i}":
       "_kkt recomputes the margin when it is not given: _margin of the same L, the number "
       "_certify has (its caller's _into_omega margin, or _margin(L) itself)"
       for i in (155, 159)},
    **{f"lqverify.riccati.dare.x_solve_dare__mutmut_{i}":
       "newton_polish recomputes the residual when it is not given: dare_residual(P) is the "
       "same _residual_terms and relative_residual on the same arrays"
       for i in (84, 91)},
    "lqverify.riccati.dare.x_solve_dare__mutmut_75":
        "with max_newton = 0, newton_polish(max_iter=0) takes no step and returns (P, residual, "
        "0): the solution, residual, method and iterations are unchanged",
    "lqverify.riccati.dare.x__sda_steps__mutmut_58":
        "norm_A = 0 happens only at the first step with A = 0 (dH = 0, so change = 0 stops the "
        "loop whatever the ratio) -- a later A_next = 0 gave ratio 0 and stopped the step before",
    **{f"lqverify.projections.x__dual_newton__mutmut_{i}":
       "A and B are square (the symmetric matrices of _quadratic): shape[0] == shape[1]"
       for i in (1, 3, 14, 24)},
    "lqverify.projections.xǁ_DualNewtonǁ__init____mutmut_2":
        "A is square (a symmetric matrix of _quadratic): shape[1] == shape[0]",
    "lqverify.projections.xǁ_DualNewtonǁpsd_jacobian__mutmut_44": _DISCARDED,
    "lqverify.game.xǁZeroSumLQGameǁundetectable_modes__mutmut_39":
        "Q.astype(None) is a float64 copy, and np.vstack with the complex A - lambda I makes "
        "it complex: the same matrix",
    "lqverify.game.xǁZeroSumLQGameǁundetectable_modes__mutmut_41":
        "np.linalg.svd tests `if compute_uv:`, and None is falsy: the singular values alone, "
        "as with False",
    "lqverify.certificates.exact.x_asymmetry__mutmut_12":
        "scanning j < i too finds nothing first: an asymmetric (i, j) with j < i is the pair "
        "(j, i), found in the earlier row j",
    "lqverify.certificates.exact.x_definiteness__mutmut_70":
        "suffix is read only under `if negated and detail`: its value when not negated is unused",
    **{f"lqverify.certificates.exact.x_trace_product__mutmut_{i}":
       "sum from the int 0 instead of fmpz(0), fmpq(total) for fmpq(total, 1): the same "
       "rational (an empty sum is 0 either way)"
       for i in (11, 23)},
    "lqverify.projections.x__ball_jacobian__mutmut_95": _DISCARDED,
    "lqverify.projections.x__eigh__mutmut_2": "X is square (a symmetric matrix): shape[0] == shape[1]",
    "lqverify.projections.x__eigh__mutmut_6":
        "with subset None the slices w[:None], U[:, :None] are w and U themselves (views of the "
        "same arrays, the same numbers)",
    **{f"lqverify.projections.x__eigh__mutmut_{i}":
       "scipy.linalg.eigh's default driver for a standard problem (b None) is 'evr', the "
       "driver named: the same LAPACK call"
       for i in (14, 18)},
    "lqverify.certificates.exact.x__bound_test__mutmut_58":
        "`return` (None) for the `break` at a shift <= 0: the loop is left with margin None "
        "either way (a margin found breaks the loop first), and then `if margin is None: "
        "return None`",
    **{f"lqverify.certificates.exact.x_to_float__mutmut_{i}":
       "p / d overflows only for |p| > 1.8e308 (d >= 1), so p > 0, p > 1 and p >= 0 give the "
       "sign alike"
       for i in (9, 10)},
    **{f"lqverify.certificates.exact.x__scaled__mutmut_{i}":
       "at an exponent of exactly 0 both branches leave the numbers alone (N * 1 and den << 0, "
       "x << 0 and den << 0)"
       for i in (24, 25, 50, 51)},
    "lqverify.certificates.exact.x__exact_bound__mutmut_29":
        "at S = 0 the next test, norm_sq < (S den)^2 = 0, is false for every norm_sq >= 0: None "
        "either way",
    **{f"lqverify.certificates.exact.x__exact_bound__mutmut_{i}":
       "the early exit norm_sq < (S den)^2 is exact r < s; when it fails, the upper bound r' "
       ">= r >= s of sqrt_upper makes margin = s - r' <= 0, and the later `not margin > 0` "
       "returns None: the early exit decides nothing of its own, loosened or not"
       for i in (51, 54)},
    **{f"lqverify.certificates.exact.x__lambda_min_estimate__mutmut_{i}":
       "the initial values of y and z are never read: the forward (backward) substitution "
       "assigns y[i] (z[i]) before any later row reads it"
       for i in (12, 27)},
    "lqverify.certificates.exact.x__lambda_min_estimate__mutmut_8":
        "the initial lam is returned only after zero steps, and its one caller uses the default "
        "8 (each step assigns lam or returns 0.0)",
    "lqverify.stein.xǁSteinSolverǁ_solve__mutmut_19":
        "numpy's reshape takes any negative size as the one to infer: W.reshape(-2) is "
        "W.reshape(-1)",
    "lqverify.stein.xǁSteinSolverǁ_solve__mutmut_22":
        "LAPACK getrs' trans = 2 is the conjugate transpose, the transpose (trans = 1) for real "
        "matrices",
    "lqverify.stein.xǁSteinSolverǁ__init____mutmut_52": "scipy.linalg.schur's default output is 'real', the one named",
    "lqverify.riccati.dare.x__sda_steps__mutmut_2": "A is square (the state matrix): shape[0] == shape[1]",
    **{f"lqverify.projections.x__spd_inverse__mutmut_{i}":
       "a shortcut not taken gives the same numbers: LAPACK's inverse of I is I exactly, of a "
       "1 x 1 matrix the one division 1/x, and symmetrize leaves both as they are (X square "
       "for shape[1])"
       for i in (1, 2, 6, 8, 9)},
    **{f"lqverify.projections.x__gram_norm2__mutmut_{i}":
       "the Gram matrix is square, so the 1 x 1 shortcut is missed only for a 1 x 1 gram, whose "
       "eigvalsh (LAPACK syevd sets w = a11 for n = 1) of symmetrize(g) = (g + g)/2 = g is g"
       for i in (8, 9)},
    "lqverify.projections.xǁ_DualNewtonǁpsd_jacobian__mutmut_9":
        "ndarray.astype(None) is astype(float64), numpy's default dtype: the same array",
    "lqverify.projections.x__into_omega__mutmut_33":
        "at ||N||_2 = 1 exactly the factor is 1/1 = 1.0, and margin(1.0) is the m1 < 0 already "
        "found: the search goes on from hi = 1.0 either way",
    "lqverify.projections.x__into_omega__mutmut_68":
        "the bisection always ends by its break before 60 halvings: its bracket is hi 2^j eps "
        "(the ladder's last delta, j <= 51, delta < 1) with lo >= hi / 2, i.e. at most "
        "2^(j+2) <= 2^53 ulps of lo, so adjacent floats are reached within 54 halvings",
    "lqverify.game.x__as_matrix__mutmut_42":
        "numpy treats any negative reshape dimension as the unknown one, so reshape(-2, 1) is "
        "reshape(-1, 1) for every size",
    "lqverify.game.x_validate_game__mutmut_49":
        "_as_matrix reads `name` only in its error messages and in the 1-D branch of B and C; "
        "np.eye(d) is a 2-D float array that raises no error, so the name is never read",
    "lqverify.policy.x__stable_solver__mutmut_9":
        "abs(rho - 1.0) == _BOUNDARY never holds: for rho in [0.5, 2) rho - 1.0 is exact and a "
        "multiple of 2^-53, and fl(1e-8) * 2^53 is not an integer; elsewhere |rho - 1| >= 0.5 "
        "(NaN fails both)",
    "lqverify.policy.x__stable_solver__mutmut_12":
        "_require_stable reads A_cl only when rho is None, and rho is a float on every path of "
        "_stable_solver",
    "lqverify.validation.x__definiteness_floor__mutmut_7":
        "eigvalsh returns ascending eigenvalues, so max(-eig[0], eig[-1]) >= 0 and the trailing "
        "0.0 (kept only when first maximal) never changes the maximum, -0.0 included, for the "
        "finite matrices every caller passes",
    "lqverify.stein.xǁSteinSolverǁ__init____mutmut_50":
        "scipy.linalg.schur only tests `if check_finite:`, and None and False are both falsy",
    "lqverify.stein.xǁSteinSolverǁ_solve__mutmut_4":
        "the only caller, _refined, passes the result through symmetrize, where (1, 0) + (0, 1) "
        "broadcasts to the (0, 0) zeros of the original; at n = 0 no refinement runs "
        "(relative_residual of empty terms is 0)",
    "lqverify.stein.xǁSteinSolverǁ_solve__mutmut_5":
        "the only caller, _refined, passes the result through symmetrize, where (0, 1) + (1, 0) "
        "broadcasts to the (0, 0) zeros of the original; at n = 0 no refinement runs "
        "(relative_residual of empty terms is 0)",
    "lqverify.projections.x__into_ball__mutmut_20":
        "at ||N||_2 = 1 exactly the mutant returns N / 1.0, which is N entry for entry (a copy, "
        "equal bit for bit)",
    "lqverify.projections.x__ball__mutmut_4":
        "numpy.linalg.svd only tests `if full_matrices:`, and None and False are both falsy",
    "lqverify.projections.x__into_ball__mutmut_12":
        "numpy.linalg.svd only tests `if compute_uv:`, and None and False are both falsy",
    "lqverify.projections.x__ball__mutmut_21":
        "at tau == 0, clipped[s >= 1.0] = 1.0 rewrites entries np.minimum(s, 1.0) already set to "
        "1 (NaN fails >= both ways; tau < 0 skips the branch both ways)",
    "lqverify.projections.x__newton__mutmut_69":
        "at tau == 0.0 the mutant recomputes residual(N, 0.0)[2] from the same N that produced R,"
        " deterministically: the same array bit for bit",
    "lqverify.projections.x__newton__mutmut_72":
        "tau is min(ACTIVE_FACTOR * rn, ACTIVE_TAU_MAX) <= 0.01 or 0.0, never 1.0, so the mutant "
        "always recomputes R_tau, which is mutant 69 (the same array)",
    "lqverify.certificates.exact.x__ldl_scan__mutmut_22":
        "at pivot == min_pivot the mutant rebinds min_pivot to an equal fmpq (flint compares by "
        "value), so the margin returned is the same rational",
    "lqverify.certificates.exact.x__ldl_scan__mutmut_61":
        "the extra j < i iterations only write entries below the diagonal of row i, which "
        "_ldl_scan never reads (it reads rk[k], rk[j] for j > k, rk[i] for i > k and ai[j] for j "
        ">= i), and // by prev >= 1 cannot raise",
    "lqverify.certificates.exact.x__ldl_scan__mutmut_68":
        "the extra j < i iterations only write entries below the diagonal of row i, which "
        "_ldl_scan never reads (it reads rk[k], rk[j] for j > k, rk[i] for i > k and ai[j] for j "
        ">= i), and // by prev >= 1 cannot raise",
    "lqverify.certificates.exact.x__ldl_scan__mutmut_64":
        "the entries are fmpz (N.tolist() of an fmpz_mat), and flint's fmpz / fmpz is exact "
        "division returning an fmpz; every division here is exact (Sylvester's identity, as the "
        "docstring states), so / and // agree",
    "lqverify.certificates.exact.x__ldl_scan__mutmut_71":
        "the entries are fmpz (N.tolist() of an fmpz_mat), and flint's fmpz / fmpz is exact "
        "division returning an fmpz; every division here is exact (Sylvester's identity, as the "
        "docstring states), so / and // agree",
    "lqverify.certificates.exact.x__bound_test__mutmut_56":
        "the only shifts with `shift > 0` false and `shift >= 0` true are +-0.0, where the "
        "mutant's _float_cholesky(a, 0.0) has already succeeded as `unshifted` and "
        "_exact_bound(..., 0.0) returns None (floor(ldexp(0.0, 124)) == 0), so it returns None as"
        " the break does",
    "lqverify.certificates.exact.x_sqrt_upper__mutmut_18":
        "it only makes k larger; with the original k, s >= 2^69, so the float F = (sqrt(q) "
        "rounded up) is a multiple of 2^-k, the dyadic u lies in [sqrt(q), F] and rounds up to F,"
        " which a larger k keeps (subnormals and inf included)",
    "lqverify.certificates.exact.x_sqrt_upper__mutmut_21":
        "it only makes k larger; with the original k, s >= 2^69, so the float F = (sqrt(q) "
        "rounded up) is a multiple of 2^-k, the dyadic u lies in [sqrt(q), F] and rounds up to F,"
        " which a larger k keeps (subnormals and inf included)",
    "lqverify.certificates.checker.x__no_attenuation_blocks__mutmut_5":
        "starts gains a sixth element, sum(sizes), which blk never indexes (a and b range over "
        "range(5))",
    "lqverify.projections.x__eigh__mutmut_15":
        "scipy.linalg.eigh uses check_finite only as `np.asarray_chkfinite if check_finite else "
        "np.asarray` (_asarray_validated): None is falsy, as False",
    "lqverify.projections.x__eigh__mutmut_26":
        "scipy.linalg.eigh uses check_finite only as `np.asarray_chkfinite if check_finite else "
        "np.asarray` (_asarray_validated): None is falsy, as False",
    "lqverify.projections.x__fit_multipliers__mutmut_58":
        "numpy.linalg.svd only tests `if full_matrices:`, and None and False are both falsy",
    **{f"lqverify.projections.x__fit_multipliers__mutmut_{i}": _FITMAX
       for i in (78, 79, 80, 81, 82)},
}


#: Functions of the mutated modules that are the program's interface, not its
#: mathematics: file and JSON I/O, the command line, text output, interop.
#: They are mutated and scored like the rest, in their own table; the score
#: of issue 14's must-show is the mathematics' (these are contracts of the
#: code, whose tests live in tests/, not results of the paper).
INTERFACE: dict[str, str] = {
    "lqverify.game.x_game_from_dict*": "game files: JSON to a game",
    "lqverify.game.x__matrix_from_json*": "game files: JSON to a matrix",
    "lqverify.game.x_game_from_bytes*": "game files: bytes to a game",
    "lqverify.game.x_game_to_dict*": "game files: a game to JSON",
    "lqverify.game.x_save_game*": "game files: writing",
    "lqverify.game.x_load_game*": "game files: reading",
    "lqverify.game.x_builtin_game*": "the CLI's names of the paper's cases",
    "lqverify.game.xǁZeroSumLQGameǁfrom_statespace*": "python-control interop",
    "lqverify.game.xǁZeroSumLQGameǁto_statespace*": "python-control interop",
    "lqverify.game.xǁZeroSumLQGameǁ__repr__*": "text output",
    "lqverify.game.xǁZeroSumLQGameǁ__eq__*": "value semantics of the game object (file round trips)",
    "lqverify.riccati.gare.x__fmt_complex*": "text of messages",
    "lqverify.certificates.checker.x_main*": "the checker's command line",
    "lqverify.certificates.checker.x_add_limit_options*": "the checker's command line",
    "lqverify.certificates.checker.x_limits_from_args*": "the checker's command line",
    "lqverify.certificates.checker.x__positive_int*": "the checker's command line",
    "lqverify.certificates.checker.xǁVerificationReportǁformat_text*": "text output",
    "lqverify.certificates.checker.x__printable*": "text output",
    "lqverify.certificates.checker.xǁVerificationReportǁto_dict*": "JSON output",
    "lqverify.certificates.checker.xǁCheckǁto_dict*": "JSON output",
    "lqverify.certificates.checker.x__json_float*": "JSON output",
}


def part(key: str) -> str:
    """``"interface"`` for a mutant of :data:`INTERFACE`, else ``"mathematics"``."""
    return "interface" if any(fnmatch.fnmatch(key, g) for g in INTERFACE) else "mathematics"


def _status_by_exit_code():
    from mutmut.stats import status_by_exit_code

    return status_by_exit_code


def _clone(suite: str, workdir: Path, rev: str = "HEAD") -> Path:
    proj = workdir / suite / "proj"
    if not proj.exists():
        proj.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "clone", "-q", str(ROOT), str(proj)], check=True)
    # the committed project (HEAD, or the commit asked for), keeping mutmut's
    # verdicts (mutants/ is ignored)
    subprocess.run(["git", "-C", str(proj), "fetch", "-q", str(ROOT), rev], check=True)
    subprocess.run(["git", "-C", str(proj), "reset", "-q", "--hard", "FETCH_HEAD"], check=True)
    cfg = proj / "pyproject.toml"
    text = cfg.read_text()
    old = 'pytest_add_cli_args_test_selection = ["tests/", "property_tests/"]'
    if old not in text:
        raise SystemExit(f"{cfg}: [tool.mutmut] has no line {old!r} to narrow to one suite")
    cfg.write_text(text.replace(old, f'pytest_add_cli_args_test_selection = ["{SUITES[suite]}"]'))
    return proj


def verdicts(proj: Path) -> dict[str, str]:
    """mutant name -> status, from the ``.meta`` files of a run."""
    status = _status_by_exit_code()
    out: dict[str, str] = {}
    for meta in sorted((proj / "mutants").rglob("*.py.meta")):
        for attempt in range(5):  # a running mutmut rewrites these files
            try:
                data = json.loads(meta.read_text())
                break
            except json.JSONDecodeError:
                if attempt == 4:
                    raise SystemExit(f"{meta}: not JSON (is mutmut writing it? try again)")
                time.sleep(0.5)
        for key, code in data.get("exit_code_by_key", {}).items():
            out[key] = status[code]
    return out


def budgets(workdir: Path, suite: str) -> dict[str, float]:
    """Mutants of ``suite`` whose last run had its tests cut to a budget:
    mutant -> seconds (from the log the project's ``conftest.py`` writes)."""
    log = workdir / suite / "proj" / "mutants" / "mutmut-budget.log"
    last: dict[str, float] = {}
    if log.exists():
        for line in log.read_text().splitlines():
            name, _, b = line.partition("\t")
            last[name] = float(b or 0)
    return {k: b for k, b in last.items() if b > 0}


def run(suite: str, workdir: Path, children: int, only: list[str] | None = None,
        budget: float = 0.0, rev: str = "HEAD") -> int:
    proj = _clone(suite, workdir, rev)
    names: list[str] = list(only or [])
    if suite == "tests":
        prop = workdir / "property" / "proj"
        if not (prop / "mutants").exists():
            raise SystemExit("run the property suite first: tools/mutation.py run property")
        # (mutants the property run has not reached yet wait for it)
        left = sorted(k for k, s in verdicts(prop).items()
                      if s not in ("killed", "timeout", "not checked"))
        names = [k for k in left if not only or any(fnmatch.fnmatch(k, p) for p in only)]
        if not names:
            print("property_tests/ killed every mutant: nothing for tests/ to do")
            return 0
        # Named mutants are always re-run by mutmut, so only those without a
        # tests/ verdict are named (resumable; mutmut itself resets the verdicts
        # that source or test edits make stale, and the next run names them).
        # --only names them all again (a deliberate re-run).
        done = verdicts(proj) if (proj / "mutants").exists() else {}
        if not only:
            names = [k for k in names if done.get(k, "not checked") == "not checked"]
        if not names:
            print("every mutant property_tests/ left has a tests/ verdict")
            return 0
    # (time limits in tests stretched: mutmut's tracing slows every test)
    # One BLAS thread per mutant: mutmut's time limit is on CPU time, which a
    # multithreaded BLAS inflates beyond the wall time the stats run measured.
    # (It did not stop equivalent mutants timing out in the tests/ leg, which
    # is why the table counts a tests/ timeout as survived.)
    env = dict(os.environ, HYPOTHESIS_PROFILE="mutation", LQVERIFY_TEST_TIME_SCALE="10",
               LQVERIFY_MUTATION_BUDGET=str(budget), OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    mutmut = Path(sys.executable).with_name("mutmut")
    return subprocess.run([str(mutmut), "run", "--max-children", str(children), *names],
                          cwd=proj, env=env).returncode


def _module(key: str) -> str:
    mod = key.split(".x_")[0].split(".xǁ")[0]
    return mod.replace(".", "/") + ".py"


def _functions(path: Path) -> dict[str, str]:
    src = path.read_text()
    lines = src.splitlines()
    return {n.name: "\n".join(lines[n.lineno - 1:n.end_lineno]) for n in ast.walk(ast.parse(src))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}


def change(proj: Path, key: str, cache: dict) -> str:
    """The changed lines of a mutant (``-`` original, ``+`` mutant)."""
    module, _, name = key.rpartition(".")
    path = proj / "mutants" / (module.replace(".", "/") + ".py")
    if path not in cache:
        cache[path] = _functions(path)
    funcs = cache[path]
    base = name.rsplit("__mutmut_", 1)[0]
    orig, mut = funcs.get(base + "__mutmut_orig", ""), funcs.get(name, "")
    mut = mut.replace(name, base + "__mutmut_orig", 1)
    lines = [ln for ln in difflib.unified_diff(orig.splitlines(), mut.splitlines(), lineterm="", n=0)
             if ln[:1] in "+-" and not ln.startswith(("+++", "---"))]
    return " / ".join(" ".join(ln.split()) for ln in lines)[:300]


_STRING = re.compile(r'f?"(?:[^"\\\\]|\\\\.)*"')


#: Calls whose string arguments only label: a check's name and stated
#: condition, a derived number's key (the checker), an error's message.
_LABEL_CALLS = ("out.add(", "out.definite(", "out.symmetric(", "out.not_evaluated(", "_derive(")


_TIE = ("an exact tie between a computed float and its bound (the one input where < and <= "
        "differ), not constructed")
_RULE = ("a constant of a stopping or acceptance rule: the drawn problems never come near enough "
         "to it for the path to change (Newton's steps cross such thresholds by orders of "
         "magnitude), and the step-by-step tests compare only the iterations decided by more than"
         " rounding")
_DRIVER = ("only the LAPACK driver changes (evr for evd): both are backward stable and agree to "
           "rounding; no contract prefers one")
_GUARD = ("the barrier's line search starts at 0.99 of the step to the boundary of Gamma > 0, so "
          "every trial has lambda_min(Gamma^-1/2 trial Gamma^-1/2) >= 0.01: the guard w_t[0] > 0 "
          "fails only by rounding, for Gamma with condition near 1e14")
_NEVER = ("the line search's lower bound is reached only at the end of a few ill-conditioned "
          "paths (2 of 400 drawn with condition 1e6 of A and b), where psi's increments are at "
          "rounding level and the step-by-step test does not compare")

#: Surviving mutants that inputs could tell apart but that are accepted, with
#: why (they stay in the counts, as not killed).
ACCEPTED: dict[str, str] = {
    "lqverify.certificates.checker.x__verify_projection__mutmut_108":
        "a negative row count makes FLINT abort the test process ('Unable to allocate memory'): "
        "caught, but as a crash, which mutmut calls suspicious, not killed",
    "lqverify.policy.x__stable_solver__mutmut_13":
        "_require_stable recomputes rho from eigvals(A_cl): for d <= 9 the Stein solver's rho is "
        "that same number, beyond, the Cayley/Schur radius agrees with it to rounding, so they "
        "decide rho < 1 apart only within rounding of 1",
    "lqverify.policy.x__stable_solver__mutmut_15":
        "_require_stable recomputes rho from eigvals(A_cl): for d <= 9 the Stein solver's rho is "
        "that same number, beyond, the Cayley/Schur radius agrees with it to rounding, so they "
        "decide rho < 1 apart only within rounding of 1",
    "lqverify.projections.x__dual_start__mutmut_13":
        "needs an eigenvalue of N0 N0^T exactly 1.0 in a direction where A is not a multiple of I"
        " (otherwise gamma_i = 0 either way); not constructed",
    "lqverify.projections.x__dual_start__mutmut_22":
        "the per-direction Newton meets its 1e-3 stop within a few steps: the 30th is never "
        "reached",
    "lqverify.projections.x__dual_start__mutmut_52": _TIE,
    "lqverify.projections.x__eigh__mutmut_25": _DRIVER,
    "lqverify.projections.x__eigh__mutmut_28": _DRIVER,
    "lqverify.projections.x__fit_multipliers__mutmut_12":
        "all eigenvectors instead of the kmax smallest: the same vectors up to rounding (evd for "
        "evr; see _eigh)",
    "lqverify.projections.x__fit_multipliers__mutmut_14":
        "all eigenvectors instead of the kmax smallest: the same vectors up to rounding (evd for "
        "evr; see _eigh)",
    "lqverify.projections.x__fit_multipliers__mutmut_99":
        "out=None leaves the entries where den = 0 uninitialized: what they hold is the "
        "allocator's, and on the inputs tried they were zeros, so no deterministic test",
    "lqverify.projections.x__gram_norm2__mutmut_5":
        "for square X, X X^T instead of X^T X: the same eigenvalues, computed to rounding",
    "lqverify.projections.x__newton__mutmut_107": _TIE,
    "lqverify.projections.x__secular_newton__mutmut_43": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_47": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_51":
        "mu reaches mu_end after 8 shrinks by 0.1, where rounding makes mu and mu_end differ by "
        "an ulp or so either way; < and <= differ only at equality",
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_77":
        _TIE + " (lo exactly 0)",
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_80":
        "moved starts True: different only when the line search finds no step; " + _NEVER,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_81": _NEVER,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_82":
        "a lower bound of 2^-9 for 2^-20: steps below 2^-10 are needed only at the end of a "
        "few ill-conditioned paths (5 of 400 drawn), where psi's increments are at rounding "
        "level and the step-by-step test does not compare",
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_105": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_104":
        "differs only in a search that gets down to its last trial, alpha = 2^-10 exactly, "
        "and accepts there; not met on the drawn problems",
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_83": _NEVER,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_91": _GUARD,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_93": _GUARD,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_94": _GUARD,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_106": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁbarrier__mutmut_108": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_2": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_3": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_8": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_12": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_122": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_124": _RULE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_50": _TIE,
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_51":
        "which weight the stopping test is made with changes only in a first step whose weight c0"
        " is below half of ||Gamma||_2 (tiny A and B); there the next steps decide alike",
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_52":
        "for c_it = max(c0, ||Gamma||_2) = ||Gamma||_2 the recomputed map is the same map; it "
        "differs only for c0 between ||Gamma||_2 and 1.5 ||Gamma||_2, where both weights decide "
        "alike on the drawn problems",
    "lqverify.riccati.dare.x_newton_polish__mutmut_66":
        "needs res_new == res with P_new != P, an exact tie of residuals of different matrices",
    "lqverify.riccati.dare.x_newton_polish__mutmut_70":
        _TIE + " (a change of exactly 8 eps)",
    "lqverify.riccati.dare.x_newton_polish__mutmut_72":
        _TIE + " (a residual of exactly eps)",
    "lqverify.riccati.dare.x_solve_dare__mutmut_1":
        "the default cap of 50 Newton steps is never reached: the polish converges quadratically "
        "from the doubling's or QZ's answer",
    "lqverify.stein.xǁSteinSolverǁ__init____mutmut_7":
        "n read from F's columns: the same for the square F every caller passes (a closed-loop "
        "matrix); SteinSolver does not validate F's shape itself",
    "lqverify.stein.xǁSteinSolverǁ_refined__mutmut_25":
        "needs a Stein residual between the scales with and without ||W|| around STEIN_REFINE, "
        "not constructed",
    "lqverify.stein.xǁSteinSolverǁ_refined__mutmut_27":
        _TIE + " (a residual of exactly STEIN_REFINE)",
    "lqverify.projections.xǁ_DualNewtonǁnatural__mutmut_68":
        "the re-weighted stopping test runs only in a first step whose weight c0 is below half of"
        " ||Gamma||_2, and a first step is never at rounding level on the drawn problems: its "
        "test is false either way",
    "lqverify.stein.xǁSteinSolverǁ_cayley__mutmut_44":
        "trsyl's scale is its overflow guard, 1.0 unless the solution would overflow; no "
        "test makes the Stein solution overflow",
    "lqverify.stein.xǁSteinSolverǁ_cayley__mutmut_37":
        "the branch is the LAPACK argument-error guard (`# pragma: no cover`): info < 0 cannot "
        "occur with these shapes, and Y is finite for the validated, finite inputs",
}


def reason(key: str, diff: str) -> str:
    """Why a mutant was not killed, where the change itself says it."""
    if key in EQUIVALENT:
        return f"equivalent: {EQUIVALENT[key]}"
    if key in ACCEPTED:
        return f"accepted: {ACCEPTED[key]}"
    minus = " ".join(p[2:] for p in diff.split(" / ") if p.startswith("- "))
    plus = " ".join(p[2:] for p in diff.split(" / ") if p.startswith("+ "))
    labelled = any(c in minus for c in _LABEL_CALLS) or re.search(r"\w+Error\(", minus)
    if plus.strip() == "None" and _STRING.fullmatch(minus.strip()):
        return ("accepted: a string on a line of its own (an error's message, continued from "
                "the line above) replaced by None; no decision changes")
    for m in _STRING.finditer(minus):
        if labelled and minus[:m.start()] + "None" + minus[m.end():] == plus:
            return ("accepted: a string argument (a check's name or stated condition, a message, "
                    "a key) replaced by None; no decision changes")
    if part(key) == "interface":
        return ("not killed: a gap of the interface's tests (file I/O, command line, text and "
                "JSON output, interop), outside the mathematical core that issue 14 scores; "
                "left for their own issue")
    return "not killed: a gap (not classified)"


def table(workdir: Path, docs: Path, note: str = "") -> None:
    prop_dir, tests_dir = workdir / "property" / "proj", workdir / "tests" / "proj"
    prop = verdicts(prop_dir)
    tests = verdicts(tests_dir) if (tests_dir / "mutants").exists() else {}
    pb, tb = budgets(workdir, "property"), budgets(workdir, "tests")
    caught = ("killed", "timeout")
    # An entry of EQUIVALENT is a mutant's number: an edit above it in the
    # same function renumbers the mutants, and the entry then names another
    # one (seen: three of solve_dare after an argument was dropped).  A
    # killed or missing "equivalent" mutant is such a stale entry.
    for k in sorted(EQUIVALENT):
        if prop.get(k, "missing") in ("killed", "missing"):
            print(f"warning: EQUIVALENT lists {k}, which the property run has "
                  f"{prop.get(k, 'missing')}: renumbered by an edit?", file=sys.stderr)
    rows = defaultdict(Counter)
    survivors = []
    for key, s in sorted(prop.items()):
        m = _module(key)
        r = rows[(part(key), m)]
        r["mutants"] += 1
        t = tests.get(key, "not checked") if s not in caught else s
        # A timeout of the tests/ leg is not counted as caught: equivalent
        # mutants timed out there (its larger tests against mutmut's 2x limit,
        # two mutants at a time), so it does not show a changed behaviour.
        # (The property leg's timeouts were each re-run and are loops.)
        both = s if s in caught else ("survived" if t == "timeout" else t)
        if key in EQUIVALENT:
            # out of every count but its own; one that a run "caught" (a
            # timeout: an equivalent mutant cannot fail a test) is listed
            r["equivalent"] += 1
            r["eq_caught"] += both in caught
            if both != "not checked":
                survivors.append((m, key, s, t))
            continue
        r[f"p_{s}"] += 1
        r[f"b_{both}"] += 1
        r["unknown"] += both == "not checked"
        # the scores' denominators: decided (run) and not equivalent
        r["p_den"] += s != "not checked"
        r["b_den"] += both != "not checked"
        if both not in caught and both != "not checked":  # (not run: counted in the table)
            survivors.append((m, key, s, t))
    cols = ("mutants", "equivalent", "property killed", "property timeout", "property survived",
            "property no tests", "property score", "both killed", "both survived", "both score",
            "not run")

    def score(r: Counter, prefix: str) -> str:
        # (an equivalent mutant that is not yet run was subtracted twice before)
        n = r[f"{prefix}_den"]
        k = r[f"{prefix}_killed"] + r[f"{prefix}_timeout"]
        return f"{100 * k / n:.1f}%" if n else "-"

    tables = []
    for which, title in (("mathematics", "The mathematics (issue 14's must-show 1 is on these)"),
                         ("interface", "The interface (file I/O, command line, text and JSON "
                                       "output, interop; see INTERFACE in tools/mutation.py)")):
        mine = sorted((m, r) for (p, m), r in rows.items() if p == which)
        total = Counter()
        for _, r in mine:
            total.update(r)
        lines = [f"**{title}**", "", "| module | " + " | ".join(cols) + " |",
                 "|---" * (len(cols) + 1) + "|"]
        for m, r in mine + [("**all**", total)]:
            b_surv = (r["mutants"] - r["equivalent"] - r["b_killed"] - r["b_timeout"]
                      - r["unknown"])
            vals = (r["mutants"], r["equivalent"], r["p_killed"], r["p_timeout"], r["p_survived"],
                    r["p_no tests"], score(r, "p"), r["b_killed"] + r["b_timeout"], b_surv,
                    score(r, "b"), r["unknown"])
            lines.append(f"| {m} | " + " | ".join(str(v) for v in vals) + " |")
        tables.append("\n".join(lines))
    summary = "\n\n".join(tables)
    kinds_file = workdir / "kinds.md"
    kinds_md = "\n" + kinds_file.read_text(encoding="utf-8") if kinds_file.exists() else ""
    cache: dict = {}
    surv_lines = ["| part | module | mutant | property | tests | change | reason |",
                  "|---|---|---|---|---|---|---|"]
    def within(v: str, key: str, book: dict) -> str:
        return f"{v} (within {book[key]:g} s)" if v == "survived" and key in book else v

    for m, key, s, t in sorted(survivors, key=lambda x: (part(x[1]), x[0], x[1])):
        diff = change(prop_dir, key, cache)
        why = reason(key, diff)
        s, t = within(s, key, pb), within(t, key, tb)
        surv_lines.append(f"| {part(key)} | {m} | `{key.rsplit('.', 1)[1]}` | {s} | {t} | "
                          f"`{diff.replace('|', '/')}` | {why} |")
    used = sorted(set(pb.values()) | set(tb.values()))
    opt = f" --budget {used[0]:g}" if len(used) == 1 else ""
    cmd = f"python tools/mutation.py run property{opt} && python tools/mutation.py run tests{opt} " \
          "&& python tools/mutation.py table"
    n_pb = sum(1 for k, v in prop.items() if v == "survived" and k in pb)
    n_tb = sum(1 for k in tb if tests.get(k) == "survived")
    budget_note = (f"  Survivors decided within a budget (`run --budget`: only the fastest tests "
                   f"of the mutant, so a later test might still kill it; the score is a lower "
                   f"bound): {n_pb} of `property_tests/`, {n_tb} of `tests/`."
                   if n_pb or n_tb else "")
    head = (f"Made by `{cmd}` (`make mutation`).  Score = (killed + timeout) / (mutants run "
            "that are not equivalent; equivalent mutants are out of every count); *both* = "
            "killed by `property_tests/` or by `tests/`, where a timeout of `tests/` counts as "
            "survived (equivalent mutants timed out there: not a sign of changed behaviour)."
            + budget_note + "\n"
            + (f"\n{note}\n" if note else "")
            + ("\nScores of chosen functions from targeted runs (`run --only`): "
               "[mutation-targeted.md](mutation-targeted.md).\n"
               if (docs / "mutation-targeted.md").exists() else ""))
    (docs / "mutation.md").write_text(
        "# Mutation testing of the mathematical core\n\n" + (__doc__ or "") + "\n## Scores\n\n"
        + head + "\n" + summary + "\n\n## Every mutant not killed by either suite (of those run)\n\n"
        + "\n".join(surv_lines) + "\n" + kinds_md, encoding="utf-8")
    tc = docs / "theorem-checks.md"
    text = tc.read_text(encoding="utf-8")
    block = (f"{BEGIN}\n## Mutation testing\n\n{head}\nEvery mutant not killed, with its change "
             f"and reason: [mutation.md](mutation.md).\n\n{summary}\n{END}")
    if BEGIN in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    tc.write_text(text, encoding="utf-8")
    print(summary)


def targeted(workdir: Path, docs: Path, only: list[str], note: str = "") -> None:
    """Per function, the verdicts of the mutants matching ``only`` (a run of
    ``run property --only`` and ``run tests --only``), written to
    ``docs/mutation-targeted.md``: the score of a chosen part of the core
    when a full run does not fit."""
    prop_dir, tests_dir = workdir / "property" / "proj", workdir / "tests" / "proj"
    prop = verdicts(prop_dir)
    tests = verdicts(tests_dir) if (tests_dir / "mutants").exists() else {}
    caught = ("killed", "timeout")
    rows: dict[str, Counter] = defaultdict(Counter)
    left = []
    for key, st in sorted(prop.items()):
        if not any(fnmatch.fnmatch(key, g) for g in only):
            continue
        fn = key.rsplit("__mutmut_", 1)[0]
        r = rows[fn]
        r["mutants"] += 1
        t = st if st in caught else tests.get(key, "not checked")
        if key in EQUIVALENT:  # out of every count but its own; listed with its reason
            r["equivalent"] += 1
            if t not in caught:
                left.append((key, st, t))
            continue
        r["p_caught"] += st in caught
        r["p_not run"] += st == "not checked"
        r["t_caught"] += st not in caught and t in caught
        r["b_not run"] += t == "not checked"
        if t not in caught and t != "not checked":
            left.append((key, st, t))
    head = ["| function | mutants | equivalent | killed by property_tests/ | then by tests/ | "
            "not killed | not run | property score | both score |", "|---" * 9 + "|"]
    total: Counter = Counter()
    for fn, r in sorted(rows.items()) + [("**all**", None)]:
        if r is None:
            r = total
        else:
            total.update(r)
        n = r["mutants"] - r["equivalent"]
        n_p, n_b = n - r["p_not run"], n - r["b_not run"]
        notk = n_b - r["p_caught"] - r["t_caught"]
        ps = f"{100 * r['p_caught'] / n_p:.1f}%" if n_p else "-"
        bs = f"{100 * (r['p_caught'] + r['t_caught']) / n_b:.1f}%" if n_b else "-"
        name = fn if fn.startswith("**") else f"`{fn}`"
        head.append(f"| {name} | {r['mutants']} | {r['equivalent']} | {r['p_caught']} | "
                    f"{r['t_caught']} | {notk} | {r['b_not run']} | {ps} | {bs} |")
    cache: dict = {}
    surv = ["| mutant | property | tests | change | reason |", "|---|---|---|---|---|"]
    for key, st, t in left:
        diff = change(prop_dir, key, cache)
        surv.append(f"| `{key}` | {st} | {t} | `{diff.replace('|', '/')}` | {reason(key, diff)} |")
    globs = " ".join(f"--only '{g}'" for g in only)
    text = ("# Mutation testing: targeted runs\n\n"
            "The mutants of chosen functions, scored when a full run (`make mutation`) does not "
            f"fit.  Made by `python tools/mutation.py run property {globs}`, then `run tests` "
            "with the same globs (on what property_tests/ left), then `python tools/mutation.py "
            f"targeted {globs}`.\n" + (f"\n{note}\n" if note else "") + "\n"
            + "\n".join(head) + "\n\n## Not killed\n\n" + ("\n".join(surv) if left else "None.")
            + "\n")
    (docs / "mutation-targeted.md").write_text(text, encoding="utf-8")
    print("\n".join(head))


#: The kinds of change of issue 14 that convergence-only checks let through,
#: each as one edit of the source and the property test named for catching
#: it: (kind, file, original text, mutant text, test).
KINDS = (
    ("the stabilizing gate accepts rho = 1 exactly", "lqverify/policy.py",
     "    if not rho < 1.0:", "    if not rho <= 1.0:",
     "property_tests/test_lemma03_policy_grad.py::test_the_stabilizing_gate_refuses_rho_exactly_one"),
    ("the natural-gradient projection in the identity metric", "lqverify/projections.py",
     "    if kind in (\"ng\", \"gn\"):\n        S = _check_spd_option(\"Sigma\", Sigma, game.d, kind)",
     "    if kind in (\"ng\", \"gn\"):\n        _check_spd_option(\"Sigma\", Sigma, game.d, kind)",
     "property_tests/test_lemma08_proj_prop.py::"
     "test_each_projection_matches_an_independent_solve_in_its_metric"),
    ("the natural-gradient step for L with Sigma instead of Sigma^-1", "lqverify/algorithms/_steps.py",
     "    if update == \"npg\":\n        return 2.0 * ev.F\n    pre =",
     "    if update == \"npg\":\n        return ev.grad_L @ ev.Sigma\n    pre =",
     "property_tests/test_thm1_full_grad_conv.py::test_each_nested_step_is_its_formula"),
    ("the Gauss-Newton step for L without its preconditioner", "lqverify/algorithms/_steps.py",
     "    return 2.0 * np.linalg.solve(pre, ev.F)", "    return 2.0 * ev.F",
     "property_tests/test_thm1_full_grad_conv.py::test_each_nested_step_is_its_formula"),
    ("the Gauss-Newton step for K without its preconditioner", "lqverify/algorithms/_steps.py",
     "    return 2.0 * np.linalg.solve(game.Ru + game.B.T @ ev.P @ game.B, ev.E)",
     "    return 2.0 * ev.E",
     "property_tests/test_thm1_full_grad_conv.py::test_each_inner_step_is_its_formula"),
    ("the exact PSD test accepts a zero pivot with a non-zero column",
     "lqverify/certificates/exact.py",
     "            for j in range(k + 1, n):\n                if rk[j] != 0:",
     "            for j in range(k + 1, n):\n                if rk[j] != 0 and False:",
     "property_tests/test_lemma02_nonconvex_nonconcave.py::"
     "test_exact_psd_rejects_a_zero_pivot_with_a_nonzero_column"),
    ("the nash upper LMI checked with the wrong sign", "lqverify/certificates/checker.py",
     "        _m_upper(g, Pu, K), \"nsd\",", "        _m_upper(g, Pu, K), \"psd\",",
     "property_tests/test_lemma01_saddle_point.py::"
     "test_nash_certificates_of_drawn_games_verify_and_broken_twins_fail"),
    ("games() with the (ii) margin disabled", "lqverify/generators.py",
     "            and rep.Q_minus_LtRvL_min_eig >= margin_ii * lam_Q",
     "            and rep.Q_minus_LtRvL_min_eig >= 0.0 * margin_ii * lam_Q",
     "property_tests/test_assumption1_invertibility.py::"
     "test_games_keep_their_margins_where_the_margins_bind"),
    ("a halved policy gradient", "lqverify/policy.py",
     "        grad_K=2.0 * E @ Sigma,\n        grad_L=2.0 * F @ Sigma,\n        residual=max(",
     "        grad_K=1.0 * E @ Sigma,\n        grad_L=2.0 * F @ Sigma,\n        residual=max(",
     "property_tests/test_thm1_full_grad_conv.py::test_each_inner_step_is_its_formula"),
)


def kinds(workdir: Path, docs: Path) -> int:
    """Apply each of ``KINDS`` in a scratch copy and run its test, which must
    fail; the table goes to ``docs/mutation.md`` (section *Kinds*)."""
    import shutil

    scratch = workdir / "kinds"
    if scratch.exists():
        shutil.rmtree(scratch)
    shutil.copytree(ROOT, scratch, ignore=shutil.ignore_patterns(
        ".venv", ".git", "mutants", "mutants-work", "__pycache__", "*.pyc"))
    env = dict(os.environ, HYPOTHESIS_PROFILE="mutation", PYTHONPATH=str(scratch))
    rows, bad = [], 0
    for kind, file, old, new, test in KINDS:
        path = scratch / file
        text = (ROOT / file).read_text()
        if text.count(old) != 1:
            raise SystemExit(f"{file}: the original of {kind!r} is not there exactly once")
        cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", test]
        clean = subprocess.run(cmd, cwd=scratch, env=env, capture_output=True, text=True)
        path.write_text(text.replace(old, new))
        mutated = subprocess.run(cmd, cwd=scratch, env=env, capture_output=True, text=True)
        path.write_text(text)
        ok = clean.returncode == 0 and mutated.returncode == 1
        bad += not ok
        verdict = "killed" if ok else f"NOT KILLED (clean exit {clean.returncode}, mutant " \
                                      f"exit {mutated.returncode})"
        rows.append(f"| {kind} | `{file}`: `{' '.join(new.split())}` | `{test.split('::')[1]}` "
                    f"| {verdict} |")
        print(rows[-1], flush=True)
    section = ("## Kinds\n\nThe changes of issue 14 that convergence-only checks let through, "
               "each applied alone (`python tools/mutation.py kinds`): the named property test "
               "passes on the original and fails on the change.\n\n"
               "| kind | change | test | verdict |\n|---|---|---|---|\n" + "\n".join(rows) + "\n")
    (workdir / "kinds.md").write_text(section, encoding="utf-8")
    shutil.rmtree(scratch)
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, default=ROOT / "mutants-work",
                    help="where the clones and their verdicts live (default: mutants-work/)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run one suite's mutants (resumable)")
    r.add_argument("suite", choices=sorted(SUITES))
    r.add_argument("--only", action="append", metavar="GLOB",
                   help="only the mutants whose names match (fnmatch, repeatable), e.g. "
                        "'lqverify.policy.*' for one module or 'lqverify.policy.x_grad_K__*' "
                        "for one function; the verdicts of the others are kept")
    r.add_argument("--budget", type=float, default=0.0, metavar="SECONDS",
                   help="run each mutant's fastest tests up to this many seconds of their "
                        "stats-run time (0: all of them); a kill is exact either way, a "
                        "survivor is one within the budget")
    r.add_argument("--rev", default="HEAD",
                   help="the commit (or branch) to test, e.g. to finish a run on the tests it "
                        "started with after later test edits (which reset verdicts)")
    r.add_argument("--children", type=int, default=os.cpu_count() or 1,
                   help="parallel mutants (default: the core count)")
    t = sub.add_parser("table", help="write docs/mutation.md and the theorem-checks section")
    t.add_argument("--docs", type=Path, default=ROOT / "docs")
    t.add_argument("--note", default="", help="a paragraph on the state of the runs")
    k = sub.add_parser("kinds", help="each kind of change of issue 14 against its named test")
    k.add_argument("--docs", type=Path, default=ROOT / "docs")
    g = sub.add_parser("targeted", help="per function, the mutants matching --only: "
                                        "docs/mutation-targeted.md")
    g.add_argument("--only", action="append", metavar="GLOB", required=True)
    g.add_argument("--docs", type=Path, default=ROOT / "docs")
    g.add_argument("--note", default="", help="a paragraph on the state of the runs")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        if not (a.budget >= 0 and math.isfinite(a.budget)):
            ap.error(f"--budget must be a finite number >= 0; got {a.budget}")
        return run(a.suite, a.workdir, a.children, a.only, a.budget, a.rev)
    if a.cmd == "kinds":
        return kinds(a.workdir, a.docs)
    if a.cmd == "targeted":
        targeted(a.workdir, a.docs, a.only, a.note)
        return 0
    table(a.workdir, a.docs, a.note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
