"""The ``lqverify`` command line.

Exit codes, for every command:

* 0 -- success;
* 1 -- the game fails a requirement of the command (for ``solve``: no
  stabilizing GARE solution satisfying Assumption 1 (i)); the message says
  which condition fails and by how much;
* 2 -- bad input or usage; the message names the problem;
* 3 -- an internal error (a bug in lqverify: please report it).

Errors are printed as one line on stderr, never as a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import __version__
from .certificates._schema import GAME_CLAIMS
from .errors import LQVerifyError, NotCertifiedError
from .game import BUILTIN_GAMES, ZeroSumLQGame, builtin_game, load_game, save_game
from .riccati import GameSolution, solve_gare

#: ``run`` options by method: the flag's attribute -> the keyword of the
#: method's function.  A flag given for a method not listed is refused.
_RUN_OPTIONS: dict[str, dict[str, str]] = {
    "nested": {"eta": "eta", "alpha": "inner_alpha", "zeta": "zeta", "tol": "tol",
               "max_iter": "max_iter", "inner": "inner", "inner_tol": "inner_tol",
               "inner_max_iter": "inner_max_iter", "projection": "projection",
               "backtracking": "backtracking"},
    "alternating": {"eta": "eta", "alpha": "alpha", "tol": "tol", "max_iter": "max_iter",
                    "inner_steps": "inner_steps"},
    "gda": {"eta": "eta", "alpha": "alpha", "tol": "tol", "max_iter": "max_iter"},
    "model-free": {"eta": "eta", "alpha": "inner_alpha", "zeta": "zeta", "max_iter": "iterations",
                   "inner_steps": "inner_iterations", "projection": "projection",
                   "samples": "n_samples", "horizon": "horizon", "radius": "radius",
                   "estimator": "estimator"},
}
_RUN_FLAGS = {"eta": "--eta", "alpha": "--alpha", "zeta": "--zeta", "tol": "--tol",
              "max_iter": "--max-iter", "inner": "--inner", "inner_steps": "--inner-steps",
              "inner_tol": "--inner-tol", "inner_max_iter": "--inner-max-iter",
              "projection": "--projection", "backtracking": "--backtracking",
              "samples": "--samples", "horizon": "--horizon", "radius": "--radius",
              "estimator": "--estimator"}

__all__ = ["main", "EXIT_OK", "EXIT_FAILS", "EXIT_USAGE", "EXIT_INTERNAL"]

EXIT_OK, EXIT_FAILS, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3


class UsageError(Exception):
    """Raised by the parser instead of printing usage and exiting."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _exit_code(exc: LQVerifyError) -> int:
    """A failed mathematical condition (an ``ArithmeticError``, including
    :class:`~lqverify.errors.NoStabilizingSolutionError`, which is also a
    ``LinAlgError``) is 1; other bad input (a ``ValueError``) is usage."""
    if isinstance(exc, ArithmeticError):
        return EXIT_FAILS
    return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_FAILS


def _fmt_matrix(M: np.ndarray, indent: str = "    ") -> str:
    with np.printoptions(precision=6, suppress=True, linewidth=100, floatmode="fixed"):
        text = np.array2string(np.asarray(M), separator="  ")
    return "\n".join(indent + line for line in text.splitlines())


def _solution_dict(game: ZeroSumLQGame, sol: GameSolution) -> dict[str, Any]:
    return {
        "game": game.name,
        "d": game.d,
        "m1": game.m1,
        "m2": game.m2,
        "status": sol.status,
        "message": sol.message,
        "converged": sol.converged,
        "P": sol.P.tolist(),
        "K": sol.K.tolist(),
        "L": sol.L.tolist(),
        "value": sol.value,
        "spectral_radius": sol.spectral_radius,
        "riccati_residual": sol.riccati_residual,
        "method": sol.method,
        "iterations": sol.iterations,
        "assumption": sol.assumption.as_dict(),
        "cross_check": None if sol.cross_check is None else {
            "method": sol.cross_check.method,
            "converged": sol.cross_check.converged,
            "iterations": sol.cross_check.iterations,
            "residual": sol.cross_check.residual,
            "relative_difference": sol.cross_check.relative_difference,
            "verdict": sol.cross_check.verdict,
        },
        "warnings": list(sol.warnings),
    }


def _print_solution(game: ZeroSumLQGame, sol: GameSolution) -> None:
    rep = sol.assumption
    cc = sol.cross_check
    yes = {True: "holds", False: "FAILS"}
    label = game.name or "game"
    print(f"{label}: d = {game.d}, m1 = {game.m1}, m2 = {game.m2}")
    print(f"status: {sol.status} ({sol.message})")
    print("P* =")
    print(_fmt_matrix(sol.P))
    print("K* =")
    print(_fmt_matrix(sol.K))
    print("L* =")
    print(_fmt_matrix(sol.L))
    print(f"value tr(P* Sigma0)             = {sol.value:.10g}")
    print(f"spectral radius rho(A-BK*-CL*)  = {sol.spectral_radius:.6f}")
    print(f"GARE relative residual          = {sol.riccati_residual:.2e}")
    print(f"method                          = {sol.method} ({sol.iterations} iterations)")
    if cc is not None:
        print(f"cross-check: {cc.describe()}")
    print("Assumption 1:")
    print(
        f"  (i)  {yes[rep.i]:5}  lambda_min(P*) = {rep.P_min_eig:.4f}, "
        f"lambda_min(Rv - C^T P* C) = {rep.Rv_minus_CtPC_min_eig:.4f}, "
        f"rho = {rep.spectral_radius:.4f}"
    )
    print(f"  (ii) {yes[rep.ii]:5}  lambda_min(Q - L*^T Rv L*) = {rep.Q_minus_LtRvL_min_eig:.4f}")


