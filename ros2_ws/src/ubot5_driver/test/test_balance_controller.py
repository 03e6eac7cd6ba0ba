"""Balance controller core: LQR gains, the closed loop on the pendulum model, falls, currents."""

import math

import numpy as np
import pytest
from ubot5_driver.balance_controller import (
    BalanceConfig,
    BalanceController,
    BalanceControllerError,
    WheelState,
    acceleration_feedforward,
    design_gains,
    discretise,
    pitch_plant,
    solve_dare,
)
from ubot5_driver.balance_model import BalanceModel
from ubot5_driver.pitch_estimator import PitchEstimator

K_NM_PER_A = (0.5738, 0.5738)  # Kt Rg Rp of the wheel motors (actuator table)
ETA = (0.7, 0.7)
ARM_POSTURES = [{}, {"left_arm_tilt_joint": 1.2, "right_arm_tilt_joint": 1.2},
                {"left_arm_tilt_joint": 2.5, "left_arm_elbow_joint": -1.5,
                 "right_arm_pan_joint": 1.2, "trunk_joint": 0.8},
                {"right_arm_tilt_joint": -1.0, "right_arm_elbow_joint": 1.5}]


@pytest.fixture(scope="module")
def model():
    return BalanceModel()


@pytest.mark.parametrize("posture", ARM_POSTURES)
def test_closed_loop_poles_stable_for_arm_postures(model, posture):
    gains = design_gains(model.parameters(posture), BalanceConfig())
    assert np.all(np.abs(gains.pitch_closed_loop_poles) < 1.0)
    assert np.all(np.abs(gains.yaw_closed_loop_poles) < 1.0)
    # The open loop is unstable: the design is not trivially stable.
    a, _ = gains.params.pitch_dynamics()
    assert np.max(np.linalg.eigvals(a).real) > 0
    # Leaning forward must drive the wheels forward (positive torque for positive lean).
    assert gains.pitch_gain[1] < 0


def test_poles_stay_stable_with_the_true_motors_weaker_or_stronger(model):
    """Gain margin: the loop stays stable when the wheel torque is 0.6x-1.6x what the
    controller assumes (true efficiency 0.60-0.66 vs the nominal 0.70, eq. 2.1 vs 2.2)."""
    config = BalanceConfig()
    gains = design_gains(model.parameters(), config)
    a_d, b_d = discretise(*pitch_plant(gains.params), 1.0 / config.rate_hz)
    for scale in (0.6, 1.0, 1.6):
        poles = np.linalg.eigvals(a_d - scale * b_d @ gains.pitch_gain[None, :])
        assert np.all(np.abs(poles) < 1.0), scale


class _Pendulum:
    """The planar pendulum (nonlinear gravity) with an ideal IMU and encoders."""

    def __init__(self, params, pitch_rad):
        self.p = params
        self.x = 0.0
        self.lean = pitch_rad - params.equilibrium_pitch_rad
        self.v = 0.0
        self.lean_rate = 0.0
        self.accel_x = 0.0

    @property
    def pitch(self):
        return self.lean + self.p.equilibrium_pitch_rad

    def sensors(self):
        g = 9.81
        c, s = math.cos(self.pitch), math.sin(self.pitch)
        accel = (c * self.accel_x - s * g, 0.0, s * self.accel_x + c * g)
        gyro = (0.0, self.lean_rate, 0.0)
        r = self.p.wheel_radius_m
        angle = self.x / r - self.pitch
        rate = self.v / r - self.lean_rate
        return gyro, accel, WheelState((angle, angle), (rate, rate))

    def advance(self, torque_nm, dt_s, push_n=0.0, push_height_m=0.3):
        p = self.p
        m, lever, r = p.body_mass_kg, p.com_distance_m, p.wheel_radius_m
        mass = np.array([[m + p.wheel_mass_kg + p.wheel_spin_inertia_kg_m2 / r**2,
                          m * lever * math.cos(self.lean)],
                         [m * lever * math.cos(self.lean),
                          p.body_pitch_inertia_kg_m2 + m * lever**2]])
        steps = 4
        for _ in range(steps):
            force = np.array([torque_nm / r + push_n + m * lever * math.sin(self.lean)
                              * self.lean_rate**2,
                              m * 9.81 * lever * math.sin(self.lean) - torque_nm
                              + push_n * push_height_m])
            acc = np.linalg.solve(mass, force)
            h = dt_s / steps
            self.v += acc[0] * h
            self.lean_rate += acc[1] * h
            self.x += self.v * h
            self.lean += self.lean_rate * h
            self.accel_x = acc[0]


