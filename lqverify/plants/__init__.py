r"""A library of textbook and literature control plants as zero-sum LQ games.

A *plant* here is a published linear model of a physical system -- its
state equations and parameter values taken from a textbook or a paper, cited
in the plant's docstring -- turned into the discrete-time game that an
H-infinity state-feedback design of that plant solves.  These are games that
nobody in this project drew: their structure (lightly damped modes, rigid
body integrators, unstable poles, ill-conditioned gains, singular weights)
is what the physics and the authors made it.

Every plant is built the same way.  The continuous-time model

.. math::

    \dot x = A_c x + B_u u + B_v v, \qquad z = C_1 x

(``u`` the control, ``v`` a physically meaningful disturbance -- a force on
a mass, a load torque, a road input, a gust, a load change --, ``z`` the
performance output, usually positions or angles only) is discretized with a
zero-order hold on both inputs, ``control.c2d(ss(A_c, [B_u B_v], C_1, 0),
Ts)``, at a sampling time ``Ts`` sensible for the plant.  The game (see
:class:`lqverify.ZeroSumLQGame`) is

.. math::

    x_{t+1} = A x_t + B u_t + C v_t, \qquad
    \sum_t x_t^T Q x_t + u_t^T R^u u_t - v_t^T R^v v_t,

with the H-infinity weighting

* ``Q = C_1^T C_1`` -- singular on most plants, since ``z`` measures only
  some of the state; every plant has ``(Q, A)`` detectable (in fact
  observable) and ``(A, B)`` stabilizable;
* ``Ru = rho I`` with a ``rho`` stated per plant;
* ``Rv = I``, so that with ``Rv = gamma^2 I`` the optimal attenuation
  ``gamma*`` (:func:`lqverify.robust.attenuation`) is the H-infinity level
  from the disturbance, in the units stated, to ``(z, sqrt(rho) u)``.

The continuous-time data of a plant are :func:`continuous_model`; the game
is :func:`plant`; :data:`PLANTS` describes them all.  Each plant's full
citation, parameter values, units, disturbance, performance output, ``rho``
and ``Ts`` are in the docstring of ``PLANTS[name].build`` (the same as that
of ``PLANTS[name].continuous``).

======================  ==  ==  ==  =======  ============================================
name                    d   m1  m2  Ts       source
======================  ==  ==  ==  =======  ============================================
``distillation``        2   2   2   1 min    Skogestad & Postlethwaite (2005), Sec. 3.7.2
``dc-motor``            3   1   1   0.01 s   CTMS, DC Motor Speed / Position
``cart-pendulum``       4   1   1   0.01 s   CTMS, Inverted Pendulum
``acc-two-mass``        4   1   1   0.1 s    Wie & Bernstein (1992), JGCD 15(5)
``quarter-car``         4   1   1   0.005 s  CTMS, Suspension (quarter bus)
``f16-longitudinal``    4   1   1   0.05 s   Stevens, Lewis & Johnson (2016), Sec. 4.4
``helicopter``          4   2   2   0.1 s    COMPleib HE1 (Singh & Coelho 1984)
``load-frequency``      4   1   1   0.1 s    Saadat (1999), Example 12.1
``flexible-satellite``  4   1   1   0.1 s    Franklin, Powell & Emami-Naeini, Sec. 10.2
``batch-reactor``       4   2   2   0.05     Rosenbrock (1974); COMPleib REA1
``three-mass-chain``    6   1   1   0.1 s    CAREX Ex. 4.3 (Abels & Benner 1999), l = 3
``flexible-beam-20``    20  1   1   0.01 s   Geromel & Gapski (1997); COMPleib EB1-EB4
``mass-chain-50``       50  1   1   0.1 s    CAREX Ex. 4.3 (Abels & Benner 1999), l = 25
======================  ==  ==  ==  =======  ============================================

Only ``distillation`` has a nonsingular ``Q``.  On ``mass-chain-50`` the
GARE's ``P*`` is singular to rounding (``lambda_min(P*) ~ -1e-13``: the far
end barely sees the modes near the actuator), so :func:`lqverify.solve_gare`
reports Assumption 1 (i) failing on ``P* > 0`` at every ``gamma``, although
the saddle point is stabilizing and ``Rv - C^T P* C > 0`` for ``gamma`` above
about 10.

Examples
--------
>>> from lqverify.plants import plant, PLANTS
>>> g = plant("cart-pendulum")
>>> (g.d, g.m1, g.m2), PLANTS["cart-pendulum"].q_singular
((4, 1, 1), True)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import GameFileError
from ..game import ZeroSumLQGame
from ..validation import exactly_psd
from .models import (
    ContinuousPlant,
    _acc_two_mass,
    _batch_reactor,
    _cart_pendulum,
    _dc_motor,
    _distillation,
    _f16_longitudinal,
    _flexible_beam_20,
    _flexible_satellite,
    _helicopter,
    _load_frequency,
    _mass_chain_50,
    _quarter_car,
    _three_mass_chain,
)

__all__ = ["ContinuousPlant", "PlantInfo", "PLANTS", "continuous_model", "plant", "plant_names"]


@dataclass(frozen=True)
class PlantInfo:
    """One plant of the library.

    Attributes
    ----------
    name : str
        The plant's name (lowercase, hyphenated), the key in :data:`PLANTS`.
    build : callable
        ``build()`` returns the plant's :class:`~lqverify.ZeroSumLQGame`.
    source : str
        The publication the model and its parameter values come from.
    d : int
        State dimension.
    description : str
        What the plant is: states, inputs, disturbance and performance output.
    m1 : int
        Number of control inputs.
    m2 : int
        Number of disturbance inputs.
    Ts : float
        Sampling time of the discretization (the model's time unit).
    q_singular : bool
        Whether ``Q = C1^T C1`` is singular (``z`` measures part of the state).
    continuous : callable
        ``continuous()`` returns the :class:`ContinuousPlant` the game is
        discretized from.
    """

    name: str
    build: Callable[[], ZeroSumLQGame]
    source: str
    d: int
    description: str
    m1: int
    m2: int
    Ts: float
    q_singular: bool
    continuous: Callable[[], ContinuousPlant]


# ---------------------------------------------------------------------------


def _discretize(name: str, model: ContinuousPlant) -> ZeroSumLQGame:
    """The game of ``model``: zero-order hold at ``model.Ts``, ``Q = C1^T C1``,
    ``Ru = rho I``, ``Rv = I``."""
    import control

    m1, m2 = model.Bu.shape[1], model.Bv.shape[1]
    sys = control.ss(model.A, np.hstack([model.Bu, model.Bv]), model.C1,
                     np.zeros((model.C1.shape[0], m1 + m2)))
    sysd = control.c2d(sys, model.Ts, method="zoh")
    Q = exactly_psd(model.C1.T @ model.C1)  # exactly >= 0 in binary64 (the certificates decide it)
    return ZeroSumLQGame.from_statespace(sysd, m1=m1, Q=(Q + Q.T) / 2,
                                         Ru=model.rho * np.eye(m1), Rv=np.eye(m2), name=name)


def _info(name: str, model: Callable[[], ContinuousPlant], source: str,
          description: str) -> PlantInfo:
    cp = model()
    d = cp.A.shape[0]

    def build() -> ZeroSumLQGame:
        return _discretize(name, model())

    build.__doc__ = model.__doc__
    return PlantInfo(name=name, build=build, source=source, d=d,
                     description=description, m1=cp.Bu.shape[1], m2=cp.Bv.shape[1], Ts=cp.Ts,
                     q_singular=bool(np.linalg.matrix_rank(cp.C1) < d), continuous=model)


_ENTRIES: tuple[tuple[str, Callable[[], ContinuousPlant], str, str], ...] = (
    ("distillation", _distillation,
     "Skogestad & Postlethwaite, Multivariable Feedback Control, 2nd ed. (2005), Sec. 3.7.2, "
     "eq. (3.82); Skogestad, Morari & Doyle, IEEE TAC 33, 1988",
     "LV distillation column, G = [[87.8, -86.4], [108.2, -109.6]]/(75s+1); u = (L, V), "
     "input disturbances on L and V, z = the two compositions"),
    ("dc-motor", _dc_motor,
     "CTMS (Messner & Tilbury), DC Motor Speed/Position: System Modeling",
     "DC motor position servo (J=0.01, b=0.1, K=0.01, R=1, L=0.5); u = voltage, "
     "v = load torque, z = shaft angle"),
    ("cart-pendulum", _cart_pendulum,
     "CTMS (Messner & Tilbury), Inverted Pendulum: System Modeling",
     "inverted pendulum on a cart (M=0.5, m=0.2, b=0.1, I=0.006, l=0.3); u = cart force, "
     "v = disturbance force on the cart, z = (cart position, angle)"),
    ("acc-two-mass", _acc_two_mass,
     "Wie & Bernstein, Benchmark problems for robust control design, J. Guidance Control "
     "Dynamics 15(5), 1992",
     "ACC benchmark two-mass-spring system (m1=m2=k=1); u = force on body 1, "
     "v = force on body 2, z = position of body 2"),
    ("quarter-car", _quarter_car,
     "CTMS (Messner & Tilbury), Suspension: System Modeling (quarter bus)",
     "active suspension, one wheel (M1=2500, M2=320, K1=8e4, K2=5e5, b1=350, b2=15020); "
     "u = actuator force (kN), v = road vertical velocity, z = (suspension, tire deflection)"),
    ("f16-longitudinal", _f16_longitudinal,
     "Stevens, Lewis & Johnson, Aircraft Control and Simulation, 3rd ed. (2016), Sec. 4.4, "
     "Example 4.4-1",
     "F-16 longitudinal dynamics at VT = 502 ft/s, sea level, relaxed static stability; "
     "u = elevator (deg), v = vertical gust (ft/s), z = (alpha, theta) in deg"),
    ("helicopter", _helicopter,
     "Leibfritz, COMPleib (2004), example HE1; Singh & Coelho, J. Dyn. Syst. Meas. Control "
     "106, 1984",
     "VTOL helicopter longitudinal dynamics at 135 knots; u = (collective, cyclic), "
     "v = COMPleib's B1 disturbances, z = COMPleib's C1 (horizontal, vertical velocity)"),
    ("load-frequency", _load_frequency,
     "Saadat, Power System Analysis (McGraw-Hill, 1999), Ch. 12, Example 12.1",
     "isolated-area load-frequency control with droop and the AGC integral (H=5, D=0.8, "
     "R=0.05, tau_g=0.2, tau_T=0.5); u = reference power, v = load change, "
     "z = (frequency deviation, its integral)"),
    ("flexible-satellite", _flexible_satellite,
     "Franklin, Powell & Emami-Naeini, Feedback Control of Dynamic Systems, 7th ed. (2015), "
     "Sec. 10.2",
     "satellite with a flexibly mounted instrument package (J1=1, J2=0.1, k=0.091, "
     "b=0.0036); u = torque on the body, v = torque on the package, z = package attitude"),
    ("batch-reactor", _batch_reactor,
     "Rosenbrock, Computer-Aided Control System Design (1974); Leibfritz, COMPleib (2004), "
     "example REA1 (Hung & MacFarlane 1982)",
     "unstable batch reactor, two inputs; v = input disturbances, z = the two outputs"),
    ("three-mass-chain", _three_mass_chain,
     "Abels & Benner, CAREX (SLICOT Working Note 1999-14), Example 4.3, l = 3",
     "three masses on springs with dampers to ground (mu=4, delta=4, kappa=1); "
     "u = force on mass 1, v = force on mass 3, z = position of mass 3"),
    ("flexible-beam-20", _flexible_beam_20,
     "Geromel & Gapski, IEEE TAC 42(7), 1997; Leibfritz, COMPleib (2004), examples EB1-EB4",
     "simply supported Euler-Bernoulli beam, 10 modes w_r = r^2, damping 1%; u = point "
     "force, v = disturbance force at the actuator, z = deflections at p_z and p_a"),
    ("mass-chain-50", _mass_chain_50,
     "Abels & Benner, CAREX (SLICOT Working Note 1999-14), Example 4.3, l = 25",
     "25 masses in a free-free chain (mu=4, delta=4, kappa=1); u = force on mass 1, "
     "v = force on mass 25, z = position of mass 25"),
)

#: Every plant by name (see the module docstring's table).
PLANTS: dict[str, PlantInfo] = {
    name: _info(name, model, source, description)
    for name, model, source, description in _ENTRIES
}


def plant_names() -> tuple[str, ...]:
    """The names of the plants, by increasing state dimension.

    Returns
    -------
    tuple of str
        The keys of :data:`PLANTS`.

    Examples
    --------
    >>> plant_names()[:3]
    ('distillation', 'dc-motor', 'cart-pendulum')
    """
    return tuple(PLANTS)


def _entry(name: str) -> PlantInfo:
    """The registry entry of ``name``, or :class:`GameFileError` listing the plants."""
    if not isinstance(name, str) or name not in PLANTS:
        raise GameFileError(f"unknown plant {name!r}; the plants are {', '.join(plant_names())}")
    return PLANTS[name]


def plant(name: str) -> ZeroSumLQGame:
    """The discrete-time game of the plant called ``name``.

    Parameters
    ----------
    name : str
        One of :func:`plant_names`.

    Returns
    -------
    ZeroSumLQGame
        Named ``name``; ``Q = C1^T C1``, ``Ru = rho I``, ``Rv = I`` (see the
        module docstring).

    Raises
    ------
    GameFileError
        No plant of that name (the message lists the plants).

    Examples
    --------
    >>> g = plant("mass-chain-50")
    >>> (g.d, g.m1, g.m2, g.name)
    (50, 1, 1, 'mass-chain-50')
    """
    return _entry(name).build()


def continuous_model(name: str) -> ContinuousPlant:
    """The continuous-time model the plant called ``name`` is discretized from.

    Parameters
    ----------
    name : str
        One of :func:`plant_names`.

    Returns
    -------
    ContinuousPlant
        ``A, Bu, Bv, C1, rho, Ts`` as the plant's source gives them.

    Raises
    ------
    GameFileError
        No plant of that name (the message lists the plants).
    """
    return _entry(name).continuous()
