"""The navigator's state machine against the in-process planner and a scripted guide."""

import math

import numpy as np
import pytest
from ubot5_planner.harmonic_solver import LogPotential
from ubot5_planner.navigator import Navigator, NavigatorConfig, NavigatorError, PlannerGuide
from ubot5_planner.occupancy_grid import FREE, GridGeometry
from ubot5_planner.planner import HarmonicPlanner
from ubot5_planner.potential_field import NoPathError, PotentialField
from ubot5_planner.streamline_guide import PathGuide

# No exploring slow-down: the bump-handling tests at full speed and turn rates.
ONE_SPEED = {"explore_speed_m_s": NavigatorConfig().cruise_speed_m_s,
             "explore_turn_rate_rad_s": NavigatorConfig().max_turn_rate_rad_s,
             "turn_in_place_rate_rad_s": 0.6}


class Kinematic:
    """A unicycle that follows the commands exactly: the navigator's test robot."""

    def __init__(self, x=0.0, y=0.0, yaw=0.0):
        self.pose = [x, y, yaw]

    def move(self, v, w, dt):
        self.pose[2] += w * dt
        self.pose[0] += v * math.cos(self.pose[2]) * dt
        self.pose[1] += v * math.sin(self.pose[2]) * dt


def _run(nav, robot, seconds, dt=0.02, t0=0.0, on_step=None, until=None):
    t = t0
    outputs = []
    for _ in range(int(seconds / dt)):
        if until is not None and until():
            break
        out = nav.update(t, robot.pose)
        outputs.append(out)
        robot.move(out.linear_m_s, out.angular_rad_s, dt)
        t += dt
        if on_step is not None:
            on_step(t, robot, nav)
        if nav.state in ("arrived", "no_path"):
            break
    return outputs, t


def test_reaches_a_goal_in_an_open_room_with_ramped_speeds():
    planner = HarmonicPlanner()
    planner.set_goals([(1.5, 1.0)])
    planner.set_start(0.0, 0.0)
    nav = Navigator(PlannerGuide(planner))
    robot = Kinematic(yaw=math.pi)  # facing away: it turns in place first
    nav.start(0.0, robot.pose)
    outputs, _ = _run(nav, robot, 80.0)
    assert nav.state == "arrived"
    assert math.hypot(robot.pose[0] - 1.5, robot.pose[1] - 1.0) < 0.2
    states = [o.state for o in outputs]
    assert states[0] == "turning" and "driving" in states
    turning = [o for o in outputs if o.state == "turning"]
    assert all(abs(o.linear_m_s) < 0.05 for o in turning[5:])
    c = nav.config
    speeds = [o.linear_m_s for o in outputs]
    steps = [b - a for a, b in zip(speeds, speeds[1:])]
    assert max(steps) <= c.linear_accel_m_s2 * 0.02 + 1e-9  # linear ramps
    assert max(speeds) == pytest.approx(c.explore_speed_m_s, abs=1e-6)  # nothing driven ahead


def test_bump_stops_backs_up_inserts_and_goes_around():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(-1.5, 0.0)
    nav = Navigator(PlannerGuide(planner), NavigatorConfig(**ONE_SPEED))
    robot = Kinematic(-1.5, 0.0, 0.0)
    nav.start(0.0, robot.pose)
    wall_x = 0.0
    bumped = []

    def wall(t, robot, nav):  # a wall across x = 0 for |y| < 1: the left arm touches it
        ee_x = robot.pose[0] + 0.19 * math.cos(robot.pose[2])
        if ee_x >= wall_x and abs(robot.pose[1]) < 1.0 and not bumped:
            bumped.append(t)
            assert nav.on_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], list(robot.pose), "left")

    outputs, t = _run(nav, robot, 20.0, on_step=wall, until=lambda: bool(bumped))
    assert bumped and nav.state == "bumped"
    before = list(robot.pose)
    outputs, _ = _run(nav, robot, 8.0, t0=t)
    states = [o.state for o in outputs]
    assert "backing_up" in states
    backing = [o for o in outputs if o.state == "backing_up"]
    assert all(o.linear_m_s <= 1e-9 for o in backing)
    assert nav.stats.bumps == 1 and nav.stats.inserted_contacts == 1
    assert (planner.grid.labels == 2).sum() > 20
    assert nav.state in ("driving", "turning")
    assert robot.pose[0] < before[0] + 0.05  # it backed up before going on


def test_no_path_stops_the_robot():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 2.0)])
    nav = Navigator(PlannerGuide(planner))
    for y in (-2.5, -2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5):  # a sensed wall
        # all across, closed even when the bumps are shortened to their footprint
        planner.insert_obstacle((1.0, y), (-1.0, 0.0))
    robot = Kinematic(-1.0, 0.0, 0.0)
    nav.start(0.0, robot.pose)
    assert nav.state == "no_path"
    out = nav.update(0.1, robot.pose)
    assert out.linear_m_s == 0.0 and out.state == "no_path"


def test_path_guide_waits_for_a_new_path_after_a_bump():
    guide = PathGuide(lookahead_m=0.2)
    guide.set_goals([(2.0, 0.0)])
    guide.set_path([[0.0, 0.0], [0.1, 0.0], [0.2, 0.1], [0.3, 0.2]], stamp_s=0.0)
    assert guide.heading(0.0, 0.0) == pytest.approx(math.atan2(0.1, 0.2))
    assert guide.replan(1.0, (0, 0, 0)) is None  # path older than the request
    guide.set_path([[0.0, 0.0], [0.0, 1.0]], stamp_s=1.2)
    assert guide.replan(1.3, (0, 0, 0)) is True
    guide.set_path([], stamp_s=2.0)
    assert guide.replan(2.0, (0, 0, 0)) is False
    with pytest.raises(NoPathError):
        guide.heading(0.0, 0.0)


