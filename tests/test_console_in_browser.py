"""The operator console end to end: the simulator, the console node started by
scripts/console.sh, and the page in headless Chromium (Debian's /usr/bin/chromium, driven by
Playwright). The grid renders, a click places a goal that appears on planner/goals, bad and
missing data show as such, Run makes the robot move, and a screenshot is saved.

The planner and navigator are the issue-6 nodes; the simulator runs in its drive mode (free
on its wheels). A test-side action server stands in for the grasp server (issue 7).
"""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path

import pytest
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import PoseArray, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic", "--disable-extensions"]
SCREENSHOTS = ROOT / "results" / "console"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
_URL = re.compile(r"operator console at (http://\S+/)")


def _browser_missing_reason() -> str:
    if not CHROMIUM.exists():
        return ("no /usr/bin/chromium: scripts/setup.sh installs Debian's chromium and "
                "chromium-driver when run as root, or: sudo apt-get install chromium "
                "chromium-driver")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (requirements.txt; re-run scripts/setup.sh)"
    return ""


@pytest.fixture(scope="module")
def browser():
    reason = _browser_missing_reason()
    if reason:
        if os.environ.get("CI"):
            pytest.fail(f"the console's browser test cannot run in CI: {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                      args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


def _start_node(package: str, executable: str, *ros_args: str) -> NodeProcess:
    from ament_index_python.packages import get_package_share_directory

    params = Path(get_package_share_directory(package)) / "config" / f"{executable}.yaml"
    args = ["--ros-args", "--params-file", str(params)] if params.exists() else []
    if ros_args:
        args = (args or ["--ros-args"]) + list(ros_args)
    return NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", package, executable, *args,
                       log_name=executable)


@pytest.fixture(scope="module")
def sim(probe):
    """The simulator (scripts/sim.sh, seed 0), free on its wheels (drive mode), for Run."""
    from sensor_msgs.msg import JointState

    proc = NodeProcess(ROOT / "scripts" / "sim.sh", "-p", "seed:=0", "-p", "mode:=drive",
                       log_name="sim")
    probe.subscribe(JointState, "/joint_states")
    try:
        probe.wait_for("/joint_states", count=10, timeout_s=30.0)
    except AssertionError:
        proc.stop()
        raise AssertionError("simulator did not publish /joint_states:\n" + proc.output()) \
            from None
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def planner(probe, sim):
    """The issue-6 planner node with its configuration (75 x 75 cells over 5 m x 5 m), and
    its navigator (no compliance controller here: the arms hold the bumper posture)."""
    procs = [_start_node("ubot5_planner", "planner_node"),
             _start_node("ubot5_planner", "navigator_node", "-p", "use_compliance:=false")]
    yield procs[0]
    for proc in procs:
        proc.stop()


@pytest.fixture(scope="module")
def console(sim, planner):
    proc = NodeProcess(ROOT / "scripts" / "console.sh", "-p", "port:=0",
                       "-p", "update_rate_hz:=20.0", log_name="console")
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        match = _URL.search(proc.output())
        if match or not proc.alive():
            break
        time.sleep(0.1)
    if not match:
        proc.stop()
        raise AssertionError("the console printed no URL:\n" + proc.output())
    yield proc, match.group(1)
    proc.stop()


@pytest.fixture(scope="module")
def page(browser, console):
    proc, url = console
    page = browser.new_page(viewport={"width": 1600, "height": 1300})
    errors = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(url)
    page.wait_for_function("() => window.ubot5Console && window.ubot5Console.connected",
                           timeout=30_000)
    yield page
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "console_e2e.png"), full_page=True)
    page.close()
    assert not errors, f"errors in the page: {errors}\nconsole log:\n{proc.output()[-3000:]}"


