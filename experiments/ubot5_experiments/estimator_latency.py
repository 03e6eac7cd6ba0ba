"""Force estimator cost and latency: in-process core update, and over DDS against the sim.

update_us_median: the core `ForceEstimator.update()` for both arms, in-process, with an arm
encoder changing on every sample (the force map is then recomputed: the worst case);
update_us_median_static: unchanged encoders (cached force map).

Latency over DDS: the simulator (real_time_factor 1) and force_estimator_node run as their
own processes; a probe node in this process records the receive time (time.monotonic) of
every joint_states, motor_currents and right_arm/wrench message. latency = wrench receive -
the later of the two inputs' receive times with the same stamp: the node's processing plus
one DDS hop (the probe's own delivery delay is common to both and cancels to first order).
dropped: input pairs (stamps seen on both inputs) in the measuring window without a wrench.
The node's own counts (wrenches published, inputs rejected or left unpaired) come from its
statistics log line.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import threading
import time

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress
from ubot5_experiments.node_processes import ROOT, Background, isolated_ros_env

NAME = "estimator_latency"
DESCRIPTION = "force estimator: core update time, wrench latency p50/p99, rate, drops"


def _core_update_us(samples: int) -> tuple[float, float]:
    from ubot5_force.arm_model import arm_joint_names
    from ubot5_force.force_estimator import ForceEstimator

    names = tuple(["left_wheel_joint", "right_wheel_joint", "trunk_joint"]
                  + list(arm_joint_names("left") + arm_joint_names("right")))
    rng = np.random.default_rng(0)
    est = ForceEstimator()
    q = np.zeros(11)
    q[3:] = 0.2
    currents = rng.normal(0.0, 0.2, size=11)
    est.update(0.0, names, q, currents)
    results = []
    for moving in (True, False):
        times = []
        for i in range(samples):
            if moving:
                q[7 + i % 4] += 1e-4
            t0 = time.perf_counter()
            est.update((i + 1) * 0.002, names, q, currents)
            times.append(time.perf_counter() - t0)
        results.append(statistics.median(times) * 1e6)
    return results[0], results[1]


class _Recorder:
    def __init__(self, env: dict, realtime: bool = False):
        self._realtime = realtime
        self._stopping = False
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = Node("estimator_latency_probe", context=self.context)
        from ubot5_node_support.executors import sensor_stream_executor

        self.executor = sensor_stream_executor("events", context=self.context)
        self.executor.add_node(self.node)
        self.recording = False
        self.received = {"js": {}, "mc": {}, "wr": {}}
        # best effort as the streams are, but a deep queue: a probe stalled for a few ms must
        # not overwrite samples in its own reader and count them as the estimator's drops
        probe_qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                               reliability=ReliabilityPolicy.BEST_EFFORT)
        for key, msg_type, topic in (("js", JointState, "/joint_states"),
                                     ("mc", JointState, "/motor_currents"),
                                     ("wr", WrenchStamped, "/right_arm/wrench")):
            self.node.create_subscription(msg_type, topic, self._callback(key), probe_qos)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _callback(self, key):
        store = self.received[key]

        def callback(msg):
            now = time.monotonic()
            if self.recording:
                s = msg.header.stamp
                store[s.sec * 1_000_000_000 + s.nanosec] = now
        return callback

    def _spin(self):
        if self._realtime:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
        while self.context.ok() and not self._stopping:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                return

    def close(self):
        import rclpy

        self._stopping = True  # the spin thread must be out of the executor before teardown
        self._thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _realtime_prefix(realtime: bool) -> list[str]:
    """`chrt -f 50` (SCHED_FIFO) for a process, as a robot's control nodes would run."""
    if not realtime:
        return []
    chrt = shutil.which("chrt")
    if chrt is None or subprocess.run([chrt, "-f", "50", "true"]).returncode != 0:
        raise RuntimeError("--realtime needs chrt and permission for SCHED_FIFO")
    return [chrt, "-f", "50"]


