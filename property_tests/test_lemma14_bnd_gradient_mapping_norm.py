r"""Lemma 14 (``lemma:bnd_gradient_mapping_norm``): for any ``L`` in ``Omega``
and the gradient mappings of ``equ:def_check_G`` (any ``eta > 0``),

.. math::

    \frac{2}{\sqrt q}\max\{\mu\nu\|\hat G_L^*\|, \mu\|\tilde G_L^*\|, \|\check G_L^*\|\}
      \le \|\nabla_L \tilde{\mathcal C}(L)\|
      \le \frac{2\mathcal C(K(L),L)}{\zeta}
          \sqrt{\frac{\|W_L\| [\mathcal C(K^*,L^*) - \mathcal C(K(L),L)]}{\mu}},

``q = min{m2, d}``, ``mu = sigma_min(Sigma0)``, ``nu = sigma_min(W_{L*})``.
Its proof goes through the trace inequalities (``F = F_L*``, ``Sigma = Sigma_L*``,
``W = W_L``)

* ``equ:bnd_grad_norm_trash_3``: ``tr(W G^ Sigma G^T) <= tr(F Sigma G^T) <= ||F Sigma||_F ||G^||_F``,
* ``equ:bnd_grad_norm_trash_4``: ``tr(G~ Sigma G~^T) <= tr(F Sigma G~^T) <= ||F Sigma||_F ||G~||_F``,
* ``equ:bnd_grad_norm_trash_5``: ``tr(Gv Gv^T) <= tr(F Sigma Gv^T) <= ||F Sigma||_F ||Gv||_F``,

and the chain ``equ:bnd_grad_norm_trash_6``:
``max{mu nu ||G^||_F, mu ||G~||_F, ||Gv||_F} <= ||F Sigma||_F <= (sqrt(q)/2) ||grad||_2``.

How it is checked.  ``L`` is drawn in ``Omega`` (boundary included), ``eta``
log-uniformly in ``[1e-2, 1e2]``, so the projections are sometimes active,
sometimes not.  The three gradient mappings are built exactly as in
``equ:def_check_G`` with :func:`lqverify.projections.project` (kinds
``"gn"``, ``"ng"``, ``"gd"`` with the weights ``Sigma_L*``, ``W_L``).  All
inequalities above are checked, and both sides of the lemma's statement: the
lower bound with spectral norms as stated (it follows from the chain) and
the upper bound in the stronger Frobenius form ``||grad||_F <= ...``.

Tolerances.  A returned projection is within metric distance ``sqrt(gap)``
of the exact one (its certificate, strong convexity), so each gradient
mapping is within ``delta = sqrt(gap / (lambda_min(M) lambda_min(S))) / (2 eta)``
in Frobenius norm; the trace inequalities are allowed the resulting first-
order error plus ``RTOL = 1e-10`` of their terms.  The upper bound is
compared in squares with an allowance of ``1e-12 C*`` for the rounding of
``C* - C~(L)`` (both from Riccati solutions at rounding level).

Broken variant, rejected by the chain ``equ:bnd_grad_norm_trash_6``: the
gradient mappings divided by ``eta`` instead of ``2 eta``, at an interior ``L``
with ``eta`` small enough that no projection is active (then the correct
``Gv`` equals ``F Sigma`` exactly and the broken one is twice it).

Not tested: ``eta`` outside ``[1e-2, 1e2]``; the norm bound used in the
paper's proof of the upper bound for ``L' = L + W_L^{-1} F`` outside ``Omega``
is not separately examined (the bound itself is).
"""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lqverify.policy import W_matrix, evaluate
from lqverify.projections import default_zeta, omega_margin, project
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members

from ._operators import n2
from ._record import record

RESULT, LABEL = "Lemma 14", "lemma:bnd_gradient_mapping_norm"

RTOL = 1e-10
COST_NOISE = 1e-12
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))


def fro(M):
    return float(np.linalg.norm(M))



@st.composite
def instances(draw, max_fill=1.0):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta, max_fill=max_fill))
    eta = 10.0 ** draw(st.floats(-2.0, 2.0))
    return game, sol, zeta, L, eta


