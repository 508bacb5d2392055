"""The continuous-time models of the textbook and benchmark plants, each as
its source gives it (the source and the numbers in each function's
docstring); :mod:`lqverify.plants` discretizes and weights them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ContinuousPlant"]


@dataclass(frozen=True, eq=False)
class ContinuousPlant:
    r"""The continuous-time model of a plant and its H-infinity weighting.

    ``dx/dt = A x + Bu u + Bv v``, ``z = C1 x``; the game discretizes it
    with a zero-order hold at ``Ts`` and weights it with ``Q = C1^T C1``,
    ``Ru = rho I``, ``Rv = I``.

    Attributes
    ----------
    A : ndarray, shape (d, d)
        State matrix.
    Bu : ndarray, shape (d, m1)
        Control input matrix.
    Bv : ndarray, shape (d, m2)
        Disturbance input matrix.
    C1 : ndarray, shape (p, d)
        Performance output.
    rho : float
        Control weight, ``Ru = rho I``.
    Ts : float
        Sampling time, in the model's time unit.
    """

    A: np.ndarray
    Bu: np.ndarray
    Bv: np.ndarray
    C1: np.ndarray
    rho: float
    Ts: float


def _cp(A: object, Bu: object, Bv: object, C1: object, rho: float, Ts: float) -> ContinuousPlant:
    """A :class:`ContinuousPlant` from array-likes (1-D ``Bu``/``Bv`` are columns)."""
    A_ = np.array(A, dtype=float)
    d = A_.shape[0]
    return ContinuousPlant(A=A_, Bu=np.array(Bu, dtype=float).reshape(d, -1),
                           Bv=np.array(Bv, dtype=float).reshape(d, -1),
                           C1=np.atleast_2d(np.array(C1, dtype=float)), rho=float(rho),
                           Ts=float(Ts))


# ---------------------------------------------------------------------------
# The plants: each returns its continuous-time model.
# ---------------------------------------------------------------------------


def _cart_pendulum() -> ContinuousPlant:
    r"""Inverted pendulum on a cart, linearized about upright.

    Source: Control Tutorials for MATLAB and Simulink (CTMS; W. Messner,
    D. Tilbury et al., University of Michigan / Carnegie Mellon), "Inverted
    Pendulum: System Modeling" (state-space model with the denominator
    ``p = I (M + m) + M m l^2``) and "State-Space Methods".  Parameters:
    cart mass M = 0.5 kg, pendulum mass m = 0.2 kg, cart friction
    b = 0.1 N/(m/s), length to the pendulum's centre of mass l = 0.3 m,
    pendulum inertia I = 0.006 kg m^2, g = 9.8 m/s^2.  The source's
    open-loop poles are 0, -0.1428, 5.5651, -5.6041 (rad/s).

    States ``[x, dx/dt, phi, dphi/dt]`` (cart position in m, pendulum angle
    from upright in rad); ``u`` the force on the cart (N); ``v`` a
    disturbance force on the cart (N; the impulse disturbance of the CTMS
    tutorials), i.e. an input disturbance; ``z = [x, phi]``; ``rho = 0.1``;
    ``Ts = 0.01 s`` (the tutorials' digital design rate, 100 Hz; the
    unstable pole is at 5.57 rad/s).
    """
    M, m, b, inertia, g, l = 0.5, 0.2, 0.1, 0.006, 9.8, 0.3
    p = inertia * (M + m) + M * m * l ** 2
    A = [[0, 1, 0, 0],
         [0, -(inertia + m * l ** 2) * b / p, m ** 2 * g * l ** 2 / p, 0],
         [0, 0, 0, 1],
         [0, -m * l * b / p, m * g * l * (M + m) / p, 0]]
    B = [0, (inertia + m * l ** 2) / p, 0, m * l / p]
    return _cp(A, B, B, [[1, 0, 0, 0], [0, 0, 1, 0]], rho=0.1, Ts=0.01)


def _acc_two_mass() -> ContinuousPlant:
    r"""The ACC robust-control benchmark: two masses joined by a spring.

    Source: B. Wie and D. S. Bernstein, "Benchmark problems for robust
    control design", Journal of Guidance, Control, and Dynamics 15(5),
    1057-1059, 1992 (Problem 1): ``m1 = m2 = 1``, ``k = 1`` (nominal),
    control force ``u`` on body 1, disturbance ``w2`` on body 2, measured
    (and here regulated) output ``y = x2``, the non-collocated position of
    body 2.  Open loop: a rigid-body double pole at 0 and the flexible mode
    at ``+-j sqrt(k (1/m1 + 1/m2)) = +-j 1.4142``.

    States ``[x1, x2, dx1/dt, dx2/dt]``; ``v`` the force ``w2`` on body 2;
    ``z = x2``; ``rho = 1``; ``Ts = 0.1`` (the mode's period is 4.4).
    """
    m1, m2, k = 1.0, 1.0, 1.0
    A = [[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, 0, 0], [k / m2, -k / m2, 0, 0]]
    return _cp(A, [0, 0, 1 / m1, 0], [0, 0, 0, 1 / m2], [[0, 1, 0, 0]], rho=1.0, Ts=0.1)


def _dc_motor() -> ContinuousPlant:
    r"""Armature-controlled DC motor, position servo.

    Source: CTMS (Messner, Tilbury et al.), "DC Motor Speed: System
    Modeling": rotor inertia J = 0.01 kg m^2, viscous friction
    b = 0.1 N m s, motor constant K = Ke = Kt = 0.01 (V/(rad/s), N m/A),
    armature resistance R = 1 Ohm, inductance L = 0.5 H; speed transfer
    function ``K / ((J s + b)(L s + R) + K^2) = 0.01 / (0.005 s^2 + 0.06 s +
    0.1001)``, poles -9.9975 and -2.0025, DC gain 0.0999 (rad/s)/V.  The
    position servo ("DC Motor Position") adds the angle as a state.

    States ``[theta, dtheta/dt, i]`` (rad, rad/s, A); ``u`` the armature
    voltage (V); ``v`` a load torque on the shaft (N m); ``z = theta``;
    ``rho = 0.1``; ``Ts = 0.01 s`` (the fast pole is at 10 rad/s).
    """
    J, b, K, R, L = 0.01, 0.1, 0.01, 1.0, 0.5
    A = [[0, 1, 0], [0, -b / J, K / J], [0, -K / L, -R / L]]
    return _cp(A, [0, 0, 1 / L], [0, -1 / J, 0], [[1, 0, 0]], rho=0.1, Ts=0.01)


def _quarter_car() -> ContinuousPlant:
    r"""Active suspension of one wheel (a quarter-vehicle model).

    Source: CTMS (Messner, Tilbury et al.), "Suspension: System Modeling"
    (the quarter-bus active suspension): body mass M1 = 2500 kg, suspension
    (wheel) mass M2 = 320 kg, suspension spring K1 = 80 000 N/m, tire
    spring K2 = 500 000 N/m, suspension damping b1 = 350 N s/m, tire damping
    b2 = 15 020 N s/m, actuator force U between body and wheel, road
    profile W.  The source's characteristic polynomial is
    ``(M1 s^2 + b1 s + K1)(M2 s^2 + (b1 + b2) s + (K1 + K2)) - (b1 s + K1)^2``.

    States ``[X1 - X2, dX1/dt, X2 - W, dX2/dt]`` (suspension deflection,
    body velocity, tire deflection, wheel velocity; m, m/s); ``u = U`` in kN;
    ``v = dW/dt``, the road's vertical velocity (m/s; it enters the tire
    deflection and, through the tire damper, the wheel); ``z = [X1 - X2,
    X2 - W]`` (the source's output, and road holding); ``rho = 1e-4``;
    ``Ts = 0.005 s`` (the wheel-hop mode is at ``|s| = 43 rad/s``, the body
    mode at 5.3 rad/s).
    """
    M1, M2, K1, K2, b1, b2 = 2500.0, 320.0, 80000.0, 500000.0, 350.0, 15020.0
    A = [[0, 1, 0, -1],
         [-K1 / M1, -b1 / M1, 0, b1 / M1],
         [0, 0, 0, 1],
         [K1 / M2, b1 / M2, -K2 / M2, -(b1 + b2) / M2]]
    Bu = [0, 1000.0 / M1, 0, -1000.0 / M2]
    Bv = [0, 0, -1, b2 / M2]
    return _cp(A, Bu, Bv, [[1, 0, 0, 0], [0, 0, 1, 0]], rho=1e-4, Ts=0.005)


#: Pinned point-force actuator and performance locations of Geromel & Gapski's beam
#: (COMPleib EB3-EB6, ``p_a``, ``p_z``), on a beam of length pi.
BEAM_P_A, BEAM_P_Z = 1.7279, 2.1991


def _flexible_beam_20() -> ContinuousPlant:
    r"""Lightly damped simply supported Euler-Bernoulli beam, 10 modes.

    Source: J. C. Geromel and P. B. Gapski, "Synthesis of positive real H2
    controllers", IEEE Transactions on Automatic Control 42(7), 988-992,
    1997, as collected in F. Leibfritz, "COMPleib: COnstrained
    Matrix-optimization Problem library" (2004), examples EB1-EB6: the
    modal model of a pinned beam on ``[0, pi]`` with natural frequencies
    ``w_r = r^2`` (mode shapes ``sin(r p)``), modal damping ``xi = 0.01``
    (EB1, EB2; EB3-EB6 use 1e-7), a point force at ``p_a = 1.7279`` and the
    transverse deflection at ``p_z = 2.1991`` as performance.  EB1 and EB2
    print the modal gains ``sin(r p_a) = 0.9877, -0.309, -0.891, 0.5878,
    0.7071`` and ``sin(r p_z) = 0.809, -0.9511, 0.309, 0.5878, -1`` for
    ``r = 1..5``.  Here: 10 modes (EB4's size, d = 20) with EB1's damping.

    States ``[q_1, dq_1/dt, ..., q_10, dq_10/dt]`` (modal coordinates);
    ``u`` the point force at ``p_a``; ``v`` a disturbance force at the same
    point (COMPleib's ``B1``); ``z = [w(p_z), w(p_a)]``, the deflections at
    the performance point and at the actuator -- ``w(p_z)`` alone does not
    sees mode 10 only through ``sin(10 p_z) = 1.5e-4`` (``10 p_z ~ 7 pi``); ``rho = 0.25``
    (COMPleib's ``D12 = 0.5``); ``Ts = 0.01`` (``w_10 Ts = 1``).
    """
    xi, modes = 0.01, 10
    r = np.arange(1, modes + 1, dtype=float)
    w = r ** 2
    A = np.zeros((2 * modes, 2 * modes))
    Bu = np.zeros(2 * modes)
    C1 = np.zeros((2, 2 * modes))
    for i in range(modes):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0, 1], [-w[i] ** 2, -2 * xi * w[i]]]
        Bu[2 * i + 1] = np.sin(r[i] * BEAM_P_A)
        C1[0, 2 * i] = np.sin(r[i] * BEAM_P_Z)
        C1[1, 2 * i] = np.sin(r[i] * BEAM_P_A)
    return _cp(A, Bu, Bu, C1, rho=0.25, Ts=0.01)


def _spring_chain(masses: int, Ts: float) -> ContinuousPlant:
    r"""CAREX's coupled spring experiment with ``masses`` masses.

    J. Abels and P. Benner, "CAREX -- A collection of benchmark examples
    for continuous-time algebraic Riccati equations (Version 2.0)", SLICOT
    Working Note 1999-14, Example 4.3 (also COMPleib CSE1, CSE2): masses
    ``mu = 4``, dampers to ground ``delta = 4``, springs ``kappa = 1``
    between neighbours (a free-free chain: ``K = kappa tridiag(-1, 2, -1)``
    with ``K[0, 0] = K[l-1, l-1] = kappa``), forces on the first and the
    last mass.
    """
    mu, delta, kappa = 4.0, 4.0, 1.0
    n = masses
    K = kappa * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    K[0, 0] = K[-1, -1] = kappa
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / mu, -delta / mu * np.eye(n)]])
    Bu = np.zeros(2 * n)
    Bu[n] = 1 / mu
    Bv = np.zeros(2 * n)
    Bv[2 * n - 1] = 1 / mu
    C1 = np.zeros((1, 2 * n))
    C1[0, n - 1] = 1.0
    return _cp(A, Bu, Bv, C1, rho=1.0, Ts=Ts)


def _three_mass_chain() -> ContinuousPlant:
    r"""Three masses in a chain (CAREX Example 4.3 with ``l = 3``).

    Source: J. Abels and P. Benner, "CAREX -- A collection of benchmark
    examples for continuous-time algebraic Riccati equations (Version
    2.0)", SLICOT Working Note 1999-14, Example 4.3, "coupled spring
    experiment" (COMPleib CSE1/CSE2 are ``l = 10, 30``): masses ``mu = 4``,
    dampers to ground ``delta = 4``, springs ``kappa = 1``, a free-free
    chain (one rigid-body mode: the open loop has a pole at 0), forces on
    the first and the last mass.  Its spectrum is that of the free-free
    chain, ``mu s^2 + delta s + lambda_k = 0`` with ``lambda_k = 2 kappa
    (1 - cos(k pi / l))``, ``k = 0..l-1``.

    States ``[q1, q2, q3, dq1/dt, dq2/dt, dq3/dt]``; ``u`` the force on mass
    1; ``v`` the force on mass 3 (the benchmark's second input, COMPleib's
    disturbance ``B1``); ``z = q3``, the far end; ``rho = 1``; ``Ts = 0.1``
    (all poles have ``|s| <= 1``).
    """
    return _spring_chain(3, Ts=0.1)


def _mass_chain_50() -> ContinuousPlant:
    r"""A chain of 25 masses (CAREX Example 4.3 with ``l = 25``, d = 50).

    Source: J. Abels and P. Benner, "CAREX -- A collection of benchmark
    examples for continuous-time algebraic Riccati equations (Version
    2.0)", SLICOT Working Note 1999-14, Example 4.3, "coupled spring
    experiment" (its size ``l`` is free; COMPleib CSE1/CSE2 use 10 and 30):
    masses ``mu = 4``, dampers to ground ``delta = 4``, springs
    ``kappa = 1``, free-free, forces on the first and the last mass.  Its
    spectrum: ``mu s^2 + delta s + lambda_k = 0``, ``lambda_k = 2 kappa
    (1 - cos(k pi / l))``.

    States ``[q1..q25, dq1/dt..dq25/dt]``; ``u`` the force on mass 1;
    ``v`` the force on mass 25; ``z = q25``, the position of the far end,
    where the disturbance acts and 24 springs away from the actuator;
    ``rho = 1``; ``Ts = 0.1``.  ``(Q, A)`` is observable, but so weakly that
    the GARE's ``P*`` is singular to rounding.
    """
    return _spring_chain(25, Ts=0.1)


#: Stevens, Lewis & Johnson's F-16 longitudinal model (states VT, alpha, theta, q;
#: elevator in degrees) and its trim airspeed (ft/s).
F16_A = ((-1.9311e-02, 8.8157e+00, -3.2170e+01, -5.7499e-01),
         (-2.5389e-04, -1.0189e+00, 0.0, 9.0506e-01),
         (0.0, 0.0, 0.0, 1.0),
         (2.9465e-12, 8.2225e-01, 0.0, -1.0774e+00))
F16_B = (1.7370e-01, -2.1499e-03, 0.0, -1.7555e-01)
F16_VT = 502.0


def _f16_longitudinal() -> ContinuousPlant:
    r"""F-16 longitudinal dynamics (short period and phugoid).

    Source: B. L. Stevens, F. L. Lewis and E. N. Johnson, Aircraft Control
    and Simulation, 3rd ed., Wiley, 2016, Section 4.4, Example 4.4-1 (the
    F-16 model linearized in straight and level flight at sea level,
    VT = 502 ft/s, with the aft centre of gravity of relaxed static
    stability -- ``M_alpha = 0.82225 > 0``, so the open loop has an
    unstable real pole): states ``[VT (ft/s), alpha (rad), theta (rad),
    q (rad/s)]``, input the elevator deflection (deg), ``g = 32.17 ft/s^2``
    in ``dVT/dt``.

    ``u`` the elevator (deg); ``v`` a vertical gust ``w_g`` (ft/s), which
    shifts the aerodynamic angle of attack by ``-w_g / VT``, so that it
    enters through the alpha-column of ``A``: ``Bv = -A[:, 1] / VT``;
    ``z = [alpha, theta]`` in degrees; ``rho = 1``; ``Ts = 0.05 s`` (the
    fastest pole is at -1.9 rad/s).
    """
    A = np.array(F16_A)
    deg = 180.0 / np.pi
    return _cp(A, F16_B, -A[:, 1] / F16_VT, [[0, deg, 0, 0], [0, 0, deg, 0]], rho=1.0,
               Ts=0.05)


def _distillation() -> ContinuousPlant:
    r"""High-purity distillation column in the LV configuration.

    Source: S. Skogestad and I. Postlethwaite, Multivariable Feedback
    Control: Analysis and Design, 2nd ed., Wiley, 2005, Section 3.7.2,
    eq. (3.82) (from Skogestad, Morari and Doyle, "Robust control of
    ill-conditioned plants: high-purity distillation", IEEE Transactions
    on Automatic Control 33, 1092-1105, 1988): ``G(s) = 1/(75 s + 1)
    [[87.8, -86.4], [108.2, -109.6]]`` (time in minutes), from reflux L
    and boilup V to the top and bottom compositions; the book states
    ``sigma(G(0)) = 197.2, 1.391`` (condition number 141.7) and
    ``lambda_11 = 35.1`` of the RGA.

    Realization ``75 dx/dt = -x + G(0) u``, ``y = x``; ``u = [L, V]``;
    ``v`` input disturbances on L and V (the input uncertainty the book
    studies this plant under; ``Bv = Bu``); ``z = y`` (so ``Q = I``);
    ``rho = 1``; ``Ts = 1 min``.
    """
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    tau = 75.0
    return _cp(-np.eye(2) / tau, G0 / tau, G0 / tau, np.eye(2), rho=1.0, Ts=1.0)


#: COMPleib's HE1 (VTOL helicopter at 135 knots): A, B, B1, C1, D12.
HE1_A = ((-0.0366, 0.0271, 0.0188, -0.4555), (0.0482, -1.01, 0.0024, -4.0208),
         (0.1002, 0.3681, -0.7070, 1.42), (0.0, 0.0, 1.0, 0.0))
HE1_B = ((0.4422, 0.1761), (3.5446, -7.5922), (-5.52, 4.49), (0.0, 0.0))
HE1_B1 = ((4.678e-2, 0.0), (4.572e-2, 9.88e-3), (4.369e-2, 1.11e-3), (-2.179e-2, 0.0))


def _helicopter() -> ContinuousPlant:
    r"""Longitudinal dynamics of a VTOL helicopter at 135 knots.

    Source: F. Leibfritz, "COMPleib: COnstrained Matrix-optimization
    Problem library -- a collection of test examples for nonlinear
    semidefinite programs, control system design and related problems",
    Tech. report, Universitaet Trier, 2004, example HE1, from S. N. Singh
    and A. A. R. Coelho, "Nonlinear control of mismatched uncertain linear
    systems and application to control of aircraft", Journal of Dynamic
    Systems, Measurement and Control 106, 203-210, 1984 (the VTOL model of
    Narendra and Tripathi, also in Keel, Bhattacharyya and Howze, IEEE TAC
    33(1), 1988).  States: horizontal velocity, vertical velocity, pitch
    rate, pitch angle; inputs: collective and longitudinal cyclic pitch.
    Open-loop eigenvalues 0.2758 +- 0.2576j, -0.2325, -2.0727 (unstable).

    ``u`` the two rotor inputs; ``v`` COMPleib's disturbance ``w`` (its
    ``B1``, 2 channels); ``z`` COMPleib's ``C1 x = (1/sqrt 2)[2 x1, x2]``
    (so ``Q = diag(2, 0.5, 0, 0)``) with its ``D12 = I / sqrt 2``, i.e.
    ``rho = 0.5``; ``Ts = 0.1 s``.
    """
    C1 = np.array([[2.0, 0, 0, 0], [0, 1.0, 0, 0]]) / np.sqrt(2.0)
    return _cp(HE1_A, HE1_B, HE1_B1, C1, rho=0.5, Ts=0.1)


def _load_frequency() -> ContinuousPlant:
    r"""Load-frequency control of an isolated power area, with the AGC integral.

    Source: H. Saadat, Power System Analysis, McGraw-Hill, 1999, Chapter
    12, Example 12.1: an isolated power station with turbine time constant
    tau_T = 0.5 s, governor time constant tau_g = 0.2 s, generator inertia
    constant H = 5 s, governor speed regulation R = 0.05 pu, load-damping
    D = 0.8 (per unit load change per unit frequency change).  With the
    governor droop loop closed the characteristic equation is
    ``s^3 + 7.08 s^2 + 10.56 s + 20.8 = 0``, and a load step of
    0.2 pu settles at ``Delta omega = -0.2 / (D + 1/R) = -0.00961 pu``
    (-0.5769 Hz at 60 Hz).  The fourth state is the integral of the
    frequency deviation that automatic generation control adds to this
    example (Saadat, Ch. 12).

    States ``[Delta omega, Delta P_m, Delta P_v, int Delta omega]`` (pu);
    ``u = Delta P_ref`` (pu); ``v = Delta P_L``, the load change (pu);
    ``z = [Delta omega, int Delta omega]``; ``rho = 0.01``; ``Ts = 0.1 s``.
    """
    tau_t, tau_g, H, R, D = 0.5, 0.2, 5.0, 0.05, 0.8
    A = [[-D / (2 * H), 1 / (2 * H), 0, 0],
         [0, -1 / tau_t, 1 / tau_t, 0],
         [-1 / (R * tau_g), 0, -1 / tau_g, 0],
         [1, 0, 0, 0]]
    return _cp(A, [0, 0, 1 / tau_g, 0], [-1 / (2 * H), 0, 0, 0],
               [[1, 0, 0, 0], [0, 0, 0, 1]], rho=0.01, Ts=0.1)


def _flexible_satellite() -> ContinuousPlant:
    r"""Satellite attitude with a flexibly mounted instrument package.

    Source: G. F. Franklin, J. D. Powell and A. Emami-Naeini, Feedback
    Control of Dynamic Systems, 7th ed., Pearson, 2015, Section 10.2
    "Design of a satellite's attitude control" (the two-body model of
    Chapter 2's satellite with a flexible boom):
    main-body inertia J1 = 1, instrument-package inertia J2 = 0.1, boom
    stiffness k = 0.091, damping b = 0.0036, giving a flexible mode with
    ``w_n = 1 rad/s`` and ``zeta = 0.02``; the control torque acts on the
    main body, the package's attitude ``theta2`` is to be controlled
    (non-collocated: ``theta2/Tc = 0.036 (s + 25.28) / (s^2 (s^2 +
    0.0396 s + 1.001))``).

    States ``[theta1, dtheta1/dt, theta2, dtheta2/dt]``; ``u`` the thruster
    torque on the main body; ``v`` a disturbance torque on the instrument
    package; ``z = theta2``; ``rho = 1``; ``Ts = 0.1 s``.
    """
    J1, J2, k, b = 1.0, 0.1, 0.091, 0.0036
    A = [[0, 1, 0, 0],
         [-k / J1, -b / J1, k / J1, b / J1],
         [0, 0, 0, 1],
         [k / J2, b / J2, -k / J2, -b / J2]]
    return _cp(A, [0, 1 / J1, 0, 0], [0, 0, 0, 1 / J2], [[0, 0, 1, 0]], rho=1.0, Ts=0.1)


#: Rosenbrock's unstable batch reactor (COMPleib REA1): A, B and the two outputs.
REACTOR_A = ((1.38, -0.2077, 6.715, -5.676), (-0.5814, -4.29, 0.0, 0.675),
             (1.067, 4.273, -6.654, 5.893), (0.048, 4.273, 1.343, -2.104))
REACTOR_B = ((0.0, 0.0), (5.679, 0.0), (1.136, -3.146), (1.136, 0.0))
REACTOR_C = ((1.0, 0.0, 1.0, -1.0), (0.0, 1.0, 0.0, 0.0))


def _batch_reactor() -> ContinuousPlant:
    r"""Rosenbrock's unstable batch reactor (a chemical reactor, two inputs).

    Source: H. H. Rosenbrock, Computer-Aided Control System Design,
    Academic Press, 1974; as COMPleib example REA1 (F. Leibfritz, 2004),
    from Y. S. Hung and A. G. J. MacFarlane, Multivariable Feedback: A
    Quasi-Classical Approach, Lecture Notes in Control and Information
    Sciences, Springer, 1982.  Open-loop eigenvalues 1.991, 0.0635,
    -5.057, -8.666 (two unstable).

    ``u`` the two inputs; ``v`` input disturbances (``Bv = Bu``); ``z`` the
    two measured outputs ``[x1 + x3 - x4, x2]``; ``rho = 1``; ``Ts = 0.05``
    (in the model's time unit; the fastest pole is at -8.67).
    """
    return _cp(REACTOR_A, REACTOR_B, REACTOR_B, REACTOR_C, rho=1.0, Ts=0.05)


# ---------------------------------------------------------------------------
# The registry.
