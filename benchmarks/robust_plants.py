"""gamma* of textbook plants at rtol 1e-10, both ends certified and verified,
checked against two independent computations (issue 26, must-show 1 to 3),
written into ``docs/robust.md`` between the ``robust:plants`` markers.

For each plant of :mod:`lqverify.plants` (Q = C1'C1 singular on most):

* ``lqverify.attenuation(game, rtol=1e-10)``; both certificates re-verified
  by :func:`lqverify.certificates.verify` (a fresh parse of the JSON text);
* an independent gamma*: bisection on scipy's ``solve_discrete_are`` with
  the indefinite weight ``diag(Ru, -gamma^2 Rv0)`` (a stabilizing ``P >= 0``
  with ``gamma^2 Rv0 - C'PC > 0``), and a frequency sweep of the closed loop
  of ``K(gamma_hi)`` (20,000 points and a bounded refinement);
* ``certify --claim nash`` at ``Rv = (1.5 gamma*)^2 Rv0``;
* ``hinf_norm`` of ``K(1.2 gamma_hi)`` and its two certificates.

Run:  .venv/bin/python benchmarks/robust_plants.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from lqverify import attenuation
from lqverify.certificates import verify
from lqverify.certificates.producer import certify_nash
from lqverify.hinfnorm import frequency_gain, hinf_norm
from lqverify.riccati import solve_gare

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import write_between  # noqa: E402

DOC = Path(__file__).resolve().parent.parent / "docs" / "robust.md"
BEGIN, END = "<!-- robust:plants -->", "<!-- /robust:plants -->"


def scipy_gamma(game, lo: float, hi: float, *, rtol: float = 1e-9,
                details: bool = False) -> float | tuple[float, bool]:
    """gamma* by bisection on scipy's DARE (independent of lqverify's GARE): a
    value at gamma when scipy's P is stabilizing, ``>= 0``, with ``gamma^2
    Rv0 - C'PC > 0`` and a relative GARE residual ``<= 1e-9``.  With
    ``details``: ``(gamma, reliable)``, reliable when every probe is decided
    by a solution (a value) or by a clean failure (an exception, ``P`` not
    ``>= 0``, not stabilizing, not concave) and none by scipy returning a
    non-solution (residual above 1e-9: scipy's own accuracy gave out)."""
    from scipy.linalg import solve_discrete_are

    BB = np.hstack([game.B, game.C])
    garbage = []

    def ok(g: float) -> bool:
        R = np.block([[game.Ru, np.zeros((game.m1, game.m2))],
                      [np.zeros((game.m2, game.m1)), -g * g * game.Rv]])
        try:
            P = solve_discrete_are(game.A, BB, game.Q, R)
        except (np.linalg.LinAlgError, ValueError):
            return False
        F = np.linalg.solve(R + BB.T @ P @ BB, BB.T @ P @ game.A)
        rho = max(abs(np.linalg.eigvals(game.A - BB @ F)))
        # scipy returns non-solutions near the boundary (relative residual up to
        # 0.07 on badly scaled games) without raising: those are not a value
        res = game.Q + game.A.T @ P @ game.A - game.A.T @ P @ BB @ F - P
        if not np.abs(res).max() <= 1e-9 * max(1.0, float(np.abs(P).max())):
            garbage.append(g)
            return False
        return bool(np.all(np.isfinite(P)) and rho < 1
                    and np.linalg.eigvalsh((P + P.T) / 2)[0] >= -1e-9 * np.abs(P).max()
                    and np.linalg.eigvalsh(g * g * game.Rv - game.C.T @ P @ game.C)[0] > 0)

    lo, hi = lo / 1.01, hi * 1.01
    while ok(lo):
        lo /= 2
    while not ok(hi):
        hi *= 2
    while hi / lo - 1 > rtol:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return (hi, not garbage) if details else hi


def sweep_norm(game, K, n: int = 20000) -> float:
    """The closed-loop H-infinity norm of u = -K x by a frequency sweep."""
    from scipy.optimize import minimize_scalar

    ws = np.linspace(0.0, np.pi, n)
    g = np.array([frequency_gain(game, K, w)[0] for w in ws])
    k = int(np.argmax(g))
    res = minimize_scalar(lambda w: -frequency_gain(game, K, w)[0],
                          bounds=(ws[max(k - 1, 0)], ws[min(k + 1, n - 1)]), method="bounded",
                          options={"xatol": 1e-14})
    return float(max(g[k], -res.fun))


def row(name: str, game) -> tuple[str, dict]:
    t0 = time.perf_counter()
    r = attenuation(game, rtol=1e-10)
    seconds = time.perf_counter() - t0
    up = r.upper is not None and verify(r.upper.dumps()).valid
    lo = r.lower is not None and verify(r.lower.dumps()).valid
    g_scipy = scipy_gamma(game, r.gamma_lo, r.gamma_hi)
    norm = sweep_norm(game, r.K)
    g15 = 1.5 * r.gamma_hi
    try:
        nash = certify_nash(game.replace(Rv=g15 * g15 * game.Rv))
        nash_ok = verify(nash.dumps()).valid
        nash_text = ("verifies (" + nash.certificate["parameters"].get("deviations", "all-causal")
                     + ")") if nash_ok else "REJECTED"
    except Exception as exc:  # noqa: BLE001 - reported in the table
        nash_ok, nash_text = False, f"not certified: {str(exc)[:60]}"
    K12 = solve_gare(game.replace(Rv=(1.2 * r.gamma_hi) ** 2 * game.Rv)).K
    h = hinf_norm(game, K12, rtol=1e-9)
    h_ok = (h.upper is not None and verify(h.upper.dumps()).valid and h.lower is not None
            and verify(h.lower.dumps()).valid)
    h_sweep = sweep_norm(game, K12)
    inside = h.norm_lo * (1 - 1e-12) <= h_sweep <= h.norm_hi * (1 + 1e-12)
    # certify --claim attenuation --K K(1.2 gamma_hi) --gamma G: certified just above the
    # norm, refused (exit 1, "does not attenuate", a certified norm lower bound) below it
    from lqverify.cli import _certify_attenuation
    from lqverify.errors import NotCertifiedError

    above = verify(_certify_attenuation(game, K12, h.norm_hi * (1 + 1e-9)).dumps()).valid
    try:
        _certify_attenuation(game, K12, h.norm_lo * (1 - 1e-6))
        below = False
    except NotCertifiedError as exc:
        below = "does not attenuate" in str(exc)
    h_ok = h_ok and above and below
    stats = dict(up=up, lo=lo, nash=nash_ok, conv=r.converged, hinf=h_ok and inside and h.residual <= 1e-8,
                 agree=r.gamma_lo * (1 - 1e-8) <= g_scipy <= r.gamma_hi * (1 + 1e-8) and
                 r.gamma_lo * (1 - 1e-12) <= norm <= r.gamma_hi * (1 + 1e-9))
    q_rank = int(np.linalg.matrix_rank(game.Q))
    line = (f"| {name} | {game.d} | {game.m1}, {game.m2} | {q_rank} | {r.gamma_lo:.12g} | "
            f"{r.gamma_hi:.12g} | {r.residual:.1e} | {'verifies' if up else r.upper_status[:50]} | "
            f"{'verifies' if lo else r.lower_status[:50]} | {seconds:.2f} | {g_scipy:.12g} | "
            f"{norm:.12g} | {nash_text} | [{h.norm_lo:.10g}, {h.norm_hi:.10g}] "
            f"{'verifies' if h_ok else 'NOT'}; sweep {h_sweep:.10g} |")
    return line, stats


def main() -> int:
    from lqverify.plants import PLANTS, plant_names

    lines = [BEGIN, "",
             "| plant | d | m1, m2 | rank Q | gamma_lo | gamma_hi | width | upper | lower | "
             "seconds | scipy DARE bisection | sweep of K(gamma_hi) | nash at 1.5 gamma* | "
             "hinfnorm of K(1.2 gamma_hi); certify --K at its norm (1 + 1e-9), refused at (1 - 1e-6) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    totals = dict(up=0, lo=0, nash=0, hinf=0, agree=0, conv=0)
    names = plant_names()
    for name in names:
        line, stats = row(name, PLANTS[name].build())
        lines.append(line)
        print(line, file=sys.stderr)
        for k in totals:
            totals[k] += bool(stats[k])
    n = len(names)
    lines += ["", f"Both ends certified and verified: upper {totals['up']} of {n}, lower "
              f"{totals['lo']} of {n} (within rtol = 1e-10: {totals['conv']} of {n}"
              + ("; the others certified further out, the width column says how far"
                 if totals['conv'] < n else "") + "); the scipy bisection lies "
              f"in the bracket (to 1e-8) and so does the sweep: {totals['agree']} of {n}; nash at 1.5 gamma*: "
              f"{totals['nash']} of {n}; hinfnorm bracket certified, <= 1e-8 wide and containing "
              f"the sweep, and `certify --claim attenuation --K --gamma` certified just above "
              f"the norm and refused just below it: {totals['hinf']} of {n}.  Sources of the plants: "
              "`lqverify/plants.py`.  Made by `benchmarks/robust_plants.py`.", "", END]
    write_between(DOC, BEGIN, END, lines, heading="## Textbook plants")
    return 0


if __name__ == "__main__":
    sys.exit(main())
