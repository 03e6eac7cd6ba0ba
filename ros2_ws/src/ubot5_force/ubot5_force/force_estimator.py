"""Endpoint force from motor currents (thesis chapter 3, eq. 3.3), ROS-free core.

For each arm (joints tilt, pan, twist, elbow; 3 x 4 linear Jacobian J in base_link axes)::

    tau      = k * (I - I_corr)                      joint torque from motor current [N m]
    tau_ext  = (g(q) - g(q_tare)) - (tau - tau_tare)  external joint torque          [N m]
    f        = (J J^T + lambda^2 I)^-1 J tau_ext      endpoint force on the arm       [N]

Sign convention. `f` is the force the environment applies *to* the end-effector (the one the
simulator's fixture applies, and the one a string and weight would), in base_link axes. At
rest, tau_motor = g(q) - J^T f, hence the minus sign in front of (tau - tau_tare): the thesis
writes f = (J^T)# tau with tau the torque "due to the load".

Methods
-------
- ``"project"``: k = gain_j * Kt Rg Rp / eta (eq. 2.2 nominal, times a per-joint gain
  calibrated by ubot5_driver: `joint_torque_gains.yaml`; gain 1 when absent), gravity from
  the Pinocchio model (so an arm that moved after its tare reads ~0, which the thesis's method
  cannot), damped least squares near singularities, optional generalized-momentum observer
  (`use_momentum_observer`, for moving arms: f = (J^T)# r with r the observer residual fed
  with tau - (tau_tare - g(q_tare))).
- ``"baseline"``: the thesis's method: k = Kt Rg Rp / eta (eq. 2.2, nominal), tau_ext =
  -(tau - tau_tare), plain Moore-Penrose pseudo-inverse (J J^T)^-1 J (eq. 3.4), no gravity.

Damping (project method). With sigma_min the smallest singular value of J (sqrt of the
smallest eigenvalue of J J^T, in m/rad):
``lambda^2 = 0`` if sigma_min >= eps, else ``lambda^2 = (1 - (sigma_min/eps)^2) lambda_max^2``
(Maciejewski & Klein / Chiaverini's variable damping), with eps = `singular_threshold_m` and
lambda_max = `damping_m`. Away from singularities the result is the exact pseudo-inverse;
near them the force gain along the singular direction is bounded by
max(1/eps, eps/lambda_max^2) N per N m (for lambda_max <= eps). Cheap test first: for a 3x3
SPD matrix A, lambda_min(A) >= 1 / trace(A^-1), so the eigenvalues are computed only near
singularities.

Outputs: the raw force (after an optional dead-band on the magnitude: |f| < dead_band -> 0)
and a first-order low-pass filtered force (cutoff `filter_cutoff_hz`, alpha = 1 -
exp(-2 pi fc dt) with dt from the input stamps; the filter runs on the un-dead-banded force,
the dead-band is applied to its output too; a gap > 0.5 s restarts it).

Caching: the force map P = (J J^T + lambda^2 I)^-1 J (both arms, 2 x 3 x 4), the end-effector
positions and g(q) are recomputed only when an arm or trunk encoder changed. Wheels do not
affect the arms and are ignored.

Tilting base: `set_gravity_base(g)` gives the model gravity in base axes (from the base's
tilt); the default is (0, 0, -9.81), a level base.

Temperature drift: `set_current_offset_correction(arm, offsets_a)` takes a per-joint current
correction [A] (e.g. from a thermal model of the H-bridge) subtracted from the measured
currents before the torque conversion (tares record the corrected currents).

Errors: `ForceEstimatorError` for non-finite values, wrong lengths, unknown or missing joints
and stale inputs (`now_s - stamp_s > max_input_age_s` when `now_s` is given); the state is
left unchanged so the next good sample is processed normally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ubot5_force.arm_model import ARMS, ArmModel, ArmModelError, arm_joint_names
from ubot5_force.momentum_observer import MomentumObserver

METHODS = ("project", "baseline")
TRUNK_JOINT = "trunk_joint"
_FILTER_MAX_GAP_S = 0.5


class ForceEstimatorError(ValueError):
    """An input the estimator cannot use (NaN, wrong length, unknown joint, stale, ...)."""


@dataclass(frozen=True)
class EstimatorConfig:
    """Estimator settings (SI units). See the module docstring for the meaning."""

    method: str = "project"
    damping_m: float = 0.02
    singular_threshold_m: float = 0.04
    dead_band_n: float = 0.0
    filter_cutoff_hz: float = 5.0
    use_momentum_observer: bool = False
    observer_gain_per_s: float = 50.0
    auto_tare: bool = True
    max_input_age_s: float = 0.05

    def validate(self) -> EstimatorConfig:
        if self.method not in METHODS:
            raise ForceEstimatorError(f"method must be one of {METHODS}, not '{self.method}'")
        for name in ("damping_m", "dead_band_n", "max_input_age_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ForceEstimatorError(f"{name} must be finite and >= 0, not {v}")
        for name in ("singular_threshold_m", "filter_cutoff_hz", "observer_gain_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ForceEstimatorError(f"{name} must be finite and > 0, not {v}")
        return self


@dataclass
class ForceEstimate:
    """One update's output, both arms stacked (row 0 left, row 1 right), base_link axes."""

    stamp_s: float
    force_n: np.ndarray  # (2, 3) raw estimate (dead-band applied)
    force_filtered_n: np.ndarray  # (2, 3) low-pass filtered (dead-band applied)
    valid: np.ndarray  # (2,) bool: the arm is tared, its force is meaningful
    end_effector_base_m: np.ndarray  # (2, 3) end-effector centres
    tared_now: tuple[str, ...] = field(default=())  # arms auto-tared by this sample

    def arm_index(self, arm: str) -> int:
        return ARMS.index(arm)