def _run(controller, plant, seconds, twist=(0.0, 0.0), push=None):
    dt = controller.dt_s
    log = []
    for n in range(round(seconds / dt)):
        if twist != (0.0, 0.0):
            controller.command_twist(*twist)
        out = controller.step(*plant.sensors())
        t = n * dt
        force = push[1] if push and push[0] <= t < push[0] + 0.2 else 0.0
        plant.advance(float(np.sum(out.torques_nm)), dt, force)
        log.append((t, plant.lean, plant.v, out))
        if out.fallen:
            break
    return log


def test_recovers_from_an_initial_lean_and_holds_position(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    p = controller.gains.params
    plant = _Pendulum(p, p.equilibrium_pitch_rad + math.radians(4))
    log = _run(controller, plant, 6.0)
    assert not log[-1][3].fallen
    assert abs(plant.lean) < math.radians(0.5)
    assert abs(plant.x) < 0.35 and abs(plant.v) < 0.05


def test_tracks_a_commanded_speed(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    plant = _Pendulum(controller.gains.params, controller.gains.params.equilibrium_pitch_rad)
    log = _run(controller, plant, 6.0, twist=(0.5, 0.0))
    speeds = [v for t, _, v, _ in log if t > 4.0]
    assert np.mean(speeds) == pytest.approx(0.5, abs=0.03)
    assert max(abs(lean) for _, lean, _, _ in log) < math.radians(10)


def test_recovers_from_a_20_n_push(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    plant = _Pendulum(controller.gains.params, controller.gains.params.equilibrium_pitch_rad)
    log = _run(controller, plant, 5.0, push=(1.0, 20.0))
    assert not log[-1][3].fallen
    assert abs(plant.lean) < math.radians(1.0)


def test_a_fall_stops_the_motors_until_reset(model):
    config = BalanceConfig()
    controller = BalanceController(model, K_NM_PER_A, ETA, config)
    p = controller.gains.params
    plant = _Pendulum(p, p.equilibrium_pitch_rad + config.fall_pitch_rad + 0.1)
    controller.estimator.pitch_rad = plant.pitch
    out = None
    for _ in range(round(config.fall_time_s * config.rate_hz) + 2):
        out = controller.step(*plant.sensors())
    assert out.fallen and np.all(out.currents_a == 0.0)
    controller.reset()
    upright = _Pendulum(p, p.equilibrium_pitch_rad)
    assert not controller.step(*upright.sensors()).fallen


def test_currents_model_driving_and_back_driven_and_the_limit(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    wheels = np.array([5.0, 5.0])  # rolling forward
    forward = controller._current_for(np.array([0.5, 0.5]), wheels)
    braking = controller._current_for(np.array([-0.5, -0.5]), wheels)
    np.testing.assert_allclose(forward, 0.5 / (0.5738 * 0.7))  # eq. 2.1 inverted
    np.testing.assert_allclose(braking, -0.5 * 0.7 / 0.5738)  # eq. 2.2 inverted
    torques, currents, saturated = controller._currents(3.0, 1.5, np.zeros(2))
    assert saturated and np.max(np.abs(currents)) <= 3.0 + 1e-9
    assert np.sum(torques) == pytest.approx(3.0)  # the pitch torque kept, the turn shrunk
    assert 0 < torques[1] - torques[0] < 1.5


def test_acceleration_feedforward_leans_forward(model):
    p = model.parameters()
    torque, lean = acceleration_feedforward(p, 0.5)
    assert torque > 0 and lean == pytest.approx(math.atan(0.5 / 9.81), rel=0.5)


def test_bad_input_rejected(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    wheels = WheelState((0.0, 0.0), (0.0, 0.0))
    with pytest.raises(BalanceControllerError, match="NaN"):
        controller.step((0.0, float("nan"), 0.0), (0.0, 0.0, 9.81), wheels)
    with pytest.raises(BalanceControllerError, match="expected 3"):
        controller.step((0.0, 0.0), (0.0, 0.0, 9.81), wheels)
    with pytest.raises(BalanceControllerError, match="NaN"):
        controller.command_twist(float("inf"), 0.0)
    with pytest.raises(BalanceControllerError):
        BalanceConfig(rate_hz=0.0)
    with pytest.raises(BalanceControllerError):
        BalanceController(model, (0.5,), ETA)


def test_pitch_estimator_learns_the_gyro_bias_and_ignores_known_acceleration():
    estimator = PitchEstimator()
    pitch, bias, g = math.radians(3.0), 0.01, 9.81
    for _ in range(round(30.0 * 500)):
        est = estimator.update(bias, -g * math.sin(pitch), g * math.cos(pitch), 0.002)
    assert est.pitch_rad == pytest.approx(pitch, abs=math.radians(0.05))
    assert est.gyro_bias_rad_s == pytest.approx(bias, abs=1e-3)
    level = PitchEstimator.accelerometer_pitch_rad(0.8, g, forward_acceleration_m_s2=0.8)
    assert level == pytest.approx(0.0, abs=1e-9)


def test_numpy_discretisation_and_riccati_match_scipy(model):
    scipy_linalg = pytest.importorskip("scipy.linalg")
    a, b = pitch_plant(model.parameters())
    dt = 0.002
    a_d, b_d = discretise(a, b, dt)
    block = np.zeros((6, 6))
    block[:5, :5], block[:5, 5:] = a, b
    reference = scipy_linalg.expm(block * dt)
    np.testing.assert_allclose(a_d, reference[:5, :5], rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(b_d, reference[:5, 5:], rtol=1e-10, atol=1e-13)
    q, r = np.diag([11.0, 400.0, 11.0, 4.0, 11.0]), np.array([[0.44]])
    np.testing.assert_allclose(solve_dare(a_d, b_d, q, r),
                               scipy_linalg.solve_discrete_are(a_d, b_d, q, r), rtol=1e-7)


def test_load_feedforward_statics(model):
    """A sensed load's feed-forward is the static equilibrium: no net moment about the
    wheels' floor contact (gravity on the body at the lean, plus the load's) and the ground
    force that cancels the load's horizontal force. A weight ahead of the axle leans the
    robot back; a push backward at the hands leans it forward, the wheels pushing forward."""
    ctl = BalanceController(model, K_NM_PER_A, ETA)
    p = model.parameters()
    assert ctl.load_feedforward(p) == (0.0, 0.0)
    weight_n, ahead_m = 18.4, 0.3
    ctl.set_load_feedforward(0.0, ahead_m * weight_n)  # moment about y of a weight ahead
    torque, lean = ctl.load_feedforward(p)
    assert torque == 0.0 and lean < 0.0
    gravity_moment = p.body_mass_kg * 9.81 * p.com_distance_m * math.sin(lean)
    assert gravity_moment + ahead_m * weight_n == pytest.approx(0.0, abs=1e-9)
    push_n, height_m = -10.0, 0.45  # backward on the hands, 0.45 m above the axle
    ctl.set_load_feedforward(push_n, height_m * push_n)
    torque, lean = ctl.load_feedforward(p)
    assert lean > 0.0 and torque == pytest.approx(-p.wheel_radius_m * push_n)
    gravity_moment = p.body_mass_kg * 9.81 * p.com_distance_m * math.sin(lean)
    assert gravity_moment + (height_m + p.wheel_radius_m) * push_n == pytest.approx(0.0,
                                                                                   abs=1e-9)
    ctl.set_load_feedforward(0.0, 1e4)  # beyond any lean: bounded
    assert ctl.load_feedforward(p)[1] == -BalanceConfig().max_load_lean_rad
    with pytest.raises(BalanceControllerError):
        ctl.set_load_feedforward(math.nan, 0.0)
    ctl.reset()
    assert ctl.load_feedforward(p) == (0.0, 0.0)


def test_a_payload_re_derives_the_equilibrium_and_stable_gains(model):
    from ubot5_driver.balance_model import Payload

    ctl = BalanceController(model, K_NM_PER_A, ETA)
    rest = ctl.gains.params.equilibrium_pitch_rad
    assert ctl.set_payload(1.88, (0.35, 0.0, 0.35))
    expected = model.parameters({}, Payload(1.88, (0.35, 0.0, 0.35)))
    np.testing.assert_allclose(ctl.gains.params.body_com_base_m, expected.body_com_base_m)
    assert ctl.gains.params.equilibrium_pitch_rad < rest - math.radians(4)
    assert np.all(np.abs(ctl.gains.pitch_closed_loop_poles) < 1.0)
    assert not ctl.set_payload(1.89, (0.355, 0.0, 0.35))  # within the tolerances
    assert ctl.set_posture({"left_arm_tilt_joint": 0.5})  # the payload stays in the model
    assert ctl.gains.params.body_mass_kg == pytest.approx(
        model.parameters().body_mass_kg + 1.88)
    assert ctl.set_payload(0.0)
    assert ctl.payload is None
    assert ctl.gains.params.body_mass_kg == pytest.approx(model.parameters().body_mass_kg)
    with pytest.raises(BalanceControllerError):
        ctl.set_payload(math.nan, (0.3, 0.0, 0.3))


def test_a_weight_taken_up_slowly_leans_the_robot_back_with_the_payload_model(model):
    """The pendulum plant carrying the true combined body (body + 1.88 kg at the hands)
    while the controller's model gets the payload ramped in: the robot stays up, ends at
    the combined equilibrium and near its position; without the payload the integral (frozen
    here) cannot find the lean and the robot drifts off."""
    from ubot5_driver.balance_model import Payload

    loaded = model.parameters(payload=Payload(1.88, (0.35, 0.0, 0.35)))
    results = {}
    for use_payload in (True, False):
        ctl = BalanceController(model, K_NM_PER_A, ETA)
        ctl.freeze_integral(True)
        plant = _Pendulum(loaded, model.parameters().equilibrium_pitch_rad)
        plant.lean = model.parameters().equilibrium_pitch_rad - loaded.equilibrium_pitch_rad
        dt = ctl.dt_s
        for n in range(round(6.0 / dt)):
            # The plant is the loaded pendulum from the start, the weight's moment ramped on
            # over 3 s as an external moment until it is all there.
            share = min(1.0, n * dt / 3.0)
            if use_payload:
                ctl.set_payload(1.88 * share, (0.35, 0.0, 0.35))
            out = ctl.step(*plant.sensors())
            moment = (1.0 - share) * 1.88 * 9.81 * 0.35 * math.cos(plant.pitch)
            plant.advance(float(np.sum(out.torques_nm)), dt, 0.0)
            plant.lean_rate -= moment / (loaded.body_pitch_inertia_kg_m2
                                         + loaded.body_mass_kg * loaded.com_distance_m**2) * dt
            if out.fallen:
                break
        results[use_payload] = (out.fallen, plant.lean, plant.x)
    fallen, lean, x = results[True]
    assert not fallen
    assert abs(lean) < math.radians(1.0)
    assert abs(x) < 0.1
    assert results[False][0] or abs(results[False][2]) > 2 * abs(x)


def test_hold_position_here_and_freeze_integral(model):
    ctl = BalanceController(model, K_NM_PER_A, ETA)
    p = ctl.gains.params
    plant = _Pendulum(p, p.equilibrium_pitch_rad)
    plant.x = 0.0
    _run(ctl, plant, 0.1)
    plant.x += 0.05  # moved 5 cm (pushed, or leant on something)
    ctl.hold_position_here()
    out = ctl.step(*plant.sensors())
    assert abs(out.position_error_m) < 1e-3
    ctl.freeze_integral(True)
    before = ctl._integral_m_s
    plant.x += 0.05
    for _ in range(50):
        ctl.step(*plant.sensors())
    assert ctl._integral_m_s == before
    ctl.freeze_integral(False)
    for _ in range(50):
        ctl.step(*plant.sensors())
    assert ctl._integral_m_s > before


def test_retune_keeps_the_state_and_re_derives_the_gains(model):
    ctl = BalanceController(model, K_NM_PER_A, ETA)
    p = ctl.gains.params
    plant = _Pendulum(p, p.equilibrium_pitch_rad + math.radians(2))
    _run(ctl, plant, 0.5)
    integral, x_ref = ctl._integral_m_s, ctl._x_ref
    loose = ctl.gains.pitch_gain.copy()
    ctl.retune(BalanceConfig(position_tolerance_m=0.03, position_integral_tolerance_m_s=0.03))
    assert abs(ctl.gains.pitch_gain[0]) > 2 * abs(loose[0])  # position weighted harder
    assert np.all(np.abs(ctl.gains.pitch_closed_loop_poles) < 1.0)
    assert (ctl._integral_m_s, ctl._x_ref) == (integral, x_ref)
    with pytest.raises(BalanceControllerError):
        ctl.retune(BalanceConfig(rate_hz=250.0))


class _LeaningOnAWall(_Pendulum):
    """The body lying back on a wall with a wheel against the wall's foot (as after reversing
    into it): neither the lean nor the axle moves, whatever the wheels do."""

    def __init__(self, params, lean_rad):
        super().__init__(params, params.equilibrium_pitch_rad + lean_rad)

    def advance(self, torque_nm, dt_s, push_n=0.0, push_height_m=0.3):
        self.accel_x = 0.0


def test_leaning_on_a_wall_with_the_wheels_at_the_limit_is_reported(model):
    config = BalanceConfig()
    controller = BalanceController(model, K_NM_PER_A, ETA, config)
    p = controller.gains.params
    plant = _LeaningOnAWall(p, -math.radians(8.0))  # lying back on it, as after reversing
    controller.estimator.pitch_rad = plant.pitch
    log = _run(controller, plant, 4.0)
    leaning_since = next(t for t, _, _, out in log if out.leaning)
    assert config.leaning_time_s <= leaning_since < config.leaning_time_s + 0.5
    last = log[-1][3]
    assert last.leaning and last.saturated and not last.fallen
    assert np.all(np.abs(last.currents_a) > 0.5 * config.max_wheel_current_a)  # still holding


def test_a_saturating_recovery_is_not_leaning(model):
    controller = BalanceController(model, K_NM_PER_A, ETA)
    p = controller.gains.params
    plant = _Pendulum(p, p.equilibrium_pitch_rad + math.radians(8))  # saturates, then moves
    controller.estimator.pitch_rad = plant.pitch
    log = _run(controller, plant, 6.0)
    assert any(out.saturated for *_, out in log)
    assert not any(out.leaning or out.fallen for *_, out in log)


def test_the_load_observer_finds_a_steady_push_from_the_motion_alone(model):
    """A 10 N forward push 0.3 m above the axle from t = 1 s on, which the controller does
    not know of: the observer reads 0 before it and [10 N, 3 N m] within a few of its time
    constants (0.1 s) after, while the robot leans into it."""
    ctl = BalanceController(model, K_NM_PER_A, ETA)
    plant = _Pendulum(model.parameters(), model.parameters().equilibrium_pitch_rad)
    dt = ctl.dt_s
    before, after = [], []
    for n in range(round(2.0 / dt)):
        t = n * dt
        out = ctl.step(*plant.sensors())
        plant.advance(float(np.sum(out.torques_nm)), dt, 10.0 if t >= 1.0 else 0.0, 0.3)
        if 0.5 <= t < 1.0:
            before.append((out.load_force_n, out.load_moment_nm))
        if t >= 1.5:
            after.append((out.load_force_n, out.load_moment_nm))
    assert not out.fallen
    assert np.max(np.abs(before)) < 0.05
    force, moment = np.mean(after, axis=0)
    assert force == pytest.approx(10.0, rel=0.03)
    assert moment == pytest.approx(3.0, rel=0.03)
    assert np.ptp(np.array(after)[:, 1]) < 0.1


def test_the_load_observer_rejects_bad_input(model):
    from ubot5_driver.load_observer import LoadObserver, LoadObserverError

    with pytest.raises(LoadObserverError):
        LoadObserver(0.0)
    observer = LoadObserver(10.0)
    with pytest.raises(LoadObserverError):
        observer.update(model.parameters(), math.nan, 0.0, 0.0, 0.0, 0.002)
    with pytest.raises(LoadObserverError):
        observer.update(model.parameters(), 0.0, 0.0, 0.0, 0.0, 0.0)
