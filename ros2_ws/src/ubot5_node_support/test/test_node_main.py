import pytest
import rclpy
import rclpy.parameter
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from ubot5_node_support.node_main import STARTUP_FAILURE_EXIT_CODE, run_node


class StartupError(ValueError):
    pass


@pytest.fixture(autouse=True)
def own_domain(monkeypatch, domain_id):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


class _SelfStoppingNode(Node):
    """Shuts the default context down from a timer after a few ticks."""

    def __init__(self, ticks: int = 3):
        super().__init__("node_main_probe")
        self.ticks = 0
        self.destroyed = False
        self._limit = ticks
        self.create_timer(0.01, self._tick)

    def _tick(self):
        self.ticks += 1
        if self.ticks >= self._limit:
            rclpy.try_shutdown()

    def destroy_node(self):
        self.destroyed = True
        return super().destroy_node()


def test_node_spins_until_shutdown_and_is_destroyed():
    made = []
    stopped = []

    def make():
        made.append(_SelfStoppingNode())
        return made[0]

    run_node("probe", make, on_shutdown=stopped.append)
    assert made[0].ticks >= 3 and made[0].destroyed
    assert stopped == made
    assert not rclpy.ok()


def test_multi_threaded_executor_from_the_factory():
    made = []
    executors = []

    def make_executor(node):
        executors.append(MultiThreadedExecutor(num_threads=2))
        return executors[0]

    run_node("probe", lambda: made.append(_SelfStoppingNode()) or made[0],
             make_executor=make_executor)
    assert made[0].ticks >= 3 and len(executors) == 1


def test_startup_error_exits_with_status_2_and_one_line(capsys):
    def make():
        raise StartupError("max_speed_m_s must be positive, got -1")

    with pytest.raises(SystemExit) as exited:
        run_node("probe_node", make, startup_errors=(StartupError,))
    assert exited.value.code == STARTUP_FAILURE_EXIT_CODE
    err = capsys.readouterr().err
    assert err.strip() == "probe_node: cannot start: max_speed_m_s must be positive, got -1"
    assert not rclpy.ok()


def test_startup_error_raised_while_running_keeps_its_traceback():
    class Failing(_SelfStoppingNode):
        def _tick(self):
            raise StartupError("a bug in a callback")

    with pytest.raises(StartupError):
        run_node("probe", Failing, startup_errors=(StartupError,))
    assert not rclpy.ok()


def test_other_errors_are_not_swallowed():
    def make():
        raise RuntimeError("unexpected")

    with pytest.raises(RuntimeError):
        run_node("probe", make, startup_errors=(StartupError,))
    assert not rclpy.ok()


def test_a_parameter_of_the_wrong_type_is_a_startup_failure(capsys):
    class Typed(Node):
        def __init__(self):
            super().__init__("node_main_typed", parameter_overrides=[
                rclpy.parameter.Parameter("rate_hz", rclpy.Parameter.Type.INTEGER, 5)])
            self.declare_parameter("rate_hz", 500.0)

    with pytest.raises(SystemExit) as exited:
        run_node("typed_node", Typed)
    assert exited.value.code == STARTUP_FAILURE_EXIT_CODE
    assert "typed_node: cannot start:" in capsys.readouterr().err
