"""The grasp state machine against an idealised pair of compliant point arms and a round object
(a fake plant: exact kinematics, Coulomb friction at the contact, no dynamics)."""

import dataclasses
import math

import numpy as np
import pytest
from ubot5_grasp.grasp_machine import (
    ARMS,
    REASON_CANCELLED,
    REASON_LIMITS,
    REASON_LOST,
    REASON_NO_CONTACT,
    GraspError,
    GraspGoal,
    GraspMachine,
)
from ubot5_grasp.grasp_settings import GraspSettings, GraspSettingsError
from ubot5_grasp.wrench_residual import epsilon

DT = 0.01
K = 250.0  # spring stiffness [N/m]
LAG_TIME_CONSTANT_S = 0.6
# The earlier default pushes (6 N, up to 7.5 N, pressing with the probe's full 12 mm
# deflection), which the tests of the push directions below were written for.
FULL_PRESS = dict(push_force_n=6.0, push_force_max_n=7.5, push_preload_m=0.0)


class FakeArms:
    """Each end-effector is a point: compliant mode puts it at the minimum-energy point of its
    spring outside a circle of radius `rho` (end-effector centres) with stick-slip friction
    `mu`; endpoint mode moves it straight to its target."""

    def __init__(self, center_xy, rho, mu=0.0, z=0.44, lag_m=0.0):
        self.center = np.asarray(center_xy, float)
        self.rho = rho
        self.mu = mu
        # A free arm trails its equilibrium moving at 4 cm/s by lag_m (friction, damping); the
        # lag builds up over LAG_TIME_CONSTANT_S as the equilibrium starts to move.
        self.lag_s = lag_m / 0.04
        self.present = True
        self.arms = {}
        for arm, y in (("left", 0.3), ("right", -0.3)):
            x = np.array([0.1, y, z])
            self.arms[arm] = dict(mode="hold", pending=None, x=x, e=x.copy(), eq_target=None,
                                  ep_target=None, push=None, lag=np.zeros(3))
        self.pushes = 0

    def apply(self, t, orders):
        for arm, o in orders.items():
            a = self.arms[arm]
            if o.mode is not None:
                a["pending"] = o.mode
            if o.equilibrium_target_m is not None:
                a["eq_target"] = np.asarray(o.equilibrium_target_m, float)
            if o.endpoint_target_m is not None:
                a["ep_target"] = np.asarray(o.endpoint_target_m, float)
            if o.cancel_push:
                a["push"] = None
            if o.push is not None:
                a["push"] = (t, o.push)
                self.pushes += 1

    def _push_force(self, a, t):
        if a["push"] is None:
            return np.zeros(3), False
        t0, p = a["push"]
        end = t0 + 2 * p.ramp_s + p.hold_s
        if t >= end:
            a["push"] = None
            return np.zeros(3), False
        s = t - t0
        mag = p.magnitude_n * (min(1.0, s / p.ramp_s) if s < p.ramp_s + p.hold_s
                               else (end - t) / p.ramp_s)
        return mag * p.direction, True

    def _inside(self, p):
        return self.present and np.hypot(*(p[:2] - self.center)) < self.rho

    def _on_circle(self, phi, z):
        return np.r_[self.center + self.rho * np.array([math.cos(phi), math.sin(phi)]), z]

    def _settle_on_surface(self, x, goal):
        """Stick-slip on the circle toward the spring's goal point."""
        phi_goal = math.atan2(*(goal[:2] - self.center)[::-1])
        phi = math.atan2(*(x[:2] - self.center)[::-1])

        def slips(angle):
            f = K * (goal - self._on_circle(angle, goal[2]))
            u = np.array([math.cos(angle), math.sin(angle), 0.0])
            t = np.array([-math.sin(angle), math.cos(angle), 0.0])
            return abs(f @ t) > self.mu * max(0.0, -(f @ u))

        if np.hypot(*(x[:2] - self.center)) > self.rho + 1e-9 or not slips(phi):
            if np.hypot(*(x[:2] - self.center)) > self.rho + 1e-9:
                return self._on_circle(phi_goal, goal[2])
            return self._on_circle(phi, goal[2])
        delta = math.atan2(math.sin(phi_goal - phi), math.cos(phi_goal - phi))
        lo, hi = 0.0, 1.0  # fraction of the way to the minimum-energy angle
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if slips(phi + mid * delta):
                lo = mid
            else:
                hi = mid
        return self._on_circle(phi + hi * delta, goal[2])

    def step(self, t):
        from ubot5_grasp.grasp_machine import ArmSense

        sense = {}
        for arm, a in self.arms.items():
            if a["pending"] is not None:
                a["mode"], a["pending"] = a["pending"], None
                a["e"] = a["x"].copy()
            if a["mode"] == "compliant":
                e_before = a["e"].copy()
                if a["eq_target"] is not None:
                    delta = a["eq_target"] - a["e"]
                    dist = np.linalg.norm(delta)
                    a["e"] = a["e"] + delta * min(1.0, 0.1 * DT / max(dist, 1e-12))
                velocity = (a["e"] - e_before) / DT
                a["lag"] += (self.lag_s * velocity - a["lag"]) * DT / LAG_TIME_CONSTANT_S
                f_push, active = self._push_force(a, t)
                goal = a["e"] + f_push / K - a["lag"]
                if self._inside(goal):
                    a["x"] = self._settle_on_surface(a["x"], goal)
                else:
                    a["x"] = goal
            else:
                active = False
                if a["mode"] == "endpoint" and a["ep_target"] is not None:
                    delta = a["ep_target"] - a["x"]
                    dist = np.linalg.norm(delta)
                    a["x"] = a["x"] + delta * min(1.0, 0.2 * DT / max(dist, 1e-12))
                    if self._inside(a["x"]):
                        a["x"] = self._settle_on_surface(a["x"], a["x"])
                a["e"] = a["x"].copy()
            sense[arm] = ArmSense(mode=a["mode"], endpoint_m=a["x"].copy(),
                                  equilibrium_m=a["e"].copy(),
                                  spring_force_n=-K * (a["x"] - a["e"]), profile_active=active)
        return sense