def test_bad_settings_and_poses_raise():
    with pytest.raises(NavigatorError):
        NavigatorConfig(cruise_speed_m_s=-1.0)
    with pytest.raises(NavigatorError):
        NavigatorConfig(turn_in_place_rad=0.2, resume_drive_rad=0.3)
    nav = Navigator(PathGuide())
    with pytest.raises(NavigatorError):
        nav.update(0.0, [math.nan, 0.0, 0.0])


def _bumped_navigator(config, contact_base, driven_m=1.0):
    """A navigator that drove `driven_m` along y = 0 and has just felt a wall across x = 0
    (contact at `contact_base`)."""
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(-1.5, 0.0)
    nav = Navigator(PlannerGuide(planner), config)
    robot = Kinematic(-contact_base[0], 0.0, 0.0)
    steps = int(round(driven_m / 0.025))
    nav.start(-0.1 * steps, (robot.pose[0] - driven_m, 0.0, 0.0))
    for k in range(steps + 1):  # odometry along the way driven (a kinematic replay)
        nav.update(-0.1 * (steps - k), (robot.pose[0] - driven_m + 0.025 * k, 0.0, 0.0))
    assert nav.state == "driving"
    assert nav.on_contact(contact_base, [-1.0, 0.0, 0.0], list(robot.pose), "left")
    return nav, robot


def test_backs_up_until_the_turning_circle_is_clear_of_the_wall_felt():
    config = NavigatorConfig(**ONE_SPEED, backup_distance_m=0.15, turn_clearance_m=0.4,
                             max_backup_distance_m=0.6)
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3])
    wall_x = robot.pose[0] + 0.19
    bump_x = robot.pose[0]
    outputs, _ = _run(nav, robot, 10.0, until=lambda: nav.state in ("driving", "turning"))
    assert "backing_up" in {o.state for o in outputs}
    assert nav.stats.inserted_contacts == 1
    # the fixed 0.15 m would have left the centre 0.34 m from the wall: it went on to 0.4 m
    assert bump_x - robot.pose[0] > 0.15 + 0.03
    assert wall_x - robot.pose[0] == pytest.approx(0.4, abs=0.03)
    assert nav.wall_clearance_m(robot.pose[0], robot.pose[1]) >= 0.4 - 1e-6


def test_backing_up_is_capped_and_clear_walls_need_no_extra():
    capped = NavigatorConfig(**ONE_SPEED, backup_distance_m=0.15, turn_clearance_m=1.5,
                             max_backup_distance_m=0.3)
    nav, robot = _bumped_navigator(capped, [0.19, 0.0, 0.3])
    start_x = robot.pose[0]
    _run(nav, robot, 15.0, until=lambda: nav.state in ("driving", "turning"))
    assert start_x - robot.pose[0] == pytest.approx(0.3, abs=0.03)
    plain = NavigatorConfig(**ONE_SPEED, backup_distance_m=0.15, turn_clearance_m=0.2)
    nav, robot = _bumped_navigator(plain, [0.19, 0.0, 0.3])
    start_x = robot.pose[0]
    _run(nav, robot, 15.0, until=lambda: nav.state in ("driving", "turning"))
    assert start_x - robot.pose[0] == pytest.approx(0.15, abs=0.03)


def _bumped_after_an_l(corner_poses):
    """A navigator that drove an L (up x = -0.6 from y = -0.6 in `corner_poses` steps of
    2.5 cm, then along y = 0 to x = -0.19) and bumped there; its robot and the path."""
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(-1.5, 0.0)
    config = NavigatorConfig(**ONE_SPEED, backup_distance_m=0.15, turn_clearance_m=1.0,
                             max_backup_distance_m=0.8)
    nav = Navigator(PlannerGuide(planner), config)
    corner = [(-0.6, -0.6 + 0.025 * k, math.pi / 2) for k in range(corner_poses)]
    along = [(-0.6 + 0.025 * k, 0.0, 0.0) for k in range(17)]
    t0 = -0.1 * (len(corner) + len(along))
    nav.start(t0, corner[0])
    for k, pose in enumerate(corner + along):
        nav.update(t0 + 0.1 * k, pose)
    robot = Kinematic(*along[-1])
    assert nav.on_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], list(robot.pose), "left")
    return nav, robot, corner + along


def test_backing_up_retraces_the_path_driven_and_ends_where_it_ends():
    nav, robot, path = _bumped_after_an_l(24)
    config = nav.config
    poses = []
    _run(nav, robot, 20.0, on_step=lambda t, r, n: poses.append(tuple(r.pose)),
         until=lambda: nav.state in ("driving", "turning"))
    driven = np.array([p[:2] for p in path])
    gaps = [np.hypot(*(driven - p[:2]).T).min() for p in poses]
    assert max(gaps) < 0.06  # the rear followed the L round its corner
    assert min(p[1] for p in poses) < -0.1  # and went down the first leg
    # reversing ended by the 0.8 m cap, short of the L's end
    assert math.hypot(poses[-1][0] + 0.19, poses[-1][1]) < 0.85
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3], driven_m=0.3)
    start_x = robot.pose[0]
    _run(nav, robot, 15.0, until=lambda: nav.state in ("driving", "turning"))
    assert start_x - robot.pose[0] == pytest.approx(0.3 - 0.1, abs=0.05)  # nothing known behind


def test_a_second_back_up_does_not_retrace_the_first_one():
    config = NavigatorConfig(**ONE_SPEED, backup_distance_m=0.15, turn_clearance_m=0.2,
                             max_backup_distance_m=0.35)
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3])
    _, t = _run(nav, robot, 10.0, until=lambda: nav.state in ("driving", "turning"))
    robot.move = lambda v, w, dt: None  # held: only the yaw below moves
    for k in range(1, 11):  # it turns 0.5 rad where the first back-up ended
        robot.pose[2] = 0.05 * k
        nav.update(t, robot.pose)
        t += 0.1
    del robot.move  # the class's unicycle again
    second_bump = list(robot.pose)
    assert nav.on_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], second_bump, "left")
    outputs, _ = _run(nav, robot, 10.0, t0=t, until=lambda: nav.state in ("driving", "turning"))
    backing = [o for o in outputs if o.state == "backing_up"]
    assert backing and all(o.linear_m_s < 0.0 for o in backing[10:])  # no turn in place
    # the rear went on along the way driven in (-x), not back along the first back-up (+x)
    assert robot.pose[0] < second_bump[0] - 0.1


