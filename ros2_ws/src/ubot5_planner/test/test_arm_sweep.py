"""The bumper arms' lateral sweep across the body front."""

import math

import numpy as np
import pytest
from ubot5_planner.arm_sweep import ArmSweep, ArmSweepConfig, ArmSweepError

POSTURE = {"left": [0.152, 0.188, 0.319], "right": [0.152, -0.188, 0.319]}
CHASSIS_HALF_WIDTH_M = 0.14
SPHERE_RADIUS_M = 0.04
WALL_HALF_THICKNESS_M = 0.025
SWEEP = ArmSweepConfig(period_s=4.0)  # off by default


def test_not_sweeping_or_off_holds_the_posture_then_where_the_sweep_stopped():
    for sweep, active in ((ArmSweep(POSTURE, SWEEP), False), (ArmSweep(POSTURE), True)):
        for t in np.linspace(0, 10, 7):
            targets = sweep.targets(t, active)
            for arm in ("left", "right"):
                assert np.allclose(targets[arm], POSTURE[arm])
    sweep = ArmSweep(POSTURE, SWEEP)
    for t in np.arange(0.0, 1.0, 0.02):
        swept = sweep.targets(t, True)
    assert not np.allclose(swept["right"], POSTURE["right"])
    for t in (1.5, 3.0, 9.0):
        held = sweep.targets(t, False)
        for arm in ("left", "right"):
            assert np.allclose(held[arm], swept[arm])


def test_arms_sweep_in_antiphase_between_inner_and_outer_keeping_x_and_z():
    config = ArmSweepConfig(period_s=4.0, inner_y_m=0.05, outer_y_m=0.2)
    sweep = ArmSweep(POSTURE, config)
    times = np.linspace(0.0, 8.0, 801)
    left = np.array([sweep.path_point("left", t) for t in times])
    right = np.array([sweep.path_point("right", t) for t in times])
    assert np.allclose(left[:, [0, 2]], [0.152, 0.319]) and np.allclose(
        right[:, [0, 2]], [0.152, 0.319])
    assert left[:, 1].min() == pytest.approx(0.05) and left[:, 1].max() == pytest.approx(0.2)
    assert (right[:, 1] < 0).all() and (left[:, 1] > 0).all()
    # antiphase: never both inside at once, so the spheres never meet
    assert (left[:, 1] - right[:, 1]).min() == pytest.approx(0.25)
    speed = np.abs(np.diff(left[:, 1]) / np.diff(times)).max()
    assert speed == pytest.approx(config.peak_speed_m_s(), rel=1e-3)


def test_a_4_s_sweep_covers_the_chassis_front_within_the_explore_lead():
    """Every lateral position of a wall end (5 cm thick) that could meet the chassis front is
    met by a sphere within the 2.4 s the sphere front leads the chassis at 0.045 m/s."""
    sweep = ArmSweep(POSTURE, SWEEP)
    lead_s = (0.152 + SPHERE_RADIUS_M - 0.08) / 0.045
    times = np.arange(0.0, 2 * sweep.config.period_s, 0.01)
    ys = np.array([[sweep.path_point(arm, t)[1] for arm in ("left", "right")]
                   for t in times])
    reach = SPHERE_RADIUS_M + WALL_HALF_THICKNESS_M
    for wall_y in np.linspace(-CHASSIS_HALF_WIDTH_M - WALL_HALF_THICKNESS_M,
                              CHASSIS_HALF_WIDTH_M + WALL_HALF_THICKNESS_M, 67):
        covered = (np.abs(ys - wall_y) < reach).any(axis=1)
        gaps = np.diff(np.flatnonzero(np.concatenate(([True], covered, [True]))))
        assert gaps.max() * 0.01 < lead_s, wall_y


def test_bad_settings_and_postures_are_refused():
    with pytest.raises(ArmSweepError):
        ArmSweepConfig(period_s=4.0, inner_y_m=0.2, outer_y_m=0.1)
    with pytest.raises(ArmSweepError):
        ArmSweepConfig(period_s=math.nan)
    with pytest.raises(ArmSweepError):
        ArmSweep({"left": POSTURE["left"]})
    with pytest.raises(ArmSweepError):
        ArmSweep({"left": POSTURE["right"], "right": POSTURE["left"]})
    with pytest.raises(ArmSweepError):
        ArmSweep(POSTURE, SWEEP).targets(math.inf, True)


def test_new_targets_are_only_the_moved_ones():
    sweep = ArmSweep(POSTURE, SWEEP)
    first = sweep.new_targets(0.0, False)
    assert set(first) == {"left", "right"}  # everything at first
    assert sweep.new_targets(0.5, False) == {}  # held: nothing to send
    moved = sweep.new_targets(1.0, True)
    assert set(moved) == {"left", "right"}
    assert np.allclose(moved["left"], sweep.targets(1.0, True)["left"])
    assert sweep.new_targets(2.0, False) == {}  # held where the sweep left them


def test_the_sweep_can_move_the_spheres_ahead_of_the_posture():
    sweep = ArmSweep(POSTURE, ArmSweepConfig(period_s=4.0, ahead_x_m=0.22))
    for t in np.linspace(0.0, 4.0, 9):
        for arm in ("left", "right"):
            target = sweep.path_point(arm, t)
            assert target[0] == pytest.approx(0.22) and target[2] == pytest.approx(0.319)
    with pytest.raises(ArmSweepError):
        ArmSweepConfig(period_s=4.0, ahead_x_m=-0.1)


