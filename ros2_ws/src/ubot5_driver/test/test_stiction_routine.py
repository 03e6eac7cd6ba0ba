"""The thesis 3.2 stiction routine against a simulated sticky 1-DOF joint.

The joint: a PD position servo (no integral term) commanding motor current, a gearbox of
efficiency eta that holds at rest any load in [eta tau_m - F, tau_m / eta + F] (Karnopp
friction: static F at rest, Coulomb Fc when sliding, viscous b), a constant load torque.
"""

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.motor_model import MotorModel
from ubot5_driver.stiction_routine import (
    StictionRoutine,
    StictionRoutineError,
    load_torque_from_breakaway,
)

JOINT = "right_arm_tilt_joint"
K = 0.0259 * 43 * 3  # Kt Rg Rp of the tilt [N m/A]


class StickyJoint:
    def __init__(self, load_nm=1.5, eta=0.65, stiction_nm=0.9, coulomb_nm=0.65, viscous=0.04,
                 inertia=0.02, kp=120.0, kd=0.3, limit_a=3.0, sense_scale=1.0, q0=0.0,
                 dt=0.0005, seed=0):
        self.load, self.eta, self.b = load_nm, eta, viscous
        self.F, self.Fc = stiction_nm, coulomb_nm
        self.J, self.kp, self.kd, self.limit, self.dt = inertia, kp, kd, limit_a, dt
        self.sense_scale = sense_scale  # measured / true current
        self.q, self.v, self.ref, self.t = q0, 0.0, q0, 0.0
        self.current = 0.0
        self.rng = np.random.default_rng(seed)

    def step(self):
        current = np.clip(self.kp * (self.ref - self.q) - self.kd * self.v, -self.limit,
                          self.limit)
        tau_m = K * current
        centre = tau_m * 0.5 * (self.eta + 1 / self.eta) - self.b * self.v
        half = abs(tau_m) * 0.5 * (1 / self.eta - self.eta)
        net = centre - self.load
        if abs(self.v) < 1e-3:
            limit = half + self.F
            if abs(net) <= limit:
                self.v = 0.0
                acc = 0.0
            else:
                acc = (net - np.sign(net) * limit) / self.J
        else:
            acc = (net - np.sign(self.v) * (half + self.Fc)) / self.J
        v_new = self.v + acc * self.dt
        if self.v != 0.0 and np.sign(v_new) != np.sign(self.v):
            v_new = 0.0  # friction stops, it does not reverse
        self.v = v_new
        self.q += self.v * self.dt
        self.t += self.dt
        self.current = current

    def measured_current(self):
        return self.sense_scale * self.current + self.rng.normal(0.0, 0.004)

    def run(self, seconds):
        for _ in range(int(round(seconds / self.dt))):
            self.step()


def drive(joint, routine, rate_hz=500.0, max_s=60.0):
    steps = int(round(1.0 / (rate_hz * joint.dt)))
    commands = []
    while not routine.done and joint.t < max_s:
        for _ in range(steps):
            joint.step()
        refs = routine.update(joint.t, [joint.q], [joint.measured_current()])
        if refs is not None:
            joint.ref = refs[JOINT]
            commands.append(refs[JOINT])
    assert routine.done, f"routine stuck in {routine.phase}"
    return commands


@pytest.fixture(scope="module")
def model():
    return MotorModel(load_actuator_table(), joint_names=[JOINT])