def run(machine, plant, t_end, t0=0.0, on_step=None):
    t = t0
    outputs = []
    while t < t_end:
        t += DT
        sense = plant.step(t)
        out = machine.step(t, sense)
        plant.apply(t, out.orders)
        outputs.append(out)
        if on_step is not None:
            on_step(t, out)
        if out.outcome is not None:
            break
    return t, outputs


def true_theta_error_deg(plant, record):
    """Angle between each estimated normal and the true one at the estimated contact."""
    errors = []
    for contact in record.contacts:
        d = contact.end_effector_m[:2] - plant.center
        true_inward = -d / np.linalg.norm(d)
        errors.append(math.degrees(math.acos(np.clip(contact.normal[:2] @ true_inward, -1, 1))))
    return errors


@pytest.mark.parametrize("offset, mu", [((0.0, 0.0), 0.0), ((0.03, 0.02), 0.0),
                                        ((-0.03, -0.03), 0.5), ((0.02, -0.03), 1.0)])
def test_probing_converges_then_squeezes_lifts_and_holds(offset, mu):
    center = np.array([0.26, 0.0]) + np.array(offset)
    plant = FakeArms(center, rho=0.14, mu=mu)
    machine = GraspMachine(GraspSettings(hold_s=1.0))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    rows = []
    t, outputs = run(machine, plant, 200.0,
                     on_step=lambda t, out: out.record and rows.append(out.record))
    outcome = outputs[-1].outcome
    assert outcome is not None and outcome.success, outcome
    assert machine.phase == "holding"
    assert outcome.epsilon < 0.006
    assert 1 <= outcome.probes_used <= 5
    assert [r.probe for r in rows] == list(range(1, outcome.probes_used + 1))
    for r in rows:
        assert r.epsilon == pytest.approx(epsilon(*np.radians(r.theta_deg)))
        assert max(true_theta_error_deg(plant, r)) < 3.0
    assert outcome.lifted_height_m >= 0.07 - 1e-6
    # 3 pushes per probe and arm, up to 1 more while the recorded positions are too close
    # (always so without friction: the arm springs back to the same point).
    assert 3 * 2 * outcome.probes_used <= plant.pushes <= 4 * 2 * outcome.probes_used
    # Squeezed: each spring pushes inward with the squeeze force.
    for arm in ARMS:
        a = plant.arms[arm]
        assert np.linalg.norm(K * (a["e"] - a["x"])[:2]) >= GraspSettings().squeeze_force_n - 0.2


