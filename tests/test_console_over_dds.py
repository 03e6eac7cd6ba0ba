"""The console node over DDS, seen through its WebSocket as the page sees it (no browser):
requests reach the planner, navigator, tare and grasp interfaces and their answers come
back; the grasp's feedback arrives probe by probe; inconsistent inputs show as bad.
Every ROS peer here is test-side (no simulator)."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import re
import threading
import time

import numpy as np
import pytest
import tornado.websocket
from conftest import ROOT, NodeProcess
from geometry_msgs.msg import Point
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.action import ActionServer
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger
from ubot5_interfaces.action import Grasp
from ubot5_interfaces.srv import ConfigureGrid

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
_URL = re.compile(r"operator console at http://localhost:(\d+)/")


class PageClient:
    """A WebSocket client on its own thread, keeping every message the console sends."""

    def __init__(self, port: int):
        self.messages: list[dict] = []
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(port,), daemon=True)
        self._thread.start()
        assert self._ready.wait(10.0), "no WebSocket connection to the console"

    def _run(self, port):
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._session(port))

    async def _session(self, port):
        self._conn = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{port}/ws")
        self._ready.set()
        while True:
            text = await self._conn.read_message()
            if text is None:
                return
            with self._lock:
                self.messages.append(json.loads(text))

    def send(self, cmd: str, **fields) -> str:
        request_id = f"t{next(self._ids)}"
        text = json.dumps({"id": request_id, "cmd": cmd, **fields})
        self._loop.call_soon_threadsafe(self._conn.write_message, text)
        return request_id

    def wait_for(self, predicate, timeout_s: float = 10.0, what: str = "a message"):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                found = [m for m in self.messages if predicate(m)]
            if found:
                return found[-1]
            time.sleep(0.02)
        raise AssertionError(f"no {what} within {timeout_s} s")

    def reply(self, request_id: str, timeout_s: float = 10.0) -> dict:
        return self.wait_for(lambda m: m["type"] == "reply" and m["id"] == request_id,
                             timeout_s, f"reply to {request_id}")

    def latest_state(self) -> dict:
        return self.wait_for(lambda m: m["type"] == "state", what="state")

    def close(self):
        self._loop.call_soon_threadsafe(self._conn.close)
        self._thread.join(timeout=5.0)


@pytest.fixture(scope="module")
def console_port():
    proc = NodeProcess(ROOT / "scripts" / "console.sh", "-p", "port:=0",
                       "-p", "service_timeout_s:=2.0", log_name="console_dds")
    deadline = time.monotonic() + 30.0
    match = None
    while time.monotonic() < deadline and proc.alive():
        match = _URL.search(proc.output())
        if match:
            break
        time.sleep(0.1)
    if not match:
        proc.stop()
        raise AssertionError("the console printed no URL:\n" + proc.output())
    yield int(match.group(1)), proc
    proc.stop()


@pytest.fixture
def page(console_port):
    client = PageClient(console_port[0])
    yield client
    client.close()


def test_hello_then_state_with_every_stream_missing(page):
    hello = page.wait_for(lambda m: m["type"] == "hello")
    assert hello["topics"]["grid"] == "/planner/grid"
    assert hello["stale_after_s"]["pose"] == 0.5 and hello["stale_after_s"]["grid"] is None
    state = page.latest_state()
    sensors = ("pose", "left_wrench", "right_wrench", "currents", "temperatures", "navigator")
    assert all(state["health"][key]["state"] == "missing" for key in sensors), state["health"]
    assert not set(sensors) & set(state["values"])
    assert state["services"]["navigator/start"] is False


def test_requests_reach_services_and_answers_come_back(page, probe):
    rid = page.send("run")
    assert "not available" in page.reply(rid)["message"]

    calls = []

    def trigger(name):
        def callback(request, response):
            calls.append(name)
            response.success, response.message = True, f"{name} ok"
            return response
        return callback

    def configure(request, response):
        calls.append(("configure", request.size_x_m, request.size_y_m, request.resolution_m,
                      request.origin_x_m, request.origin_y_m))
        response.success, response.message = False, "grid too big for this test"
        return response

    services = [probe.node.create_service(Trigger, name, trigger(name))
                for name in ("navigator/start", "navigator/stop", "left_arm/tare")]
    services.append(probe.node.create_service(ConfigureGrid, "planner/configure_grid",
                                              configure))
    try:
        # Availability is checked once a second.
        page.wait_for(lambda m: m["type"] == "state" and m["services"]["navigator/start"]
                      and m["services"]["planner/configure_grid"], 5.0, "services available")
        assert page.reply(page.send("run"))["ok"]
        assert page.reply(page.send("stop"))["message"] == "navigator/stop: navigator/stop ok"
        assert page.reply(page.send("tare", arm="left"))["ok"]
        answer = page.reply(page.send("configure_grid", size_x_m=4, size_y_m=3,
                                      resolution_m=0.05, origin_x_m=-2, origin_y_m=-1.5))
        assert not answer["ok"] and "too big" in answer["message"]
        assert calls == ["navigator/start", "navigator/stop", "left_arm/tare",
                         ("configure", 4.0, 3.0, 0.05, -2.0, -1.5)]
        # Rejected by the console itself, never reaching ROS.
        bad = page.reply(page.send("configure_grid", size_x_m=4, size_y_m=3,
                                   resolution_m=math.inf))
        assert not bad["ok"] and "finite" in bad["message"]
        assert len(calls) == 4
    finally:
        for service in services:
            probe.node.destroy_service(service)


def test_grasp_feedback_rows_and_result(page, probe):
    def execute(goal_handle):
        assert goal_handle.request.use_object_center
        for k in range(1, 4):
            feedback = Grasp.Feedback(probe=k, phase="probe", theta_1_deg=10.0 * k,
                                      theta_2_deg=-10.0 * k, epsilon=1.0 / k)
            feedback.contact_points = [Point(x=0.3, y=0.1, z=0.5), Point(x=0.3, y=-0.1, z=0.5)]
            goal_handle.publish_feedback(feedback)
            # A probe takes time; rclpy's action client drops feedback that arrives after the
            # result, so a row published just before the result could be lost.
            time.sleep(0.1)
        goal_handle.succeed()
        return Grasp.Result(success=True, epsilon=0.01, probes_used=3, lifted_height_m=0.05)

    server = ActionServer(probe.node, Grasp, "grasp", execute)
    try:
        page.wait_for(lambda m: m["type"] == "state" and m["services"]["grasp"], 5.0,
                      "grasp server available")
        rid = page.send("grasp_start", use_object_center=True, object_center=[0.35, 0, 0.55])
        assert page.reply(rid)["message"] == "grasp: accepted"
        done = page.wait_for(lambda m: m["type"] == "grasp" and m["status"] == "succeeded",
                             10.0, "grasp result")
        assert [r["probe"] for r in done["rows"]] == [1, 2, 3]
        assert done["rows"][2]["theta_1_deg"] == 30.0
        assert done["rows"][0]["contact_points"] == [[0.3, 0.1, 0.5], [0.3, -0.1, 0.5]]
        assert done["result"]["probes_used"] == 3 and done["result"]["success"]
    finally:
        probe.destroy_in_spin_thread(server)


def test_inconsistent_inputs_show_as_bad(page, probe):
    grid_pub = probe.publisher(OccupancyGrid, "/planner/grid", LATCHED)
    image_pub = probe.publisher(Image, "/planner/potential", LATCHED)
    odom_pub = probe.publisher(Odometry, "/odom")
    grid = OccupancyGrid()
    grid.header.frame_id = "odom"
    grid.info.width, grid.info.height, grid.info.resolution = 4, 3, 0.5
    grid.info.origin.orientation.w = 1.0
    grid.data = [0] * 12
    grid_pub.publish(grid)
    wrong = Image(width=5, height=3, step=20, encoding="32FC1")
    wrong.data = np.zeros((3, 5), dtype="<f4").tobytes()
    image_pub.publish(wrong)
    odom = Odometry()
    odom.header.frame_id = "map"
    odom.pose.pose.orientation.w = 1.0
    for _ in range(10):
        odom_pub.publish(odom)
        time.sleep(0.05)
    state = page.wait_for(lambda m: m["type"] == "state"
                          and m["health"]["pose"]["state"] == "bad"
                          and m["health"]["potential"]["state"] == "bad", 5.0, "bad inputs")
    assert "grid is in 'odom'" in state["health"]["pose"]["reason"]
    assert "5 x 3 but the grid is 4 x 3" in state["health"]["potential"]["reason"]
    assert "pose" not in state["values"]
    assert page.wait_for(lambda m: m["type"] == "potential")["invalid"] is True
    assert page.wait_for(lambda m: m["type"] == "grid")["width"] == 4
    # The grid's publisher leaves: the grid shows as stale, not as current.
    probe.node.destroy_publisher(grid_pub)
    stale = page.wait_for(lambda m: m["type"] == "state"
                          and m["health"]["grid"]["state"] == "stale", 5.0, "stale grid")
    assert "publisher is gone" in stale["health"]["grid"]["reason"]
    probe.node.destroy_publisher(image_pub)
    probe.node.destroy_publisher(odom_pub)
