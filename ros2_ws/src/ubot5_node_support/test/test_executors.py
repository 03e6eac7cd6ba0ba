import gc

import pytest
from rclpy.executors import SingleThreadedExecutor
from ubot5_node_support.executors import (
    EventsExecutor,
    freeze_startup_objects,
    sensor_stream_executor,
    spin,
)


def test_single_kind_is_the_single_threaded_executor(context):
    executor = sensor_stream_executor("single", context=context)
    assert isinstance(executor, SingleThreadedExecutor)
    executor.shutdown()


def test_events_kind_uses_the_events_executor_when_rclpy_has_it(context):
    executor = sensor_stream_executor("events", context=context)
    if EventsExecutor is None:
        assert isinstance(executor, SingleThreadedExecutor)
    else:
        assert not isinstance(executor, SingleThreadedExecutor)
    executor.shutdown()


@pytest.mark.parametrize("kind", ["events", "single"])
def test_spin_dispatches_callbacks_until_shutdown(context, kind):
    from rclpy.node import Node
    from std_msgs.msg import String

    node = Node("executor_probe", context=context)
    received = []
    publisher = node.create_publisher(String, "executor_probe", 10)

    def on_message(msg):
        received.append(msg.data)
        if len(received) >= 20:
            context.try_shutdown()

    node.create_subscription(String, "executor_probe", on_message, 10)
    node.create_timer(0.002, lambda: publisher.publish(String(data="x")))
    executor = sensor_stream_executor(kind, context=context)
    executor.add_node(node)
    spin(executor, context)
    assert len(received) >= 20


def test_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="unknown"):
        sensor_stream_executor("multi")


def test_freeze_moves_objects_to_the_permanent_generation():
    kept = [object() for _ in range(100)]
    before = gc.get_freeze_count()
    freeze_startup_objects()
    assert gc.get_freeze_count() >= before + len(kept)
    gc.unfreeze()