def _run(sweep, schedule, dt_s=0.02, start_s=0.0):
    """(time [s], sweeping, targets) for a schedule of (duration [s], sweeping)."""
    out, t = [], start_s
    for duration_s, sweeping in schedule:
        for _ in range(int(round(duration_s / dt_s))):
            out.append((t, sweeping, sweep.targets(t, sweeping)))
            t += dt_s
    return out


def test_no_target_moves_faster_than_the_sweeps_peak_speed():
    """Onto the sweep from the posture, sweeping, held (turning, backing up) and resumed: the
    equilibrium targets never jump (a jump's lag reads as a contact over DDS)."""
    config = ArmSweepConfig(period_s=12.0, outer_y_m=0.22, ahead_x_m=0.22)
    run = _run(ArmSweep(POSTURE, config), [(1.0, False), (20.0, True), (3.7, False),
                                             (9.0, True), (0.5, False), (5.0, True)])
    for (t0, _, a), (t1, _, b) in zip(run, run[1:]):
        for arm in ("left", "right"):
            speed = np.linalg.norm(b[arm] - a[arm]) / (t1 - t0)
            assert speed <= config.peak_speed_m_s() * (1 + 1e-9), (t1, arm, speed)


def test_the_glide_from_the_posture_ends_on_the_path_and_resuming_continues_the_phase():
    config = ArmSweepConfig(period_s=12.0, outer_y_m=0.22, ahead_x_m=0.22)
    sweep = ArmSweep(POSTURE, config)
    run = _run(sweep, [(10.0, True)])
    # the right arm starts inside (antiphase): 0.15 m from the posture, ~3.2 s at 0.047 m/s
    sweep_time_s = run[-1][0]
    for arm in ("left", "right"):
        assert np.allclose(run[-1][2][arm], sweep.path_point(arm, sweep_time_s), atol=1e-9)
    held = _run(sweep, [(5.0, False)], start_s=10.0)  # held 5 s: the phase does not run
    resumed = [sweep.targets(15.0, True), sweep.targets(15.02, True)]
    for arm in ("left", "right"):
        assert np.allclose(held[-1][2][arm], run[-1][2][arm])
        assert np.allclose(resumed[0][arm], sweep.path_point(arm, sweep_time_s))
        assert np.allclose(resumed[1][arm], sweep.path_point(arm, sweep_time_s + 0.02))


def test_a_constant_speed_sweep_reverses_smoothly_within_its_travel():
    config = ArmSweepConfig(period_s=8.64, reversal_s=1.0, outer_y_m=0.19, inner_y_m=0.04)
    sweep = ArmSweep(POSTURE, config)
    dt_s = 0.001
    times = np.arange(0.0, 2 * config.period_s, dt_s)
    left = np.array([sweep.offset_y_m("left", t) for t in times])
    right = np.array([sweep.offset_y_m("right", t) for t in times])
    assert left.max() == pytest.approx(0.19) and left.min() == pytest.approx(0.04)
    assert (left + right).max() == pytest.approx(0.23, abs=1e-6)  # antiphase
    speed = np.diff(left) / dt_s
    assert np.abs(speed).max() == pytest.approx(config.peak_speed_m_s(), rel=1e-3)
    # constant speed outside the reversals: 1 s of 4.32 s at each end of a half period
    crossing = np.abs(speed) > 0.999 * config.peak_speed_m_s()
    assert crossing.mean() == pytest.approx((8.64 - 2 * 1.0) / 8.64, abs=0.01)
    # the speed changes by at most 2 x peak / reversal_s per second: no jump
    accel = np.abs(np.diff(speed) / dt_s)
    assert accel.max() <= 2 * config.peak_speed_m_s() / 1.0 * (1 + 1e-3)


def test_at_the_same_peak_speed_constant_speed_comes_back_to_the_outer_end_sooner():
    """The careful profile's coverage bound: the time a sphere centre is more than 1 cm from
    its outer end (where its lead over the forearm is least) each period."""
    cosine = ArmSweepConfig(period_s=12.0)
    constant = ArmSweepConfig(period_s=8.64, reversal_s=1.0)
    assert constant.peak_speed_m_s() == pytest.approx(cosine.peak_speed_m_s(), rel=1e-3)

    def away_s(config):
        fractions = np.linspace(0.0, 1.0, 100001)
        return np.mean([config.inward_m(u) > 0.01 for u in fractions]) * config.period_s

    assert away_s(cosine) == pytest.approx(10.0, abs=0.05)
    assert away_s(constant) == pytest.approx(7.63, abs=0.05)


def test_a_reversal_longer_than_half_the_period_is_refused():
    with pytest.raises(ArmSweepError):
        ArmSweepConfig(period_s=4.0, reversal_s=2.5)
    with pytest.raises(ArmSweepError):
        ArmSweepConfig(period_s=4.0, reversal_s=-1.0)
    assert ArmSweepConfig(period_s=4.0, reversal_s=2.0).peak_speed_m_s() == pytest.approx(
        2 * 0.15 / 2.0)