def test_driving_held_where_no_end_effector_feels_it_is_a_bump():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(-1.5, 0.0)
    nav = Navigator(PlannerGuide(planner), NavigatorConfig(**ONE_SPEED, drive_stall_s=3.0))
    robot = Kinematic(-1.0, 0.0, 0.0)
    nav.start(0.0, robot.pose)
    _run(nav, robot, 2.0)
    assert nav.state == "driving" and nav.stats.bumps == 0
    robot.move = lambda v, w, dt: None  # the body against a post: the wheels get nowhere
    outputs, t = _run(nav, robot, 5.0, t0=2.0, until=lambda: nav.state == "bumped")
    assert nav.state == "bumped" and nav.stats.bumps == 1
    assert 3.0 <= len(outputs) * 0.02 <= 3.0 + 0.1
    assert "no end-effector" in nav.message
    outputs, _ = _run(nav, robot, 5.0, t0=t, until=lambda: nav.state == "backing_up")
    assert nav.state == "backing_up"  # and it backs off as after any bump


class _StraightOn:
    """A guide heading +x everywhere, keeping what is inserted."""

    def __init__(self):
        self.inserted = []

    def heading(self, x_m, y_m):
        return 0.0

    def insert(self, contacts):
        self.inserted.append(list(contacts))
        return len(contacts)

    def replan(self, now_s, pose):
        return True

    def at_goal(self, x_m, y_m):
        return False


@pytest.mark.parametrize("left_change_n", [0.0, 0.3, 1.1])
def test_a_stall_goes_to_the_end_effector_whose_force_changed(left_change_n):
    """Held by a wall at the left sphere that its joint friction carries: the left arm's
    sensed force (resting at 1.85 N from its yield bias) changes by `left_change_n` along -y,
    under the contact threshold. With stall_attribution_n 0.5 N a change of 1.1 N puts the
    stall there, its normal along the change; smaller changes put it ahead of the centre."""
    guide = _StraightOn()
    nav = Navigator(guide, NavigatorConfig(**ONE_SPEED, drive_stall_s=1.5,
                                           stall_attribution_n=0.5))
    robot = Kinematic(0.0, 0.0, 0.0)
    free_move = robot.move
    centre = {"left": np.array([0.145, 0.187, 0.32]), "right": np.array([0.145, -0.187, 0.32])}

    def held_at_wall(v, w, dt):
        free_move(v, w, dt)
        robot.pose[0] = min(robot.pose[0], 0.3)

    def sense(t, robot, nav):
        held = robot.pose[0] >= 0.3
        nav.on_sensed_force("left", t, [-1.85, -0.2 - (left_change_n if held else 0.0), 0.0],
                            centre["left"])
        nav.on_sensed_force("right", t, [0.1, 0.05, 0.0], centre["right"])
    robot.move = held_at_wall
    nav.start(0.0, robot.pose)
    _run(nav, robot, 20.0, on_step=sense, until=lambda: len(guide.inserted) == 1)
    assert nav.stats.bumps == 1 and len(guide.inserted) == 1
    (contact,) = guide.inserted[0]
    assert contact is nav.stall_contact
    if left_change_n >= 0.5:
        assert contact.arm == "left"
        np.testing.assert_allclose(contact.normal_base, [0.0, -1.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(contact.point_base_m, centre["left"] + [0.0, 0.04, 0.0])
    else:
        assert contact.arm == "body"
        np.testing.assert_allclose(contact.point_base_m, [0.15, 0.0, 0.0])


def test_sensed_force_must_be_finite_3_vectors():
    nav = Navigator(_StraightOn(), NavigatorConfig(stall_attribution_n=0.5))
    with pytest.raises(NavigatorError):
        nav.on_sensed_force("left", 0.0, [np.nan, 0.0, 0.0], [0.1, 0.2, 0.3])
    with pytest.raises(NavigatorError):
        nav.on_sensed_force("left", 0.0, [1.0, 0.0], [0.1, 0.2, 0.3])


def _rolling_back(robot, speed_m_s=0.02):
    """The body held by an obstacle ahead, its axle rolling backward at `speed_m_s` whatever
    is commanded (a balancing base pitching onto the obstacle)."""
    def move(v, w, dt):
        robot.pose[0] -= speed_m_s * math.cos(robot.pose[2]) * dt
        robot.pose[1] -= speed_m_s * math.sin(robot.pose[2]) * dt
    robot.move = move


@pytest.mark.parametrize("along_heading", [False, True])
def test_rolling_back_while_driving_is_a_stall_only_along_the_heading(along_heading):
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(-1.5, 0.0)
    nav = Navigator(PlannerGuide(planner), NavigatorConfig(
        **ONE_SPEED, drive_stall_s=1.5, progress_along_heading=along_heading))
    robot = Kinematic(-1.0, 0.0, 0.0)
    nav.start(0.0, robot.pose)
    _run(nav, robot, 2.0)
    assert nav.state == "driving" and nav.stats.bumps == 0
    _rolling_back(robot)  # 3 cm per 1.5 s the wrong way: "moved" 1 cm, but never forward
    outputs, _ = _run(nav, robot, 5.0, t0=2.0, until=lambda: nav.state == "bumped")
    if along_heading:
        assert nav.state == "bumped" and "no end-effector" in nav.message
        assert 1.5 <= len(outputs) * 0.02 <= 1.5 + 0.1
    else:
        assert nav.state == "driving" and nav.stats.bumps == 0


@pytest.mark.parametrize("along_heading", [False, True])
def test_rolling_forward_while_reversing_is_no_distance_reversed(along_heading):
    config = NavigatorConfig(**ONE_SPEED, backup_stall_s=2.0, backup_distance_m=0.05,
                             turn_clearance_m=0.0, progress_along_heading=along_heading)
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3])
    _rolling_back(robot, -0.03)  # the rear on a wall: the axle rolls forward
    states = []
    t = 0.0
    for _ in range(int(10.0 / 0.02)):
        out = nav.update(t, robot.pose)
        states.append((t, out.state))
        robot.move(out.linear_m_s, out.angular_rad_s, 0.02)
        t += 0.02
        if out.state in ("driving", "turning", "no_path"):
            break
    backing = [t for t, state in states if state == "backing_up"]
    assert backing and nav.state in ("driving", "turning")
    if along_heading:  # blocked behind: it ends at the stall time, having gained nothing
        assert 2.0 - 0.05 <= backing[-1] - backing[0] <= 2.0 + 0.1
    else:  # 5 cm "reversed" (forward) well before the stall time
        assert backing[-1] - backing[0] < 2.0