@pytest.mark.parametrize("load_nm", [1.5, -1.2, 0.3])
def test_routine_ends_at_the_midpoint_with_breakaway_currents_of_the_model(model, load_nm):
    eta, friction = 0.65, 0.9
    joint = StickyJoint(load_nm=load_nm, eta=eta, stiction_nm=friction, q0=0.3)
    joint.ref = 0.3
    joint.run(1.0)  # come to rest under the load
    routine = StictionRoutine([JOINT], move_threshold_rad=0.003, ramp_rate_rad_s=0.01,
                              settle_s=0.3, start_references_rad={JOINT: 0.3})
    commands = drive(joint, routine)
    result = routine.result
    assert result.success and not result.cancelled
    # the last command is the midpoint: rest position + mean of the two errors
    assert commands[-1] == pytest.approx(result.midpoint_reference_rad[0])
    low, high = result.low_error_rad[0], result.high_error_rad[0]
    assert high > low
    # the thesis's position errors: the stiction band in position terms
    assert high - low > 2 * friction / (joint.kp * K) * 0.7
    # breakaway currents match the efficiency band of the gearbox
    tau_plus = (load_nm + friction) / eta if load_nm + friction > 0 else eta * (load_nm + friction)
    tau_minus = eta * (load_nm - friction) if load_nm - friction > 0 else (load_nm - friction) / eta
    assert result.high_current_a[0] == pytest.approx(tau_plus / K, abs=0.03)
    assert result.low_current_a[0] == pytest.approx(tau_minus / K, abs=0.03)
    # at the midpoint the motor current is inside the band, far from both breakaways
    final = result.final_current_a[0]
    assert result.low_current_a[0] < final < result.high_current_a[0]
    assert joint.v == pytest.approx(0.0, abs=1e-3)
    # the load is recoverable with the true efficiency ...
    true = MotorModel(load_actuator_table(), {JOINT: {"gain": 1.0, "efficiency": eta,
                                                      "current_scale": 1.0}}, [JOINT])
    est = load_torque_from_breakaway(result.high_current_a, result.low_current_a, true)
    assert est.load_nm[0] == pytest.approx(load_nm, abs=0.08)
    assert est.friction_nm[0] == pytest.approx(friction, abs=0.08)
    # ... and with the nominal 0.70 only approximately
    nominal = load_torque_from_breakaway(result.high_current_a, result.low_current_a, model)
    assert nominal.load_nm[0] == pytest.approx(load_nm, abs=0.25)
    assert result.duration_s > 4 * 0.3
    assert result.joint_duration_s[0] == pytest.approx(result.duration_s, abs=0.01)


def test_midpoint_draws_less_than_how_it_came_to_rest():
    """Coming to rest after an upward move leaves the motor near its breakaway current; the
    routine's midpoint brings the current back near the friction-free load current."""
    load, eta = 1.5, 0.65
    joint = StickyJoint(load_nm=load, eta=eta, q0=0.0)
    joint.ref = 0.1  # a move up: comes to rest pushing against stiction
    joint.run(2.0)
    before = joint.current
    routine = StictionRoutine([JOINT], start_references_rad=[0.1])
    drive(joint, routine)
    after = routine.result.final_current_a[0]
    centre = load * 2 / (eta + 1 / eta) / K  # current at the centre of the holding band
    assert abs(after - centre) < abs(before - centre)


def test_current_limited_joint_fails_and_is_restored():
    joint = StickyJoint(load_nm=1.5, limit_a=0.6, q0=0.2)  # cannot break away upward
    joint.ref = 0.2
    joint.run(1.0)
    routine = StictionRoutine([JOINT], timeout_s=2.0, start_references_rad=[0.2])
    commands = drive(joint, routine)
    result = routine.result
    assert not result.success
    assert not result.succeeded[0]
    assert commands[-1] == pytest.approx(0.2)
    assert "did not move" in result.message


def test_cancel_restores_the_start_references():
    joint = StickyJoint(q0=0.2)
    joint.ref = 0.2
    routine = StictionRoutine([JOINT], start_references_rad=[0.2])
    for _ in range(600):
        joint.run(0.002)
        refs = routine.update(joint.t, [joint.q], [joint.measured_current()])
        joint.ref = refs[JOINT]
    assert routine.phase in ("ramp_up", "return", "ramp_down")
    assert joint.ref != pytest.approx(0.2, abs=1e-6)
    assert routine.cancel() == {JOINT: 0.2}
    assert routine.done and routine.result.cancelled and not routine.result.success
    assert routine.update(joint.t + 0.01, [joint.q], [0.0]) is None


def test_bad_input():
    routine = StictionRoutine(["a", "b"])
    with pytest.raises(StictionRoutineError):
        routine.update(0.0, [0.0], [0.0, 0.0])
    with pytest.raises(StictionRoutineError):
        routine.update(0.0, [0.0, np.nan], [0.0, 0.0])
    routine.update(1.0, [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(StictionRoutineError):
        routine.update(0.5, [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(StictionRoutineError):
        StictionRoutine(["a"], ramp_rate_rad_s=0.0)
    with pytest.raises(StictionRoutineError):
        StictionRoutine(["a"], start_references_rad={"b": 0.0})
