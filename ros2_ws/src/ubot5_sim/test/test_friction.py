"""The transmission/friction model as PyBullet applies it: holding band, drive vs back-drive,
stiction holding a load with no current change, and rest-direction hysteresis.

`JointRig` mimics one PyBullet joint: a rigid inertia with the applied torque, an external
load, and a velocity motor (target 0, force limited) that stops the joint whenever the
impulse needed fits within its limit, else opposes the motion with the limit.
"""

import numpy as np
import pytest
from ubot5_sim.friction import transmission_torques

DT_S = 1.0 / 2000.0
ETA = 0.6
TORQUE_PER_AMP_NM = 3.34  # tilt-like, [N m/A]
STICTION_NM = 0.9
COULOMB_NM = 0.6
VISCOUS_NM_S_PER_RAD = 0.04
INERTIA_KG_M2 = 0.02


class JointRig:
    """One joint: q [rad], v [rad/s], integrated with semi-implicit Euler like Bullet."""

    def __init__(self, eta=ETA, stiction=STICTION_NM, coulomb=COULOMB_NM,
                 viscous=VISCOUS_NM_S_PER_RAD, inertia=INERTIA_KG_M2, q=0.0, v=0.0):
        self.eta, self.stiction, self.coulomb, self.viscous = eta, stiction, coulomb, viscous
        self.inertia, self.q, self.v = inertia, q, v

    def step(self, current_a, load_nm):
        """One step with motor current [A] and external joint torque `load_nm` [N m]."""
        applied, limit = transmission_torques(
            TORQUE_PER_AMP_NM * current_a, self.v, self.eta, self.stiction, self.coulomb,
            self.viscous)
        net = applied + load_nm
        stop = -(self.inertia * self.v / DT_S + net)
        motor = np.clip(stop, -limit, limit)
        self.v += (net + motor) * DT_S / self.inertia
        self.q += self.v * DT_S

    def run(self, current_a, load_nm, duration_s):
        for _ in range(round(duration_s / DT_S)):
            self.step(current_a, load_nm)


def band(tau_motor, eta=ETA, stiction=STICTION_NM):
    """The load torques against the motor [N m] a joint at rest holds: (low, high)."""
    applied, limit = transmission_torques(tau_motor, 0.0, eta, stiction, COULOMB_NM,
                                          VISCOUS_NM_S_PER_RAD)
    return applied - limit, applied + limit


@pytest.mark.parametrize("tau_motor", [1.2, -0.7, 0.0])
def test_band_is_eta_tau_minus_f_to_tau_over_eta_plus_f(tau_motor):
    low, high = band(tau_motor)
    drive, backdrive = ETA * tau_motor, tau_motor / ETA
    assert low == pytest.approx(min(drive, backdrive) - STICTION_NM)
    assert high == pytest.approx(max(drive, backdrive) + STICTION_NM)


def test_vectorised_over_joints_with_karnopp_levels():
    tau = np.array([1.0, -1.0, 0.5, 0.0])
    v = np.array([0.0, 5e-4, 0.01, -0.2])
    eta = np.array([0.6, 0.5, 0.68, 0.6])
    stiction = np.array([0.9, 0.4, 0.6, 0.1])
    coulomb = 0.7 * stiction
    viscous = np.array([0.03, 0.01, 0.02, 0.005])
    applied, limit = transmission_torques(tau, v, eta, stiction, coulomb, viscous)
    np.testing.assert_allclose(applied, tau * (eta + 1 / eta) / 2 - viscous * v)
    sticking = np.array([True, True, False, False])
    np.testing.assert_allclose(limit, np.abs(tau) * (1 / eta - eta) / 2
                               + np.where(sticking, stiction, coulomb))


def test_load_inside_the_band_does_not_move_the_joint():
    current = 0.4
    low, high = band(TORQUE_PER_AMP_NM * current)
    for load in np.linspace(low + 1e-3, high - 1e-3, 7):
        rig = JointRig()
        rig.run(current, -load, 0.5)
        assert rig.q == 0.0 and rig.v == 0.0, load


def test_load_outside_the_band_moves_the_joint_the_right_way():
    current = 0.4
    low, high = band(TORQUE_PER_AMP_NM * current)
    lifted = JointRig()
    lifted.run(current, -(low - 0.02), 0.5)  # load lighter than eta tau - F: motor lifts it
    assert lifted.q > 1e-3
    backdriven = JointRig()
    backdriven.run(current, -(high + 0.02), 0.5)  # heavier than tau / eta + F: back-drives
    assert backdriven.q < -1e-3