def _cmd_cases(args: argparse.Namespace) -> int:
    if args.write is None:
        width = max(map(len, BUILTIN_GAMES))
        for name, (_, description) in BUILTIN_GAMES.items():
            print(f"{name:<{width}}  {description}")
        return EXIT_OK
    out = Path(args.write)
    _check_output(args.write, "--write", force=args.force, kind="dir")
    targets = {name: out / f"{name}.json" for name in BUILTIN_GAMES}
    clash = [str(p) for p in targets.values() if p.exists()]
    if clash and not args.force:
        raise UsageError(f"refusing to overwrite {', '.join(clash)} (use --force)")
    out.mkdir(parents=True, exist_ok=True)
    for name, path in targets.items():
        save_game(builtin_game(name), path, overwrite=args.force)
        print(f"wrote {path}")
    return EXIT_OK


def _cmd_solve(args: argparse.Namespace) -> int:
    game = load_game(args.game)
    sol = solve_gare(game, cross_check=args.cross_check)
    if args.json:
        print(_compact_json(_solution_dict(game, sol)))
    else:
        _print_solution(game, sol)
    if sol.status != "solved":
        print(f"lqverify solve: {_one_line(sol.message)}", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _compact_json(obj: Any, indent: int = 1, _level: int = 0) -> str:
    """JSON with one line per matrix row: a list of numbers (a vector, a row)
    stays on one line, everything else is indented (a d = 20 matrix is 20
    lines, not 400)."""
    pad, inner = " " * (indent * _level), " " * (indent * (_level + 1))
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {_compact_json(v, indent, _level + 1)}"
                 for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, (list, tuple)):
        if all(not isinstance(x, (dict, list, tuple)) for x in obj):
            return json.dumps(list(obj))
        items = [inner + _compact_json(x, indent, _level + 1) for x in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(obj)


#: What ``--plot`` can write (matplotlib's Agg, PDF, SVG and PS backends).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif",
                 ".tiff", ".webp")


def _check_output(path: str | None, flag: str, *, force: bool, kind: str = "file",
                  suffixes: tuple[str, ...] | None = None) -> None:
    """Check an output path before any work (exit 2, one line; nothing is
    created here).

    ``kind="file"``: a file whose folder must exist and be writable, and
    which is not replaced unless ``force``; ``kind="dir"``: a folder that is
    created if missing (its parent must exist) or must be a folder.
    """
    if path is None:
        return
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise UsageError(f"{flag}: {path!r} has an unsupported extension "
                         f"{target.suffix or '(none)'!r}; use one of {', '.join(suffixes)}")
    if kind == "dir":
        if target.exists() and not target.is_dir():
            raise UsageError(f"{flag}: {path!r} exists and is not a directory")
        if not target.exists() and not parent.is_dir():
            raise UsageError(f"{flag}: the parent directory {str(parent)!r} of {path!r} does not "
                             "exist (only the last component is created)")
        probe = target if target.exists() else parent
        if not os.access(probe, os.W_OK):
            raise UsageError(f"{flag}: directory {str(probe)!r} is not writable")
        return
    if target.is_dir():
        raise UsageError(f"{flag}: {path!r} is a directory, not a file")
    if not parent.is_dir():
        raise UsageError(f"{flag}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{flag}: directory {str(parent)!r} is not writable")
    if target.exists() and not force:
        raise UsageError(f"{flag}: refusing to overwrite {path!r} (use --force)")


def _int_at_least(lo: int, what: str):
    """An argparse type: an integer ``>= lo`` (``what`` names it in errors)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value
    return parse


def _workers_arg(text: str) -> int | str:
    """An argparse type: ``auto`` or a positive integer."""
    return "auto" if text == "auto" else _positive_int(text)


#: A seed for numpy's generators.
_seed = _int_at_least(0, "a non-negative integer")
_positive_int = _int_at_least(1, "a positive integer")


def _run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword options of the method's function, from the flags given
    (a flag that does not apply to ``--method`` is a usage error)."""
    if args.update is None:
        args.update = "npg" if args.method == "model-free" else "gn"
    if args.method == "model-free" and args.update == "gn":
        raise UsageError("--update gn has no model-free version (Algorithms 1-3 estimate the "
                         "gradient: use --update pg or npg)")
    allowed = _RUN_OPTIONS[args.method]
    options: dict[str, Any] = {}
    for key, flag in _RUN_FLAGS.items():
        value = getattr(args, key, None)
        if value in (None, False):
            continue
        if key not in allowed:
            where = [m for m, keys in _RUN_OPTIONS.items() if key in keys]
            raise UsageError(f"{flag} applies to --method {' / '.join(where)} only")
        options[allowed[key]] = value
    if args.method == "nested" and args.inner in (None, "exact"):
        for key in ("alpha", "inner_tol", "inner_max_iter"):
            if getattr(args, key, None) is not None:
                raise UsageError(f"{_RUN_FLAGS[key]} applies to an iterative inner solver "
                                 "(--inner pg, npg or gn); the default --inner exact solves K(L) "
                                 "exactly")
    if args.zeta is not None and not args.projection:
        raise UsageError("--zeta is Omega's margin for --projection; add --projection")
    return options


