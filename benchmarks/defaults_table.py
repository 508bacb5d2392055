"""Convergence of AG and GDA with default options on 20 distinct games drawn by
strategies.games (d <= 10, derandomized): the table in docs/algorithms.md
(issue 11, must-show 4).  Run: .venv/bin/python benchmarks/defaults_table.py"""
import numpy as np
from hypothesis import given, settings, HealthCheck, strategies as st
from lqverify.strategies import games
from lqverify.algorithms import alternating_gradient, gradient_descent_ascent
seen, rows = [], []
@settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)
@given(games(d=st.integers(1, 10)))
def t(drawn):
    g, s = drawn
    if len(rows) >= 20: return
    if any(g == h for h in seen): return
    seen.append(g)
    row = [len(rows) + 1, g.d, g.m1, g.m2]
    for f in (alternating_gradient, gradient_descent_ascent):
        for upd in ('pg', 'npg', 'gn'):
            r = f(g, update=upd, seed=0, solution=s)
            cell = f"{r.iterations}" if r.converged else f"**{r.status}**"
            if r.options.get("halvings"): cell += f" ({r.options['halvings']}h)"
            row.append(cell)
    rows.append(row)
t()
print("| # | d | m1 | m2 | AG pg | AG npg | AG gn | GDA pg | GDA npg | GDA gn |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows: print("| " + " | ".join(map(str, r)) + " |")
print(len(rows), sum("**" in str(c) for r in rows for c in r))