def motion_under_load(current, load_nm):
    """Direction (+1, 0, -1) the frictionless joint moves under a load against the motor."""
    rig = JointRig(stiction=0.0, coulomb=0.0, viscous=0.0)
    rig.run(current, -load_nm, 0.05)
    return int(np.sign(rig.q)) if abs(rig.q) > 1e-9 else 0


def load_threshold(current, low, high, moves_at_low):
    """Bisect [low, high] [N m] for where the motion under load changes from moves_at_low."""
    for _ in range(30):
        load = 0.5 * (low + high)
        if motion_under_load(current, load) == moves_at_low:
            low = load
        else:
            high = load
    return 0.5 * (low + high)


def test_drive_and_backdrive_differ_by_eta_and_one_over_eta():
    current = 0.5
    tau_motor = TORQUE_PER_AMP_NM * current
    assert motion_under_load(current, 0.0) == 1 and motion_under_load(current, tau_motor) == 0
    assert motion_under_load(current, 5.0) == -1
    lifted = load_threshold(current, 0.0, tau_motor, 1)  # heaviest load the motor still lifts
    backdriven = load_threshold(current, tau_motor, 5.0, 0)  # lightest that back-drives it
    assert lifted == pytest.approx(ETA * tau_motor, rel=1e-4)
    assert backdriven == pytest.approx(tau_motor / ETA, rel=1e-4)
    assert lifted / backdriven == pytest.approx(ETA**2, rel=1e-3)


@pytest.mark.parametrize("v0", [0.5, -0.5])
def test_sliding_joint_feels_eta_tau_minus_f_or_tau_over_eta_plus_f(v0):
    current = 0.5
    rig = JointRig(viscous=0.0, inertia=1.0, v=v0)
    load = -1.0
    rig.run(current, load, 0.05)
    actuator_torque = rig.inertia * (rig.v - v0) / 0.05 - load
    tau_motor = TORQUE_PER_AMP_NM * current
    expected = ETA * tau_motor - COULOMB_NM if v0 > 0 else tau_motor / ETA + COULOMB_NM
    assert actuator_torque == pytest.approx(expected, rel=1e-6)


def pd_current(rig, q_ref, kp=120.0, kd=0.3):
    return kp * (q_ref - rig.q) - kd * rig.v


def test_stiction_holds_a_small_load_with_no_change_in_motor_current():
    rig = JointRig()
    currents = []
    for step in range(2000):
        load = 0.6 * STICTION_NM if step >= 1000 else 0.0
        current = pd_current(rig, 0.0)
        currents.append(current)
        rig.step(current, load)
    assert rig.q == 0.0
    np.testing.assert_array_equal(currents, 0.0)
    rig.run(pd_current(rig, 0.0), 1.5 * STICTION_NM, 0.05)  # beyond stiction: it moves
    assert rig.q > 1e-4


def come_to_rest(q_start, load_nm, duration_s=1.0, settle_s=1.0):
    """Ramp the position reference from q_start to 0, then hold: (rest position, current)."""
    rig = JointRig(q=q_start)
    steps = round(duration_s / DT_S)
    for k in range(steps):
        rig.step(pd_current(rig, q_start * (1 - (k + 1) / steps)), load_nm)
    for _ in range(round(settle_s / DT_S)):
        rig.step(pd_current(rig, 0.0), load_nm)
    assert abs(rig.v) < 1e-12  # stuck (to rounding)
    return rig.q, pd_current(rig, 0.0)


def test_holding_current_depends_on_the_direction_the_joint_came_to_rest_from():
    load = 1.0  # e.g. gravity, against the motor's positive direction
    q_below, i_below = come_to_rest(-0.05, -load)  # arrives moving up: motor drives
    q_above, i_above = come_to_rest(+0.05, -load)  # arrives moving down: load back-drives
    # Quasi-static sliding ends at eta tau = L + Fc from below and tau / eta = L - Fc from above.
    expected_below = (load + COULOMB_NM) / (ETA * TORQUE_PER_AMP_NM)
    expected_above = ETA * (load - COULOMB_NM) / TORQUE_PER_AMP_NM
    assert i_below - i_above > 0.5 * (expected_below - expected_above)
    assert i_below > load / (ETA * TORQUE_PER_AMP_NM)  # the motor also carries friction
    assert i_above < ETA * load / TORQUE_PER_AMP_NM  # friction carries part of the load
    assert q_below < q_above < 0.0
    for current in (i_below, i_above):
        low, high = band(TORQUE_PER_AMP_NM * current)
        assert low <= load <= high
