"""Taring motor currents: record the joint torques of an arm at rest, after they settle.

The thesis (3.3) found that letting the arm rest for 30 s before taring cut its worst 4 N
direction error from 43 to 16 deg: the current sense drifts thermally after the arm moved
(a couple of hundred mA over a few seconds after a 1.5 A step). `TareRecorder` keeps a short
history of (time, positions, currents) samples and decides that readings have settled when,
over the last `window_s`, the least-squares slope of every channel's current (the slope of
its moving mean) is below `slope_threshold_a_per_s` and no joint moved more than
`still_rad`; a wait ends there or after `max_wait_s`, whichever comes first.

ROS-free; times in seconds on any monotonic clock (the simulator's stamps), SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ubot5_driver.motor_model import MotorModel


class TareError(ValueError):
    """Bad samples (wrong lengths, NaN/Inf) or no data to tare from."""


class _Samples:
    """Append-only sample arrays with cheap dropping of the oldest rows."""

    def __init__(self, n: int, capacity: int = 1024):
        self._t = np.empty(capacity)
        self._q = np.empty((capacity, n))
        self._i = np.empty((capacity, n))
        self._start = 0
        self._end = 0

    def __len__(self) -> int:
        return self._end - self._start

    def append(self, t: float, q: np.ndarray, i: np.ndarray) -> None:
        if self._end == self._t.size:
            count = len(self)
            if count > self._t.size // 2:  # grow
                cap = 2 * self._t.size
                for name in ("_t", "_q", "_i"):
                    old = getattr(self, name)
                    new = np.empty((cap,) + old.shape[1:])
                    new[:count] = old[self._start:self._end]
                    setattr(self, name, new)
            else:  # compact
                for name in ("_t", "_q", "_i"):
                    arr = getattr(self, name)
                    arr[:count] = arr[self._start:self._end]
            self._start, self._end = 0, count
        self._t[self._end] = t
        self._q[self._end] = q
        self._i[self._end] = i
        self._end += 1

    def drop_before(self, t: float) -> None:
        self._start += int(np.searchsorted(self._t[self._start:self._end], t, side="left"))

    def clear(self) -> None:
        self._start = self._end = 0

    def first_t(self) -> float:
        return float(self._t[self._start])

    def last_t(self) -> float:
        return float(self._t[self._end - 1])

    def since(self, t: float):
        t_all = self._t[self._start:self._end]
        k = self._start + int(np.searchsorted(t_all, t, side="left"))
        return self._t[k:self._end], self._q[k:self._end], self._i[k:self._end]


@dataclass(frozen=True)
class Tare:
    """One arm's tare."""

    joint_names: tuple[str, ...]
    stamp_s: float  # time of the last sample used [s]
    positions_rad: np.ndarray  # mean over the averaging window [rad]
    currents_a: np.ndarray  # mean over the averaging window [A]
    torques_nm: np.ndarray  # motor model (eq. 2.2, calibrated gains) of currents_a [N m]
    settle_wait_s: float  # how long the tare waited for settling [s]
    settled: bool  # the readings met the settling criterion (False: max wait or no settling)
    slopes_a_per_s: np.ndarray  # current slopes over the last window when taken [A/s]
    samples: int  # number of samples averaged


