"""Operator console: does the page update at >= 10 Hz without falling behind?

The simulator (real time), motor interface and force estimator run as their own processes
(500 Hz currents, odometry and wrenches, 10 Hz temperatures), with the console node; headless
Chromium (Debian's /usr/bin/chromium, Playwright) opens the page. Two cases: the sensor
streams only, and the same plus planner layers (a 150 x 150 grid, its potential image and a
400-point path) republished at 10 Hz by a load publisher in this process, as a replanning
planner would.

Per case, from the page (`window.ubot5Console.stats()`): the rate of state messages, their
arrival intervals, latency = page receive time - the bridge's update time (same machine
clock), the age of the robot pose when it reaches the page (latency + the sample's age at the
update), and the drift of the latency from the first to the last third of the run (a
bridge or page that falls behind shows a growing latency); from the bridge: its update time
and the publishes it skipped for a busy client; CPU use of the console process.
"""

from __future__ import annotations

import os
import re
import threading
import time
from pathlib import Path

import numpy as np

from ubot5_experiments.framework import ExperimentOptions, ExperimentResult, Progress
from ubot5_experiments.node_processes import ROOT, Background, isolated_ros_env

NAME = "console_updates"
DESCRIPTION = "operator console: page update rate, latency and drift in headless Chromium"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic", "--disable-extensions"]
_URL = re.compile(r"operator console at (http://\S+/)")


class _LayerLoad:
    """Publishes planner-like layers (grid once, potential and path at `rate_hz`)."""

    def __init__(self, env: dict, size: int, rate_hz: float):
        import rclpy
        from nav_msgs.msg import OccupancyGrid
        from nav_msgs.msg import Path as PathMsg
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Image

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = Node("console_updates_layers", context=self.context)
        self._grid_pub = self.node.create_publisher(OccupancyGrid, "planner/grid", latched)
        self._potential_pub = self.node.create_publisher(Image, "planner/potential", latched)
        self._path_pub = self.node.create_publisher(PathMsg, "planner/path", latched)
        self._types = (OccupancyGrid, Image, PathMsg)
        self.size, self.period_s = size, 1.0 / rate_hz
        self.published = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from geometry_msgs.msg import PoseStamped

        occupancy_grid, image_type, path_type = self._types
        n, res = self.size, 5.0 / self.size
        grid = occupancy_grid()
        grid.header.frame_id = "odom"
        grid.info.width = grid.info.height = n
        grid.info.resolution = res
        grid.info.origin.position.x = grid.info.origin.position.y = -2.5
        grid.info.origin.orientation.w = 1.0
        cells = np.zeros((n, n), dtype=np.int8)
        cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
        grid.data = cells.ravel().tolist()
        self._grid_pub.publish(grid)
        xs = np.linspace(-2.5, 2.5, n)
        rng = np.random.default_rng(0)
        k = 0
        while not self._stop.is_set():
            t0 = time.monotonic()
            gx, gy = 2.0 * np.cos(0.1 * k), 2.0 * np.sin(0.1 * k)  # a moving goal
            dist = np.hypot(xs[None, :] - gx, xs[:, None] - gy)
            values = (-8.0 * dist / dist.max() + 1e-3 * rng.standard_normal((n, n)))
            image = image_type(height=n, width=n, encoding="32FC1", is_bigendian=0, step=4 * n)
            image.header.frame_id = "odom"
            image.data = values.astype("<f4").tobytes()
            self._potential_pub.publish(image)
            path = path_type()
            path.header.frame_id = "odom"
            for s in np.linspace(0.0, 1.0, 400):
                pose = PoseStamped()
                pose.pose.position.x, pose.pose.position.y = s * gx, s * gy
                path.poses.append(pose)
            self._path_pub.publish(path)
            self.published += 1
            k += 1
            self._stop.wait(max(0.0, self.period_s - (time.monotonic() - t0)))

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a process and its children that were waited for."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _browser_cpu_seconds() -> float:
    """CPU time [s] of all Chromium processes (this experiment's browser)."""
    total = 0.0
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if b"/usr/lib/chromium/" in (proc / "cmdline").read_bytes():
                    total += _cpu_seconds(int(proc.name))
            except (OSError, ProcessLookupError, IndexError):
                continue
    return total