def _pixel(page, canvas_id: str, x_m: float, y_m: float) -> list[int]:
    """RGBA of the canvas pixel at a grid-frame point [m]."""
    return page.evaluate(
        """([id, x, y]) => {
            const c = document.getElementById(id);
            const [px, py] = window.ubot5Console.canvasPoint(x, y);
            const d = window.devicePixelRatio || 1;
            return Array.from(c.getContext('2d').getImageData(Math.round(px * d),
                                                              Math.round(py * d), 1, 1).data);
        }""", [canvas_id, x_m, y_m])


COLORS = {0: [255, 255, 255], 100: [0, 0, 0], 70: [139, 69, 19]}  # Figure 5.3


def _cells_to_check(grid, avoid_m: list[tuple[float, float]], path_xy) -> dict:
    """One cell centre per occupancy class present (free, known, sensed), away from what is
    drawn on top (start, goals, robot, streamline)."""
    import numpy as np

    cells = np.asarray(grid.data).reshape(grid.info.height, grid.info.width)
    res = grid.info.resolution
    ox, oy = grid.info.origin.position.x, grid.info.origin.position.y
    path = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    chosen = {}
    for value in COLORS:
        rows, cols = np.nonzero(cells == value)
        for row, col in zip(rows[::7], cols[::7]):
            x, y = ox + (col + 0.5) * res, oy + (row + 0.5) * res
            clear = all(math.dist((x, y), a) > 0.45 for a in avoid_m)
            if clear and (not len(path) or np.min(np.hypot(*(path - (x, y)).T)) > 0.15):
                chosen[value] = (x, y)
                break
    return chosen


def test_grid_renders(page, probe, planner):
    from nav_msgs.msg import OccupancyGrid
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from ubot5_interfaces.msg import ContactEvent

    probe.subscribe(OccupancyGrid, "/planner/grid", qos=LATCHED)
    probe.subscribe(Odometry, "/odom")
    page.wait_for_function(
        "() => { const c = window.ubot5Console; return c.grid && !c.grid.invalid &&"
        " c.health('grid').state === 'ok' && c.health('pose').state === 'ok'; }",
        timeout=20_000)
    # A bump to the robot's left: the planner inserts a newly sensed obstacle (brown).
    contact = ContactEvent(arm="left", source="force", force_magnitude_n=5.0)
    contact.header.frame_id = "base_link"
    contact.header.stamp = probe.wait_for("/odom")[-1].header.stamp
    contact.contact_point.x, contact.contact_point.y, contact.contact_point.z = 0.0, 0.9, 0.3
    contact.contact_normal.y = -1.0
    contact.force_n.y = -5.0
    pub = probe.publisher(ContactEvent, "/contact_events",
                          QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 15.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)  # a message published before the planner matched would be lost
    for _ in range(10):  # the same contact again inserts the same cells
        pub.publish(contact)
        try:
            page.wait_for_function("() => window.ubot5Console.grid.counts.sensed_obstacle > 0",
                                   timeout=3_000)
            break
        except PlaywrightTimeout:
            continue
    assert page.evaluate("() => window.ubot5Console.grid.counts.sensed_obstacle") > 0, \
        "the planner inserted no sensed obstacle:\n" + planner.output()[-2000:]
    page.wait_for_timeout(300)  # a frame drawn with everything
    grid = probe.wait_for("/planner/grid")[-1]
    deadline = time.monotonic() + 5.0
    while not any(v == 70 for v in grid.data) and time.monotonic() < deadline:
        time.sleep(0.05)
        grid = probe.messages("/planner/grid")[-1]
    state = page.evaluate("() => window.ubot5Console.state")
    values = state["values"]
    pose = (values["pose"]["x"], values["pose"]["y"])
    start = values.get("start")
    goals = values.get("goals") or []
    path = page.evaluate("() => window.ubot5Console.path?.points ?? []")
    avoid = [pose, *[tuple(g) for g in goals]] + ([(start["x"], start["y"])] if start else [])
    cells = _cells_to_check(grid, avoid, path)
    assert set(cells) == {0, 100, 70}, f"cell classes found away from overlays: {cells}"
    for value, (x, y) in cells.items():
        assert _pixel(page, "grid-canvas", x, y)[:3] == COLORS[value], (value, x, y)
    if start:
        assert _pixel(page, "grid-canvas", start["x"], start["y"])[:3] == [22, 163, 74]
    for x, y in goals:
        assert _pixel(page, "grid-canvas", x, y)[:3] == [220, 38, 38]
    # The robot, from the simulator's odometry, in orange.
    robot = _pixel(page, "grid-canvas", pose[0], pose[1] - 0.1)
    assert robot[0] > 200 and 120 < robot[1] < 190 and robot[2] < 100, robot
    text = page.inner_text("#map-info")
    sensed = sum(1 for v in grid.data if v == 70)
    assert f"{grid.info.width} × {grid.info.height} cells" in text
    assert f"{sensed} sensed obstacle cells" in text
    # The heat map: two free cells far apart get different colours, neither "no value".
    if page.evaluate("() => window.ubot5Console.health('potential').state") == "ok":
        a = _pixel(page, "potential-canvas", *cells[0])
        far = (2 * grid.info.origin.position.x + grid.info.width * grid.info.resolution
               - cells[0][0], cells[0][1])
        b = _pixel(page, "potential-canvas", *far)
        assert a[:3] != [60, 60, 60] and b[:3] != [60, 60, 60]


