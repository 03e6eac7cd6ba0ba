"""Test data for the operator console where the issue-6 planner node is not installed: the
planner's topics (a grid with a border, a wall and sensed cells, a potential image, a straight
streamline, start and goals) and its set_goals / set_start services, which store and
republish what they are given. It plans nothing and is not shipped in the product."""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, PointStamped, Pose, PoseArray, PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from ubot5_interfaces.srv import SetGoals, SetStart

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
SIZE = 75
RESOLUTION_M = 5.0 / SIZE
ORIGIN_M = -2.5
FRAME = "odom"


def cell_centre(col: int, row: int) -> tuple[float, float]:
    return (ORIGIN_M + (col + 0.5) * RESOLUTION_M, ORIGIN_M + (row + 0.5) * RESOLUTION_M)


def cell_of(x: float, y: float) -> tuple[int, int]:
    return int((x - ORIGIN_M) / RESOLUTION_M), int((y - ORIGIN_M) / RESOLUTION_M)


class PlannerStandIn:
    WALL_ROW = 30            # known obstacle: cols 0..25 of this row
    SENSED = (50, 20)        # 3 x 3 sensed cells around this (col, row)

    def __init__(self, node, start=(-2.0, -2.0), goals=((2.0, 2.0),)):
        self.node = node
        self.start = start
        self.goals = [tuple(g) for g in goals]
        self.cells = np.zeros((SIZE, SIZE), dtype=np.int8)
        self.cells[0, :] = self.cells[-1, :] = self.cells[:, 0] = self.cells[:, -1] = 100
        self.cells[self.WALL_ROW, :26] = 100
        c, r = self.SENSED
        self.cells[r - 1:r + 2, c - 1:c + 2] = 70
        self.set_goals_calls: list[list[tuple[float, float]]] = []
        self._pubs = {name: node.create_publisher(msg_type, f"planner/{name}", LATCHED)
                      for name, msg_type in (("grid", OccupancyGrid), ("potential", Image),
                                             ("path", Path), ("start", PointStamped),
                                             ("goals", PoseArray))}
        self._services = [node.create_service(SetGoals, "planner/set_goals", self._on_goals),
                          node.create_service(SetStart, "planner/set_start", self._on_start)]
        self.publish_all()

    def _header(self, msg):
        msg.header.frame_id = FRAME
        msg.header.stamp = self.node.get_clock().now().to_msg()
        return msg

    def publish_all(self) -> None:
        grid = self._header(OccupancyGrid())
        grid.info.width = grid.info.height = SIZE
        grid.info.resolution = RESOLUTION_M
        grid.info.origin.position.x = grid.info.origin.position.y = ORIGIN_M
        grid.info.origin.orientation.w = 1.0
        grid.data = self.cells.ravel().tolist()
        self._pubs["grid"].publish(grid)
        self.publish_layers()

    def publish_layers(self) -> None:
        # An image with the grid's geometry that falls towards the first goal (log10-like,
        # -inf at obstacles), and the straight line from the start to that goal.
        gx, gy = self.goals[0]
        xs = ORIGIN_M + (np.arange(SIZE) + 0.5) * RESOLUTION_M
        dist = np.hypot(xs[None, :] - gx, xs[:, None] - gy)
        values = (-6.0 * dist / dist.max()).astype("<f4")
        values[self.cells == 100] = -np.inf
        image = self._header(Image(height=SIZE, width=SIZE, encoding="32FC1", is_bigendian=0,
                                   step=4 * SIZE))
        image.data = values.tobytes()
        self._pubs["potential"].publish(image)
        path = self._header(Path())
        sx, sy = self.start
        for s in np.linspace(0.0, 1.0, 40):
            pose = PoseStamped()
            pose.header = path.header
            pose.pose.position.x = sx + s * (gx - sx)
            pose.pose.position.y = sy + s * (gy - sy)
            path.poses.append(pose)
        self._pubs["path"].publish(path)
        start = self._header(PointStamped(point=Point(x=sx, y=sy)))
        self._pubs["start"].publish(start)
        goals = self._header(PoseArray())
        goals.poses = [Pose(position=Point(x=x, y=y)) for x, y in self.goals]
        self._pubs["goals"].publish(goals)

    def _on_goals(self, request, response):
        goals = [(p.x, p.y) for p in request.goals]
        self.set_goals_calls.append(goals)
        if not goals or not all(math.isfinite(v) for g in goals for v in g):
            response.success, response.message = False, "goals must be finite, at least one"
            return response
        self.goals = goals
        self.publish_layers()
        response.success, response.message = True, f"{len(goals)} goal(s)"
        return response

    def _on_start(self, request, response):
        self.start = (request.start.x, request.start.y)
        self.publish_layers()
        response.success, response.message = True, "start set"
        return response

    def close(self) -> None:
        for pub in self._pubs.values():
            self.node.destroy_publisher(pub)
        for srv in self._services:
            self.node.destroy_service(srv)
