"""The uBot-5 rigid-body model for the force estimator: one Pinocchio model, data and q.

`ArmModel` plays the role of pink's `Configuration`: it owns the Pinocchio model built from
the URDF (the single robot description), its data and the current configuration, and
computes lazily what the estimator asks for (kinematics, Jacobians, gravity, mass matrix,
Coriolis matrix), each at most once per configuration.

Frames and conventions
----------------------
- The root of the model is `base_link` (fixed base; the wheels are continuous joints that
  Pinocchio stores as (cos, sin), so nq = 13 and nv = 11). Pinocchio's world frame *is*
  `base_link`, so `LOCAL_WORLD_ALIGNED` quantities are expressed in the base axes.
- `jacobian_base(arm)` is the 3 x 4 linear part of the end-effector frame Jacobian
  (`<arm>_end_effector`, the centre of the rubber sphere), `LOCAL_WORLD_ALIGNED`, arm joint
  columns in (tilt, pan, twist, elbow) order; it includes the current trunk angle.
- Gravity is Pinocchio's default (0, 0, -9.81) m/s^2 in base axes (the base is upright:
  `stand` mode). `set_gravity()` takes another direction, e.g. from a base attitude estimate.
- Torques are generalized forces in the joint convention of the URDF [N m].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

ARMS = ("left", "right")
ARM_JOINTS = ("tilt", "pan", "twist", "elbow")


class ArmModelError(ValueError):
    """Bad input to the model: unknown joint, wrong length, non-finite value, unknown arm."""


def arm_joint_names(arm: str) -> tuple[str, str, str, str]:
    """Joint names of one arm in (tilt, pan, twist, elbow) order."""
    if arm not in ARMS:
        raise ArmModelError(f"unknown arm '{arm}' (expected one of {ARMS})")
    return tuple(f"{arm}_arm_{j}_joint" for j in ARM_JOINTS)


class _NameMap:
    """Where the entries of a named joint vector go in q and v (cached per name list)."""

    __slots__ = ("q_idx", "v_idx", "src_revolute", "wheel_q", "src_wheel", "names")

    def __init__(self, model: pin.Model, names: tuple[str, ...]):
        if len(set(names)) != len(names):
            raise ArmModelError("joint names repeated")
        q_idx, v_idx, src_rev, wheel_q, src_wheel = [], [], [], [], []
        for i, name in enumerate(names):
            if not model.existJointName(name):
                raise ArmModelError(f"unknown joint '{name}'")
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 2:  # continuous joint stored as (cos, sin)
                wheel_q.append(joint.idx_q)
                src_wheel.append(i)
            elif joint.nq == 1:
                q_idx.append(joint.idx_q)
                src_rev.append(i)
            else:
                raise ArmModelError(f"joint '{name}' has nq = {joint.nq}: not supported")
            v_idx.append(joint.idx_v)
        self.names = names
        self.q_idx = np.array(q_idx, dtype=np.intp)
        self.src_revolute = np.array(src_rev, dtype=np.intp)
        self.wheel_q = np.array(wheel_q, dtype=np.intp)
        self.src_wheel = np.array(src_wheel, dtype=np.intp)
        self.v_idx = np.array(v_idx, dtype=np.intp)


class ArmModel:
    """Pinocchio model + data + configuration of the uBot-5, with per-arm accessors."""

    def __init__(self, urdf: Path | str | None = None):
        if urdf is None:
            from ubot5_description.paths import urdf_path

            urdf = urdf_path()
        self.model: pin.Model = pin.buildModelFromUrdf(str(urdf))
        self.data: pin.Data = self.model.createData()
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.model.nv)
        self._names_cache: dict[tuple[str, ...], _NameMap] = {}
        self._arm_v: dict[str, np.ndarray] = {}
        self._arm_q: dict[str, np.ndarray] = {}
        self._ee_frame: dict[str, int] = {}
        for arm in ARMS:
            ids = []
            for name in arm_joint_names(arm):
                if not self.model.existJointName(name):
                    raise ArmModelError(f"URDF has no joint '{name}'")
                ids.append(self.model.getJointId(name))
            self._arm_v[arm] = np.array([self.model.joints[j].idx_v for j in ids], np.intp)
            self._arm_q[arm] = np.array([self.model.joints[j].idx_q for j in ids], np.intp)
            frame = f"{arm}_end_effector"
            if not self.model.existFrame(frame):
                raise ArmModelError(f"URDF has no frame '{frame}'")
            self._ee_frame[arm] = self.model.getFrameId(frame)
        # Both arms' v columns, stacked (2 x 4): one fancy-index per quantity.
        self.arm_v_stack = np.stack([self._arm_v[a] for a in ARMS])
        self._tril = np.tril_indices(self.model.nv, -1)
        self._kin_valid = False
        self._grav_valid = False
        self._dyn_valid = False
        self._jac = np.zeros((2, 3, 4))
        self._ee = np.zeros((2, 3))

    # -- configuration ---------------------------------------------------------------------
    def _name_map(self, joint_names) -> _NameMap:
        key = joint_names if isinstance(joint_names, tuple) else tuple(joint_names)
        m = self._names_cache.get(key)
        if m is None:
            m = _NameMap(self.model, key)
            if len(self._names_cache) > 32:
                self._names_cache.clear()
            self._names_cache[key] = m
        return m

    def update(self, joint_names, positions_rad, velocities_rad_s=None) -> bool:
        """Set the named joints' positions [rad] (and velocities [rad/s]); others keep theirs.

        Continuous (wheel) joints are converted to Pinocchio's (cos, sin). Returns True when
        the configuration changed (cached kinematics are then recomputed on demand).
        Raises ArmModelError on unknown joints, wrong lengths or non-finite values.
        """
        m = self._name_map(joint_names)
        pos = np.asarray(positions_rad, dtype=float)
        n = len(m.names)
        if pos.shape != (n,):
            raise ArmModelError(f"{n} joint names but positions of shape {pos.shape}")
        if not np.isfinite(pos).all():
            raise ArmModelError("non-finite joint position")
        changed = False
        new = pos[m.src_revolute]
        if not np.array_equal(self.q[m.q_idx], new):
            self.q[m.q_idx] = new
            changed = True
        if m.wheel_q.size:
            w = pos[m.src_wheel]
            cs = np.empty(2 * w.size)
            cs[0::2] = np.cos(w)
            cs[1::2] = np.sin(w)
            idx = np.empty(2 * w.size, np.intp)
            idx[0::2] = m.wheel_q
            idx[1::2] = m.wheel_q + 1
            self.q[idx] = cs  # wheels do not move the arms: no invalidation needed
        if changed:
            self._kin_valid = self._grav_valid = self._dyn_valid = False
        if velocities_rad_s is not None:
            vel = np.asarray(velocities_rad_s, dtype=float)
            if vel.shape != (n,):
                raise ArmModelError(f"{n} joint names but velocities of shape {vel.shape}")
            if not np.isfinite(vel).all():
                raise ArmModelError("non-finite joint velocity")
            if not np.array_equal(self.v[m.v_idx], vel):
                self.v[m.v_idx] = vel
                self._dyn_valid = False
        return changed

    def set_q_indexed(self, q_idx: np.ndarray, values: np.ndarray) -> bool:
        """Fast path (no checks): q[q_idx] = values for 1-dof joints; True if q changed."""
        if (self.q[q_idx] != values).any():
            self.q[q_idx] = values
            self._kin_valid = self._grav_valid = self._dyn_valid = False
            return True
        return False

    def set_v_indexed(self, v_idx: np.ndarray, values: np.ndarray) -> None:
        """Fast path (no checks): v[v_idx] = values."""
        self.v[v_idx] = values
        self._dyn_valid = False

    def joint_q_index(self, name: str) -> int:
        """Index in q of a 1-dof joint (ArmModelError for unknown or 2-dof joints)."""
        if not self.model.existJointName(name):
            raise ArmModelError(f"unknown joint '{name}'")
        joint = self.model.joints[self.model.getJointId(name)]
        if joint.nq != 1:
            raise ArmModelError(f"joint '{name}' is not a 1-dof joint")
        return joint.idx_q

    def joint_v_index(self, name: str) -> int:
        """Index in v of a joint (ArmModelError for unknown joints)."""
        if not self.model.existJointName(name):
            raise ArmModelError(f"unknown joint '{name}'")
        return self.model.joints[self.model.getJointId(name)].idx_v

    def set_gravity(self, gravity_base_m_s2) -> None:
        """Gravity vector in base axes [m/s^2] (default (0, 0, -9.81))."""
        g = np.asarray(gravity_base_m_s2, dtype=float)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ArmModelError("gravity must be 3 finite values")
        self.model.gravity.linear = g
        self._grav_valid = self._dyn_valid = False

    # -- per-arm accessors -----------------------------------------------------------------
    @staticmethod
    def arm_joint_names(arm: str) -> tuple[str, str, str, str]:
        return arm_joint_names(arm)

    def arm_v_indices(self, arm: str) -> np.ndarray:
        """Indices of the arm's joints in v (tilt, pan, twist, elbow)."""
        self._check_arm(arm)
        return self._arm_v[arm]

    def arm_positions_rad(self, arm: str) -> np.ndarray:
        self._check_arm(arm)
        return self.q[self._arm_q[arm]].copy()

    def _check_arm(self, arm: str) -> int:
        try:
            return ARMS.index(arm)
        except ValueError:
            raise ArmModelError(f"unknown arm '{arm}' (expected one of {ARMS})") from None

    def _kinematics(self) -> None:
        if self._kin_valid:
            return
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self.q)  # also forward kinematics
        pin.updateFramePlacements(model, data)
        for k, arm in enumerate(ARMS):
            fid = self._ee_frame[arm]
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            self._jac[k] = jac[:3, self._arm_v[arm]]
            self._ee[k] = data.oMf[fid].translation
        self._kin_valid = True

    def jacobians_base(self) -> np.ndarray:
        """Both arms' 3 x 4 linear Jacobians, stacked (left, right): shape (2, 3, 4). A view
        into the model's cache: copy it to keep it across updates."""
        self._kinematics()
        return self._jac

    def jacobian_base(self, arm: str) -> np.ndarray:
        """3 x 4 linear end-effector Jacobian in base axes (tilt, pan, twist, elbow columns)."""
        k = self._check_arm(arm)
        self._kinematics()
        return self._jac[k].copy()

    def end_effector_positions_base(self) -> np.ndarray:
        """Both end-effector centres in base_link [m], shape (2, 3) (a cache view)."""
        self._kinematics()
        return self._ee

    def end_effector_position_base(self, arm: str) -> np.ndarray:
        """End-effector (sphere centre) position in base_link [m]."""
        k = self._check_arm(arm)
        self._kinematics()
        return self._ee[k].copy()

    def gravity_torques_all(self) -> np.ndarray:
        """Generalized gravity torques g(q) of all nv joints [N m] (a cache view)."""
        if not self._grav_valid:
            pin.computeGeneralizedGravity(self.model, self.data, self.q)
            self._grav_valid = True
        return self.data.g

    def gravity_torques_stack(self) -> np.ndarray:
        """Both arms' gravity torques, shape (2, 4) [N m] (a new array)."""
        return self.gravity_torques_all()[self.arm_v_stack]

    def gravity_torques_nm(self, arm: str) -> np.ndarray:
        """The arm's gravity torques g(q) (tilt, pan, twist, elbow) [N m]: the joint torques
        that hold the arm still against gravity."""
        self._check_arm(arm)
        return self.gravity_torques_all()[self._arm_v[arm]].copy()

    def dynamics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M(q) nv x nv symmetric, C(q, v) nv x nv, g(q) nv) at the current q and v (views)."""
        if not self._dyn_valid:
            model, data = self.model, self.data
            pin.crba(model, data, self.q)
            m = data.M  # crba fills the upper triangle only
            m[self._tril] = m.T[self._tril]
            pin.computeCoriolisMatrix(model, data, self.q, self.v)
            self.gravity_torques_all()
            self._dyn_valid = True
        return self.data.M, self.data.C, self.data.g