def test_a_free_arm_lagging_its_equilibrium_is_not_a_contact():
    """Friction makes a moving compliant arm trail its equilibrium by more than the touch
    deflection; only a stalled end-effector counts as touching."""
    plant = FakeArms([0.26, 0.0], rho=0.12, lag_m=0.015)
    machine = GraspMachine(GraspSettings(max_probes=1, hold_s=0.5))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    rows = []
    run(machine, plant, 60.0, on_step=lambda t, out: out.record and rows.append(out.record))
    assert rows, "no probe finished"
    for contact in rows[0].contacts:  # on the surface, not 1.5 cm short of it
        radial = np.hypot(*(contact.end_effector_m[:2] - plant.center))
        assert radial == pytest.approx(plant.rho, abs=2e-3)
    plant.present = False
    machine = GraspMachine()
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    _, outputs = run(machine, plant, 60.0)
    assert outputs[-1].outcome.reason == REASON_NO_CONTACT


def test_the_first_probe_finds_the_contacts_of_a_centred_object():
    plant = FakeArms([0.26, 0.0], rho=0.12)
    machine = GraspMachine(GraspSettings(max_probes=1, hold_s=0.5))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    rows = []
    run(machine, plant, 60.0, on_step=lambda t, out: out.record and rows.append(out.record))
    # The start is reached to within the move tolerance, so the contacts lie a few degrees
    # off the y axis; the estimate is that of the contact actually found.
    assert rows[0].theta_deg == pytest.approx((90.0, 270.0), abs=6.0)
    assert max(true_theta_error_deg(plant, rows[0])) < 0.1
    assert rows[0].epsilon < 0.01
    assert rows[0].radius_m == pytest.approx(0.12, abs=0.005)
    assert rows[0].center_xy_m == pytest.approx([0.26, 0.0], abs=0.005)


def test_no_object_means_no_contact_found_and_compliant_arms():
    plant = FakeArms([0.26, 0.0], rho=0.12)
    plant.present = False
    machine = GraspMachine()
    machine.start(GraspGoal(), 0.0)
    _, outputs = run(machine, plant, 60.0)
    outcome = outputs[-1].outcome
    assert outcome is not None and not outcome.success
    assert outcome.reason == REASON_NO_CONTACT
    assert outcome.probes_used == 0
    assert machine.phase == "done"
    assert all(plant.arms[a]["mode"] == "compliant" for a in ARMS)


def test_max_probes_reached_reports_limits():
    plant = FakeArms([0.29, 0.03], rho=0.14, mu=0.5)
    machine = GraspMachine(GraspSettings(residual_threshold=1e-6))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44]), max_probes=2), 0.0)
    _, outputs = run(machine, plant, 100.0)
    outcome = outputs[-1].outcome
    assert outcome.reason == REASON_LIMITS and "2 probes" in outcome.message
    assert outcome.probes_used == 2
    assert len(outcome.contact_points_m) == 2 and len(outcome.contact_normals) == 2


def test_cancel_while_probing_retreats_and_leaves_the_arms_compliant():
    plant = FakeArms([0.26, 0.0], rho=0.14)
    machine = GraspMachine()
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    t = 0.0
    while machine.phase != "push":
        t += DT
        plant.apply(t, machine.step(t, plant.step(t)).orders)
    assert machine.cancel()
    assert not machine.cancel()  # already winding down
    _, outputs = run(machine, plant, t + 20.0, t0=t)
    outcome = outputs[-1].outcome
    assert outcome.reason == REASON_CANCELLED and not outcome.success
    for arm in ARMS:
        a = plant.arms[arm]
        assert a["mode"] == "compliant"
        assert np.hypot(*(a["x"][:2] - plant.center)) > plant.rho + 0.02  # clear of the object
        assert a["push"] is None


