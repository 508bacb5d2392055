"""Benchmark: time to produce and to verify certificates for d = 3, 10, 20.

Run on demand:  .venv/bin/python benchmarks/bench_verify.py
(results are reported in docs/certificates.md).
"""

import json
import time

from lqverify import NotCertifiedError
from lqverify.certificates import verify
from lqverify.certificates.producer import (
    certify_inner_bound,
    certify_nash,
    certify_projection,
    certify_stabilizing,
)
from lqverify.generators import random_game
from lqverify.projections import default_zeta


def best_of(f, n=3):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    rows = []
    for d in (3, 10, 20):
        game, sol = random_game(0, d=d, m1=2, m2=2)
        certs = {
            "stabilizing": lambda: certify_stabilizing(game, sol.K, sol.L),
            "nash": lambda: certify_nash(game, solution=sol),
            "inner-bound": lambda: certify_inner_bound(game, 0.5 * sol.L, solution=sol),
            "projection": lambda: certify_projection(game, 3 * sol.L,
                                                     zeta=default_zeta(game, solution=sol)),
        }
        for claim, make in certs.items():
            try:
                t_prod, cert = best_of(make, 1)
            except NotCertifiedError as exc:
                print(f"d={d:>2} {claim:<12} not certified: {exc}", flush=True)
                continue
            t_ver, report = best_of(lambda: verify(cert))
            assert report.valid, (d, claim)
            rows.append({"d": d, "m1": 2, "m2": 2, "claim": claim, "produce_s": t_prod,
                         "verify_s": t_ver, "size_kB": len(json.dumps(cert)) / 1024})
            print(f"d={d:>2} {claim:<12} produce {t_prod:7.3f} s  verify {t_ver:7.3f} s  "
                  f"{rows[-1]['size_kB']:7.1f} kB", flush=True)
    return rows


if __name__ == "__main__":
    main()