class _Data:
    """Everything at ``L``: ``F``, ``Sigma``, ``W``, the gradient, ``mu``, ``nu``."""

    def __init__(self, game, sol, zeta, L):
        self.game, self.sol, self.zeta, self.L = game, sol, zeta, L
        self.inn = inn = solve_inner(game, L)
        self.ev = evaluate(game, inn.K, L)
        self.F, self.Sigma, self.W, self.grad = self.ev.F, inn.Sigma, inn.W, inn.grad
        self.mu = float(np.linalg.eigvalsh(game.Sigma0)[0])
        self.nu = float(np.linalg.eigvalsh(W_matrix(game, sol.P))[0])
        self.q = min(game.m2, game.d)

    def tildes(self, eta):
        """The points projected in ``equ:def_check_G``: ``(kind, L~, M, S)``."""
        L, W, S, g = self.L, self.W, self.Sigma, self.grad
        S_inv = np.linalg.inv(S)
        return {
            "gn": (L + eta * np.linalg.solve(W, g) @ S_inv, W, S),
            "ng": (L + eta * g @ S_inv, np.eye(self.game.m2), S),
            "gd": (L + eta * g, np.eye(self.game.m2), np.eye(self.game.d)),
        }

    def mappings(self, eta, *, divisor=2.0):
        """``{kind: (G, delta)}`` with ``G = (P[L~] - L) / (divisor eta)`` and
        ``delta`` its certified Frobenius error."""
        out = {}
        for kind, (Lt, M, S) in self.tildes(eta).items():
            pr = project(self.game, Lt, zeta=self.zeta, kind=kind, Sigma=self.Sigma,
                         W=self.W if kind == "gn" else None)
            lam = float(np.linalg.eigvalsh(M)[0] * np.linalg.eigvalsh(S)[0])
            delta = np.sqrt(max(pr.gap, 0.0) / lam) / (divisor * eta)
            out[kind] = ((pr.L - self.L) / (divisor * eta), delta, pr.active)
        return out


def _trace_checks(dat, maps):
    """``equ:bnd_grad_norm_trash_3`` - ``_5``: ``{name: (passed, margin)}``."""
    F, S, W = dat.F, dat.Sigma, dat.W
    FS = F @ S
    nFS = fro(FS)
    out = {}
    weights = {"gn": (W, S), "ng": (np.eye(dat.game.m2), S),
               "gd": (np.eye(dat.game.m2), np.eye(dat.game.d))}
    labels = {"gn": "trash_3 (G^)", "ng": "trash_4 (G~)", "gd": "trash_5 (Gv)"}
    for kind, (G, delta, _) in maps.items():
        M, Sw = weights[kind]
        quad = float(np.sum((M @ G @ Sw) * G))          # tr(M G Sw G^T)
        lin = float(np.sum(FS * G))                      # tr(F Sigma G^T)
        cs = nFS * fro(G)
        # First-order effect of an error delta in G on each term, plus rounding.
        err_quad = 2.0 * n2(M) * n2(Sw) * fro(G) * delta + RTOL * abs(quad)
        err_lin = nFS * delta + RTOL * abs(lin)
        err_cs = nFS * delta + RTOL * cs
        scale = max(abs(quad), abs(lin), cs, np.finfo(float).tiny)
        m1 = lin - quad + err_quad + err_lin
        m2 = cs - lin + err_lin + err_cs
        out[f"{labels[kind]}: tr(M G S G^T) <= tr(F Sigma G^T)"] = (m1 >= 0, (lin - quad) / scale)
        out[f"{labels[kind]}: tr(F Sigma G^T) <= ||F Sigma||_F ||G||_F"] = (m2 >= 0, (cs - lin) / scale)
    return out


