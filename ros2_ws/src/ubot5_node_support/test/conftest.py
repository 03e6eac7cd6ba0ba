import pytest
import rclpy


@pytest.fixture
def context():
    """An rclpy context of its own, on a domain of its own (localhost discovery: the test
    runner's environment)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=231)
    yield ctx
    rclpy.try_shutdown(context=ctx)