class TareRecorder:
    """Sample history and settling test for one set of joints (an arm).

    joint_names: the joints, in the order of every array.
    model: motor model for the torques (eq. 2.2 with its calibrated gains).
    window_s: settling window, also the averaging window of a settled tare [s].
    slope_threshold_a_per_s: max |d mean current / dt| over the window on every channel [A/s].
    still_rad: max position range over the window on every joint [rad].
    max_wait_s: a wait gives up (settled False) after this long [s].
    average_s: averaging window of an immediate (no settling) tare [s].
    """

    def __init__(self, joint_names, model: MotorModel, window_s: float = 2.0,
                 slope_threshold_a_per_s: float = 0.002, still_rad: float = 0.001,
                 max_wait_s: float = 30.0, average_s: float = 0.2):
        self.joint_names = tuple(joint_names)
        if not self.joint_names:
            raise TareError("no joints")
        if tuple(model.joint_names) != self.joint_names:
            model = model.subset(self.joint_names)
        for name, value in (("window_s", window_s), ("max_wait_s", max_wait_s),
                            ("average_s", average_s),
                            ("slope_threshold_a_per_s", slope_threshold_a_per_s),
                            ("still_rad", still_rad)):
            if not (np.isfinite(value) and value > 0):
                raise TareError(f"{name} must be > 0, got {value}")
        self.model = model
        self.window_s = float(window_s)
        self.slope_threshold_a_per_s = float(slope_threshold_a_per_s)
        self.still_rad = float(still_rad)
        self.max_wait_s = float(max_wait_s)
        self.average_s = float(average_s)
        self._history_s = max(self.window_s, self.average_s) + 0.5
        self._samples = _Samples(len(self.joint_names))
        self._wait_start_s: float | None = None
        self._restart_wait = False

    # Samples ---------------------------------------------------------------------------------
    def add(self, t_s: float, positions_rad, currents_a) -> None:
        """One sample; a time going backwards (a reset) clears the history."""
        n = len(self.joint_names)
        q = np.asarray(positions_rad, dtype=float)
        i = np.asarray(currents_a, dtype=float)
        if q.shape != (n,) or i.shape != (n,):
            raise TareError(f"expected {n} positions and currents, got {q.shape} and {i.shape}")
        if not (np.isfinite(t_s) and np.all(np.isfinite(q)) and np.all(np.isfinite(i))):
            raise TareError("NaN/Inf in a sample")
        samples = self._samples
        if len(samples) and t_s <= samples.last_t():
            if t_s < samples.last_t():
                self.clear()
            else:
                return  # duplicate stamp
        samples.append(float(t_s), q, i)
        if self._restart_wait:
            self._wait_start_s = float(t_s)
            self._restart_wait = False
        samples.drop_before(t_s - self._history_s)

    def clear(self) -> None:
        self._samples.clear()
        self._restart_wait = self._wait_start_s is not None  # a wait restarts at the next sample

    @property
    def latest_time_s(self) -> float | None:
        return self._samples.last_t() if len(self._samples) else None

    def _last(self, span_s: float):
        if not len(self._samples):
            raise TareError("no samples yet")
        return self._samples.since(self._samples.last_t() - span_s)

    # Settling --------------------------------------------------------------------------------
    def slopes_a_per_s(self) -> np.ndarray | None:
        """Least-squares slope of each channel's current over the last window [A/s], or None
        while the history spans less than a window."""
        samples = self._samples
        if not len(samples) or samples.last_t() - samples.first_t() < self.window_s * 0.999:
            return None
        t, _, i = self._last(self.window_s)
        if t.size < 3:
            return None
        tc = t - t.mean()
        return (tc @ (i - i.mean(axis=0))) / (tc @ tc)

    def is_settled(self) -> bool:
        """A full window at rest with every current slope below the threshold."""
        slopes = self.slopes_a_per_s()
        if slopes is None:
            return False
        _, q, _ = self._last(self.window_s)
        still = np.all(np.ptp(q, axis=0) <= self.still_rad)
        return bool(still and np.all(np.abs(slopes) < self.slope_threshold_a_per_s))

    def begin(self, t_s: float | None = None) -> None:
        """Start waiting for the readings to settle (at `t_s`, default the latest sample)."""
        start = t_s if t_s is not None else self.latest_time_s
        if start is None:
            raise TareError("no samples yet")
        self._wait_start_s = float(start)
        self._restart_wait = False

    @property
    def waiting(self) -> bool:
        return self._wait_start_s is not None

    def poll(self) -> Tare | None:
        """During a wait: the tare once settled (or at the max wait), else None.

        History from before `begin` counts, so an arm that has long been at rest tares at once.
        """
        if self._wait_start_s is None:
            raise TareError("poll() without begin()")
        if not len(self._samples):
            return None
        waited = max(0.0, self._samples.last_t() - self._wait_start_s)
        settled = self.is_settled()
        if not settled and waited < self.max_wait_s:
            return None
        self._wait_start_s = None
        span = self.window_s if settled else min(self.average_s, self.window_s)
        return self._tare(span, waited, settled)

    def tare_now(self) -> Tare:
        """An immediate tare: means over the last `average_s`; `settled` says whether the
        readings happened to meet the criterion."""
        return self._tare(self.average_s, 0.0, self.is_settled())

    def _tare(self, span_s: float, waited_s: float, settled: bool) -> Tare:
        t, q, i = self._last(span_s)
        currents = i.mean(axis=0)
        slopes = self.slopes_a_per_s()
        return Tare(joint_names=self.joint_names, stamp_s=float(t[-1]),
                    positions_rad=q.mean(axis=0), currents_a=currents,
                    torques_nm=self.model.joint_torques_nm(currents, mode="backdriven"),
                    settle_wait_s=float(waited_s), settled=bool(settled),
                    slopes_a_per_s=(slopes if slopes is not None
                                    else np.full(len(self.joint_names), np.nan)),
                    samples=int(t.size))