@dataclass
class _Tare:
    stamp_s: float
    positions_rad: np.ndarray  # (4,)
    torques_nm: np.ndarray  # (4,) from (corrected) currents with this estimator's gains
    gravity_nm: np.ndarray  # (4,) g(q_tare) from the model


class _InputMap:
    """Index arrays that pick the trunk + arm joints out of the input vectors."""

    __slots__ = ("n_pos", "n_cur", "pos_src", "q_dst", "v_dst", "cur_src")

    def __init__(self, model: ArmModel, pos_names: tuple[str, ...], cur_names: tuple[str, ...]):
        needed = (TRUNK_JOINT,) + arm_joint_names("left") + arm_joint_names("right")
        for names, what in ((pos_names, "joint_states"), (cur_names, "motor_currents")):
            if len(set(names)) != len(names):
                raise ForceEstimatorError(f"{what}: joint names repeated")
            for name in names:
                if not model.model.existJointName(name):
                    raise ForceEstimatorError(f"{what}: unknown joint '{name}'")
        pos_index = {n: i for i, n in enumerate(pos_names)}
        cur_index = {n: i for i, n in enumerate(cur_names)}
        missing = [n for n in needed if n not in pos_index]
        if missing:
            raise ForceEstimatorError(f"joint_states: missing joints {missing}")
        arm_joints = needed[1:]
        missing = [n for n in arm_joints if n not in cur_index]
        if missing:
            raise ForceEstimatorError(f"motor_currents: missing joints {missing}")
        self.n_pos = len(pos_names)
        self.n_cur = len(cur_names)
        self.pos_src = np.array([pos_index[n] for n in needed], np.intp)
        self.q_dst = np.array([model.joint_q_index(n) for n in needed], np.intp)
        self.v_dst = np.array([model.joint_v_index(n) for n in needed], np.intp)
        self.cur_src = np.array([cur_index[n] for n in arm_joints], np.intp)


