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
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import __version__
from .errors import LQVerifyError
from .game import BUILTIN_GAMES, ZeroSumLQGame, builtin_game, load_game, save_game
from .riccati import GameSolution, solve_gare

__all__ = ["main", "EXIT_OK", "EXIT_FAILS", "EXIT_USAGE", "EXIT_INTERNAL"]

EXIT_OK, EXIT_FAILS, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3


class UsageError(Exception):
    """Raised by the parser instead of printing usage and exiting."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _exit_code(exc: LQVerifyError) -> int:
    """Bad input (a ``ValueError``) is usage; a failed condition is 1."""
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
        "assumption": sol.assumption.as_dict(),
        "cross_check": {
            "method": sol.cross_check.method,
            "converged": sol.cross_check.converged,
            "iterations": sol.cross_check.iterations,
            "residual": sol.cross_check.residual,
            "relative_difference": sol.cross_check.relative_difference,
        },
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
    print(
        f"cross-check ({cc.method}): {'converged' if cc.converged else 'did not converge'}"
        f" in {cc.iterations} iterations, relative difference {cc.relative_difference:.2e}"
    )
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
    if out.exists() and not out.is_dir():
        raise UsageError(f"--write: {str(out)!r} exists and is not a directory")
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
    sol = solve_gare(game)
    if args.json:
        print(json.dumps(_solution_dict(game, sol), indent=1))
    else:
        _print_solution(game, sol)
    if sol.status != "solved":
        print(f"lqverify solve: {_one_line(sol.message)}", file=sys.stderr)
        return EXIT_FAILS
    return EXIT_OK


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
    p.set_defaults(func=_cmd_solve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError("lqverify: a command is required (cases, solve); see --help")
        return int(args.func(args))
    except UsageError as exc:
        print(_one_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except LQVerifyError as exc:
        print(f"lqverify: {_one_line(exc)}", file=sys.stderr)
        return _exit_code(exc)
    except (OSError, FileExistsError) as exc:
        print(f"lqverify: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("lqverify: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is: no traceback
        print(
            f"lqverify: internal error ({type(exc).__name__}: {_one_line(exc)}); please report it",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
