"""Real-time factor of the simulator: in-process core, headless node, node with an echo."""

from __future__ import annotations

import re
import statistics
import time

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress
from ubot5_experiments.node_processes import ROOT, Background, isolated_ros_env

NAME = "sim_rtf"
DESCRIPTION = "simulator real-time factor: headless and with a subscriber echoing joint states"
_REPORT = re.compile(r"real-time factor ([0-9.]+) \(simulated")


def _core_rtf(sim_seconds: float, progress: Progress) -> float:
    from ubot5_sim.simulator import SimConfig, Ubot5Simulator

    sim = Ubot5Simulator(SimConfig(seed=0))
    try:
        steps_per_publish = 4
        chunks = int(sim_seconds / (sim.dt_s * steps_per_publish))
        start = time.perf_counter()
        for i in range(chunks):
            sim.step(steps_per_publish)
            sim.measured_currents_a()  # what the node reads per publication
            progress.update("in-process core", i + 1, chunks)
        return sim.time_s / (time.perf_counter() - start)
    finally:
        sim.close()


def _node_rtf(label: str, wall_seconds: float, with_echo: bool, real_time_factor: float,
              options: ExperimentOptions, progress: Progress) -> list[float]:
    env = isolated_ros_env()
    logs = options.plots_dir
    sim = Background([str(ROOT / "scripts" / "sim.sh"), "-p", f"seed:={options.seed}",
                      "-p", f"real_time_factor:={real_time_factor}",
                      "-p", "rtf_report_period_s:=2.0"], logs / f"{label}_sim.log", env)
    echo = None
    try:
        if not sim.wait_for_output("uBot-5 simulator up", 30.0):
            raise RuntimeError(f"simulator did not start:\n{sim.output()}")
        if with_echo:
            echo = Background([str(ROOT / "scripts" / "bin" / "ros2"), "topic", "echo",
                               "/joint_states"], logs / f"{label}_echo.log", env)
        start = time.monotonic()
        while time.monotonic() - start < wall_seconds:
            time.sleep(0.5)
            progress.update(label, int(time.monotonic() - start), int(wall_seconds))
        reports = [float(v) for v in _REPORT.findall(sim.output())]
        if len(reports) < 2:
            raise RuntimeError(f"no real-time factor reports from the simulator:\n{sim.output()}")
        if echo is not None and "---" not in echo.output()[:20000]:
            raise RuntimeError(f"the echo received nothing:\n{echo.output()[:2000]}")
        return reports[1:]  # the first covers start-up
    finally:
        if echo is not None:
            echo.stop()
        sim.stop()


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    options.plots_dir.mkdir(parents=True, exist_ok=True)
    wall = 8.0 if options.quick else 20.0
    core = _core_rtf(5.0 if options.quick else 20.0, progress)
    headless = _node_rtf("headless node", wall, False, 0.0, options, progress)
    with_nodes = _node_rtf("node + echo", wall, True, 0.0, options, progress)
    paced = _node_rtf("paced at 1.0 + echo", wall, True, 1.0, options, progress)
    metrics = {
        "rtf_headless": statistics.median(headless),
        "rtf_with_nodes": statistics.median(with_nodes),
        "rtf_paced_with_nodes": statistics.median(paced),
        "rtf_core": core,
        "physics_rate_hz": 2000.0,
        "publish_rate_hz": 500.0,
    }
    rows = [
        ("in-process core (no ROS)", f"{core:.2f}", "-"),
        ("node, free-running, no subscribers", f"{metrics['rtf_headless']:.2f}", ">= 5"),
        ("node, free-running, ros2 topic echo /joint_states", f"{metrics['rtf_with_nodes']:.2f}",
         ">= 1"),
        ("node, paced at 1.0, with the echo", f"{metrics['rtf_paced_with_nodes']:.2f}", "1.0"),
    ]
    return ExperimentResult(metrics=metrics, table_header=("case (2 kHz physics, 500 Hz pub)",
                                                           "real-time factor", "target"),
                            table_rows=rows, artifacts=[options.plots_dir])