def test_approach_speed_near_walls_felt_before():
    config = NavigatorConfig(cruise_speed_m_s=0.2, explore_speed_m_s=0.2,
                             approach_speed_m_s=0.08, approach_distance_m=0.6)
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3])
    wall_x = robot.pose[0] + 0.19
    assert nav.wall_clearance_m(wall_x, 0.1) == pytest.approx(0.0, abs=1e-9)
    assert nav.wall_clearance_m(wall_x, 0.35) == pytest.approx(0.1, abs=1e-9)  # patch 0.25
    samples = []

    def record(t, robot, nav):
        samples.append((nav.state, nav.wall_clearance_m(robot.pose[0], robot.pose[1])))

    outputs, _ = _run(nav, robot, 60.0, on_step=record)
    assert nav.state == "arrived"
    driving = [(o.linear_m_s, clear) for o, (state, clear) in zip(outputs, samples)
               if o.state == "driving"]
    near = [v for v, clear in driving if clear < 0.5]  # well inside: the ramp has caught up
    far = [v for v, clear in driving if clear > 0.8]
    assert near and max(near) <= 0.08 + 1e-9
    assert far and max(far) == pytest.approx(0.2, abs=1e-6)
    assert NavigatorConfig().approach_speed_m_s == NavigatorConfig().cruise_speed_m_s


def test_cruise_speed_only_where_the_way_ahead_was_driven_before():
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.0)])
    planner.set_start(0.0, 0.0)
    nav = Navigator(PlannerGuide(planner), NavigatorConfig(cruise_speed_m_s=0.2,
                                                           explore_speed_m_s=0.05))
    nav.start(0.0, (0.0, 0.0, 0.0))
    for k in range(41):  # odometry along y = 0 from x = 0 to 1 m
        nav.update(0.1 * k, (0.025 * k, 0.0, 0.0))
    assert nav.driven_ahead(0.2, 0.0, 0.0)  # along the strip, either way
    assert nav.driven_ahead(0.8, 0.05, math.pi)
    assert not nav.driven_ahead(0.7, 0.0, 0.0)  # the last 0.1 m ahead is new
    assert not nav.driven_ahead(0.5, 0.0, math.pi / 2)  # across it
    assert not nav.driven_ahead(0.2, 0.2, 0.0)  # beside it
    # Driving back along it is at cruise speed; beyond x = 1 at the explore speed.
    robot = Kinematic(0.1, 0.0, 0.0)
    nav = Navigator(PlannerGuide(planner), nav.config)
    nav.start(0.0, robot.pose)
    nav._driven = [(0.05 * k, 0.0) for k in range(25)]  # driven before: x 0 to 1.2 m
    outputs, _ = _run(nav, robot, 60.0)

    assert nav.state == "arrived"
    along = [o.linear_m_s for o in outputs[:40] if o.state == "driving"]
    assert max(along) == pytest.approx(0.2, abs=1e-6)
    late = [o.linear_m_s for o in outputs[-40:] if o.state == "driving"]
    assert max(late) == pytest.approx(0.05, abs=1e-6)


def test_backing_up_blocked_behind_ends_after_the_stall_time():
    config = NavigatorConfig(**ONE_SPEED, backup_stall_s=2.0)
    nav, robot = _bumped_navigator(config, [0.19, 0.0, 0.3])
    blocked = Kinematic(*robot.pose)
    blocked.move = lambda v, w, dt: None  # something behind: it cannot reverse
    states = []
    t = 0.0
    for _ in range(int(10.0 / 0.02)):
        out = nav.update(t, blocked.pose)
        states.append((t, out.state))
        t += 0.02
        if out.state in ("driving", "turning", "no_path"):
            break
    backing = [t for t, state in states if state == "backing_up"]
    assert backing and nav.state in ("driving", "turning")
    assert 2.0 - 0.05 <= backing[-1] - backing[0] <= 2.0 + 0.1
    assert nav.stats.inserted_contacts == 1


def test_reversing_straight_when_the_backup_turn_gain_is_zero():
    nav, robot = _bumped_navigator(NavigatorConfig(**ONE_SPEED, backup_turn_gain_per_s=0.0),
                                   [0.19, 0.1, 0.3])
    robot.pose[2] = 0.6  # not facing downhill: with a gain it would turn while reversing
    outputs, _ = _run(nav, robot, 10.0, until=lambda: nav.state in ("driving", "turning"))
    backing = [o for o in outputs if o.state == "backing_up"]
    assert backing and all(abs(o.angular_rad_s) < 1e-9 for o in backing)


