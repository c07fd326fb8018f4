"""Stability of force-coupled DMPs: the Appendix of Gams et al. (IROS 2013), Eqs. (25)-(31).

Two 1-DOF DMPs joined by the virtual spring of Eq. (14) (or one DMP on an environment of
stiffness ``k``, ``coupled_pair=False``), forcing terms left out, tracked perfectly. Their
distance error has the characteristic polynomial ``s^2 + a1 s + a0``; ``formula="derived"``
(default) is derived from Eqs. (16)-(21), ``formula="paper"`` is Eq. (27) as printed.
:func:`check_gains` also checks the loop sampled at the controller period (zero-order hold of
the coupling). Units: tau and c2 in s, c in m/N, k in N/m, dt in s, poles in 1/s. The derivation
and where it differs from the printed Appendix are in ``docs/stability.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupled_dmp.controllers.dmp import zoh_matrices
from coupled_dmp.controllers.validation import (
    as_finite_array,
    require_finite,
    require_one_of,
    require_positive,
)

SCHEMES = ("velocity_acceleration", "velocity", "acceleration")
"""Where the coupling enters: ``tau y'`` and ``tau z'`` (Eqs. 11-12), ``tau y'`` only (Eq. 9),
``tau z'`` only (Eq. 6)."""

FORMULAS = ("derived", "paper")


def _spring_factor(coupled_pair: bool) -> float:
    return 2.0 if coupled_pair else 1.0


def characteristic_coefficients(
    alpha_z: float,
    beta_z: float,
    tau: float,
    ck: float,
    c2: float,
    scheme: str = "velocity_acceleration",
    formula: str = "derived",
    coupled_pair: bool = True,
) -> tuple[float, float]:
    """Coefficients ``(a1, a0)`` of ``s^2 + a1 s + a0`` (1/s and 1/s^2) of the coupled loop.

    Args:
        alpha_z, beta_z: DMP gains (with tau = 1 s, 1/s and unitless).
        tau: temporal scaling (s).
        ck: product of the force gain c (m/N) and the spring stiffness k (N/m), unitless.
        c2: acceleration-level gain of ``C'`` (s); unused by the acceleration-only scheme, and
            taken as 0 by the velocity-only scheme.
        scheme: one of ``SCHEMES``.
        formula: ``"derived"`` (this module's derivation) or ``"paper"`` (Eq. 27 as printed;
            velocity + acceleration or velocity scheme of the pair only).
        coupled_pair: True for the two DMPs of Eqs. (16)-(21) (the difference sees ``2 c k``),
            False for one DMP against an environment of stiffness k (it sees ``c k``).

    No sign checks: this is the algebra, also for wrong-signed gains (see ``check_gains``).
    """
    alpha_z = require_finite("alpha_z", alpha_z)
    beta_z = require_finite("beta_z", beta_z)
    tau = require_positive("tau", tau)
    ck = require_finite("ck", ck)
    c2 = require_finite("c2", c2)
    require_one_of("scheme", scheme, SCHEMES)
    require_one_of("formula", formula, FORMULAS)
    gain = _spring_factor(coupled_pair) * ck
    if scheme == "velocity":
        c2 = 0.0
    if formula == "paper":
        if scheme == "acceleration" or not coupled_pair:
            raise ValueError(
                "formula='paper' exists only for the coupled pair with velocity-level coupling "
                f"(Eq. 27), got scheme={scheme!r}, coupled_pair={coupled_pair!r}"
            )
        a1 = (alpha_z * tau + gain * (c2 + tau)) / tau**2
        a0 = (alpha_z * beta_z * tau + gain) / tau**2
        return a1, a0
    if scheme == "acceleration":
        return alpha_z / tau, (alpha_z * beta_z + gain) / tau**2
    a1 = (alpha_z * tau + gain * (c2 + tau)) / tau**2
    a0 = alpha_z * (beta_z + gain) / tau**2
    return a1, a0


