"""The stiction-reduction routine of thesis 3.2, as a synchronous state machine.

Each joint in turn, in position mode (the servo is a PD without integral term, so the motor
torque follows the position error): from rest, ramp the position reference slowly one way
until the joint has moved `move_threshold_rad` from where it rested; record the position
error (reference - actual) and the motor current at breakaway; go back to the starting
reference and let it settle; do the other direction; then command actual + the mean of the two
errors, where the motor applies the least torque against stiction.

Drive it with `update(t_s, positions_rad, currents_a)` at the sensor rate (the node does so
on every joint_states/motor_currents pair, an in-process experiment on every simulator
sample); it returns the position references to command now for all its joints.

Beyond the thesis: the two breakaway currents also give the friction-free load torque. With
a direction-dependent gearbox efficiency the breakaway torques are tau_m+ = (tau_L + F) / eta
and tau_m- = eta (tau_L - F) (tau_L > F), so tau_L = (eta tau_m+ + tau_m- / eta) / 2 (signs
handled generally in `MotorModel.breakaway_load`): `load_torque_from_breakaway`.

ROS-free; SI units; times on any monotonic clock [s].
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ubot5_driver.motor_model import BreakawayLoad, MotorModel

PHASES = ("settle", "ramp_up", "return", "ramp_down", "hold", "midpoint", "done")


class StictionRoutineError(ValueError):
    """Bad samples or settings."""


@dataclass
class StictionResult:
    """Per-joint outcome, arrays in `joint_names` order (NaN where a joint failed).

    high_*: ramping the reference up (+ direction); low_*: ramping it down (- direction).
    errors: reference - actual when the joint had moved the threshold [rad]; currents: mean
    measured current just before the joint started to move (breakaway) [A].
    """

    joint_names: tuple[str, ...]
    low_error_rad: np.ndarray
    high_error_rad: np.ndarray
    low_current_a: np.ndarray
    high_current_a: np.ndarray
    midpoint_reference_rad: np.ndarray  # commanded at the end (start reference if failed)
    start_reference_rad: np.ndarray
    final_position_rad: np.ndarray
    final_current_a: np.ndarray  # mean over the last settle at the midpoint [A]
    joint_duration_s: np.ndarray
    succeeded: np.ndarray  # bool per joint
    duration_s: float = 0.0
    cancelled: bool = False
    messages: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(not self.cancelled and np.all(self.succeeded))

    @property
    def message(self) -> str:
        if self.cancelled:
            head = "cancelled: start references restored"
        elif self.success:
            head = f"stiction reduced on {len(self.joint_names)} joints"
        else:
            head = f"{int(np.count_nonzero(~self.succeeded))} joint(s) failed"
        detail = "; ".join(self.messages)
        return f"{head} in {self.duration_s:.1f} s" + (f" ({detail})" if detail else "")


def load_torque_from_breakaway(i_plus_a, i_minus_a, model: MotorModel) -> BreakawayLoad:
    """Friction-free load torque and static friction [N m] of the model's joints from the
    breakaway currents [A] moving + (`high_current_a`) and - (`low_current_a`), with the
    model's efficiency and current scale (nominal 0.70 unless calibrated)."""
    return model.breakaway_load(i_plus_a, i_minus_a)


