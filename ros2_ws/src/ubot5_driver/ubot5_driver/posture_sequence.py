"""Smooth joint-space motion through a sequence of postures (minimum-jerk segments)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class PostureSequenceError(ValueError):
    """A posture sequence that cannot be played (mismatched joints, bad durations, NaN)."""


@dataclass(frozen=True)
class Posture:
    """Target joint positions [rad] reached `move_s` [s] after the previous one, held `hold_s`."""

    name: str
    positions_rad: np.ndarray
    move_s: float
    hold_s: float = 0.0


class PostureSequence:
    """Joint positions and velocities at any time along the sequence, looping if asked."""

    def __init__(self, joint_names, start_rad, postures: list[Posture], loop: bool = False):
        self.joint_names = tuple(joint_names)
        n = len(self.joint_names)
        start = np.asarray(start_rad, dtype=float)
        if start.shape != (n,) or not np.all(np.isfinite(start)):
            raise PostureSequenceError(f"start posture needs {n} finite values")
        if not postures:
            raise PostureSequenceError("no postures")
        for p in postures:
            if p.positions_rad.shape != (n,) or not np.all(np.isfinite(p.positions_rad)):
                raise PostureSequenceError(f"posture '{p.name}' needs {n} finite values")
            if p.move_s <= 0 or p.hold_s < 0:
                raise PostureSequenceError(f"posture '{p.name}': move_s > 0 and hold_s >= 0")
        self.loop = loop
        self._postures = postures
        self._start = start
        self.duration_s = sum(p.move_s + p.hold_s for p in postures)

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, str]:
        """Positions [rad], velocities [rad/s] and the name of the posture being approached."""
        if self.loop and t_s >= self.duration_s:
            t_s %= self.duration_s
        previous = self._start
        for p in self._postures:
            if t_s < p.move_s:
                s = t_s / p.move_s
                shape = 10 * s**3 - 15 * s**4 + 6 * s**5
                rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / p.move_s
                delta = p.positions_rad - previous
                return previous + shape * delta, rate * delta, p.name
            t_s -= p.move_s
            if t_s < p.hold_s:
                return p.positions_rad.copy(), np.zeros_like(previous), p.name
            t_s -= p.hold_s
            previous = p.positions_rad
        last = self._postures[-1]
        return last.positions_rad.copy(), np.zeros_like(previous), last.name

    def finished(self, t_s: float) -> bool:
        return not self.loop and t_s >= self.duration_s


def postures_from_config(joint_names, entries: list[dict]) -> list[Posture]:
    """Postures from config entries {name, move_s, hold_s, positions_rad: {joint: value}}.

    Joints a posture does not name keep their value from the previous posture (0 at first).
    """
    names = list(joint_names)
    current = np.zeros(len(names))
    out = []
    for entry in entries:
        positions = dict(entry.get("positions_rad", {}))
        unknown = set(positions) - set(names)
        if unknown:
            raise PostureSequenceError(
                f"posture '{entry.get('name')}': unknown joints {sorted(unknown)}")
        current = current.copy()
        for joint, value in positions.items():
            current[names.index(joint)] = float(value)
        out.append(Posture(str(entry.get("name", f"posture {len(out) + 1}")), current,
                           float(entry.get("move_s", 2.0)), float(entry.get("hold_s", 0.0))))
    return out
