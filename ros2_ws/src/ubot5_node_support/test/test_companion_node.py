import threading
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger
from ubot5_node_support.companion_node import CompanionNode


def _wait(predicate, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.01)
    return predicate()


def test_names_are_resolved_by_the_owner(context):
    owner = Node("owner_probe", namespace="/robot", context=context,
                 cli_args=["--ros-args", "-r", "chatter:=talk", "-r", "reset:=restart"])
    companion = CompanionNode(owner)
    try:
        sub = companion.subscribe(String, "chatter", lambda _msg: None, 10)
        client = companion.client(Trigger, "reset")
        assert sub.topic_name == "/robot/talk"
        assert client.srv_name == "/robot/restart"
        assert companion.node.get_name() == "_owner_probe_companion"
        assert companion.node.get_namespace() == "/robot"
    finally:
        companion.stop()
        owner.destroy_node()


def test_subscriptions_are_served_while_the_owner_blocks(context):
    """The owner's only executor thread waits in a callback for messages that the companion
    receives: the companion's thread serves them."""
    owner = Node("owner_probe", context=context)
    companion = CompanionNode(owner)
    received = []
    companion.subscribe(String, "companion_probe", lambda msg: received.append(msg.data), 50)
    publisher = owner.create_publisher(String, "companion_probe", 50)
    companion.start()
    outcome = {}

    def blocking_callback():
        if outcome:
            return
        deadline = time.monotonic() + 5.0
        while len(received) < 20 and time.monotonic() < deadline:
            publisher.publish(String(data="x"))
            time.sleep(0.005)  # blocks the owner's executor the whole time
        outcome["received"] = len(received)

    owner.create_timer(0.01, blocking_callback)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(owner)
    try:
        deadline = time.monotonic() + 10.0
        while not outcome and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        companion.stop()
        executor.shutdown()
        owner.destroy_node()
    assert outcome.get("received", 0) >= 20


def test_client_futures_complete_while_the_owner_waits(context):
    server = Node("server_probe", context=context)
    server.create_service(Trigger, "companion_trigger",
                          lambda _req, res: Trigger.Response(success=True, message="done"))
    server_executor = SingleThreadedExecutor(context=context)
    server_executor.add_node(server)
    server_thread = threading.Thread(
        target=lambda: [server_executor.spin_once(0.05) for _ in range(200)], daemon=True)
    server_thread.start()
    owner = Node("owner_probe", context=context)
    companion = CompanionNode(owner)
    client = companion.client(Trigger, "companion_trigger")
    companion.start()
    try:
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(Trigger.Request())
        # nothing spins the owner: only the companion's thread can complete the future
        assert _wait(future.done)
        assert future.result().message == "done"
    finally:
        companion.stop()
        owner.destroy_node()
        server_thread.join(timeout=15.0)
        server_executor.shutdown()
        server.destroy_node()


def test_a_failing_callback_is_counted_and_the_stream_goes_on(context):
    owner = Node("owner_probe", context=context)
    companion = CompanionNode(owner)
    received = []

    def callback(msg):
        received.append(msg.data)
        if msg.data == "bad":
            raise RuntimeError("a bug in a callback")

    companion.subscribe(String, "companion_failure_probe", callback, 50)
    publisher = owner.create_publisher(String, "companion_failure_probe", 50)
    companion.start()
    try:
        assert _wait(lambda: publisher.get_subscription_count() > 0)
        publisher.publish(String(data="bad"))
        assert _wait(lambda: companion.callback_failures == 1)
        publisher.publish(String(data="good"))
        assert _wait(lambda: "good" in received)
        assert companion.running
    finally:
        companion.stop()
        owner.destroy_node()


def test_stop_ends_the_thread_and_may_be_called_twice(context):
    owner = Node("owner_probe", context=context)
    companion = CompanionNode(owner)
    companion.start()
    assert companion.running
    companion.stop()
    companion.stop()
    assert not companion.running
    owner.destroy_node()