def test_click_places_a_goal_on_the_planner_goal_topic(page, probe, planner):
    probe.subscribe(PoseArray, "/planner/goals", qos=LATCHED)
    before = page.evaluate("() => window.ubot5Console.state.values.goals?.length ?? 0")
    target = (-1.2, 1.8)
    page.check("input[name=click-mode][value=add_goal]")
    px, py = page.evaluate("([x, y]) => window.ubot5Console.canvasPoint(x, y)", list(target))
    page.click("#grid-canvas", position={"x": px, "y": py})

    def has_target(msgs):
        return any(math.dist((p.position.x, p.position.y), target) <= 0.07  # a cell
                   for m in msgs for p in m.poses)

    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and not has_target(probe.messages("/planner/goals")):
        time.sleep(0.05)
    msgs = probe.messages("/planner/goals")
    assert has_target(msgs), f"no goal near {target} on planner/goals: " \
        f"{[[(p.position.x, p.position.y) for p in m.poses] for m in msgs]}"
    # Added after the existing goals, and the page shows them and the reply.
    assert len(msgs[-1].poses) == before + 1
    page.wait_for_function(f"() => window.ubot5Console.state.values.goals?.length === "
                           f"{before + 1}", timeout=15_000)
    page.wait_for_selector("#log li.ok", timeout=15_000)
    assert "planner/set_goals" in page.inner_text("#log")


def test_bad_and_missing_data_show_as_such(page, probe):
    import threading

    # No force estimator runs here, so this test owns left_arm/wrench_filtered.
    pub = probe.publisher(WrenchStamped, "/left_arm/wrench_filtered")
    badge = "span.badge[data-stream=left_wrench]"
    assert page.get_attribute(badge, "data-state") == "missing"
    assert page.get_attribute("span.badge[data-stream=right_wrench]", "data-state") == "missing"
    force_x = [3.0]
    stop = threading.Event()

    def publish():  # 50 Hz, like a live estimator, until stopped
        while not stop.is_set():
            msg = WrenchStamped()
            msg.header.frame_id = "base_link"
            msg.wrench.force.x, msg.wrench.force.z = force_x[0], 4.0
            pub.publish(msg)
            stop.wait(0.02)

    def shows(state, text):
        page.wait_for_function(
            """([sel, state, text]) => document.querySelector(sel)?.dataset.state === state &&
                document.getElementById('left-force').textContent === text""",
            arg=[badge, state, text], timeout=20_000)

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        shows("ok", "5.00 N")
        force_x[0] = math.nan
        shows("bad", "— (bad)")
        assert "NaN" in page.get_attribute(badge, "title")
        force_x[0] = 3.0
        shows("ok", "5.00 N")
    finally:
        stop.set()
        thread.join()
    # Publishing stops: stale after sensor_stale_after_s (0.5 s), the value no longer current.
    shows("stale", "— (stale)")
    probe.node.destroy_publisher(pub)