def _chain(dat, maps):
    """``equ:bnd_grad_norm_trash_6`` and the lemma's lower bound."""
    nFS = fro(dat.F @ dat.Sigma)
    (Gh, dh, _), (Gt, dt, _), (Gc, dc, _) = maps["gn"], maps["ng"], maps["gd"]
    terms = [dat.mu * dat.nu * fro(Gh), dat.mu * fro(Gt), fro(Gc)]
    errs = [dat.mu * dat.nu * dh, dat.mu * dt, dc]
    worst = int(np.argmax(terms))
    lhs = terms[worst]
    allow = errs[worst] + RTOL * nFS
    right = np.sqrt(dat.q) / 2.0 * n2(dat.grad)
    out = {
        "max{mu nu||G^||_F, mu||G~||_F, ||Gv||_F} <= ||F Sigma||_F":
            (lhs <= nFS + allow, (nFS - lhs) / max(nFS, np.finfo(float).tiny)),
        "||F Sigma||_F <= sqrt(q)/2 ||grad||_2":
            (nFS <= right * (1 + RTOL), (right - nFS) / max(right, np.finfo(float).tiny)),
    }
    spec = [dat.mu * dat.nu * n2(Gh), dat.mu * n2(Gt), n2(Gc)]
    lower = 2.0 / np.sqrt(dat.q) * max(spec)
    ng = n2(dat.grad)
    out["lemma, lower: 2/sqrt(q) max{...} <= ||grad||_2"] = (
        lower <= ng + 2.0 / np.sqrt(dat.q) * max(errs) + RTOL * ng,
        (ng - lower) / max(ng, np.finfo(float).tiny))
    return out, lhs / nFS if nFS > 0 else None


def _upper(dat):
    """The lemma's upper bound, Frobenius form, compared in squares."""
    c, c_star = dat.inn.cost, dat.sol.value
    gap = max(c_star - c, 0.0) + COST_NOISE * abs(c_star)
    bound_sq = (2.0 * c / dat.zeta) ** 2 * n2(dat.W) * gap / dat.mu
    g_sq = fro(dat.grad) ** 2
    return g_sq <= bound_sq * (1 + RTOL), np.sqrt(g_sq / bound_sq) if bound_sq > 0 else None


def _describe(dat, eta, maps):
    act = "".join(k[0] if a else "-" for k, (_, _, a) in maps.items())
    return (f"d={dat.game.d} m1={dat.game.m1} m2={dat.game.m2} eta={eta:.3g} "
            f"margin={omega_margin(dat.game, dat.L, dat.zeta):.2e} active={act}")


@given(instances())
def test_lemma14_holds(inst):
    game, sol, zeta, L, eta = inst
    dat = _Data(game, sol, zeta, L)
    maps = dat.mappings(eta)
    where = _describe(dat, eta, maps)
    traces = _trace_checks(dat, maps)
    chain, tight = _chain(dat, maps)
    up_ok, up_ratio = _upper(dat)
    for name, (ok, margin) in traces.items():
        record(RESULT, LABEL, name, passed=ok, margin=margin, instance=where)
    for name, (ok, margin) in chain.items():
        record(RESULT, LABEL, name, passed=ok, margin=margin,
               ratio=tight if name.startswith("max") else None, instance=where)
    record(RESULT, LABEL, "lemma, upper: ||grad||_F <= 2C/zeta sqrt(||W_L||(C*-C)/mu)",
           passed=up_ok, margin=None if up_ratio is None else 1.0 - up_ratio, ratio=up_ratio,
           instance=where)
    assert all(ok for ok, _ in traces.values()), traces
    assert all(ok for ok, _ in chain.values()), chain
    assert up_ok, up_ratio


@BROKEN_SETTINGS
@given(instances(max_fill=0.9))
def test_broken_mapping_scale_is_rejected(inst):
    game, sol, zeta, L, eta = inst
    dat = _Data(game, sol, zeta, L)
    assume(fro(dat.F @ dat.Sigma) > 1e-8 * (fro(dat.Sigma) * (1.0 + fro(dat.ev.P))))
    # Shrink eta until no projection is active (L is interior: fill <= 0.9).
    for _ in range(60):
        if all(omega_margin(game, Lt, zeta) >= 0 for Lt, _, _ in dat.tildes(eta).values()):
            break
        eta /= 2.0
    maps = dat.mappings(eta, divisor=1.0)
    chain, tight = _chain(dat, maps)
    name = "max{mu nu||G^||_F, mu||G~||_F, ||Gv||_F} <= ||F Sigma||_F"
    ok, margin = chain[name]
    record(RESULT, LABEL, "broken: gradient mappings divided by eta, not 2 eta", passed=ok,
           broken=True, margin=margin, ratio=tight, instance=_describe(dat, eta, maps))
    assert not ok