def test_cancel_while_holding_sets_down_before_letting_go():
    plant = FakeArms([0.26, 0.0], rho=0.14)
    machine = GraspMachine(GraspSettings(hold_s=30.0))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    t = 0.0
    while machine.phase != "hold":
        t += DT
        plant.apply(t, machine.step(t, plant.step(t)).orders)
    for _ in range(100):
        t += DT
        plant.apply(t, machine.step(t, plant.step(t)).orders)
    lifted_z = plant.arms["left"]["x"][2]
    assert lifted_z > 0.44 + 0.06
    machine.cancel()
    phases = []
    _, outputs = run(machine, plant, t + 30.0, t0=t,
                     on_step=lambda t, out: phases.append(machine.phase))
    assert outputs[-1].outcome.reason == REASON_CANCELLED
    assert "set_down" in phases and phases.index("set_down") < phases.index("release")
    for arm in ARMS:
        assert plant.arms[arm]["x"][2] == pytest.approx(0.44, abs=0.005)
        assert plant.arms[arm]["mode"] == "compliant"


def test_a_lost_object_is_reported():
    plant = FakeArms([0.26, 0.0], rho=0.14)
    machine = GraspMachine(GraspSettings(hold_s=10.0))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    t = 0.0
    while machine.phase != "hold":
        t += DT
        plant.apply(t, machine.step(t, plant.step(t)).orders)
    plant.present = False  # it slipped out
    _, outputs = run(machine, plant, t + 30.0, t0=t)
    assert outputs[-1].outcome.reason == REASON_LOST


def test_release_after_success_and_goals_while_busy():
    plant = FakeArms([0.26, 0.0], rho=0.14)
    machine = GraspMachine(GraspSettings(hold_s=0.5))
    goal = GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44]))
    machine.start(goal, 0.0)
    with pytest.raises(GraspError):
        machine.start(goal, 0.0)
    t, outputs = run(machine, plant, 200.0)
    assert outputs[-1].outcome.success
    with pytest.raises(GraspError, match="release"):
        machine.start(goal, t)
    assert machine.release()
    _, outputs = run(machine, plant, t + 30.0, t0=t)
    assert outputs[-1].outcome.message == "released"
    assert machine.phase == "done"
    machine.start(goal, t)  # a new grasp may start once released


def test_bad_goals_and_inputs_raise():
    machine = GraspMachine()
    with pytest.raises(GraspError):
        machine.start(GraspGoal(object_center_m=np.array([0.2, math.nan, 0.4])), 0.0)
    with pytest.raises(GraspError):
        machine.start(GraspGoal(residual_threshold=1.5), 0.0)
    machine.start(GraspGoal(), 0.0)
    plant = FakeArms([0.26, 0.0], rho=0.14)
    sense = plant.step(0.01)
    sense["left"].endpoint_m = np.array([0.0, math.nan, 0.0])
    with pytest.raises(GraspError):
        machine.step(0.01, sense)
    with pytest.raises(GraspSettingsError):
        GraspSettings(touch_deflection_m=0.05, probe_deflection_m=0.02)
    with pytest.raises(GraspSettingsError):
        GraspSettings(normal_source="guess")