def system_matrix(
    alpha_z: float,
    beta_z: float,
    tau: float,
    ck: float,
    c2: float,
    scheme: str = "velocity_acceleration",
    formula: str = "derived",
    coupled_pair: bool = True,
) -> np.ndarray:
    """The 2x2 matrix ``A = [[-a1, 1], [-a0, 0]]`` (controllable canonical form, Eq. 27).

    Arguments as for ``characteristic_coefficients``. Its state is Eq. (30):
    ``[F, F' + a1 F]`` (N, N/s), or the same in ``e`` (m, m/s).
    """
    a1, a0 = characteristic_coefficients(
        alpha_z, beta_z, tau, ck, c2, scheme, formula, coupled_pair
    )
    return np.array([[-a1, 1.0], [-a0, 0.0]])


def eigenvalues(
    alpha_z: float,
    beta_z: float,
    tau: float,
    ck: float,
    c2: float,
    scheme: str = "velocity_acceleration",
    formula: str = "derived",
    coupled_pair: bool = True,
) -> np.ndarray:
    """The two poles (1/s), Eq. (31), complex array ``[(-a1 - r) / 2, (-a1 + r) / 2]``."""
    a1, a0 = characteristic_coefficients(
        alpha_z, beta_z, tau, ck, c2, scheme, formula, coupled_pair
    )
    return _quadratic_roots(np.array([a1]), np.array([a0]))[0]