def force_maps(jac: np.ndarray, singular_threshold_m: float, damping_m: float,
               plain: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force maps P (k x 3 x 4) with f = P tau_ext, from stacked 3 x 4 Jacobians (k x 3 x 4).

    plain: the Moore-Penrose pseudo-inverse of J^T, (J J^T)^-1 J (eq. 3.4; numpy's SVD pinv if
    J J^T is exactly singular). Else the damped least-squares map (J J^T + lambda^2 I)^-1 J
    with the variable damping of the module docstring. Also returns, per arm, sigma_min (a
    lower bound sqrt(1 / trace((J J^T)^-1)) when far from singular; nan for `plain`) and the
    damping lambda used [m].
    """
    a = jac @ jac.transpose(0, 2, 1)  # J J^T, (k, 3, 3)
    k = jac.shape[0]
    if plain:
        try:
            return np.linalg.solve(a, jac), np.full(k, np.nan), np.zeros(k)
        except np.linalg.LinAlgError:
            return np.linalg.pinv(jac.transpose(0, 2, 1)), np.full(k, np.nan), np.zeros(k)
    eps2 = singular_threshold_m ** 2
    try:
        inv = np.linalg.inv(a)
        # lambda_min(A) >= 1 / trace(A^-1) (>= lambda_min / 3): the cheap singularity test
        lower = 1.0 / (inv[:, 0, 0] + inv[:, 1, 1] + inv[:, 2, 2])
        far = bool((lower >= eps2).all())
    except np.linalg.LinAlgError:
        far = False
    if far:
        return inv @ jac, np.sqrt(lower), np.zeros(k)
    lam_min = np.maximum(np.linalg.eigvalsh(a)[:, 0], 0.0)
    lam2 = np.where(lam_min < eps2, (1.0 - lam_min / eps2) * damping_m ** 2, 0.0)
    a[:, (0, 1, 2), (0, 1, 2)] += lam2[:, None]
    return np.linalg.solve(a, jac), np.sqrt(lam_min), np.sqrt(lam2)


def nominal_torque_per_amp(table=None) -> np.ndarray:
    """Eq. 2.2 (back-driven) nominal joint torque per motor amp, Kt Rg Rp / eta, (2, 4)."""
    if table is None:
        from ubot5_description.actuators import load_actuator_table

        table = load_actuator_table()
    names = arm_joint_names("left") + arm_joint_names("right")
    sub = table.subset(names)
    return (sub.torque_per_amp_nm / sub.gearhead_efficiency).reshape(2, 4)


def gain_multipliers(entries: dict[str, dict]) -> dict[str, float]:
    """Per-joint multipliers on eq. 2.2 (the `gain` of each entry of a gains file)."""
    return {joint: float(entry["gain"]) for joint, entry in entries.items()}


def load_joint_gains(path: Path | str) -> dict[str, float]:
    """Per-joint multipliers on eq. 2.2 from ubot5_driver's calibration file (its `gain`).

    Raises ForceEstimatorError on a missing or malformed file.
    """
    from ubot5_description.joint_torque_gains import GainsFileError, load_gains

    try:
        return gain_multipliers(load_gains(path))
    except GainsFileError as exc:
        raise ForceEstimatorError(str(exc)) from exc


class ForceEstimator:
    """Both arms' endpoint forces from encoder positions and measured motor currents."""

    def __init__(self, config: EstimatorConfig | None = None, model: ArmModel | None = None,
                 table=None, joint_gains: dict[str, float] | None = None):
        self.config = (config or EstimatorConfig()).validate()
        self.model = model or ArmModel()
        nominal = nominal_torque_per_amp(table)
        gains = np.ones((2, 4))
        names = (arm_joint_names("left"), arm_joint_names("right"))
        if joint_gains:
            known = set(names[0] + names[1])
            unknown = [n for n in joint_gains if n not in known]
            if unknown:
                raise ForceEstimatorError(f"gains for unknown arm joints {unknown}")
            for k in range(2):
                for j, name in enumerate(names[k]):
                    gains[k, j] = float(joint_gains.get(name, 1.0))
            if not (np.isfinite(gains).all() and (gains > 0).all()):
                raise ForceEstimatorError("joint gains must be finite and > 0")
        self.joint_gains = gains
        self.baseline = self.config.method == "baseline"
        self.torque_per_amp = nominal if self.baseline else nominal * gains
        self._current_corr = np.zeros((2, 4))
        self._tares: list[_Tare | None] = [None, None]
        self._tau_tare = np.zeros((2, 4))
        self._g_tare = np.zeros((2, 4))
        self._valid = np.zeros(2, bool)
        self._maps: dict[tuple, _InputMap] = {}
        self._force_map = np.zeros((2, 3, 4))  # P = (J J^T + lambda^2 I)^-1 J
        self._force_map_valid = False
        self._last_qa = np.zeros(0)
        self._ee = np.zeros((2, 3))
        self._g = np.zeros((2, 4))
        self._gravity_changed = False
        self._filtered = np.zeros((2, 3))
        self._filter_stamp: float | None = None
        self._omega = 2.0 * math.pi * self.config.filter_cutoff_hz
        self.observer: MomentumObserver | None = None
        self._observer_stamp: float | None = None
        if self.config.use_momentum_observer and not self.baseline:
            self.observer = MomentumObserver(8, self.config.observer_gain_per_s)
        self._rows = self.model.arm_v_stack.ravel()  # the 8 arm rows of v
        self.last_singular_min = np.full(2, np.nan)
        self.last_damping = np.zeros(2)

    # -- configuration ---------------------------------------------------------------------
    def set_gravity_base(self, gravity_base_m_s2) -> None:
        """Gravity in base_link axes [m/s^2] (default (0, 0, -9.81)), e.g. from the base's
        tilt: the model's g(q) follows it from the next update and tare on. Tares keep the
        g(q_tare) of the gravity they were taken under (what their torques balanced)."""
        try:
            self.model.set_gravity(gravity_base_m_s2)
        except ArmModelError as exc:
            raise ForceEstimatorError(str(exc)) from exc
        self._gravity_changed = True

    def set_current_offset_correction(self, arm: str, offsets_a) -> None:
        """Per-joint current correction [A] (tilt, pan, twist, elbow), subtracted from the
        measured currents before the torque conversion (temperature-drift hook)."""
        k = self._arm_index(arm)
        off = np.asarray(offsets_a, dtype=float)
        if off.shape != (4,) or not np.isfinite(off).all():
            raise ForceEstimatorError("current offset correction must be 4 finite values")
        self._current_corr[k] = off

    def is_tared(self, arm: str) -> bool:
        return self._tares[self._arm_index(arm)] is not None

    def tare_of(self, arm: str) -> _Tare | None:
        return self._tares[self._arm_index(arm)]

    @staticmethod
    def _arm_index(arm: str) -> int:
        try:
            return ARMS.index(arm)
        except ValueError:
            raise ForceEstimatorError(f"unknown arm '{arm}' (expected one of {ARMS})") from None

    def tare(self, arm: str, joint_names, positions_rad, currents_a=None, torques_nm=None,
             stamp_s: float = 0.0) -> None:
        """Record an arm's tare: positions [rad] and currents [A] (converted with this
        estimator's torque constants and current correction), or torques [N m] directly.
        `joint_names` name the entries (at least the arm's four joints; others ignored)."""
        k = self._arm_index(arm)
        names = list(joint_names)
        arm_names = arm_joint_names(arm)
        index = {n: i for i, n in enumerate(names)}
        missing = [n for n in arm_names if n not in index]
        if missing:
            raise ForceEstimatorError(f"tare of {arm} arm: missing joints {missing}")
        sel = [index[n] for n in arm_names]
        pos = self._vector(positions_rad, len(names), "tare positions")[sel]
        if (currents_a is None) == (torques_nm is None):
            raise ForceEstimatorError("tare needs currents_a or torques_nm (exactly one)")
        if currents_a is not None:
            cur = self._vector(currents_a, len(names), "tare currents")[sel]
            tau = self.torque_per_amp[k] * (cur - self._current_corr[k])
        else:
            tau = self._vector(torques_nm, len(names), "tare torques")[sel]
        # gravity at the tare posture: evaluate the model there, then restore q
        q_saved = self.model.q.copy()
        try:
            self.model.update(arm_names, pos)
            g = self.model.gravity_torques_nm(arm)
        except ArmModelError as exc:
            raise ForceEstimatorError(str(exc)) from exc
        finally:
            self.model.q[:] = q_saved
            self._invalidate_model_cache()
        self._tares[k] = _Tare(float(stamp_s), pos.copy(), tau.copy(), g.copy())
        self._tau_tare[k] = tau
        self._g_tare[k] = g
        self._valid[k] = True

    def clear_tare(self, arm: str) -> None:
        k = self._arm_index(arm)
        self._tares[k] = None
        self._tau_tare[k] = 0.0
        self._g_tare[k] = 0.0
        self._valid[k] = False

    def _invalidate_model_cache(self) -> None:
        self.model._kin_valid = self.model._grav_valid = self.model._dyn_valid = False
        self._force_map_valid = False

    @staticmethod
    def _array(values, what: str) -> np.ndarray:
        try:
            return np.asarray(values, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ForceEstimatorError(f"{what}: not numbers") from exc

    @staticmethod
    def _vector(values, n: int, what: str) -> np.ndarray:
        try:
            v = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ForceEstimatorError(f"{what}: not numbers") from exc
        if v.shape != (n,):
            raise ForceEstimatorError(f"{what}: {n} joint names but {v.size} values")
        if not np.isfinite(v).all():
            raise ForceEstimatorError(f"{what}: non-finite value")
        return v

    # -- the update ------------------------------------------------------------------------
    def _input_map(self, pos_names, cur_names) -> _InputMap:
        key = (pos_names if isinstance(pos_names, tuple) else tuple(pos_names),
               cur_names if isinstance(cur_names, tuple) else tuple(cur_names))
        m = self._maps.get(key)
        if m is None:
            m = _InputMap(self.model, key[0], key[1])
            if len(self._maps) > 16:
                self._maps.clear()
            self._maps[key] = m
        return m

    def _update_force_map(self) -> None:
        jac = self.model.jacobians_base()  # (2, 3, 4)
        self._force_map, self.last_singular_min, self.last_damping = force_maps(
            jac, self.config.singular_threshold_m, self.config.damping_m, plain=self.baseline)
        self._ee = self.model.end_effector_positions_base().copy()
        if not self.baseline:
            self._g = self.model.gravity_torques_stack()
        self._force_map_valid = True

    def update(self, stamp_s: float, joint_names, positions_rad, currents_a=None,
               current_names=None, velocities_rad_s=None, torques_nm=None,
               now_s: float | None = None) -> ForceEstimate:
        """One sample: encoder positions [rad] (named by `joint_names`, e.g. a JointState's
        name/position) and measured motor currents [A] (named by `current_names`, default
        `joint_names`), or joint torques [N m] in `torques_nm` instead of currents (e.g. from
        ubot5_driver's MotorModel). Velocities [rad/s] are needed by the momentum observer.

        Raises ForceEstimatorError on bad input; untared arms are tared on this sample when
        `auto_tare` (their force is then 0), else reported `valid = False`.
        """
        cfg = self.config
        if now_s is not None and now_s - stamp_s > cfg.max_input_age_s:
            raise ForceEstimatorError(
                f"stale input: {1000.0 * (now_s - stamp_s):.1f} ms old "
                f"(max {1000.0 * cfg.max_input_age_s:.0f} ms)")
        if not math.isfinite(stamp_s):
            raise ForceEstimatorError("non-finite stamp")
        if current_names is None:
            current_names = joint_names
        m = self._input_map(joint_names, current_names)
        pos = self._array(positions_rad, "joint positions")
        if pos.shape != (m.n_pos,):
            raise ForceEstimatorError(f"joint_states: {m.n_pos} names but {pos.size} positions")
        qa = pos[m.pos_src]
        if torques_nm is None:
            if currents_a is None:
                raise ForceEstimatorError("no currents and no torques")
            cur = self._array(currents_a, "motor currents")
            if cur.shape != (m.n_cur,):
                raise ForceEstimatorError(
                    f"motor_currents: {m.n_cur} names but {cur.size} currents")
            ia = cur[m.cur_src].reshape(2, 4)
            tau = self.torque_per_amp * (ia - self._current_corr)
        else:
            t = self._array(torques_nm, "joint torques")
            if t.shape != (m.n_cur,):
                raise ForceEstimatorError(f"torques: {m.n_cur} names but {t.size} values")
            tau = t[m.cur_src].reshape(2, 4)
        if not (np.isfinite(qa).all() and np.isfinite(tau).all()):
            raise ForceEstimatorError("non-finite joint position or motor current")
        va = None
        if self.observer is not None:
            if velocities_rad_s is None:
                raise ForceEstimatorError("the momentum observer needs joint velocities")
            vel = self._array(velocities_rad_s, "joint velocities")
            if vel.shape != (m.n_pos,):
                raise ForceEstimatorError(
                    f"joint_states: {m.n_pos} names but {vel.size} velocities")
            va = vel[m.pos_src]
            if not np.isfinite(va).all():
                raise ForceEstimatorError("non-finite joint velocity")
        # -- input accepted: state changes from here on
        # cache keyed on this estimator's own last posture (the model may be shared)
        last = self._last_qa
        if not self._force_map_valid or last.shape != qa.shape or (last != qa).any():
            self.model.set_q_indexed(m.q_dst, qa)
            self._update_force_map()
            self._last_qa = qa
        elif self._gravity_changed and not self.baseline:
            self.model.set_q_indexed(m.q_dst, qa)  # no-op unless the model is shared
            self._g = self.model.gravity_torques_stack()
        self._gravity_changed = False
        tared_now = ()
        if not self._valid.all():
            if cfg.auto_tare:
                tared_now = tuple(ARMS[k] for k in range(2) if not self._valid[k])
                for arm in tared_now:
                    k = ARMS.index(arm)
                    self._tares[k] = _Tare(stamp_s, qa[1 + 4 * k:5 + 4 * k].copy(),
                                           tau[k].copy(), self._g[k].copy())
                    self._tau_tare[k] = tau[k]
                    self._g_tare[k] = self._g[k]
                    self._valid[k] = True
        if self.baseline:
            tau_ext = self._tau_tare - tau
        elif self.observer is not None:
            self.model.set_q_indexed(m.q_dst, qa)  # no-op unless the model is shared
            self.model.set_v_indexed(m.v_dst, va)
            mass, cor, grav = self.model.dynamics()
            rows = self._rows
            v = self.model.v
            p = mass[rows] @ v
            ctv = cor[:, rows].T @ v  # (C^T v)[rows]
            tau_in = (tau - (self._tau_tare - self._g_tare)).ravel()
            dt = -1.0 if self._observer_stamp is None else stamp_s - self._observer_stamp
            self._observer_stamp = stamp_s
            tau_ext = self.observer.update(dt, p, tau_in, ctv, grav[rows]).reshape(2, 4)
        else:
            tau_ext = (self._g - self._g_tare) - (tau - self._tau_tare)
        force = (self._force_map @ tau_ext[:, :, None])[:, :, 0]
        force[~self._valid] = 0.0
        # low-pass filter on the un-dead-banded force
        last = self._filter_stamp
        if last is None or not (0.0 < stamp_s - last <= _FILTER_MAX_GAP_S):
            self._filtered[:] = force
        else:
            alpha = 1.0 - math.exp(-self._omega * (stamp_s - last))
            self._filtered += alpha * (force - self._filtered)
        self._filter_stamp = stamp_s
        filtered = self._filtered.copy()
        db = cfg.dead_band_n
        if db > 0.0:
            force[np.einsum("ki,ki->k", force, force) < db * db] = 0.0
            filtered[np.einsum("ki,ki->k", filtered, filtered) < db * db] = 0.0
        return ForceEstimate(stamp_s, force, filtered, self._valid.copy(), self._ee, tared_now)
