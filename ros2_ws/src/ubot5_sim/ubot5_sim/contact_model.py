"""The rubber end-effectors' contact: Hertz contact of a solid rubber ball, as a linear spring
and damper that PyBullet's soft contact can hold.

A solid elastic sphere of radius R pressed against a rigid flat by delta carries (Hertz)
F = K delta^1.5 with K = 4/3 E* sqrt(R), E* = E / (1 - nu^2) (the counterface, wood, metal
or plastic, is orders of magnitude stiffer than rubber; K. L. Johnson, Contact Mechanics,
1985, eq. 4.22). Rubber is nearly incompressible, nu = 0.5, and its Young's modulus follows
from the Shore A hardness (A. N. Gent, Trans. Inst. Rubber Ind. 34, 1958: E [MPa] =
0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S)), Shore A 40 / 50 / 60 -> 1.7 / 2.5 /
3.6 MPa).

PyBullet's contact is a linear spring k and damper d per contact point. A mass m hitting the
flat at v peaks at F = K^0.4 (5/4 m v^2)^0.6 on the Hertz spring (Johnson 11.2) and at
v sqrt(k m) on a linear one; `equivalent_linear_stiffness` is the k with the same peak force
for a reference impact. The peak depends on m v^2 only to the power 0.2, so the reference
(the arm's reflected mass and the maze's bump speeds) matters little: a factor 2 in m v^2
changes k by 15 %. A slow squeeze (a grasp at 10-20 N) sees the Hertz secant stiffness
instead, of the same order (see the tests). The damper gives the coefficient of restitution
e of a solid rubber ball at low speed for the reference mass: zeta = -ln e / sqrt(pi^2 +
ln^2 e), d = 2 zeta sqrt(k m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RNG_STREAM_OFFSET = 3_000_003  # the contact draw's own random stream: other draws stay as they were


class ContactModelError(ValueError):
    """Invalid rubber or contact parameters."""


@dataclass(frozen=True)
class RubberBall:
    """A solid rubber sphere: Young's modulus [Pa], Poisson's ratio [-], radius [m],
    coefficient of restitution against a rigid flat at low speed [-]."""

    youngs_modulus_pa: float
    poisson_ratio: float
    radius_m: float
    restitution: float

    def __post_init__(self) -> None:
        values = (self.youngs_modulus_pa, self.poisson_ratio, self.radius_m, self.restitution)
        if not all(math.isfinite(v) for v in values):
            raise ContactModelError(f"rubber ball parameters must be finite: {values}")
        if self.youngs_modulus_pa <= 0 or self.radius_m <= 0:
            raise ContactModelError("Young's modulus and radius must be > 0")
        if not 0.0 <= self.poisson_ratio <= 0.5:
            raise ContactModelError("Poisson's ratio must lie within [0, 0.5]")
        if not 0.0 < self.restitution < 1.0:
            raise ContactModelError("the coefficient of restitution must lie within (0, 1)")

    @property
    def hertz_constant_n_per_m1_5(self) -> float:
        """K of F = K delta^1.5 against a rigid flat [N / m^1.5]."""
        effective_modulus = self.youngs_modulus_pa / (1.0 - self.poisson_ratio**2)
        return 4.0 / 3.0 * effective_modulus * math.sqrt(self.radius_m)


@dataclass(frozen=True)
class LinearContact:
    """PyBullet's contact spring [N/m] and damper [N s/m] of one link."""

    stiffness_n_per_m: float
    damping_n_s_per_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stiffness_n_per_m) and self.stiffness_n_per_m > 0):
            raise ContactModelError(f"contact stiffness must be finite and > 0, got "
                                    f"{self.stiffness_n_per_m}")
        if not (math.isfinite(self.damping_n_s_per_m) and self.damping_n_s_per_m >= 0):
            raise ContactModelError(f"contact damping must be finite and >= 0, got "
                                    f"{self.damping_n_s_per_m}")