def test_reversing_round_a_corner_turns_in_place_not_while_reversing_fast():
    nav, robot, _ = _bumped_after_an_l(25)  # with a turn in place at its corner
    config = nav.config
    outputs, _ = _run(nav, robot, 30.0, until=lambda: nav.state in ("driving", "turning"))
    backing = [o for o in outputs if o.state == "backing_up"]
    # reversing at (nearly) full speed, not in a ramp between reversing and turning in place
    reversing = [o for o in backing if o.linear_m_s < -0.9 * config.backup_speed_m_s]
    assert reversing and max(abs(o.angular_rad_s) for o in reversing) <= (
        config.backup_max_turn_rate_rad_s + 0.05)
    in_place = [o for o in backing if abs(o.linear_m_s) < 1e-6
                and abs(o.angular_rad_s) == pytest.approx(config.turn_in_place_rate_rad_s)]
    assert in_place  # it stopped and turned at the corner
    assert robot.pose[1] < -0.1  # and reversed down the first leg after it


def test_backup_turn_rate_limit_is_validated():
    with pytest.raises(NavigatorError):
        NavigatorConfig(backup_max_turn_rate_rad_s=-0.1)


def test_turn_rate_where_the_way_is_new_is_capped_at_the_explore_rate():
    """Driving where nothing was driven ahead, a heading error below the turn-in-place angle
    turns at most `explore_turn_rate_rad_s` (0.15 rad/s here: an end-effector 0.24 m from
    the centre then meets a wall at ~0.08 m/s, not ~0.12 m/s as at the default 0.3 rad/s)."""
    planner = HarmonicPlanner()
    planner.set_goals([(1.5, 0.0)])
    planner.set_start(0.0, 0.0)
    c = NavigatorConfig(explore_turn_rate_rad_s=0.15)
    nav = Navigator(PlannerGuide(planner), c)
    robot = Kinematic(yaw=0.5)  # 0.5 rad off: gain x error 0.75 rad/s, but no turn in place
    nav.start(0.0, robot.pose)
    outputs, _ = _run(nav, robot, 15.0)
    driving = [abs(o.angular_rad_s) for o in outputs if o.state == "driving"]
    assert all(o.state == "driving" for o in outputs)
    assert max(driving) == pytest.approx(c.explore_turn_rate_rad_s, abs=1e-6)


def test_curve_where_the_way_is_new_is_no_tighter_than_the_explore_radius():
    """With `explore_min_turn_radius_m`, driving where the way is new turns at most
    speed / radius (0.045 m/s on a 1.5 m curve: 0.03 rad/s), however large the error below
    the turn-in-place angle; without it the same error turns 10x faster (0.3 rad/s)."""
    def turn_rates(radius_m):
        planner = HarmonicPlanner()
        planner.set_goals([(1.5, 0.0)])
        planner.set_start(0.0, 0.0)
        c = NavigatorConfig(explore_min_turn_radius_m=radius_m)
        nav = Navigator(PlannerGuide(planner), c)
        robot = Kinematic(yaw=0.5)
        nav.start(0.0, robot.pose)
        outputs, _ = _run(nav, robot, 5.0)
        assert all(o.state == "driving" and o.exploring for o in outputs[1:])
        return c, [abs(o.angular_rad_s) for o in outputs]

    c, bounded = turn_rates(1.5)
    assert max(bounded) == pytest.approx(c.explore_speed_m_s / 1.5, rel=1e-6)
    _, free = turn_rates(0.0)
    assert max(free) == pytest.approx(c.explore_turn_rate_rad_s, abs=1e-6)


class _FixedHeading:
    """A guide that always points the same way (a streamline bending to one side)."""

    def __init__(self, heading_rad):
        self.heading_rad = heading_rad

    def heading(self, x_m, y_m):
        return self.heading_rad

    def insert(self, contacts):
        return len(contacts)

    def replan(self, now_s, pose):
        return True

    def at_goal(self, x_m, y_m):
        return False