def test_a_slow_take_up_until_the_object_leaves_its_support_then_the_lift_speed():
    """lift_takeup_speed_m_s: the equilibria rise slowly until the hands rose liftoff_rise_m,
    then at lift_speed_m_s; the default (0) lifts at lift_speed_m_s throughout."""
    rates = {}
    for takeup in (0.01, 0.0):
        plant = FakeArms(np.array([0.26, 0.0]), rho=0.14)
        machine = GraspMachine(GraspSettings(hold_s=0.5, lift_takeup_speed_m_s=takeup,
                                             liftoff_rise_m=0.005))
        machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
        lift = []

        def on_step(t, out, machine=machine, lift=lift):
            target = out.orders.get("left")
            if machine.phase == "lift" and target and target.equilibrium_target_m is not None:
                lift.append((t, float(target.equilibrium_target_m[2])))

        _, outputs = run(machine, plant, 200.0, on_step=on_step)
        assert outputs[-1].outcome is not None and outputs[-1].outcome.success
        t, z = np.array(lift).T
        early = (z[10] - z[0]) / (t[10] - t[0])
        late = (z[-1] - z[-11]) / (t[-1] - t[-11])
        rates[takeup] = (early, late)
    assert rates[0.01][0] == pytest.approx(0.01, rel=0.05)
    assert rates[0.01][1] == pytest.approx(0.05, rel=0.05)
    assert rates[0.0][0] == pytest.approx(0.05, rel=0.05)


def test_a_squeeze_delay_holds_the_hands_where_the_probe_left_them_then_squeezes():
    """squeeze_delay_s: from the squeeze phase's start the equilibria stay put (no squeeze
    glide) for the delay, then the squeeze runs as without it, to a held object."""
    plant = FakeArms(np.array([0.26, 0.0]), rho=0.14)
    machine = GraspMachine(GraspSettings(hold_s=0.5, squeeze_delay_s=1.5))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    waiting = []  # (t, left equilibrium) while the machine waits to squeeze
    squeezing = []

    def on_step(t, out):
        if machine.phase == "squeeze":
            row = (t, plant.arms["left"]["e"].copy())
            (waiting if machine.waiting_to_squeeze else squeezing).append(row)

    _, outputs = run(machine, plant, 200.0, on_step=on_step)
    assert outputs[-1].outcome is not None and outputs[-1].outcome.success
    assert waiting and squeezing
    assert waiting[-1][0] - waiting[0][0] == pytest.approx(1.5, abs=2 * DT)
    moved = max(np.linalg.norm(e - waiting[0][1]) for _, e in waiting)
    assert moved < 1e-9  # held
    assert np.linalg.norm(squeezing[-1][1] - waiting[-1][1]) > 0.01  # then squeezed in
    assert not machine.waiting_to_squeeze


def test_two_pushes_per_probe_record_the_positions_after_the_first_and_second():
    """push_count 2 (an option of the node's YAML): one stick-slip crossing of the contact per
    probe instead of the thesis's two; the chord between the positions after the 1st and 2nd
    push."""
    plant = FakeArms(np.array([0.28, 0.02]), rho=0.14, mu=0.5)
    machine = GraspMachine(GraspSettings(hold_s=0.5, push_count=2, **FULL_PRESS))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    directions = {arm: [] for arm in ARMS}
    rows = []

    def on_step(t, out):
        for arm, order in out.orders.items():
            if order.push is not None:
                directions[arm].append(order.push.direction.copy())
        if out.record is not None:
            rows.append(out.record)

    _, outputs = run(machine, plant, 200.0, on_step=on_step)
    outcome = outputs[-1].outcome
    assert outcome is not None and outcome.success, outcome
    for arm in ARMS:  # 2 per probe (the chord is long enough here: no extra push)
        pushes = directions[arm]
        assert len(pushes) == 2 * outcome.probes_used
        assert all(a @ b < 0 for a, b in zip(pushes, pushes[1:]))  # alternating
    for r in rows:
        assert max(true_theta_error_deg(plant, r)) < 3.0
        assert all(c.spread_m >= GraspSettings().min_chord_m for c in r.contacts)