def _dds_run(rate_hz: float, seconds: float, options: ExperimentOptions,
             progress: Progress, executor: str = "events", realtime: bool = False) -> dict:
    env = isolated_ros_env()
    logs = options.plots_dir
    label = f"{rate_hz:.0f}Hz_{executor}{'_rt' if realtime else ''}"
    prefix = _realtime_prefix(realtime)
    sim = Background(prefix + [str(ROOT / "scripts" / "sim.sh"), "-p", f"seed:={options.seed}",
                               "-p", "real_time_factor:=1.0",
                               "-p", f"publish_rate_hz:={rate_hz}"],
                     logs / f"{label}_sim.log", env)
    node = None
    recorder = None
    try:
        if not sim.wait_for_output("uBot-5 simulator up", 30.0):
            raise RuntimeError(f"simulator did not start:\n{sim.output()}")
        node = Background(prefix + [str(ROOT / "scripts" / "bin" / "ros2"), "run", "ubot5_force",
                                    "force_estimator_node", "--ros-args",
                                    "-p", f"stats_period_s:={max(2.0, seconds / 2 - 1)}",
                                    "-p", f"executor:={executor}"],
                          logs / f"{label}_estimator.log", env)
        if not node.wait_for_output("tared on the first good sample", 30.0):
            raise RuntimeError(f"estimator did not start:\n{node.output()}")
        recorder = _Recorder(env, realtime)
        time.sleep(2.0)  # discovery, warm-up
        recorder.recording = True
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            time.sleep(0.5)
            progress.update(f"DDS at {label}", int(time.monotonic() - start), int(seconds))
        recorder.recording = False
        time.sleep(0.2)
        js, mc, wr = (recorder.received[k] for k in ("js", "mc", "wr"))
        pairs = sorted(set(js) & set(mc))
        # the window's edges: drop the last 50 ms of pairs (their wrench may be in flight)
        pairs = [s for s in pairs if s <= pairs[-1] - 50_000_000] if pairs else []
        latencies = [(wr[s] - max(js[s], mc[s])) * 1000.0 for s in pairs if s in wr]
        missing = [i for i, s in enumerate(pairs) if s not in wr]
        dropped = len(missing)
        drop_bursts = [1] if missing else []  # lengths of runs of consecutive missing pairs
        for a, b in zip(missing, missing[1:]):
            if b == a + 1:
                drop_bursts[-1] += 1
            else:
                drop_bursts.append(1)
        stamps = sorted(wr)
        span_s = (stamps[-1] - stamps[0]) * 1e-9 if len(stamps) > 1 else float("nan")
        wall = (max(wr.values()) - min(wr.values())) if len(wr) > 1 else float("nan")
        return {
            "latency_ms_p50": float(np.percentile(latencies, 50)) if latencies else float("nan"),
            "latency_ms_p99": float(np.percentile(latencies, 99)) if latencies else float("nan"),
            "latency_ms_max": float(np.max(latencies)) if latencies else float("nan"),
            "rate_hz": (len(stamps) - 1) / wall if len(stamps) > 1 else 0.0,
            "rate_hz_sim_time": (len(stamps) - 1) / span_s if len(stamps) > 1 else 0.0,
            "dropped": int(dropped),
            "pairs": len(pairs),
            "drop_bursts": drop_bursts,
            "stale_warnings": node.output().count("stale input"),
            "node_processing_ms_p50": _last_stat(node.output(), "p50"),
            "node_processing_ms_p99": _last_stat(node.output(), "p99"),
            "node_rejected": _last_total(node.output(), "rejected"),
            "node_unpaired": _last_total(node.output(), "unpaired inputs"),
        }
    finally:
        if recorder is not None:
            recorder.close()
        if node is not None:
            node.stop()
        sim.stop()


def _last_stat(log: str, which: str) -> float:
    import re

    found = re.findall(rf"processing \(estimate \+ 4 publishes\).*?{which} ([0-9.]+) ms", log)
    return float(found[-1]) if found else float("nan")