class _GoalBehind(_FixedHeading):
    """A guide whose goal lies straight behind the robot's start, the heading it gives
    wobbling +-0.05 rad about 180 deg every 0.2 s (odometry noise), so the sign of the
    heading error flips until the robot has turned."""

    def __init__(self):
        super().__init__(math.pi)
        self.calls = 0

    def heading(self, x_m, y_m):
        self.calls += 1
        return self.heading_rad + (0.05 if (self.calls // 10) % 2 else -0.05)


@pytest.mark.parametrize("commit_rad, turns", [(1.6, True), (0.0, True), (math.pi, False)])
def test_turning_in_place_keeps_its_direction_while_the_goal_is_behind(commit_rad, turns):
    """With the commitment the robot turns one way round (its yaw grows steadily to face the
    goal); without it (`turn_commit_rad` pi: every error is below it) and without the turn
    stall rule the flipping error reverses the turn every 0.2 s and it stays facing away."""
    nav = Navigator(_GoalBehind(), NavigatorConfig(turn_commit_rad=commit_rad, turn_stall_s=0.0))
    robot = Kinematic(yaw=0.0)
    nav.start(0.0, robot.pose)
    outputs, _ = _run(nav, robot, 15.0)
    turned = abs(math.remainder(robot.pose[2], 2 * math.pi))
    if turns:
        assert turned > math.pi - 0.3
        assert nav.state == "driving"
        rates = [o.angular_rad_s for o in outputs if o.state == "turning"]
        assert all(r * rates[-1] >= 0 for r in rates)  # never reversed
    else:
        assert turned < 0.3
        assert all(o.state == "turning" for o in outputs)



def test_a_turn_flipping_about_the_goal_behind_is_a_turn_stall_and_then_goes_one_way():
    """The livelock above with the turn stall rule on (the default): 3 s without 0.05 rad
    of yaw gained, then one way round to face the goal."""
    nav = Navigator(_GoalBehind(), NavigatorConfig())
    robot = Kinematic(yaw=0.0)
    nav.start(0.0, robot.pose)
    _run(nav, robot, 20.0)
    assert nav.stats.turn_stalls == 1
    assert abs(math.remainder(robot.pose[2], 2 * math.pi)) > math.pi - 0.3
    assert nav.state == "driving"


class _FixedHeading(_GoalBehind):
    def __init__(self, heading_rad):
        super().__init__()
        self.heading_rad = heading_rad

    def heading(self, x_m, y_m):
        return self.heading_rad


def _turn_blocked(robot, blocked_sign):
    """Turning toward `blocked_sign` (+1 left, -1 right, 0 both) gets nowhere: an arm
    resting on a wall on that side."""
    def move(v, w, dt):
        Kinematic.move(robot, v, 0.0 if blocked_sign == 0 or w * blocked_sign > 0 else w, dt)
    robot.move = move


def test_a_turn_blocked_one_way_turns_the_other_way_round():
    config = NavigatorConfig(turn_stall_s=3.0)
    nav = Navigator(_FixedHeading(2.0), config)  # 2 rad to the left
    robot = Kinematic(yaw=0.0)
    _turn_blocked(robot, +1)
    nav.start(0.0, robot.pose)
    outputs, _ = _run(nav, robot, 40.0,
                      until=lambda: nav.state == "driving" and nav.stats.turn_stalls)
    assert nav.stats.turn_stalls == 1 and nav.state == "driving"
    rates = [o.angular_rad_s for o in outputs if o.state == "turning"]
    turning = [r for r in rates if r != 0.0]
    assert turning[0] > 0 and turning[-1] < 0  # began left, ended turning right
    assert abs(math.remainder(robot.pose[2] - 2.0, 2 * math.pi)) < config.resume_drive_rad + 0.05
    # the stall came after turn_stall_s of turning left (with the ramp up), not before
    first_right = next(i for i, r in enumerate(rates) if r < 0)
    assert 3.0 <= first_right * 0.02 <= 3.0 + 0.2


def test_a_turn_blocked_both_ways_backs_up_and_replans():
    guide = _FixedHeading(0.0)
    nav = Navigator(guide, NavigatorConfig(turn_stall_s=3.0))
    robot = Kinematic(yaw=0.0)
    nav.start(0.0, robot.pose)
    _, t = _run(nav, robot, 5.0)  # 0.6 m driven: known clear behind
    guide.heading_rad = 2.0
    _turn_blocked(robot, 0)
    x_turned = robot.pose[0]
    states = []
    _run(nav, robot, 30.0, t0=t, on_step=lambda t, r, n: states.append(n.state),
         until=lambda: nav.stats.replans >= 2)
    assert nav.stats.turn_stalls == 2 and nav.stats.bumps == 0
    assert states.index("bumped") * 0.02 == pytest.approx(6.0, abs=0.3)
    assert "backing_up" in states and nav.state == "driving"  # re-planned, on again
    assert robot.pose[0] < x_turned - 0.1  # reversed along the path driven


def test_a_back_up_whose_turn_in_place_is_blocked_at_once_reverses_straight():
    """A turn blocked both ways where the path driven ended in a turn in place: retracing it
    would turn in place again, blocked too (a wheel against a wall end beside it turned for
    636 s so in a maze, the back-up ending where it began each time); the back-up reverses
    straight instead, backup_distance_m, and re-plans from there."""
    guide = _FixedHeading(0.0)
    config = NavigatorConfig(turn_stall_s=3.0)
    nav = Navigator(guide, config)
    robot = Kinematic(yaw=0.0)
    nav.start(0.0, robot.pose)
    _, t = _run(nav, robot, 5.0)  # east
    guide.heading_rad = math.pi / 2
    _, t = _run(nav, robot, 15.0, t0=t, until=lambda: nav.state == "driving" and abs(
        robot.pose[2] - math.pi / 2) < config.resume_drive_rad)  # turned north in place
    guide.heading_rad = math.pi / 2 + 2.0
    _turn_blocked(robot, 0)
    turned = tuple(robot.pose)
    rows = []
    _run(nav, robot, 40.0, t0=t, on_step=lambda t, r, n: rows.append((n.state, r.pose)),
         until=lambda: nav.stats.replans >= 2)  # the start's, then the back-up's
    states = [state for state, _ in rows]
    assert "backing_up" in states and nav.stats.turn_stalls == 3  # both ways, then the rear's
    backed = [pose for state, pose in rows if state == "backing_up"][-1]
    yaw = turned[2]
    back = -((backed[0] - turned[0]) * math.cos(yaw) + (backed[1] - turned[1]) * math.sin(yaw))
    side = -(backed[0] - turned[0]) * math.sin(yaw) + (backed[1] - turned[1]) * math.cos(yaw)
    assert back > config.backup_distance_m - 0.01 and abs(side) < 0.005  # straight back


def test_a_blocked_turn_in_place_while_backing_up_ends_the_back_up():
    nav, robot, _ = _bumped_after_an_l(25)  # reversing round its corner turns in place
    blocked = {"on": False}

    def move(v, w, dt):
        if abs(v) < 1e-9 and abs(w) > 0:
            blocked["on"] = True  # the first turn in place: blocked from here on
        if not blocked["on"]:
            Kinematic.move(robot, v, w, dt)
    robot.move = move
    states = []
    _run(nav, robot, 30.0, on_step=lambda t, r, n: states.append(n.state),
         until=lambda: nav.state in ("driving", "turning"))
    assert blocked["on"] and nav.stats.turn_stalls == 1
    assert nav.state in ("driving", "turning")
    assert nav.stats.inserted_contacts >= 1



class _FieldPlanner:
    """A planner stand-in that serves one fixed potential field."""

    def __init__(self, field):
        self._field = field
        self.geometry = field.geometry

    def field(self):
        return self._field


def _valley_field():
    """log phi falling 3 per cell away from column 5 (x = 0.55 m) and rising 0.3 per row:
    a narrow valley along +y on a cell-centre line, where the bilinear patches meet."""
    geometry = GridGeometry(1.0, 1.0, 0.1, 0.0, 0.0)
    rows, cols = np.mgrid[0:10, 0:10]
    log_phi = -3.0 * np.abs(cols - 5) + 0.3 * rows - 10.0
    potential = LogPotential(log_phi, np.ones((10, 10), bool), 1, 100)
    return PotentialField(geometry, potential, np.full((10, 10), FREE))


@pytest.mark.parametrize("offset_m", [-0.003, -0.0005, 0.0005, 0.003])
def test_heading_on_a_valley_floor_runs_along_the_valley(offset_m):
    field = _valley_field()
    x, y = 0.55 + offset_m, 0.5
    raw = math.degrees(field.descent_direction(x, y).heading_rad)
    assert abs(abs(raw) - 90.0) > 60.0  # the bilinear gradient points across the valley
    heading = math.degrees(PlannerGuide(_FieldPlanner(field)).heading(x, y))
    assert heading == pytest.approx(90.0, abs=15.0)


def test_heading_off_the_valley_floor_still_leads_into_it():
    guide = PlannerGuide(_FieldPlanner(_valley_field()))
    assert math.cos(guide.heading(0.32, 0.5)) > 0.5  # west of the floor: eastwards
    assert math.cos(guide.heading(0.78, 0.5)) < -0.5  # east of it: westwards


def test_heading_is_continuous_across_cell_centre_and_edge_lines():
    """Either side of every line where the bilinear patches meet (cell centres) or the
    central differences change cells (cell edges), 0.2 mm apart, in a room with a wall,
    around the start cell too."""
    planner = HarmonicPlanner()
    planner.set_goals([(2.0, 0.5)])
    planner.set_start(-1.5, 0.0)
    planner.insert_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], (0.0, 0.0, 0.0))
    field = planner.field()
    guide = PlannerGuide(planner)
    g = field.geometry
    rng = np.random.default_rng(3)
    jumps = []
    for _ in range(300):
        k = int(rng.integers(3, g.nx - 3))
        line = g.origin_x_m + (k + rng.choice([0.0, 0.5])) * g.resolution_m
        y = float(rng.uniform(-2.0, 2.0))
        if not (field.reachable_from(line, y) and np.isfinite(field.log_phi_at(line, y))):
            continue
        a, b = guide.heading(line - 1e-4, y), guide.heading(line + 1e-4, y)
        jumps.append(abs(math.degrees(math.remainder(a - b, 2 * math.pi))))
    assert len(jumps) > 150
    assert max(jumps) < 5.0


