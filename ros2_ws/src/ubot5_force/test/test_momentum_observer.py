"""Momentum observer: converges to a constant external torque on a simulated trajectory
(Pinocchio forward dynamics), alone and inside the force estimator."""

import numpy as np
import pinocchio as pin
import pytest
from ubot5_force.arm_model import ArmModel, arm_joint_names
from ubot5_force.force_estimator import EstimatorConfig, ForceEstimator
from ubot5_force.momentum_observer import MomentumObserver, MomentumObserverError

NAMES = ["left_wheel_joint", "right_wheel_joint", "trunk_joint"] + list(
    arm_joint_names("left") + arm_joint_names("right"))


def _simulate(model: ArmModel, seconds: float, dt: float, tau_ext_fn, callback):
    """Arms tracking sinusoids under PD + gravity control, with an external torque."""
    m = model.model
    d = m.createData()
    q = pin.neutral(m)
    v = np.zeros(m.nv)
    rows = model.arm_v_stack.ravel()
    qrows = np.array([m.joints[m.getJointId(n)].idx_q for n in NAMES[3:]])
    amp = np.array([0.4, 0.2, 0.3, 0.5] * 2)
    freq = np.array([0.5, 0.7, 0.3, 0.6] * 2)
    kp, kd = 20.0, 2.0
    t = 0.0
    while t < seconds:
        ref = amp * np.sin(2 * np.pi * freq * t)
        tau = np.zeros(m.nv)
        g = pin.computeGeneralizedGravity(m, d, q)
        tau[rows] = kp * (ref - q[qrows]) - kd * v[rows] + g[rows]
        tau_ext = np.zeros(m.nv)
        tau_ext[rows] = tau_ext_fn(q)
        a = pin.aba(m, d, q, v, tau + tau_ext)
        v = v + a * dt  # semi-implicit Euler
        q = pin.integrate(m, q, v * dt)
        t += dt
        callback(t, q, v, tau)


def test_observer_converges_to_constant_external_torque():
    model = ArmModel()
    m = model.model
    d = m.createData()
    rows = model.arm_v_stack.ravel()
    tau_ext = np.array([0.3, -0.2, 0.1, 0.25, -0.4, 0.15, -0.1, 0.2])
    obs = MomentumObserver(8, gain_per_s=50.0)
    dt = 0.0005
    residuals = []

    def callback(t, q, v, tau):
        pin.crba(m, d, q)
        mass = np.triu(d.M) + np.triu(d.M, 1).T
        cor = pin.computeCoriolisMatrix(m, d, q, v)
        g = pin.computeGeneralizedGravity(m, d, q)
        # tau: the applied torque of the step that led to (q, v)
        r = obs.update(dt if residuals else -1.0, mass[rows] @ v, tau[rows], (cor.T @ v)[rows],
                       g[rows])
        residuals.append((t, r.copy()))

    _simulate(model, 2.0, dt, lambda q: tau_ext, callback)
    late = np.array([r for t, r in residuals if t > 1.0])
    assert np.abs(late - tau_ext).max() < 0.02, np.abs(late - tau_ext).max()
    assert np.abs(residuals[10][1] - tau_ext).max() > 0.05  # it does take time (K = 50 /s)


def test_estimator_observer_reads_endpoint_force_on_moving_arm():
    model = ArmModel()
    sim_model = ArmModel()  # the simulation's own copy
    f_ext = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, -4.0]])

    def tau_ext_fn(q):
        sim_model.q[:] = q
        sim_model._kin_valid = False
        jac = sim_model.jacobians_base()
        return np.einsum("kij,ki->kj", jac, f_ext).ravel()

    results = {obs: _max_error_while_moving(model, sim_model, tau_ext_fn, f_ext, obs)
               for obs in (True, False)}
    print(f"max |f error| while moving: observer {results[True]:.3f} N, "
          f"static {results[False]:.3f} N")
    assert results[True] < 0.3, results
    assert results[True] < results[False], results


def _max_error_while_moving(model, sim_model, tau_ext_fn, f_ext, use_observer):
    est = ForceEstimator(EstimatorConfig(use_momentum_observer=use_observer,
                                         filter_cutoff_hz=50.0), model=model)
    out_list = []
    m = model.model
    qrows = np.array([m.joints[m.getJointId(n)].idx_q for n in NAMES])
    vrows = np.array([m.joints[m.getJointId(n)].idx_v for n in NAMES])
    k = est.torque_per_amp.ravel()
    step = [0]

    def callback(t, q, v, tau):
        step[0] += 1
        if step[0] % 4:  # 2 kHz simulation, 500 Hz estimator
            return
        pos = q[qrows].copy()
        pos[:2] = 0.0  # wheels (cos, sin) -> angle 0
        cur = np.zeros(len(NAMES))
        cur[3:] = tau[vrows[3:]] / k
        out_list.append((t, est.update(t, NAMES, pos, cur, velocities_rad_s=v[vrows])))

    # tared at the start posture (q = 0, at rest, no force)
    zeros = np.zeros(len(NAMES))
    est.tare("right", NAMES, zeros, torques_nm=np.r_[np.zeros(7), _gravity_at_zero(model)])
    est.tare("left", NAMES, zeros,
             torques_nm=np.r_[np.zeros(3), _gravity_at_zero(model, "left"), np.zeros(4)])
    _simulate(sim_model, 3.0, 0.0005, tau_ext_fn, callback)
    late = np.array([o.force_n[1] for t, o in out_list if t > 1.0])
    return np.abs(late - f_ext[1]).max()


def _gravity_at_zero(model, arm="right"):
    saved = model.q.copy()
    model.update(NAMES, np.zeros(len(NAMES)))
    g = model.gravity_torques_nm(arm)
    model.q[:] = saved
    model._kin_valid = model._grav_valid = model._dyn_valid = False
    return g


def test_observer_restarts_after_gap_and_rejects_bad_gain():
    obs = MomentumObserver(2, gain_per_s=10.0)
    z = np.zeros(2)
    obs.update(0.002, np.ones(2), z, z, z)  # first call: starts, r = 0
    r = obs.update(0.002, np.ones(2), np.ones(2), z, z)
    assert (r != 0).all()
    r = obs.update(1.0, np.ones(2), z, z, z)  # gap: restart
    assert not r.any()
    with pytest.raises(MomentumObserverError):
        MomentumObserver(2, gain_per_s=0.0)
