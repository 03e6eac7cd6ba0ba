import os
import random

import pytest
import rclpy


@pytest.fixture(scope="session")
def domain_id() -> int:
    """The test session's ROS domain (scripts/test.sh gives each session its own), else one
    picked at random from 200-232 (pytest run by hand)."""
    return int(os.environ.get("ROS_DOMAIN_ID") or random.randint(200, 232))


@pytest.fixture
def context(domain_id):
    """An rclpy context of its own, on the session's domain (localhost discovery: the test
    runner's environment)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)