def test_a_bump_on_the_border_corrects_drifted_odometry_and_the_goal_is_reached():
    """Odometry 0.25 m off in x; the goal 0.275 m from the x_min border's face. Driving there by
    odometry the left sphere meets the border; the localizer takes the 0.25 m out, the path
    comes back in the odom frame, and the true robot ends at the goal."""
    from ubot5_planner.border_localizer import BorderLocalizer

    planner = HarmonicPlanner()  # 5 m x 5 m from (-2.5, -2.5); the x_min face at -2.475 m
    goal = (-2.2, 0.0)
    planner.set_goals([goal])
    planner.set_start(0.0, 0.0)
    localizer = BorderLocalizer(planner.geometry)
    guide = PlannerGuide(planner, localizer=localizer)
    nav = Navigator(guide, NavigatorConfig(**ONE_SPEED))
    robot = Kinematic(yaw=math.pi)
    drift = np.array([0.25, 0.0])

    def odometry():
        return [robot.pose[0] + drift[0], robot.pose[1] + drift[1], robot.pose[2]]

    contacts = []

    def border(t, robot, nav):
        ee_x = robot.pose[0] + 0.19 * math.cos(robot.pose[2])
        if ee_x <= -2.475 and not contacts:
            robot.pose[0] = -2.475 - 0.19 * math.cos(robot.pose[2])  # held by the wall
            contacts.append(t)
            nav.on_contact([0.19, 0.0, 0.3], [-1.0, 0.0, 0.0], odometry(), "left")

    class Drifting:  # the navigator sees the odometry, the wall the true pose
        pose = property(lambda self: odometry())

        def move(self, v, w, dt):
            robot.move(v, w, dt)

    nav.start(0.0, odometry())
    _run(nav, Drifting(), 120.0, on_step=lambda t, _, n: border(t, robot, n))
    assert contacts, ("the sphere never met the border", nav.state, robot.pose)
    assert [c.border for c in localizer.corrections] == ["x_min"]
    assert localizer.offset_m[0] == pytest.approx(-0.25, abs=0.01)
    assert nav.state == "arrived"
    assert math.hypot(robot.pose[0] - goal[0], robot.pose[1] - goal[1]) < 0.2
    np.testing.assert_allclose(guide.pose_in_map(odometry())[:2], robot.pose[:2], atol=0.01)
    assert guide.path_m.size == 0 or np.linalg.norm(guide.path_m[0] - odometry()[:2]) < 0.2


SPHERE_CENTRE_M = {1.0: [0.22, 0.19, 0.32], -1.0: [0.22, -0.19, 0.32]}  # left, right