def test_grasp_feedback_table(page, probe):
    """The grasp panel: Start sends the goal; rows appear probe by probe; the result shows.
    The action server is test-side (the issue-7 grasp server is not part of this test)."""
    from geometry_msgs.msg import Point
    from rclpy.action import ActionServer
    from ubot5_interfaces.action import Grasp

    goals = []

    def execute(goal_handle):
        goals.append(goal_handle.request)
        for k in range(1, 4):
            feedback = Grasp.Feedback(probe=k, phase="probe", theta_1_deg=12.5 * k,
                                      theta_2_deg=-7.0 * k, epsilon=0.5 / k)
            feedback.contact_points = [Point(x=0.3, y=0.12, z=0.55),
                                       Point(x=0.3, y=-0.12, z=0.55)]
            goal_handle.publish_feedback(feedback)
            time.sleep(0.15)
        goal_handle.succeed()
        return Grasp.Result(success=True, epsilon=0.05, probes_used=3, lifted_height_m=0.04)

    server = ActionServer(probe.node, Grasp, "grasp", execute)
    try:
        page.wait_for_selector("#grasp-start:enabled", timeout=20_000)
        page.check("#grasp-form input[name=use_object_center]")
        page.fill("#grasp-form input[name=max_probes]", "5")
        page.click("#grasp-start")
        page.wait_for_selector("#grasp-status:has-text('succeeded')", timeout=30_000)
        rows = page.locator("#grasp-table tbody tr")
        assert rows.count() == 3
        assert rows.nth(2).locator("td").nth(2).inner_text() == "37.5"
        assert "(0.300, 0.120, 0.550)" in rows.nth(0).inner_text()
        assert "grasped" in page.inner_text("#grasp-result")
        assert goals[0].use_object_center and goals[0].max_probes == 5
    finally:
        probe.destroy_in_spin_thread(server)


def test_run_makes_the_robot_move(page, probe, planner):
    probe.subscribe(Odometry, "/odom")
    first = probe.wait_for("/odom")[-1].pose.pose.position
    # One goal 1 m ahead in the open, placed by a click like the operator would.
    page.check("input[name=click-mode][value=only_goal]")
    px, py = page.evaluate("([x, y]) => window.ubot5Console.canvasPoint(x, y)",
                           [first.x + 1.0, first.y])
    page.click("#grid-canvas", position={"x": px, "y": py})
    page.wait_for_function("() => window.ubot5Console.state.services['navigator/start']"
                           " && window.ubot5Console.health('navigator').state === 'ok'",
                           timeout=30_000)
    for _attempt in range(3):  # "no odometry yet" right after the navigator started
        page.click("#run")
        reply = page.wait_for_selector("#log li:nth-child(1):has-text('navigator/start:')",
                                       timeout=15_000)
        if reply.get_attribute("class") == "ok" or "no odometry yet" not in reply.inner_text():
            break
        page.wait_for_timeout(1000)
    assert reply.get_attribute("class") == "ok", reply.inner_text()
    deadline = time.monotonic() + 20.0
    moved = 0.0
    while time.monotonic() < deadline and moved < 0.2:
        last = probe.messages("/odom")[-1].pose.pose.position
        moved = math.dist((first.x, first.y), (last.x, last.y))
        time.sleep(0.1)
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "console_run.png"), full_page=True)
    page.click("#stop")
    assert moved >= 0.2, f"the robot moved {moved:.2f} m after Run"


def test_page_stayed_connected(page):
    stats = page.evaluate("() => window.ubot5Console.stats()")
    assert stats["states"] > 40, stats
    assert page.evaluate("() => window.ubot5Console.connected")