def _quadratic_roots(a1: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Roots of s^2 + a1 s + a0, shape (n, 2); a real discriminant gives exactly real roots."""
    root = np.sqrt((a1**2 - 4.0 * a0).astype(complex))
    return np.stack([(-a1 - root) / 2.0, (-a1 + root) / 2.0], axis=-1)


@dataclass(frozen=True)
class RootLocus:
    """Poles of both schemes over a sweep of ``c k``: arrays of shape (n, 2), complex (1/s)."""

    ck: np.ndarray
    velocity_acceleration: np.ndarray
    acceleration: np.ndarray

    def max_imag(self, scheme: str) -> float:
        """Largest ``|imag|`` (rad/s) of the scheme's poles over the sweep."""
        require_one_of("scheme", scheme, ("velocity_acceleration", "acceleration"))
        return float(np.max(np.abs(getattr(self, scheme).imag)))

    def is_stable(self) -> bool:
        """True if every pole of both schemes has a negative real part."""
        return bool(
            np.all(self.velocity_acceleration.real < 0.0) and np.all(self.acceleration.real < 0.0)
        )


def root_locus(
    alpha_z: float,
    beta_z: float,
    tau: float,
    c2: float,
    ck_values: np.ndarray,
    formula: str = "derived",
    coupled_pair: bool = True,
) -> RootLocus:
    """Poles of the velocity + acceleration and of the acceleration-only scheme (Fig. 11).

    Args:
        alpha_z, beta_z, tau, c2: as for ``characteristic_coefficients``.
        ck_values: gains ``c k`` to sweep (unitless), 1-D.
        formula: applies to the velocity + acceleration scheme; the acceleration-only scheme is
            always the derived one (the paper prints no matrix for it).
    """
    ck = as_finite_array("ck_values", ck_values, (None,))
    require_one_of("formula", formula, FORMULAS)

    def poles(scheme: str, chosen_formula: str) -> np.ndarray:
        pairs = [
            characteristic_coefficients(
                alpha_z, beta_z, tau, float(value), c2, scheme, chosen_formula, coupled_pair
            )
            for value in ck
        ]
        coefficients = np.array(pairs, dtype=float).reshape(-1, 2)
        return _quadratic_roots(coefficients[:, 0], coefficients[:, 1])

    return RootLocus(
        ck=ck.copy(),
        velocity_acceleration=poles("velocity_acceleration", formula),
        acceleration=poles("acceleration", "derived"),
    )


# ---------------------------------------------------------------------- sampled loop
def sampled_loop_matrix(
    alpha_z: float,
    beta_z: float,
    tau: float,
    ck: float,
    c2: float,
    dt: float,
    scheme: str = "velocity_acceleration",
    coupled_pair: bool = True,
) -> np.ndarray:
    """One step of the sampled loop on the state ``[e_n, w_n, e_{n-1}]`` (m, m, m).

    The DMP is integrated exactly with the couplings held over the step (as ``DMP.step``); the
    coupling is computed from the positions at the start of the step, ``dC/dt`` as the backward
    difference ``(C_n - C_{n-1}) / dt``. ``w = z1 - z2`` (or ``z`` for one DMP). Constant inputs
    (goals, ``d_d``, the surface) only shift the fixed point and are left out.
    """
    alpha_z = require_positive("alpha_z", alpha_z)
    beta_z = require_positive("beta_z", beta_z)
    tau = require_positive("tau", tau)
    dt = require_positive("dt", dt)
    ck = require_finite("ck", ck)
    c2 = require_finite("c2", c2)
    require_one_of("scheme", scheme, SCHEMES)
    a_d, b_d = zoh_matrices(alpha_z, beta_z, tau, dt)
    return _loop_matrix(a_d, b_d, _spring_factor(coupled_pair) * ck, c2, dt, scheme)


def _loop_matrix(
    a_d: np.ndarray, b_d: np.ndarray, gain: float, c2: float, dt: float, scheme: str
) -> np.ndarray:
    # Inputs per unit state: u_y (into tau y') and u_z (into tau z') as rows over [e, w, e_prev].
    if scheme == "acceleration":
        u_y = np.zeros(3)
        u_z = np.array([-gain, 0.0, 0.0])
    else:
        u_y = np.array([-gain, 0.0, 0.0])
        derivative_gain = 0.0 if scheme == "velocity" else c2 * gain / dt
        u_z = np.array([-derivative_gain, 0.0, derivative_gain])
    step = np.zeros((3, 3))
    step[:2, :2] = a_d
    step[:2, :] += np.outer(b_d[:, 0], u_y) + np.outer(b_d[:, 1], u_z)
    step[2, 0] = 1.0
    return step


def sampled_spectral_radius(
    alpha_z: float,
    beta_z: float,
    tau: float,
    ck: float,
    c2: float,
    dt: float,
    scheme: str = "velocity_acceleration",
    coupled_pair: bool = True,
) -> float:
    """Spectral radius of ``sampled_loop_matrix``; the sampled loop is stable iff it is < 1."""
    matrix = sampled_loop_matrix(alpha_z, beta_z, tau, ck, c2, dt, scheme, coupled_pair)
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def sampled_gain_limit(
    alpha_z: float,
    beta_z: float,
    tau: float,
    c2: float,
    dt: float,
    scheme: str = "velocity_acceleration",
    coupled_pair: bool = True,
    ck_max: float = 1e9,
) -> float:
    """Largest ``c k`` (unitless) for which the sampled loop is stable, by bisection.

    Returns ``inf`` if the loop is stable up to ``ck_max``. Assumes, as holds for these loops,
    that stability is lost once and for all as ``c k`` grows.
    """
    # Validates the arguments once; the hold matrices do not depend on the gain.
    sampled_loop_matrix(alpha_z, beta_z, tau, 0.0, c2, dt, scheme, coupled_pair)
    a_d, b_d = zoh_matrices(float(alpha_z), float(beta_z), float(tau), float(dt))
    factor = _spring_factor(coupled_pair)

    def stable(ck: float) -> bool:
        matrix = _loop_matrix(a_d, b_d, factor * ck, float(c2), float(dt), scheme)
        return float(np.max(np.abs(np.linalg.eigvals(matrix)))) < 1.0

    if stable(ck_max):
        return float("inf")
    low, high = 0.0, 1.0
    while stable(high):
        low, high = high, 2.0 * high
    for _ in range(60):
        middle = 0.5 * (low + high)
        if stable(middle):
            low = middle
        else:
            high = middle
        if high - low <= 1e-7 * high:
            break
    return low


# ---------------------------------------------------------------------- gain check
@dataclass(frozen=True)
class GainCheck:
    """Outcome of a passed ``check_gains``.

    Attributes:
        scheme: the scheme checked.
        eigenvalues: continuous-time poles (1/s), complex, shape (2,).
        loop_gain: ``m c k dt / tau`` (unitless), None without dt.
        derivative_loop_gain: ``m c k c2 dt / tau^2`` (unitless), None without dt.
        spectral_radius: of the sampled loop, None without dt.
        ck_limit: largest stable ``c k`` at this dt, None without dt.
    """

    scheme: str
    eigenvalues: np.ndarray
    loop_gain: float | None = None
    derivative_loop_gain: float | None = None
    spectral_radius: float | None = None
    ck_limit: float | None = None


def check_gains(
    alpha_z: float,
    beta_z: float,
    tau: float,
    c: float,
    k: float,
    c2: float,
    dt: float | None = None,
    scheme: str = "velocity_acceleration",
    formula: str = "derived",
    coupled_pair: bool = True,
) -> GainCheck:
    """Refuse gains that make the coupled loop unstable, before anything runs.

    Args:
        alpha_z, beta_z: DMP gains (> 0).
        tau: temporal scaling (s, > 0).
        c: force gain of ``C = c F`` (m/N), >= 0: Eq. (15) fixes its sign; with c < 0 the
            coupling pulls into the contact and the loop becomes unstable.
        k: stiffness of the spring or environment (N/m), >= 0.
        c2: acceleration-level gain (s), >= 0 (a negative one removes damping).
        dt: controller period (s); if given, the sampled loop must be stable too.
        scheme, formula, coupled_pair: as for ``characteristic_coefficients``.

    Returns:
        A ``GainCheck`` with the poles and, with dt, the sampled-loop figures.

    Raises:
        ValueError: naming the gain and saying why.
    """
    alpha_z = require_positive("alpha_z", alpha_z)
    beta_z = require_positive("beta_z", beta_z)
    tau = require_positive("tau", tau)
    c = require_finite("c", c)
    k = require_finite("k", k)
    c2 = require_finite("c2", c2)
    require_one_of("scheme", scheme, SCHEMES)
    require_one_of("formula", formula, FORMULAS)
    if dt is not None:
        dt = require_positive("dt", dt)
    factor = _spring_factor(coupled_pair)
    poles = eigenvalues(alpha_z, beta_z, tau, c * k, c2, scheme, formula, coupled_pair)
    described = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in poles)
    if c < 0.0:
        raise ValueError(
            f"c must be >= 0, got {c!r}: Eq. (15) fixes its sign so that c*F pushes away from "
            f"the contact (for the pair: back towards the desired distance); with c < 0 the "
            f"coupling pushes the wrong way and the loop is unstable (here c*k = {c * k:.4g}, "
            f"poles {described})"
        )
    if k < 0.0:
        raise ValueError(
            f"k must be >= 0, got {k!r}: a negative stiffness pulls the DMPs into the contact and "
            f"the loop is unstable (poles {described})"
        )
    if c2 < 0.0:
        raise ValueError(
            f"c2 must be >= 0, got {c2!r}: a negative acceleration-level gain removes damping "
            f"from the loop (poles {described})"
        )
    if np.any(poles.real >= 0.0):
        raise ValueError(
            f"gains c={c!r}, k={k!r}, c2={c2!r} make the continuous loop unstable: "
            f"poles {described}"
        )
    if dt is None:
        return GainCheck(scheme=scheme, eigenvalues=poles)
    loop_gain = factor * c * k * dt / tau
    derivative_loop_gain = 0.0 if scheme != "velocity_acceleration" else loop_gain * c2 / tau
    radius = sampled_spectral_radius(alpha_z, beta_z, tau, c * k, c2, dt, scheme, coupled_pair)
    limit = sampled_gain_limit(alpha_z, beta_z, tau, c2, dt, scheme, coupled_pair)
    if radius >= 1.0:
        bound = (
            f"the acceleration loop gain {factor:g}*c*k*dt/tau = {loop_gain:.4g} must stay below "
            f"2*alpha_z = {2 * alpha_z:.4g}"
            if scheme == "acceleration"
            else f"the velocity loop gain {factor:g}*c*k*dt/tau = {loop_gain:.4g} must stay below 2"
            + (
                f" and {factor:g}*c*k*c2*dt/tau^2 = {derivative_loop_gain:.4g} below 2"
                if scheme == "velocity_acceleration"
                else ""
            )
        )
        raise ValueError(
            f"c={c!r} with k={k!r}, c2={c2!r} is too large for dt={dt!r}: the sampled loop is "
            f"unstable (spectral radius {radius:.4f} >= 1); {bound}; at this dt c*k must be "
            f"below {limit:.4g}, i.e. c < {limit / k if k > 0 else float('inf'):.4g}"
        )
    return GainCheck(
        scheme=scheme,
        eigenvalues=poles,
        loop_gain=loop_gain,
        derivative_loop_gain=derivative_loop_gain,
        spectral_radius=radius,
        ck_limit=limit,
    )