class StictionRoutine:
    """Thesis 3.2 on a set of joints (one arm), one joint at a time, in the given order.

    move_threshold_rad: motion that counts as breakaway (0.003 rad worked in the thesis).
    ramp_rate_rad_s: reference ramp rate [rad/s].
    settle_s: rest before each ramp and after each return / the midpoint [s].
    timeout_s: per ramp; a joint that does not move within it (e.g. current-limited) fails,
        is put back to its start reference and the routine goes on [s].
    max_excursion_rad: a ramp also gives up beyond this reference excursion [rad].
    onset_rad: motion taken as the start of breakaway for the current reading [rad].
    current_window_s: the breakaway current is the mean over this window just before onset.
    start_references_rad: the references the joints hold now (mapping or sequence); None:
        the positions of the first sample (the joints are then re-referenced where they are).
    """

    def __init__(self, joint_names, move_threshold_rad: float = 0.003,
                 ramp_rate_rad_s: float = 0.01, settle_s: float = 0.3, timeout_s: float = 10.0,
                 max_excursion_rad: float = 0.15, onset_rad: float = 0.0003,
                 current_window_s: float = 0.01, start_references_rad=None):
        self.joint_names = tuple(joint_names)
        n = len(self.joint_names)
        if n == 0:
            raise StictionRoutineError("no joints")
        checks = {"move_threshold_rad": move_threshold_rad, "ramp_rate_rad_s": ramp_rate_rad_s,
                  "settle_s": settle_s, "timeout_s": timeout_s,
                  "max_excursion_rad": max_excursion_rad, "onset_rad": onset_rad,
                  "current_window_s": current_window_s}
        for name, value in checks.items():
            if not (np.isfinite(value) and value > 0):
                raise StictionRoutineError(f"{name} must be > 0, got {value}")
        if onset_rad > move_threshold_rad:
            raise StictionRoutineError("onset_rad must not exceed move_threshold_rad")
        self.move_threshold_rad = float(move_threshold_rad)
        self.ramp_rate_rad_s = float(ramp_rate_rad_s)
        self.settle_s = float(settle_s)
        self.timeout_s = float(timeout_s)
        self.max_excursion_rad = float(max_excursion_rad)
        self.onset_rad = float(onset_rad)
        self.current_window_s = float(current_window_s)
        self._start_refs = None
        if start_references_rad is not None:
            if isinstance(start_references_rad, dict):
                missing = [j for j in self.joint_names if j not in start_references_rad]
                if missing:
                    raise StictionRoutineError(f"start references lack {missing}")
                refs = [start_references_rad[j] for j in self.joint_names]
            else:
                refs = start_references_rad
            self._start_refs = self._vector(refs, "start references [rad]")
        nan = np.full(n, np.nan)
        self._result = StictionResult(
            joint_names=self.joint_names, low_error_rad=nan.copy(), high_error_rad=nan.copy(),
            low_current_a=nan.copy(), high_current_a=nan.copy(),
            midpoint_reference_rad=nan.copy(), start_reference_rad=nan.copy(),
            final_position_rad=nan.copy(), final_current_a=nan.copy(),
            joint_duration_s=nan.copy(), succeeded=np.zeros(n, dtype=bool))
        self._refs: np.ndarray | None = None
        self._t0: float | None = None
        self._t_last: float | None = None
        self._joint = 0
        self._phase = "settle"
        self._phase_t = 0.0
        self._joint_t = 0.0
        self._rest_pos = 0.0
        self._onset_current: float | None = None
        self._recent: deque[tuple[float, float]] = deque()
        self._settle_currents: list[float] = []
        self._done = False
        self._finished_returned = False

    # State -----------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._done

    @property
    def result(self) -> StictionResult | None:
        """The outcome once `done` (None before)."""
        return self._result if self._done else None

    @property
    def phase(self) -> str:
        return "done" if self._done else self._phase

    @property
    def joint_index(self) -> int:
        return min(self._joint, len(self.joint_names) - 1)

    @property
    def joint_name(self) -> str:
        return self.joint_names[self.joint_index]

    @property
    def start_references_rad(self) -> dict[str, float] | None:
        if self._start_refs is None:
            return None
        return dict(zip(self.joint_names, self._start_refs.tolist()))

    def references(self) -> dict[str, float] | None:
        """The references commanded now (None before the first sample)."""
        if self._refs is None:
            return None
        return dict(zip(self.joint_names, self._refs.tolist()))

    def _vector(self, values, what: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (len(self.joint_names),):
            raise StictionRoutineError(f"{what}: expected {len(self.joint_names)} values, got "
                                       f"shape {array.shape}")
        if not np.all(np.isfinite(array)):
            raise StictionRoutineError(f"{what}: NaN/Inf rejected")
        return array.copy()

    # Control ---------------------------------------------------------------------------------
    def cancel(self) -> dict[str, float] | None:
        """Stop; returns the start references to command (None if never started)."""
        if not self._done:
            self._result.cancelled = True
            self._finish(self._t_last if self._t_last is not None else 0.0)
        self._finished_returned = True
        if self._start_refs is None:
            return None
        self._refs = self._start_refs.copy()
        return self.start_references_rad

    def update(self, t_s: float, positions_rad, currents_a) -> dict[str, float] | None:
        """One sample; returns the references to command now (every joint of the routine), or
        None once done and the final references were returned."""
        if self._done:
            if self._finished_returned:
                return None
            self._finished_returned = True
            return self.references()
        if not np.isfinite(t_s):
            raise StictionRoutineError("time must be finite")
        q = self._vector(positions_rad, "positions [rad]")
        i = self._vector(currents_a, "currents [A]")
        if self._t0 is None:
            self._t0 = self._t_last = float(t_s)
            if self._start_refs is None:
                self._start_refs = q.copy()
            self._refs = self._start_refs.copy()
            self._result.start_reference_rad[:] = self._start_refs
            self._begin_joint(float(t_s))
        if t_s < self._t_last:
            raise StictionRoutineError(f"time went backwards ({t_s} < {self._t_last})")
        self._t_last = float(t_s)
        self._step(float(t_s), q, i)
        if self._done:
            self._finished_returned = True
        return self.references()

    def _begin_joint(self, t_s: float) -> None:
        self._phase = "settle"
        self._phase_t = t_s
        self._joint_t = t_s
        self._recent.clear()

    def _enter(self, phase: str, t_s: float) -> None:
        self._phase = phase
        self._phase_t = t_s
        self._onset_current = None
        self._recent.clear()
        self._settle_currents = []

    def _step(self, t: float, q: np.ndarray, i: np.ndarray) -> None:
        j = self._joint
        r = self._result
        r0 = self._start_refs[j]
        elapsed = t - self._phase_t
        pos, cur = q[j], i[j]
        phase = self._phase
        if phase in ("settle", "return"):
            if elapsed >= self.settle_s:
                self._rest_pos = pos
                self._enter("ramp_up" if phase == "settle" else "ramp_down", t)
            return
        if phase in ("ramp_up", "ramp_down"):
            sign = 1.0 if phase == "ramp_up" else -1.0
            self._refs[j] = r0 + sign * self.ramp_rate_rad_s * elapsed
            moved = sign * (pos - self._rest_pos)
            if self._onset_current is None and moved >= self.onset_rad:
                window = [c for (tc, c) in self._recent if tc >= t - self.current_window_s]
                self._onset_current = float(np.mean(window)) if window else float(cur)
            self._recent.append((t, cur))
            while self._recent and self._recent[0][0] < t - 2 * self.current_window_s:
                self._recent.popleft()
            if moved >= self.move_threshold_rad:
                error = self._refs[j] - pos
                current = self._onset_current if self._onset_current is not None else cur
                if sign > 0:
                    r.high_error_rad[j], r.high_current_a[j] = error, current
                    self._refs[j] = r0
                    self._enter("return", t)
                else:
                    r.low_error_rad[j], r.low_current_a[j] = error, current
                    self._enter("hold", t)  # reference stays where it broke away
                return
            if elapsed > self.timeout_s or self.ramp_rate_rad_s * elapsed > self.max_excursion_rad:
                direction = "up" if sign > 0 else "down"
                r.messages.append(f"{self.joint_names[j]} did not move {self.move_threshold_rad} "
                                  f"rad ramping {direction} within {elapsed:.1f} s")
                self._refs[j] = r0
                r.midpoint_reference_rad[j] = r0
                self._enter("midpoint", t)
            return
        if phase == "hold":
            if elapsed >= self.settle_s:
                mid = pos + 0.5 * (r.low_error_rad[j] + r.high_error_rad[j])
                self._refs[j] = mid
                r.midpoint_reference_rad[j] = mid
                self._enter("midpoint", t)
            return
        if phase == "midpoint":
            if elapsed >= 0.5 * self.settle_s:
                self._settle_currents.append(cur)
            if elapsed >= self.settle_s:
                r.final_position_rad[j] = pos
                r.final_current_a[j] = (float(np.mean(self._settle_currents))
                                        if self._settle_currents else cur)
                r.succeeded[j] = bool(np.isfinite(r.low_error_rad[j])
                                      and np.isfinite(r.high_error_rad[j]))
                r.joint_duration_s[j] = t - self._joint_t
                self._joint += 1
                if self._joint >= len(self.joint_names):
                    self._finish(t)
                else:
                    self._begin_joint(t)

    def _finish(self, t: float) -> None:
        self._done = True
        self._phase = "done"
        self._result.duration_s = float(t - self._t0) if self._t0 is not None else 0.0