def _side_touch_run(side, heading_error_rad, force_n, touch_force_n=2.5, seconds=16.0):
    """Exploring with the streamline `heading_error_rad` toward `side` (+1 left, -1 right),
    the sphere on that side sensing `force_n` (x, y) [N] in the base frame for 0.5 s from
    1 s: (turn rate [rad/s], state, exploring) at each cycle, and the navigator."""
    nav = Navigator(_FixedHeading(side * heading_error_rad),
                    NavigatorConfig(side_touch_force_n=touch_force_n, side_touch_clear_m=0.45))
    robot = Kinematic()
    nav.start(0.0, robot.pose)

    def sense(t, robot, nav):
        if 1.0 <= t < 1.5:
            nav.on_sensed_force("arm", t, [force_n[0], force_n[1], 0.0], SPHERE_CENTRE_M[side])

    outputs, _ = _run(nav, robot, seconds, on_step=sense)
    return [(o.angular_rad_s, o.state, o.exploring) for o in outputs], nav


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_sphere_pressed_from_outside_holds_turns_toward_that_side_for_the_clearance(side):
    """Driving where the way is new, the streamline bending 0.3 rad toward one side: it turns
    that way until the sphere on that side is pressed inward (3 N toward the centre line,
    0.5 N along x), then drives straight for 0.45 m (10 s at 0.045 m/s), then turns again."""
    cycles, nav = _side_touch_run(side, 0.3, (0.5, -side * 3.0))
    rates = [w for w, _, _ in cycles]
    dt = 0.02
    assert all(state == "driving" for _, state, _ in cycles[1:])
    assert rates[40] * side > 0  # 0.8 s: turning toward that side
    held = rates[int(2.0 / dt):int(10.5 / dt)]
    assert max(abs(w) for w in held) == 0.0  # after the ramp down: straight
    assert rates[int(12.5 / dt)] * side > 0  # 0.45 m later it turns that way again
    assert nav.stats.side_touches == 1


@pytest.mark.parametrize("force_n, why", [
    ((-4.0, 3.0), "mostly along x: a wall ahead, for the contact detector"),
    ((0.3, -3.0), "pushing the sphere outward (the sweep's lag coming in)"),
    ((0.3, 2.0), "under side_touch_force_n"),
])
def test_forces_that_are_no_side_touch_leave_the_turns_free(force_n, why):
    """The right side (-1): the force's y part toward the centre line is +y there."""
    cycles, nav = _side_touch_run(-1.0, 0.3, force_n)
    rates = [w for w, _, _ in cycles]
    assert all(w < 0 for w in rates[int(2.0 / 0.02):int(10.5 / 0.02)]), why
    assert nav.stats.side_touches == 0


def test_no_side_guard_when_off():
    cycles, nav = _side_touch_run(-1.0, 0.3, (0.5, 3.0), touch_force_n=0.0)
    assert all(w < 0 for w, _, _ in cycles[int(2.0 / 0.02):])
    assert nav.stats.side_touches == 0


def test_a_side_guard_drives_on_instead_of_turning_in_place_toward_that_side():
    """The streamline 1.2 rad to the right (beyond turn_in_place_rad 0.7): touched on the
    right before the error grew, it drives straight on for 0.45 m rather than turn in place
    to the right; then it turns in place."""
    nav = Navigator(_FixedHeading(-0.3), NavigatorConfig(side_touch_force_n=2.5))
    robot = Kinematic()
    nav.start(0.0, robot.pose)
    _run(nav, robot, 1.0)
    nav.on_sensed_force("right", 1.0, [0.5, 3.0, 0.0], SPHERE_CENTRE_M[-1.0])
    nav.guide.heading_rad = robot.pose[2] - 1.2
    outputs, _ = _run(nav, robot, 9.0, t0=1.0)
    assert all(o.state == "driving" and o.angular_rad_s == pytest.approx(0.0, abs=1e-9)
               for o in outputs[50:])
    outputs, _ = _run(nav, robot, 3.0, t0=10.0)
    assert outputs[-1].state == "turning" and outputs[-1].angular_rad_s < 0


def test_a_side_guard_needs_a_clearance():
    with pytest.raises(NavigatorError):
        NavigatorConfig(side_touch_force_n=2.5, side_touch_clear_m=0.0)


def _side_push_while_sliding(slide_window_s, slide_y_m_s, force_n):
    """The left sphere sensing `force_n` (x, y) [N] from 1 s to 1.6 s while its centre moves
    sideways at `slide_y_m_s` [m/s], the streamline 0.3 rad to the left: the navigator."""
    nav = Navigator(_FixedHeading(0.3), NavigatorConfig(
        side_touch_force_n=2.5, side_touch_slide_window_s=slide_window_s))
    robot = Kinematic()
    nav.start(0.0, robot.pose)

    def sense(t, robot, nav):
        centre = np.array(SPHERE_CENTRE_M[1.0]) + [0.0, slide_y_m_s * (t - 0.5), 0.0]
        touching = 1.0 <= t < 1.6
        nav.on_sensed_force("left", t, [*force_n, 0.0] if touching else [0.0, 0.0, 0.0],
                            centre)

    _run(nav, robot, 4.0, on_step=sense)
    return nav


def test_friction_of_a_sphere_swept_outward_along_a_wall_ahead_is_no_side_push():
    """A wall ahead (2.6 N along -x) and the friction of the sphere sliding outward along it
    at 0.04 m/s (3.0 N toward the centre line, mu 1.15 with the lag): read across the slide
    the force has no inward part, so no guard; the same force as sensed begins one."""
    nav = _side_push_while_sliding(0.5, 0.04, (-2.6, -3.0))
    assert nav.stats.side_touches == 0 and nav.stats.side_slides == 1
    nav = _side_push_while_sliding(0.0, 0.04, (-2.6, -3.0))
    assert nav.stats.side_touches == 1 and nav.stats.side_slides == 0


@pytest.mark.parametrize("slide_y_m_s, why", [
    (0.0, "held where it is: a wall end beside the sphere"),
    (0.04, "pushing outward into what presses it inward: no slide along it"),
])
def test_a_side_push_on_a_sphere_that_does_not_slide_along_it_still_guards(slide_y_m_s, why):
    nav = _side_push_while_sliding(0.5, slide_y_m_s, (0.5, -3.0))
    assert nav.stats.side_touches == 1, why
    assert nav.stats.side_slides == 0