def _cmd_run(args: argparse.Namespace) -> int:
    from .algorithms import run
    from .plots import plot_runs
    from .progress import Progress

    _check_output(args.json, "--json", force=args.force)
    _check_output(args.plot, "--plot", force=args.force, suffixes=PLOT_SUFFIXES)
    if args.json is not None and args.plot is not None and \
            Path(args.json).resolve() == Path(args.plot).resolve():
        raise UsageError("--json and --plot name the same file")
    options = _run_options(args)
    game = load_game(args.game)  # after every option is checked
    # The game-level reason first: a game without a stabilizing GARE solution
    # satisfying Assumption 1 (i) has no saddle point to converge to, and a
    # method would only fail later with an algorithm-level message.
    try:
        sol = solve_gare(game)
    except LQVerifyError as exc:
        raise LQVerifyError(f"the game has no saddle point to converge to: {_one_line(exc)}") from None
    if sol.status != "solved":
        print(f"lqverify run: the game has no saddle point to converge to: {_one_line(sol.message)}",
              file=sys.stderr)
        return EXIT_FAILS
    options["solution"] = sol
    default_cap = {"nested": 5000, "model-free": 10}.get(args.method, 20000)
    max_iter = options.get("iterations", options.get("max_iter", default_cap))
    bar = Progress(f"{args.method}/{args.update}", max_iter,
                   enabled=None if args.progress is None else args.progress)
    if args.method == "model-free":
        from .algorithms import model_free_nested

        result = model_free_nested(game, update=args.update, seed=args.seed, callback=bar,
                                   **options)
    else:
        result = run(game, method=args.method, update=args.update, seed=args.seed,
                     callback=bar, **options)
    bar.close()
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_dict()) + "\n")
    if args.plot:
        plot_runs([result], args.plot, value=None if sol is None else sol.value,
                  title=f"{game.name or 'game'}: {args.method} / {args.update}",
                  cost_label=r"$\mathcal{C}(K(L_t),L_t)$" if args.method == "nested"
                  else r"$\mathcal{C}(K_t,L_t)$")
    print(f"{args.method}/{args.update} on {game.name or args.game}: {result.status} "
          f"after {result.iterations} iterations ({result.elapsed:.2f} s)")
    print(f"cost C(K, L)       = {result.cost:.12g}")
    if result.relative_cost_error is not None:
        print(f"rel. cost error    = {result.relative_cost_error:.2e}")
        print(f"||K - K*||_F       = {result.distance_K:.2e}")
        print(f"||L - L*||_F       = {result.distance_L:.2e}")
    print(f"stationarity       = {result.residual:.2e}")
    if args.method == "model-free":
        print(f"rollouts simulated = {result.options['rollouts']}")
    print("K =")
    print(_fmt_matrix(result.K))
    print("L =")
    print(_fmt_matrix(result.L))
    # The model-free algorithms have no stopping test: a run that completes
    # its iterations (status max_iterations) is the expected outcome.
    finished = result.converged or (args.method == "model-free"
                                    and result.status == "max_iterations")
    if not finished:
        print(f"lqverify run: {_one_line(result.message)}", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .progress import Progress
    from .reproduce import reproduce

    def progress(label: str):
        return Progress(label, 5000, enabled=args.progress)

    _check_output(args.out, "--out", force=args.force, kind="dir")
    rep = reproduce(args.out, seed=args.seed, overwrite=args.force, progress=progress)
    print(rep.summary_md.read_text(), end="")
    for fig in rep.figures:
        print(f"wrote {fig}")
    print(f"wrote {rep.summary_md}, {rep.summary_json} and {rep.out / 'runs'}/*.json")
    if not rep.all_reached_ne:
        print("lqverify reproduce: some runs did not reach the NE (see the summary)",
              file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _matrix_arg(text: str | None, flag: str) -> np.ndarray | None:
    """A matrix given on the command line as JSON text or as a JSON file."""
    if text is None:
        return None
    source = text
    if not text.lstrip().startswith("["):
        path = Path(text)
        if not path.exists():
            raise UsageError(f"{flag}: neither JSON text nor an existing file: {text!r}")
        source = path.read_text()
    from .certificates._numbers import to_fraction

    def number(x: Any) -> Any:  # a certificate's number strings (hex, p/q) are accepted too
        if isinstance(x, list):
            return [number(y) for y in x]
        return float(to_fraction(x, path=flag)) if isinstance(x, str) else x

    try:
        value = number(json.loads(source))
        M = np.array(value, dtype=float)
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        raise UsageError(f"{flag}: not a JSON matrix ({_one_line(exc)})") from None
    if M.ndim == 1:
        M = M.reshape(1, -1)
    if M.ndim != 2 or not np.all(np.isfinite(M)):
        raise UsageError(f"{flag}: expected a finite matrix (list of rows)")
    return M


def _certify_one(game: ZeroSumLQGame, claim: str, args: argparse.Namespace):
    from .certificates import producer as prod

    options = dict(K=_matrix_arg(args.K, "--K"), L=_matrix_arg(args.L, "--L"),
                   L_tilde=_matrix_arg(args.L_tilde, "--L-tilde"), zeta=args.zeta,
                   kind=args.kind, digits=args.digits, sdp_check=args.sdp_check, form=args.form,
                   seed=args.seed, budget=args.budget)
    if claim == "attenuation":
        return _certify_attenuation(game, options["K"], args.gamma)
    if claim != "nonconvexity":
        return prod.certify_claim(game, claim, **options)
    if not args.search:
        return prod.certify_nonconvexity(None, form=args.form)
    found = prod.search_nonconvexity(game, form=args.form, seed=args.seed, budget=args.budget)
    print(f"nonconvexity search ({args.form} form, seed {args.seed}): "
          f"{'found' if found['found'] else 'not found'} after {found['trials']} of "
          f"{found['budget']} trials")
    if not found["found"]:
        raise prod.NotCertifiedError(
            f"no nonconvexity witness found within the budget of {args.budget} trials "
            "(this proves nothing about the game)")
    return prod.certify_nonconvexity(game, form=args.form, fixed=found["fixed"],
                                     G1=found["G1"], G2=found["G2"])


def _certify_attenuation(game: ZeroSumLQGame, K: Any, gamma: float | None):
    """``certify --claim attenuation --K K --gamma G``: the bounded-real
    certificate of the user's controller; when it cannot be given, the
    closed loop's norm is bracketed and, if it exceeds G, that is the
    reason (proven by a frequency witness)."""
    from .certificates._robust import certify_attenuation
    from .hinfnorm import hinf_norm
    from .policy import validate_policy

    if K is None or gamma is None:
        raise UsageError("--claim attenuation needs --K (the controller u = -K x) and --gamma "
                         "(the level to certify)")
    K, _ = validate_policy(game, K, np.zeros((game.m2, game.d)))
    try:
        return certify_attenuation(game, K, gamma)
    except NotCertifiedError as exc:
        why = exc
    norm = hinf_norm(game, K, rtol=1e-6)
    if norm.lower is not None and norm.norm_lo > gamma:
        raise NotCertifiedError(
            f"u = -K x does not attenuate at gamma = {gamma:.9g}: its closed-loop H-infinity norm "
            f"is at least {norm.norm_lo:.9g} (an exactly checked frequency witness at omega = "
            f"{norm.frequency:.6g} rad/sample; lqverify hinfnorm writes it)") from None
    raise NotCertifiedError(f"{why} (the closed loop's norm is in [{norm.norm_lo:.9g}, "
                            f"{norm.norm_hi:.9g}]: gamma is within rounding of it; a slightly "
                            "larger gamma certifies)") from None


def _cmd_hinfnorm(args: argparse.Namespace) -> int:
    from .hinfnorm import hinf_norm

    if args.output is not None:
        _check_output(args.output, "-o", force=args.force, kind="dir")
        if Path(args.output).is_dir():
            for name in ("hinfnorm-upper.json", "hinfnorm-lower.json"):
                _check_output(str(Path(args.output) / name), "-o", force=args.force)
    if not 0 < args.rtol < 1:
        raise UsageError(f"--rtol must lie in (0, 1); got {args.rtol!r}")
    if args.K is None:
        raise UsageError("hinfnorm needs --K (the controller u = -K x), JSON text or a file")
    game = load_game(args.game)
    K = _matrix_arg(args.K, "--K")
    result = hinf_norm(game, K, rtol=args.rtol)
    paths: dict[str, str | None] = {"upper": None, "lower": None}
    if args.output is not None:
        Path(args.output).mkdir(exist_ok=True)
        for side in ("upper", "lower"):
            cert = getattr(result, side)
            if cert is not None:
                path = Path(args.output) / f"hinfnorm-{side}.json"
                path.write_text(cert.dumps())
                paths[side] = str(path)
    if args.json:
        print(_compact_json(result.as_dict(upper_path=paths["upper"], lower_path=paths["lower"])))
    else:
        print(f"{game.name or args.game}: {result.message}")
        print(f"upper end (bounded-real certificate): {result.upper_status}"
              + (f"; wrote {paths['upper']}" if paths["upper"] else ""))
        print(f"lower end (frequency witness): {result.lower_status}"
              + (f"; wrote {paths['lower']}" if paths["lower"] else ""))
    bad = [side for side in ("upper", "lower") if getattr(result, side) is None]
    if bad:
        print(f"lqverify hinfnorm: the {' and '.join(bad)} end is not certified: "
              f"{_one_line(getattr(result, bad[0] + '_status'))}", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_certify(args: argparse.Namespace) -> int:
    from .certificates.producer import CLAIMS

    claims = CLAIMS if args.claim == "all" else (args.claim,)
    out = Path(args.output)
    if args.claim == "all":
        _check_output(args.output, "-o", force=args.force, kind="dir")
        targets = {c: out / f"{c}.json" for c in claims}
    else:
        _check_output(args.output, "-o", force=args.force)
        targets = {args.claim: out}
    clash = [str(p) for p in targets.values() if p.exists()]
    if clash and not args.force:
        raise UsageError(f"refusing to overwrite {', '.join(clash)} (use --force)")
    if args.claim == "nonconvexity" and not (args.search or args.canonical):
        raise UsageError(
            "--claim nonconvexity needs --search (a seeded search for a witness on GAME) or "
            "--canonical (the construction of Lemma 2's proof, on its own 3-state game A = I, "
            "not on GAME)")
    if args.search and args.canonical:
        raise UsageError("--search and --canonical exclude each other")
    game = load_game(args.game)
    failures = []
    for claim, path in targets.items():
        if claim == "nonconvexity" and not args.search:
            note = (" (the canonical construction of Lemma 2's proof, on its own game A = I3, "
                    "not on GAME; --search searches GAME)")
        else:
            note = ""
        try:
            result = _certify_one(game, claim, args)
        except LQVerifyError as exc:
            if args.claim != "all" or isinstance(exc, ValueError):
                raise
            failures.append(f"{claim}: {_one_line(exc)}")
            print(f"{claim}: NOT CERTIFIED - {_one_line(exc)}")
            continue
        # The producer verified it exactly, once; its report is used here.
        report = result.report
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(result.dumps())
        extra = ""
        if "eps_float" in report.derived:
            extra = f", eps = {report.derived['eps_float']:.3g}"
        if not report.valid:  # pragma: no cover - the producer verifies before returning
            raise LQVerifyError(f"{claim}: the produced certificate does not verify")
        print(f"{claim}: certified{note}{extra}; wrote {path}")
        if result.sdp_check is not None:
            sdp = result.sdp_check
            why = "; ".join(sdp[side]["message"] for side in ("lower", "upper")
                            if "message" in sdp.get(side, {}))
            print(f"{claim}: SDP cross-check {sdp['status']}" + (f" ({why})" if why else "")
                  + " -- the certificate above is decided by the exact check, not by the SDP")
    if failures:
        print("lqverify certify: " + "; ".join(failures), file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_verify(args: argparse.Namespace) -> int:
    from .certificates.checker import verify
    from .certificates.format import CheckerLimits

    given = {name: getattr(args, name) for name in ("max_bytes", "max_dim", "max_digits", "max_exact_work")}
    limits = CheckerLimits(**{name: value for name, value in given.items() if value is not None})
    report = verify(Path(args.certificate), limits=limits)
    if args.json:
        print(_compact_json(report.to_dict()))
    else:
        print(report.format_text())
    if not report.valid:
        names = ", ".join(c.name for c in report.failed_checks())
        print(f"lqverify verify: INVALID: failing check(s): {names}", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch import parse_sweep, run_batch
    from .progress import CountProgress

    if args.action == "certify" and args.claim is None:
        raise UsageError("batch certify needs --claim (stabilizing, nash, inner-bound, projection, "
                         "nonconvexity or all)")
    if args.action != "certify" and args.claim is not None:
        raise UsageError("--claim applies to batch certify only")
    if args.action != "gamma" and (args.rtol is not None or args.certify is not None):
        raise UsageError("--rtol and --certify/--no-certify apply to batch gamma only")
    if args.rtol is not None and not 0 < args.rtol < 1:
        raise UsageError(f"--rtol must lie in (0, 1); got {args.rtol!r}")
    if args.sweep is not None:
        parse_sweep(args.sweep, linear=args.linear)  # a malformed sweep: exit 2 before any work
    elif args.linear:
        raise UsageError("--linear applies to --sweep only")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers applies to the embedded cluster; with --scheduler the "
                         "cluster's own workers run the tasks")
    _check_output(args.output, "-o", force=True, kind="dir")
    workers = args.workers
    if args.scheduler is not None or (workers or (os.cpu_count() or 1)) > 1:
        import importlib.util

        if importlib.util.find_spec("distributed") is None:
            raise UsageError("batches on more than one worker run on Dask, which is not "
                             f"installed: {sys.executable} -m pip install 'lqverify[dask]' "
                             "(or --workers 1 runs serially without it)")
    label = f"batch {args.action}" + (f" {args.claim}" if args.claim else "")
    bar = CountProgress(label, enabled=args.progress is not False)
    result = run_batch(args.action, args.input, args.output, claim=args.claim, sweep=args.sweep,
                       linear=args.linear, workers=workers, scheduler=args.scheduler,
                       timeout=args.timeout, seed=args.seed, budget=args.budget, rtol=args.rtol,
                       certify=args.certify, progress=bar)
    counts = ", ".join(f"{n} {o}" for o, n in result.counts.items() if n)
    print(f"{label}: {len(result.rows)} rows ({counts}); {result.ran} run on {result.engine}, "
          f"{result.skipped} already done; tables in {result.outdir}/results.csv, summary.md")
    if result.failed:
        print(f"lqverify batch: {result.failed} of {len(result.rows)} not ok (see "
              f"{result.outdir}/summary.md)", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_gamma(args: argparse.Namespace) -> int:
    from .plots import sweep_plot
    from .robust import _bracket_text, attenuation, write_certificates

    if args.output is not None:
        _check_output(args.output, "-o", force=args.force, kind="dir")
        if Path(args.output).is_dir():
            for name in ("attenuation.json", "no-attenuation.json", "gamma.png"):
                _check_output(str(Path(args.output) / name), "-o", force=args.force)
    if not 0 < args.rtol < 1:
        raise UsageError(f"--rtol must lie in (0, 1); got {args.rtol!r}")
    if args.at is not None and not args.at > 1:
        raise UsageError(f"--at must be > 1 (the deployed controller is K*(F gamma_hi)); got "
                         f"{args.at!r}")
    if args.output is not None and args.at is not None and Path(args.output).is_dir():
        _check_output(str(Path(args.output) / "attenuation-at.json"), "-o", force=args.force)
    game = load_game(args.game)
    result = attenuation(game, rtol=args.rtol, certify=args.output is not None or args.certify,
                         at=args.at)
    upper_path = lower_path = at_path = None
    if args.output is not None:
        Path(args.output).mkdir(exist_ok=True)
        upper_path, lower_path = write_certificates(result, args.output, overwrite=args.force)
        if result.at_certificate is not None:
            at_path = str(Path(args.output) / "attenuation-at.json")
            Path(at_path).write_text(result.at_certificate.dumps())
        sweep_plot(game, result, Path(args.output) / "gamma.png")
    if args.json:
        out = result.as_dict(upper_path=upper_path, lower_path=lower_path, at_path=at_path)
        for side in ("upper", "lower"):
            if args.output is None and getattr(result, side) is not None:
                out[f"{side}_status"] += " (not written: pass -o DIR to write the certificate)"
        print(_compact_json(out))
    else:
        print(f"{game.name or args.game}: optimal attenuation gamma* in "
              f"{_bracket_text(result.gamma_lo, result.gamma_hi)} (relative width "
              f"{result.residual:.2g}; Rv = gamma^2 Rv0, gamma = 1 is the game as given)")
        print(f"upper end (K achieves gamma_hi): {result.upper_status}"
              + (f"; wrote {upper_path}" if upper_path else ""))
        print(f"lower end (no causal controller achieves less than gamma_lo): "
              f"{result.lower_status}" + (f"; wrote {lower_path}" if lower_path else ""))
        print("K =")
        print(_fmt_matrix(result.K))
        if result.at is not None and result.K_at is not None:
            print(f"deployed controller K*({result.at:g} gamma_hi) at gamma = "
                  f"{result.at * result.gamma_hi:.10g}: {result.at_status}"
                  + (f"; wrote {at_path}" if at_path else ""))
            print(_fmt_matrix(result.K_at))
    failed = [(side, getattr(result, f"{side}_status")) for side in ("upper", "lower")
              if getattr(result, side) is None
              and getattr(result, f"{side}_status") not in ("not requested", "no lower end")]
    if failed:
        side, why = failed[0]
        print(f"lqverify gamma: the {side} end is not certified: {_one_line(why)} (a looser "
              "--rtol leaves the certificates more margin)", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import DATA_DIR, _as_json, run_report

    _check_output(args.out, "--out", force=args.force, kind="dir")
    md, summaries = run_report(args.out, profile=args.profile, overwrite=args.force,
                               reproduction=not args.no_reproduction, progress=sys.stderr,
                               workers=args.workers)
    (Path(args.out) / DATA_DIR / "theorem-checks.json").write_text(
        json.dumps(_as_json(summaries), indent=1))
    ok = sum(s.ok for s in summaries)
    print(f"{ok} of {len(summaries)} results pass; wrote {md}")
    for s in summaries:
        if not s.ok:
            print(f"  {s.result}: {s.tests_failed} failed tests, "
                  f"{s.instances - s.instances_passed} failed instances, "
                  f"{s.broken - s.broken_rejected} broken variants accepted"
                  + ("" if s.tests_passed or s.tests_failed else " (no module)"))
    if ok < len(summaries):
        print("lqverify report: some results do not pass (see the report)", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``lqverify`` command."""
    parser = _Parser(
        prog="lqverify",
        description="Solve, run policy optimization on, and verify zero-sum LQ games.",
    )
    parser.add_argument("--version", action="version", version=f"lqverify {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("cases", help="list the built-in games, or write them as JSON files")
    p.add_argument("--write", metavar="DIR", help="write each built-in game to DIR/NAME.json")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(func=_cmd_cases)

    p = sub.add_parser("solve", help="solve the GARE and check Assumption 1")
    p.add_argument("game", metavar="GAME", help="a game JSON file or a built-in name (case1, case2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--cross-check", action="store_true",
                   help="also solve the GARE independently (Newton from the LQR solution) and "
                        "report the agreement; the residual, stability and Assumption 1 checks "
                        "run on every solve")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser("run", help="run a policy-optimization method on a game")
    p.add_argument("game", metavar="GAME", help="a game JSON file or a built-in name")
    p.add_argument("--method", choices=("nested", "alternating", "gda", "model-free"),
                   default="nested",
                   help="nested gradients (Section 4), alternating gradient or "
                        "gradient-descent-ascent (Appendix C), or the model-free nested method "
                        "(Algorithms 1-3: gradients estimated from simulated rollouts); "
                        "default nested")
    p.add_argument("--update", choices=("pg", "npg", "gn"), default=None,
                   help="policy gradient, natural PG or Gauss-Newton; default gn "
                        "(npg for model-free, which has pg and npg only)")
    p.add_argument("--projection", action=argparse.BooleanOptionalAction, default=False,
                   help="project L onto Omega (nested, model-free; default off, as in the paper)")
    p.add_argument("--zeta", type=_positive_float,
                   help="Omega's margin; default lambda_min(Q - L*^T Rv L*) / 2")
    p.add_argument("--eta", type=_positive_float,
                   help="player 2's (outer) step size; default from the game's constants at the "
                        "initial pair (default_eta_nested / default_eta_game)")
    p.add_argument("--alpha", type=_positive_float,
                   help="player 1's step size (alternating, gda; the inner step of nested with "
                        "an iterative --inner, and of model-free); default default_alpha at the "
                        "initial pair (model-free: 0.1 npg, 0.3 pg)")
    p.add_argument("--inner", choices=("exact", "pg", "npg", "gn"),
                   help="inner solver of the nested method (default exact)")
    p.add_argument("--inner-steps", dest="inner_steps", type=_positive_int,
                   help="player-1 steps per outer step (alternating, default 5; model-free, "
                        "default 3)")
    p.add_argument("--inner-tol", dest="inner_tol", type=_positive_float,
                   help="stopping tolerance of an iterative inner solver (nested; default 1e-13)")
    p.add_argument("--inner-max-iter", dest="inner_max_iter", type=_positive_int,
                   help="iteration cap of an iterative inner solver (nested; default 100000)")
    p.add_argument("--max-iter", dest="max_iter", type=_positive_int,
                   help="iteration cap (default 5000 nested, 20000 alternating and gda); the "
                        "number of iterations for model-free (default 10)")
    p.add_argument("--samples", type=_positive_int,
                   help="model-free: perturbations per outer gradient estimate (default 40)")
    p.add_argument("--horizon", type=_positive_int,
                   help="model-free: rollout length (default 100)")
    p.add_argument("--radius", type=_positive_float,
                   help="model-free: smoothing radius of the perturbations (default 0.05)")
    p.add_argument("--estimator", choices=("paper", "two-point"),
                   help="model-free: the paper's one-point estimate or the antithetic "
                        "two-point one (default two-point)")
    p.add_argument("--tol", type=_positive_float, help="relative stationarity tolerance (default 1e-11)")
    p.add_argument("--seed", type=_seed, default=0,
                   help="seed of the random initial pair (a non-negative integer; default 0)")
    p.add_argument("--backtracking", action="store_true",
                   help="halve eta until the step keeps K(L) defined and the cost rising "
                        "(nested only)")
    p.add_argument("--json", metavar="FILE", help="write the result and history as JSON")
    p.add_argument("--plot", metavar="FILE", help="write the three panels as PNG")
    p.add_argument("--force", action="store_true", help="overwrite --json / --plot files")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress on stderr for runs over 2 s: a tqdm line on a terminal, a log line "
                        "every 10 s otherwise (default on; --no-progress: none)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("certify", help="produce a certificate checked in exact arithmetic")
    p.add_argument("game", metavar="GAME", help="a game JSON file or a built-in name")
    p.add_argument("--claim", required=True,
                   choices=(*GAME_CLAIMS, "attenuation", "all"),
                   help="what to certify (docs/certificates.md); all: each claim to -o DIR/CLAIM.json")
    p.add_argument("-o", "--output", required=True, metavar="CERT.json",
                   help="output file (a directory for --claim all)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--K", help="player 1's gain, JSON text or file (default K*)")
    p.add_argument("--L", help="player 2's gain, JSON text or file (default L*; for "
                               "inner-bound L*/2)")
    p.add_argument("--L-tilde", dest="L_tilde", help="the point to project (default 3 L*)")
    p.add_argument("--zeta", type=_positive_float, help="Omega's margin (default "
                   "lambda_min(Q - L*^T Rv L*) / 2)")
    p.add_argument("--kind", choices=("gd", "ng", "gn"), default="gd",
                   help="projection metric (default gd)")
    p.add_argument("--form", choices=("K", "L"), default="K", help="nonconvexity form")
    p.add_argument("--search", action="store_true",
                   help="nonconvexity: search GAME for a witness instead of the canonical one")
    p.add_argument("--canonical", action="store_true",
                   help="nonconvexity: certify the construction of Lemma 2's proof (its own game "
                        "A = I3, B = C = I3), not a witness on GAME; the default of --claim all")
    p.add_argument("--budget", type=_positive_int, default=2000,
                   help="nonconvexity --search: trials (default 2000)")
    p.add_argument("--seed", type=_seed, default=0,
                   help="nonconvexity --search: seed (default 0)")
    p.add_argument("--digits", type=_positive_int, default=None, metavar="N",
                   help="nash, inner-bound: exact rational witnesses refined beyond binary64; "
                        "nash: eps below 10^-N of the value (checked as eps_bound)")
    p.add_argument("--gamma", type=_positive_float, default=None,
                   help="attenuation: the level G at which to certify the controller --K "
                        "(exit 1 with the reason when u = -K x does not attenuate at G)")
    p.add_argument("--sdp-check", dest="sdp_check", action="store_true",
                   help="nash: also solve the value-bound SDPs (cvxpy + Clarabel) as a float "
                        "cross-check; reported beside the certificate, never instead of it")
    p.set_defaults(func=_cmd_certify)

    p = sub.add_parser("batch", help="solve, certify, verify or find gamma* of a folder of games "
                                     "(or certificates), a JSON-lines file or a sweep, on Dask")
    p.add_argument("action", choices=("solve", "certify", "verify", "gamma"),
                   help="what each input gets (verify: INPUT holds certificates; gamma: the "
                        "optimal attenuation, as lqverify gamma)")
    p.add_argument("input", metavar="INPUT",
                   help="a folder of .json files, a .jsonl file (one game per line), or with "
                        "--sweep the base game (a file or a built-in name)")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                   help="outputs, rows/, results.csv, results.json, summary.md (created if "
                        "missing; a rerun resumes, skipping inputs already done)")
    p.add_argument("--claim", choices=(*GAME_CLAIMS, "all"),
                   help="certify: the claim (all: the first four; nonconvexity searches each "
                        "game for a witness)")
    p.add_argument("--sweep", metavar="KEY=LO:HI:N",
                   help="a grid of N factors of one matrix of the base game, e.g. Rv=0.01:1:40 "
                        "(log-spaced)")
    p.add_argument("--linear", action="store_true", help="even spacing of --sweep")
    p.add_argument("--workers", type=_positive_int,
                   help="processes of the embedded Dask cluster (default: the core count); 1 "
                        "runs serially without Dask")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use an existing Dask cluster (e.g. tcp://host:8786) instead")
    p.add_argument("--timeout", type=_positive_float, metavar="S",
                   help="seconds per input; a task over it is stopped and recorded as timeout "
                        "(default none)")
    p.add_argument("--seed", type=_seed, default=0,
                   help="certify --claim nonconvexity: the search's seed (default 0)")
    p.add_argument("--budget", type=_positive_int, default=2000,
                   help="certify --claim nonconvexity: the search's trials (default 2000)")
    p.add_argument("--rtol", type=_positive_float, default=None,
                   help="gamma: relative width of each bracket [gamma_lo, gamma_hi] (default "
                        "1e-6)")
    p.add_argument("--certify", action=argparse.BooleanOptionalAction, default=None,
                   help="gamma: write both ends' certificates, NAME.attenuation.json and "
                        "NAME.no-attenuation.json (default on; --no-certify: brackets only)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress with an ETA on stderr (default on; --no-progress: none)")
    p.set_defaults(func=_cmd_batch)

    p = sub.add_parser("gamma", help="the optimal H-infinity attenuation gamma* of the game's Rv "
                                     "direction, bracketed by certificates")
    p.add_argument("game", metavar="GAME", help="a game JSON file or a built-in name")
    p.add_argument("--rtol", type=_positive_float, default=1e-6,
                   help="relative width of the bracket [gamma_lo, gamma_hi] (default 1e-6)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="write attenuation.json, no-attenuation.json and gamma.png here "
                        "(created if missing)")
    p.add_argument("--certify", action=argparse.BooleanOptionalAction, default=True,
                   help="produce the two certificates (default on; always with -o)")
    p.add_argument("--at", type=_positive_float, default=None, metavar="F",
                   help="also the controller an engineer deploys: K*(F gamma_hi), F > 1, with "
                        "its attenuation certificate (attenuation-at.json)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--force", action="store_true", help="overwrite files in DIR")
    p.set_defaults(func=_cmd_gamma)

    p = sub.add_parser("hinfnorm", help="the closed-loop H-infinity norm of a given controller, "
                                        "bracketed by certificates")
    p.add_argument("game", metavar="GAME", help="a game JSON file or a built-in name")
    p.add_argument("--K", help="the controller u = -K x, JSON text or file")
    p.add_argument("--rtol", type=_positive_float, default=1e-9,
                   help="relative width of the bracket [norm_lo, norm_hi] (default 1e-9)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="write hinfnorm-upper.json and hinfnorm-lower.json here")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--force", action="store_true", help="overwrite files in DIR")
    p.set_defaults(func=_cmd_hinfnorm)

    p = sub.add_parser("verify", help="check a certificate in exact arithmetic")
    p.add_argument("certificate", metavar="CERT.json", help="the certificate file")
    p.add_argument("--json", action="store_true",
                   help="print the report (checks, margins, derived values) as one JSON object")
    # The checker's limits (certificates.format.CheckerLimits; the defaults
    # are stated here so that building the parser does not import FLINT).
    p.add_argument("--max-bytes", dest="max_bytes", type=_positive_int, default=None, metavar="N",
                   help="read at most N bytes (default 67108864, 64 MiB)")
    p.add_argument("--max-dim", dest="max_dim", type=_positive_int, default=None, metavar="N",
                   help="largest d, m1, m2 and Z_factor width (default 2000)")
    p.add_argument("--max-digits", dest="max_digits", type=_positive_int, default=None, metavar="N",
                   help="longest number, in characters (default 1000000)")
    p.add_argument("--max-exact-work", dest="max_exact_work", type=_positive_int, default=None, metavar="N",
                   help="most estimated word operations of one exact definiteness decision "
                        "(default 2000000000)")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("report", help="run the property checks and write theorem-checks.md")
    p.add_argument("--out", default="report-out", metavar="DIR",
                   help="output directory (default report-out)")
    p.add_argument("--profile", choices=("ci", "thorough"), default="ci",
                   help="hypothesis profile: ci (few derandomized examples, default) or thorough")
    p.add_argument("--force", action="store_true", help="overwrite an earlier report in DIR")
    p.add_argument("--no-reproduction", dest="no_reproduction", action="store_true",
                   help="skip the paper reproduction")
    p.add_argument("--workers", type=_workers_arg, default="auto",
                   help="pytest-xdist processes for the property tests: N, or auto (one per "
                        "core when pytest-xdist is installed, the default); 1 runs serially")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("reproduce", help="run the paper's Section 6 / Appendix C experiments")
    p.add_argument("--out", default="reproduce-out", metavar="DIR",
                   help="output directory (default reproduce-out)")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the experiments (default 0)")
    p.add_argument("--force", action="store_true", help="overwrite earlier output in DIR")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress on stderr for runs over 2 s: a tqdm line on a terminal, a log "
                        "line every 10 s otherwise (default on; --no-progress: none)")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def _run_capturing_warnings(args: argparse.Namespace, prefix: str) -> int:
    """Run the command with numerical warnings captured: none leaks as a
    library traceback line with site-packages paths; at most one stderr line
    says how many there were and what the first one said."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return int(args.func(args))
        finally:
            if caught:
                kinds = sorted({w.category.__name__ for w in caught})
                first = _one_line(str(caught[0].message))[:160]
                print(f"{prefix} note: {len(caught)} numerical warning(s) during the computation "
                      f"({', '.join(kinds)}; first: {first}); the results above were checked "
                      "as usual", file=sys.stderr)


def _misplaced_option_hint(argv: Sequence[str], parser: argparse.ArgumentParser) -> str:
    """``lqverify --json solve case1``: options placed before the command
    belong to it; say where they go (``parser``: the CLI's, for its commands)."""
    argv = list(argv)
    # (ignore: argparse's private attributes, typed for any parser and action; here the
    # subparsers group exists and its action's choices is the dict of commands)
    commands = set(parser._subparsers._group_actions[0].choices)  # type: ignore[union-attr, arg-type]
    at = next((i for i, a in enumerate(argv) if a in commands), None)
    early = [a for a in argv[:at] if a.startswith("-") and a not in ("-h", "--help",
                                                                     "--version")]
    if at is None or not early:
        return ""
    return (f"; options go after the command: lqverify {argv[at]} "
            f"{' '.join(argv[at + 1:] + early)}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code.

    Every error is printed as one line on stderr (``lqverify COMMAND:
    ...``), never as a traceback, and becomes the exit code.

    Parameters
    ----------
    argv : sequence of str or None, default None
        The arguments after the program name; ``None`` reads
        ``sys.argv[1:]`` (argparse's default).

    Returns
    -------
    int
        :data:`EXIT_OK` (0); :data:`EXIT_FAILS` (1) when the game fails a
        requirement of the command; :data:`EXIT_USAGE` (2) for bad input
        or usage (a ``ValueError`` subclass of
        :class:`~lqverify.errors.LQVerifyError`, or an ``OSError``);
        :data:`EXIT_INTERNAL` (3) for any other exception (a bug); 130
        when interrupted; 141 when stdout is a closed pipe.

    Raises
    ------
    SystemExit
        For ``--help`` and ``--version``, which argparse answers by
        printing and exiting with status 0.
    """
    parser = build_parser()
    # One message style: every error is one line "lqverify COMMAND: ...".
    prefix = "lqverify:"
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError("lqverify: a command is required (cases, solve, run, certify, verify, "
                             "batch, gamma, hinfnorm, report, reproduce); see --help")
        prefix = f"lqverify {args.command}:"
        return _run_capturing_warnings(args, prefix)
    except UsageError as exc:
        text = _one_line(exc) + _misplaced_option_hint(sys.argv[1:] if argv is None else argv, parser)
        print(text if text.startswith("lqverify") else f"{prefix} {text}", file=sys.stderr)
        return EXIT_USAGE
    except LQVerifyError as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return _exit_code(exc)
    except BrokenPipeError:  # `lqverify solve --json | head`: the reader left; say nothing
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return 141
    except OSError as exc:
        print(f"{prefix} {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prefix} interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is: no traceback
        print(
            f"{prefix} internal error ({type(exc).__name__}: {_one_line(exc)}); please report it",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