@pytest.mark.parametrize("reversal", ["relax", "direct"])
def test_relaxed_reversing_pushes_start_from_zero_tangential_spring_pull(reversal):
    """push_reversal relax: before each reversing push the equilibria move along the push axis
    (the tangent of the estimated object) to the end-effectors' measured rests: the push is
    tangential and ramps up from zero spring pull. direct (the default) takes the tangent
    perpendicular to the deflection the last push left, which tilts the reversing push out
    of the surface (it unloads the contact)."""
    plant = FakeArms(np.array([0.26, 0.0]), rho=0.14, mu=0.8)
    machine = GraspMachine(GraspSettings(hold_s=0.5, push_reversal=reversal, **FULL_PRESS))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    pushes = {arm: [] for arm in ARMS}  # (outward part of the push, tangential spring pull)

    def on_step(t, out):
        for arm, order in out.orders.items():
            if order.push is not None:
                a, d = plant.arms[arm], order.push.direction
                outward = np.r_[a["x"][:2] - plant.center, 0.0]
                outward /= np.linalg.norm(outward)
                tangent = np.cross([0.0, 0.0, 1.0], outward)
                tangent *= np.sign(tangent @ d)
                pushes[arm].append((float(d @ outward),
                                    float(K * (a["e"] - a["x"]) @ tangent)))

    _, outputs = run(machine, plant, 200.0, on_step=on_step)
    outcome = outputs[-1].outcome
    assert outcome is not None and outcome.success, outcome
    for arm in ARMS:
        reversing = pushes[arm][1:3]  # the 2nd and 3rd push of the first probe
        assert len(reversing) == 2
        if reversal == "relax":
            assert all(abs(out) < 0.05 and abs(pull) < 0.1 for out, pull in reversing), reversing
        else:  # the pull the last push left adds to the push, which points out of the surface
            assert all(out > 0.2 and pull > 0.5 for out, pull in reversing), reversing


def _pushes_seen(plant, machine, t_end=200.0):
    """Per push order: for each arm (outward part of the push along the true normal,
    tangential spring pull along it) and the springs' net force on the object [N]."""
    seen = []

    def on_step(t, out):
        if all(out.orders[arm].push is not None for arm in ARMS):
            row = {}
            for arm in ARMS:
                a, d = plant.arms[arm], out.orders[arm].push.direction
                outward = np.r_[a["x"][:2] - plant.center, 0.0]
                outward /= np.linalg.norm(outward)
                tangent = np.cross([0.0, 0.0, 1.0], outward)
                tangent *= np.sign(tangent @ d)
                row[arm] = (float(d @ outward), float(K * (a["e"] - a["x"]) @ tangent),
                            out.orders[arm].push)
            net = sum(K * (plant.arms[arm]["e"] - plant.arms[arm]["x"]) for arm in ARMS)
            row["net_n"] = float(np.linalg.norm(net[:2]))
            seen.append(row)

    _, outputs = run(machine, plant, t_end, on_step=on_step)
    return seen, outputs[-1].outcome


def test_tangent_pushes_follow_the_estimated_object_without_relaxing():
    """push_reversal tangent: every push along the tangent of the object as estimated (the
    goal's centre on the first probe, here the true one): no push points out of the
    object, and a reversing push still starts against the pull the last push left."""
    plant = FakeArms(np.array([0.26, 0.0]), rho=0.14, mu=0.8)
    machine = GraspMachine(GraspSettings(hold_s=0.5, push_reversal="tangent", **FULL_PRESS))
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    seen, outcome = _pushes_seen(plant, machine)
    assert outcome is not None and outcome.success, outcome
    assert len(seen) >= 3
    for arm in ARMS:
        assert all(abs(row[arm][0]) < 0.05 for row in seen), [row[arm][:2] for row in seen]
        assert all(row[arm][1] > 0.5 for row in seen[1:3])  # not relaxed