def _console_pid(console: Background) -> int:
    """The console_node Python process under scripts/console.sh."""
    for _ in range(50):
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                cmdline = (proc / "cmdline").read_bytes().decode(errors="replace")
                if "console_node" in cmdline and "python" in cmdline and \
                        os.getpgid(int(proc.name)) == console.process.pid:
                    return int(proc.name)
            except (OSError, ProcessLookupError):
                continue
        time.sleep(0.1)
    raise RuntimeError("console_node process not found")


def _percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else float("nan")


def _measure(browser, url: str, seconds: float, console_pid: int, label: str,
             progress: Progress) -> tuple[dict, dict]:
    page = browser.new_page(viewport={"width": 1600, "height": 1300})
    try:
        page.goto(url)
        page.wait_for_function("() => window.ubot5Console && window.ubot5Console.state",
                               timeout=20_000)
        time.sleep(2.0)  # the page's first frames and the layers' first arrival
        start_stats = page.evaluate("() => window.ubot5Console.stats()")
        cpu0, browser0, wall0 = _cpu_seconds(console_pid), _browser_cpu_seconds(), \
            time.monotonic()
        while time.monotonic() - wall0 < seconds:
            time.sleep(1.0)
            progress.update(label, int(time.monotonic() - wall0), int(seconds))
        elapsed = time.monotonic() - wall0
        cpu = (_cpu_seconds(console_pid) - cpu0) / elapsed
        browser_cpu = (_browser_cpu_seconds() - browser0) / elapsed
        stats = page.evaluate("() => window.ubot5Console.stats()")
        state = page.evaluate("() => window.ubot5Console.state")
    finally:
        page.close()
    skip = start_stats["states"]
    first_arrival = stats["arrivalsMs"][-(stats["states"] - skip)] if stats["states"] > skip \
        else None
    keep = [i for i, t in enumerate(stats["arrivalsMs"]) if first_arrival is not None
            and t >= first_arrival]
    arrivals = np.array([stats["arrivalsMs"][i] for i in keep])
    latency = np.array([stats["latencyMs"][i] for i in keep])
    pose_age = np.array([v for v in (stats["poseAgeMs"][i] for i in keep) if v is not None])
    intervals = np.diff(arrivals)
    third = max(1, len(latency) // 3)
    span_s = (arrivals[-1] - arrivals[0]) / 1000.0 if len(arrivals) > 1 else float("nan")
    metrics = {
        "rate_hz": (len(arrivals) - 1) / span_s if span_s > 0 else 0.0,
        "interval_p50_ms": _percentile(intervals, 50),
        "interval_p95_ms": _percentile(intervals, 95),
        "interval_max_ms": float(intervals.max()) if len(intervals) else float("nan"),
        "latency_p50_ms": _percentile(latency, 50),
        "latency_p95_ms": _percentile(latency, 95),
        "latency_p99_ms": _percentile(latency, 99),
        "latency_max_ms": float(latency.max()) if len(latency) else float("nan"),
        "latency_drift_ms": float(np.median(latency[-third:]) - np.median(latency[:third])),
        "pose_age_p50_ms": _percentile(pose_age, 50),
        "pose_age_p95_ms": _percentile(pose_age, 95),
        "page_render_p50_ms": _percentile(stats["renderMs"], 50),
        "bridge_update_p50_ms": state["stats"]["p50_ms"],
        "bridge_update_max_ms": state["stats"]["max_ms"],
        "bridge_skipped_publishes": state["stats"]["skipped_publishes"],
        "console_cpu_fraction": cpu,
        "browser_cpu_fraction": browser_cpu,
        "states": len(arrivals),
    }
    series = {"t_s": ((arrivals - arrivals[0]) / 1000.0).tolist(), "latency_ms": latency.tolist()}
    return metrics, series


def _plot(series_by_case: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for label, series in series_by_case.items():
        axes[0].plot(series["t_s"], series["latency_ms"], lw=0.8, label=label)
        intervals = np.diff(np.array(series["t_s"])) * 1000.0
        axes[1].hist(intervals, bins=np.arange(0, 160, 5), histtype="step", label=label)
    axes[0].set(xlabel="time [s]", ylabel="latency [ms]",
                title="bridge update -> page (state messages)")
    axes[1].set(xlabel="interval between state messages [ms]", ylabel="count",
                title="arrival intervals (20 Hz = 50 ms)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(options: ExperimentOptions, progress: Progress) -> ExperimentResult:
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        raise RuntimeError("no /usr/bin/chromium: run scripts/setup.sh as root or "
                           "apt-get install chromium chromium-driver")
    out = options.plots_dir
    out.mkdir(parents=True, exist_ok=True)
    seconds = 8.0 if options.quick else 30.0
    env = isolated_ros_env()
    procs = []
    load = None
    try:
        sim = Background([str(ROOT / "scripts" / "sim.sh"), "-p", f"seed:={options.seed}"],
                         out / "sim.log", env)
        procs.append(sim)
        if not sim.wait_for_output("uBot-5 simulator up", 30.0):
            raise RuntimeError(f"simulator did not start:\n{sim.output()}")
        for package, node in (("ubot5_driver", "motor_interface_node"),
                              ("ubot5_force", "force_estimator_node")):
            procs.append(Background([str(ROOT / "scripts" / "bin" / "ros2"), "run", package,
                                     node], out / f"{node}.log", env))
        console = Background([str(ROOT / "scripts" / "console.sh"), "-p", "port:=0"],
                             out / "console.log", env)
        procs.append(console)
        if not console.wait_for_output("operator console at", 30.0):
            raise RuntimeError(f"console did not start:\n{console.output()}")
        url = _URL.search(console.output()).group(1)
        pid = _console_pid(console)
        progress.log(f"console at {url} (pid {pid}); load average {os.getloadavg()[0]:.1f}")
        metrics, series = {}, {}
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                         args=CHROMIUM_ARGS)
            try:
                metrics["sensors"], series["sensors"] = _measure(
                    browser, url, seconds, pid, "sensors only", progress)
                load = _LayerLoad(env, 150, 10.0)
                metrics["sensors_layers"], series["sensors + 150x150 layers at 10 Hz"] = \
                    _measure(browser, url, seconds, pid, "sensors + layers", progress)
                metrics["sensors_layers"]["layer_messages_published"] = load.published
            finally:
                browser.close()
        load_average = os.getloadavg()[0]
    finally:
        if load is not None:
            load.close()
        for proc in reversed(procs):
            proc.stop()
    plot = out / "console_updates.png"
    _plot(series, plot)
    rows = []
    for case, m in metrics.items():
        rows.append((case, f"{m['rate_hz']:.1f}", f"{m['interval_p95_ms']:.0f}",
                     f"{m['latency_p50_ms']:.1f} / {m['latency_p95_ms']:.1f} / "
                     f"{m['latency_max_ms']:.0f}", f"{m['latency_drift_ms']:+.1f}",
                     f"{m['pose_age_p50_ms']:.1f}", f"{m['bridge_update_p50_ms']}",
                     f"{100 * m['console_cpu_fraction']:.0f} %",
                     f"{100 * m['browser_cpu_fraction']:.0f} %"))
    all_metrics = {**{f"{case}_{k}": v for case, m in metrics.items() for k, v in m.items()},
                   "update_rate_hz_setting": 20.0, "run_seconds": seconds,
                   "load_average_1min": load_average,
                   "min_rate_hz": min(m["rate_hz"] for m in metrics.values())}
    notes = [f"target: >= 10 Hz, no latency growth; 1-min load average at the end "
             f"{load_average:.1f} on {os.cpu_count()} cores (shared machine: timings are noisy)"]
    return ExperimentResult(
        metrics=all_metrics,
        table_header=("case", "rate [Hz]", "interval p95 [ms]", "latency p50 / p95 / max [ms]",
                      "drift [ms]", "pose age p50 [ms]", "bridge update p50 [ms]",
                      "console CPU", "browser CPU"),
        table_rows=rows, artifacts=[plot], notes=notes)