def _last_total(log: str, which: str) -> int:
    import re

    found = re.findall(rf"totals: .*?(\d+) {which}", log)
    return int(found[-1]) if found else -1


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    options.plots_dir.mkdir(parents=True, exist_ok=True)
    seconds = 10.0 if options.quick else 60.0
    parser = argparse.ArgumentParser(prog=f"experiment {NAME}")
    parser.add_argument("--realtime", action="store_true",
                        help="also run simulator, estimator and probe under SCHED_FIFO "
                             "(chrt -f 50), as a robot's control computer would")
    parser.add_argument("--cases", default="500,1000,single",
                        help="comma-separated DDS cases: 500, 1000, single (500 Hz with the "
                             "SingleThreadedExecutor); --realtime adds 500_rt, 1000_rt")
    extra = parser.parse_args(list(options.extra))
    wanted = set(extra.cases.split(","))
    if extra.realtime:
        wanted |= {"500_rt", "1000_rt"}
    moving_us, static_us = _core_update_us(2000 if options.quick else 20000)
    progress.log(f"core update: {moving_us:.1f} us (moving), {static_us:.1f} us (static)")
    all_cases = {"500": ("500 Hz", "", 500.0, "events", False),
                 "1000": ("1 kHz", "_1khz", 1000.0, "events", False),
                 "single": ("500 Hz, SingleThreadedExecutor", "_single", 500.0, "single", False),
                 "500_rt": ("500 Hz, SCHED_FIFO", "_rt", 500.0, "events", True),
                 "1000_rt": ("1 kHz, SCHED_FIFO", "_1khz_rt", 1000.0, "events", True)}
    unknown = wanted - set(all_cases)
    if unknown:
        raise ValueError(f"unknown --cases {sorted(unknown)}; known: {sorted(all_cases)}")
    cases = [c for key, c in all_cases.items() if key in wanted]
    metrics = {"update_us_median": moving_us, "update_us_median_static": static_us,
               "duration_s": seconds, "load_average_1min_at_start": os.getloadavg()[0]}
    results = []
    for label, suffix, rate, executor, realtime in cases:
        r = _dds_run(rate, seconds, options, progress, executor, realtime)
        results.append((label, r))
        metrics.update({f"{k}{suffix}": v for k, v in r.items()})
    rows = [("core update, both arms, encoders moving [us]", f"{moving_us:.1f}", "<= 50"),
            ("core update, both arms, encoders static [us]", f"{static_us:.1f}", "-")]
    for label, r in results:
        target = "<= 2 ms p99, 0 dropped" if label == "500 Hz" else "-"
        rows.append((f"{label}: latency p50 / p99 / max [ms]",
                     f"{r['latency_ms_p50']:.3f} / {r['latency_ms_p99']:.3f} / "
                     f"{r['latency_ms_max']:.2f}", target))
        rows.append((f"{label}: node's own processing p50 / p99 [ms]",
                     f"{r['node_processing_ms_p50']:.3f} / {r['node_processing_ms_p99']:.3f}",
                     "-"))
        rows.append((f"{label}: wrench rate [Hz], dropped / pairs; node rejected, unpaired",
                     f"{r['rate_hz']:.1f}, {r['dropped']} / {r['pairs']}; "
                     f"{r['node_rejected']}, {r['node_unpaired']}", "-"))
    notes = ["latency = wrench receive - later input receive (same stamp), in one probe "
             "process: node processing + one DDS hop; sim at real_time_factor 1; estimator "
             "with rclpy's EventsExecutor unless the case says otherwise.",
             f"1-minute load average at the start: {metrics['load_average_1min_at_start']:.2f} "
             f"on {os.cpu_count()} cores (other processes' load shows in the tails)."]
    return ExperimentResult(metrics=metrics, table_header=("measure", "value", "target"),
                            table_rows=rows, artifacts=[options.plots_dir], notes=notes)
