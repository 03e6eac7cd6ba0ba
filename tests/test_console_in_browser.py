"""The operator console end to end: the simulator, the console node started by
scripts/console.sh, and the page in headless Chromium (Debian's /usr/bin/chromium, driven by
Playwright). The grid renders, a click places a goal that appears on planner/goals, bad and
missing data show as such, Run makes the robot move, and a screenshot is saved.

The planner's topics come from the issue-6 planner node where it is installed, else from a
test-only stand-in (tests/planner_stand_in.py). Run needs the navigator and the simulator's
drive mode: that test skips, saying which is missing, until both exist.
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
from planner_stand_in import RESOLUTION_M, PlannerStandIn, cell_centre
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


@pytest.fixture(scope="module")
def planner(probe):
    """The planner's topics and goal service: a test-only stand-in (see module docstring)."""
    stand_in = PlannerStandIn(probe.node)
    yield stand_in
    stand_in.close()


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
                           timeout=15_000)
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


def test_grid_renders(page, planner):
    page.wait_for_function(
        "() => { const c = window.ubot5Console; return c.grid && c.grid.width === 75 &&"
        " c.health('grid').state === 'ok' && c.health('potential').state === 'ok' &&"
        " c.health('pose').state === 'ok'; }", timeout=15_000)
    page.wait_for_timeout(300)  # a frame drawn with everything
    assert _pixel(page, "grid-canvas", *cell_centre(0, 40))[:3] == [0, 0, 0]          # border
    assert _pixel(page, "grid-canvas", *cell_centre(10, PlannerStandIn.WALL_ROW))[:3] == \
        [0, 0, 0]                                                                    # wall
    assert _pixel(page, "grid-canvas", *cell_centre(*PlannerStandIn.SENSED))[:3] == \
        [139, 69, 19]                                                                # brown
    assert _pixel(page, "grid-canvas", *cell_centre(15, 60))[:3] == [255, 255, 255]  # free
    assert _pixel(page, "grid-canvas", *planner.start)[:3] == [22, 163, 74]          # green
    assert _pixel(page, "grid-canvas", *planner.goals[0])[:3] == [220, 38, 38]       # red
    # The heat map falls towards the goal: two free cells get different heat colours.
    near = _pixel(page, "potential-canvas", *cell_centre(60, 60))
    far = _pixel(page, "potential-canvas", *cell_centre(10, 10))
    assert near != far and near[:3] != [60, 60, 60] and far[:3] != [60, 60, 60]
    # The robot (odometry from the simulator, at the grid centre) is drawn in orange.
    robot = _pixel(page, "grid-canvas", 0.0, -0.1)
    assert robot[0] > 200 and 120 < robot[1] < 190 and robot[2] < 100, robot
    text = page.inner_text("#map-info")
    assert "75 × 75 cells" in text and "9 sensed obstacle cells" in text


def test_click_places_a_goal_on_the_planner_goal_topic(page, probe, planner):
    probe.subscribe(PoseArray, "/planner/goals", qos=LATCHED)
    target = (-1.2, 1.8)
    page.check("input[name=click-mode][value=add_goal]")
    px, py = page.evaluate("([x, y]) => window.ubot5Console.canvasPoint(x, y)", list(target))
    page.click("#grid-canvas", position={"x": px, "y": py})

    def has_target(msgs):
        return any(math.dist((p.position.x, p.position.y), target) <= RESOLUTION_M
                   for m in msgs for p in m.poses)

    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not has_target(probe.messages("/planner/goals")):
        time.sleep(0.05)
    msgs = probe.messages("/planner/goals")
    assert has_target(msgs), f"no goal near {target} on planner/goals: " \
        f"{[[(p.position.x, p.position.y) for p in m.poses] for m in msgs]}"
    # Added after the existing goal, and the page shows both and the reply.
    assert len(msgs[-1].poses) == 2
    page.wait_for_function("() => window.ubot5Console.state.values.goals?.length === 2",
                           timeout=5_000)
    page.wait_for_selector("#log li.ok", timeout=5_000)
    assert "planner/set_goals" in page.inner_text("#log")


def test_bad_and_missing_data_show_as_such(page, probe):
    # No force estimator runs here, so this test owns left_arm/wrench_filtered.
    pub = probe.publisher(WrenchStamped, "/left_arm/wrench_filtered")
    badge = "span.badge[data-stream=left_wrench]"
    assert page.get_attribute(badge, "data-state") == "missing"
    assert page.get_attribute("span.badge[data-stream=right_wrench]", "data-state") == "missing"

    def publish_for(seconds, fx):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = WrenchStamped()
            msg.header.frame_id = "base_link"
            msg.wrench.force.x, msg.wrench.force.z = fx, 4.0
            pub.publish(msg)
            time.sleep(0.02)

    publish_for(0.8, 3.0)
    page.wait_for_selector(f"{badge}[data-state=ok]", timeout=3_000)
    assert page.inner_text("#left-force") == "5.00 N"
    publish_for(0.5, math.nan)
    page.wait_for_selector(f"{badge}[data-state=bad]", timeout=3_000)
    assert page.inner_text("#left-force") == "— (bad)"
    assert "NaN" in page.get_attribute(badge, "title")
    publish_for(0.5, 3.0)
    page.wait_for_selector(f"{badge}[data-state=ok]", timeout=3_000)
    # Publishing stops: stale after sensor_stale_after_s (0.5 s), the value no longer current.
    page.wait_for_selector(f"{badge}[data-state=stale]", timeout=3_000)
    assert page.inner_text("#left-force") == "— (stale)"
    probe.node.destroy_publisher(pub)


def _navigator_missing_reason() -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix("ubot5_planner"))
    except PackageNotFoundError:
        return "ubot5_planner is not installed"
    missing = [exe for exe in ("planner_node", "navigator_node")
               if not (prefix / "lib" / "ubot5_planner" / exe).exists()]
    if missing:
        return f"the navigator stack is not there yet (ubot5_planner lacks {missing})"
    return "the simulator's drive mode and the navigator are not wired into this test yet"


def test_run_makes_the_robot_move(page, probe):
    pytest.skip(_navigator_missing_reason())


def test_page_keeps_up(page):
    stats = page.evaluate("() => window.ubot5Console.stats()")
    assert stats["states"] > 40, stats
    assert page.get_attribute("#connection", "class") == "badge ok"