def check_rotational_gains(
    alpha_z: float,
    beta_z: float,
    tau: float,
    c_rot: float,
    k_rot: float,
    c2: float = 0.0,
    dt: float | None = None,
    scheme: str = "velocity",
) -> GainCheck:
    """``check_gains`` for an orientation DMP coupled to a measured torque about one axis.

    Linearised about its goal, each axis of the orientation DMP (``OrientationDMP``, the rotation
    vector in place of ``y``) is the position DMP's loop: ``c_rot`` (rad/(N m)) scales the torque
    into ``C`` added to ``eta = tau omega`` (or to ``tau eta'``), ``k_rot`` (N m/rad) is the
    rotational stiffness the tool turns against (the environment's in series with the arm's),
    and one DMP meets its environment (``coupled_pair=False``). Errors name ``c_rot`` and
    ``k_rot``.
    """
    for name, value in (("c_rot", c_rot), ("k_rot", k_rot)):
        if require_finite(name, value) < 0.0:
            raise ValueError(f"{name} must be >= 0, got {value!r}: with a negative one the torque "
                             "coupling turns the tool into what resists it, not away")
    try:
        return check_gains(alpha_z, beta_z, tau, c_rot, k_rot, c2, dt=dt, scheme=scheme,
                           coupled_pair=False)
    except ValueError as error:
        raise ValueError(f"rotational loop, c_rot = {c_rot!r} rad/(N m) with k_rot = {k_rot!r} "
                         f"N m/rad (c, k below): {error}") from None