def test_balanced_pushes_cancel_and_leave_less_net_spring_force_than_direct_ones():
    """push_reversal balance: before each push both equilibria shift together by what makes
    the springs' sensed forces sum to zero on the object (exactly so where the end-effectors
    do not slip as they shift: the first push of a probe, from the landing; less so after a
    push, where they rest at the friction limit), and the two pushes are equal and
    antiparallel (perpendicular to the line between the end-effectors). Against the direct
    pushes on an object 3 cm off the goal's centre (first contacts not antipodal)."""
    seen = {}
    for reversal in ("balance", "direct"):
        plant = FakeArms(np.array([0.29, 0.03]), rho=0.14, mu=0.8)
        machine = GraspMachine(GraspSettings(hold_s=0.5, push_reversal=reversal, **FULL_PRESS))
        machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
        seen[reversal], outcome = _pushes_seen(plant, machine)
        assert outcome is not None and outcome.success, (reversal, outcome)
    balance, direct = seen["balance"], seen["direct"]
    for row in balance:
        pl, pr = row["left"][2], row["right"][2]
        assert pl.direction @ pr.direction == pytest.approx(-1.0, abs=1e-9)
        assert pl.magnitude_n == pr.magnitude_n
    firsts = balance[::3]  # 3 pushes per probe here (no extra ones: mu = 0.8)
    assert all(row["net_n"] < 0.01 for row in firsts), [row["net_n"] for row in balance]
    assert max(r["net_n"] for r in balance) < 0.8 * max(r["net_n"] for r in direct)
    # ... and the reversing pushes point less out of the object than the direct ones
    outward = {k: max(max(r["left"][0], r["right"][0]) for r in v) for k, v in seen.items()}
    assert outward["balance"] < 0.5 * outward["direct"], outward


def test_the_node_yaml_sets_every_grasp_setting_validly():
    from pathlib import Path

    import yaml

    path = Path(__file__).resolve().parents[1] / "config" / "grasp.yaml"
    p = yaml.safe_load(path.read_text())["grasp"]["ros__parameters"]
    names = [f.name for f in dataclasses.fields(GraspSettings)]
    assert sorted(set(names) - set(p)) == []
    values = {n: p[n] for n in names}
    values["default_center_m"] = tuple(values["default_center_m"])
    GraspSettings(**values)  # raises on a value out of range


@pytest.mark.parametrize("press", [
    dict(push_preload_m=0.006),
    dict(push_preload_m=0.006, push_force_n=3.0, push_force_max_n=4.0),
    FULL_PRESS,
])
def test_a_push_preload_backs_the_springs_off_before_the_pushes(press):
    """push_preload_m 6 mm (with 6 N or 3 N pushes): before a probe's first push both
    equilibria back off along the probe directions until the springs press only that far
    into the surface, so every push of the probe starts from that smaller normal force
    (friction drag and couple on the object shrink); the chord between the recorded
    positions stays usable. 0: the pushes press with the probe's deflection (12 mm)."""
    plant = FakeArms(np.array([0.26, 0.0]), rho=0.14, mu=0.8)
    settings = GraspSettings(hold_s=0.5, **press)
    preload_m = settings.push_preload_m
    machine = GraspMachine(settings)
    machine.start(GraspGoal(object_center_m=np.array([0.26, 0.0, 0.44])), 0.0)
    normal_n = {arm: [] for arm in ARMS}  # the spring's normal force as each push starts [N]
    rows = []

    def on_step(t, out):
        for arm, order in out.orders.items():
            if order.push is not None:
                a = plant.arms[arm]
                inward = np.r_[plant.center - a["x"][:2], 0.0]
                inward /= np.linalg.norm(inward)
                normal_n[arm].append(float(K * (a["e"] - a["x"]) @ inward))
        if out.record is not None:
            rows.append(out.record)

    _, outputs = run(machine, plant, 200.0, on_step=on_step)
    outcome = outputs[-1].outcome
    assert outcome is not None and outcome.success, outcome
    expected_n = K * (preload_m or GraspSettings().probe_deflection_m)
    for arm in ARMS:
        assert len(normal_n[arm]) >= 3
        assert normal_n[arm] == pytest.approx([expected_n] * len(normal_n[arm]), abs=0.25)
    for r in rows:
        assert all(c.spread_m >= GraspSettings().min_chord_m for c in r.contacts)
        assert max(true_theta_error_deg(plant, r)) < 3.0


def test_a_push_preload_deeper_than_the_probe_is_refused():
    with pytest.raises(GraspSettingsError):
        GraspSettings(push_preload_m=0.02)
    with pytest.raises(GraspSettingsError):
        GraspSettings(push_preload_m=-0.001)