def hertz_peak_force_n(hertz_constant: float, mass_kg: float, speed_m_s: float) -> float:
    """Peak force of an undamped Hertz impact of `mass_kg` at `speed_m_s` on a flat [N]."""
    _check_reference(mass_kg, speed_m_s)
    return hertz_constant**0.4 * (1.25 * mass_kg * speed_m_s**2) ** 0.6


def hertz_secant_stiffness_n_per_m(hertz_constant: float, force_n: float) -> float:
    """F / delta of the Hertz contact at a static load `force_n` [N/m]."""
    if not force_n > 0:
        raise ContactModelError("force must be > 0")
    return hertz_constant ** (2.0 / 3.0) * force_n ** (1.0 / 3.0)


def equivalent_linear_stiffness_n_per_m(hertz_constant: float, mass_kg: float,
                                        speed_m_s: float) -> float:
    """The linear spring with the Hertz contact's peak force for this reference impact [N/m]."""
    peak = hertz_peak_force_n(hertz_constant, mass_kg, speed_m_s)
    return peak**2 / (mass_kg * speed_m_s**2)


def restitution_damping_n_s_per_m(stiffness_n_per_m: float, mass_kg: float,
                                  restitution: float) -> float:
    """The damper that gives a linear contact of `stiffness_n_per_m` hit by `mass_kg` the
    coefficient of restitution `restitution` [N s/m]."""
    if not 0.0 < restitution < 1.0:
        raise ContactModelError("the coefficient of restitution must lie within (0, 1)")
    _check_reference(mass_kg, 1.0)
    log_e = math.log(restitution)
    zeta = -log_e / math.sqrt(math.pi**2 + log_e**2)
    return 2.0 * zeta * math.sqrt(stiffness_n_per_m * mass_kg)


def linear_contact_for(ball: RubberBall, reference_mass_kg: float,
                       reference_speed_m_s: float) -> LinearContact:
    """PyBullet's spring and damper for `ball`, matched at the reference impact."""
    k = equivalent_linear_stiffness_n_per_m(ball.hertz_constant_n_per_m1_5, reference_mass_kg,
                                            reference_speed_m_s)
    return LinearContact(k, restitution_damping_n_s_per_m(k, reference_mass_kg,
                                                          ball.restitution))


def draw_end_effector_contacts(seed: int, config: dict, radius_m: float,
                               arms=("left", "right")) -> dict[str, tuple[RubberBall,
                                                                         LinearContact]]:
    """Each arm's rubber ball (modulus and restitution drawn from `seed` within the ranges of
    the hardware truth's `end_effector_rubber` section) and its linear contact."""
    try:
        section = config["end_effector_rubber"]
        modulus = [float(v) for v in section["youngs_modulus_pa"]]
        restitution = [float(v) for v in section["restitution"]]
        poisson = float(section["poisson_ratio"])
        mass = float(section["reference_mass_kg"])
        speed = float(section["reference_speed_m_s"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ContactModelError(f"hardware truth config: bad or missing end_effector_rubber "
                                f"value ({exc})") from exc
    for name, (low, high) in (("youngs_modulus_pa", modulus), ("restitution", restitution)):
        if not low <= high:
            raise ContactModelError(f"end_effector_rubber.{name}: invalid range [{low}, {high}]")
    rng = np.random.default_rng(seed + RNG_STREAM_OFFSET)
    out = {}
    for arm in arms:
        ball = RubberBall(float(rng.uniform(*modulus)), poisson, radius_m,
                          float(rng.uniform(*restitution)))
        out[arm] = (ball, linear_contact_for(ball, mass, speed))
    return out


def _check_reference(mass_kg: float, speed_m_s: float) -> None:
    if not (math.isfinite(mass_kg) and mass_kg > 0 and math.isfinite(speed_m_s)
            and speed_m_s > 0):
        raise ContactModelError("reference mass and speed must be finite and > 0")