def check_periodic_gains(
    alpha_z: float,
    beta_z: float,
    frequency: float,
    c: float,
    k: float,
    c2: float,
    dt: float | None = None,
    scheme: str = "velocity_acceleration",
    coupled_pair: bool = True,
) -> GainCheck:
    """``check_gains`` for a periodic DMP (``controllers.periodic``) running at ``frequency``
    Omega (rad/s).

    The periodic DMP has the discrete DMP's transformation system with ``tau = 1 / Omega``
    (s/rad), and its forcing term ``f(phi)`` is, like the discrete one's, an input that does not
    depend on the state: the coupled loop's error dynamics, continuous and sampled, are those
    that ``check_gains`` checks, at that tau. So: the same poles and the same bounds, e.g. the
    velocity loop gain ``m c k dt Omega < 2`` (m = 2 for the pair, 1 on a surface): a faster
    rhythm tolerates proportionally less gain. Raises ``ValueError`` naming the gain (and the
    frequency) as ``check_gains`` does.
    """
    omega = require_positive("frequency", frequency)
    try:
        return check_gains(alpha_z, beta_z, 1.0 / omega, c, k, c2, dt=dt, scheme=scheme,
                           coupled_pair=coupled_pair)
    except ValueError as error:
        raise ValueError(f"periodic DMP at frequency = {frequency!r} rad/s (tau = 1/frequency "
                         f"= {1.0 / omega:.4g} s): {error}") from None
