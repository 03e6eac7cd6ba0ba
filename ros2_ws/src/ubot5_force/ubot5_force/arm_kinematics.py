"""Closed-form, vectorised kinematics of one uBot-5 arm (thesis chapter 4).

The arm chain (see `urdf/generate_ubot5_urdf.py`) is read from the URDF once, so the lengths
and offsets here are not a second copy of the description: `load_arm()` parses the joint
origins, axes and limits and checks that the chain has the structure the closed form below
assumes (it raises `ValueError` otherwise).

Frames and conventions
----------------------
Everything is expressed in the trunk frame, which is the base frame (`base_link`, REP 103:
x forward, y left, z up, origin at the wheel axle) when the trunk joint is at zero. A trunk
rotation is a rotation about z; it rotates positions and Jacobians but leaves every
horizontal ellipse's axis lengths unchanged.

Joint order is always (tilt, pan, twist, elbow); with s = +1 (left) or -1 (right)::

    p(q) = o + Ry(-tilt) Rx(s pan) Rz(s twist) [(0, 0, -L1) + Ry(phi0 - elbow) (0, 0, -L2)]

o is the shoulder (tilt joint origin), L1 the upper arm, L2 the forearm (elbow axis to the
end-effector centre), phi0 the elbow frame's fixed pitch (-pi/2 as rounded in the URDF, so
elbow -pi/2 = straight, 0 = right angle, +pi/2 = folded). The right arm is the mirror image
of the left one in the x-z plane: same joint angles, y negated.

The Jacobian is the 3 x 4 linear part of the geometric Jacobian of the end-effector frame
origin, in the trunk axes: Pinocchio's `LOCAL_WORLD_ALIGNED` frame Jacobian of
`<side>_end_effector` (at trunk angle 0), which the tests check to 1e-9.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SIDES = ("left", "right")
JOINTS = ("tilt", "pan", "twist", "elbow")
_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """One arm's kinematic constants, as read from the URDF (compared by identity)."""

    side: str
    sign: int  # +1 left, -1 right (mirror in the x-z plane)
    joint_names: tuple[str, str, str, str]  # tilt, pan, twist, elbow
    end_effector_frame: str
    shoulder: np.ndarray  # tilt-joint origin in the base frame (trunk at 0) [m]
    upper_arm_length: float  # shoulder to elbow axis [m]
    forearm_length: float  # elbow axis to end-effector centre [m]
    elbow_pitch: float  # fixed pitch of the elbow joint frame (about -pi/2) [rad]
    lower: np.ndarray  # joint lower limits (tilt, pan, twist, elbow) [rad]
    upper: np.ndarray  # joint upper limits [rad]
    ground_z: float  # height of the ground (base_footprint) in the base frame [m]
    body_front_x: float  # foremost x of the body's collision shapes (arms excluded) [m]
    end_effector_radius: float  # radius of the end-effector's collision sphere [m] (0 if none)

    @property
    def reach(self) -> float:
        return self.upper_arm_length + self.forearm_length


def _floats(text: str | None, default=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([float(v) for v in text.split()]) if text else np.array(default, float)


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), \
        math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def half_extents(shape: BodyShape) -> np.ndarray:
    """Half-extents (3,) [m] along the base axes of a box, cylinder or sphere (its
    axis-aligned bounding box)."""
    if shape.kind == "box":
        return np.abs(shape.rotation) @ (np.asarray(shape.size, dtype=float) / 2)
    if shape.kind == "cylinder":
        radius, length = shape.size
        axis = np.abs(shape.rotation[:, 2])
        return radius * np.sqrt(np.clip(1 - axis**2, 0.0, 1.0)) + length / 2 * axis
    return np.full(3, float(shape.size[0]))


def _check(condition: bool, what: str) -> None:
    if not condition:
        raise ValueError(f"URDF arm chain does not match the closed-form kinematics: {what}")


@dataclass(frozen=True, eq=False)
class BodyShape:
    """A collision shape of the body (arms excluded), base frame, all joints at zero."""

    link: str
    kind: str  # "box" (size = x, y, z), "cylinder" (radius, length along local z), "sphere"
    centre: np.ndarray
    rotation: np.ndarray
    size: tuple


class _Tree:
    """The joints and links of a URDF, with zero-angle link poses."""

    def __init__(self, urdf: str):
        root = ET.parse(urdf).getroot()
        self.joints = {j.get("name"): j for j in root.findall("joint")}
        self.links = {lk.get("name"): lk for lk in root.findall("link")}
        self.parent_of = {j.find("child").get("link"): j for j in self.joints.values()}
        self.arm_links = set()
        for s in SIDES:
            first = self.joints.get(f"{s}_arm_tilt_joint")
            stack = [] if first is None else [first.find("child").get("link")]
            while stack:
                lk = stack.pop()
                self.arm_links.add(lk)
                stack += [j.find("child").get("link") for j in self.joints.values()
                          if j.find("parent").get("link") == lk]

    @staticmethod
    def origin(element):
        o = element.find("origin")
        return (_floats(None if o is None else o.get("xyz")),
                _floats(None if o is None else o.get("rpy")))

    @staticmethod
    def axis(joint):
        a = joint.find("axis")
        return _floats(None if a is None else a.get("xyz"), (1.0, 0.0, 0.0))

    def link_pose(self, link: str):
        """(rotation, position) of `link` in the root frame with every joint at zero."""
        rotation, position = np.eye(3), np.zeros(3)
        while link in self.parent_of:
            j = self.parent_of[link]
            xyz, rpy = self.origin(j)
            r = _rpy_matrix(rpy)
            position = xyz + r @ position
            rotation = r @ rotation
            link = j.find("parent").get("link")
        return rotation, position

    def body_shapes(self) -> list[BodyShape]:
        shapes = []
        for name, link in self.links.items():
            if name in self.arm_links:
                continue
            rot, pos = self.link_pose(name)
            for col in link.findall("collision"):
                xyz, rpy = self.origin(col)
                geometry = col.find("geometry")
                box, cyl, sph = (geometry.find(k) for k in ("box", "cylinder", "sphere"))
                if box is not None:
                    kind, size = "box", tuple(_floats(box.get("size")))
                elif cyl is not None:
                    kind, size = "cylinder", (float(cyl.get("radius")),
                                              float(cyl.get("length")))
                elif sph is not None:
                    kind, size = "sphere", (float(sph.get("radius")),)
                else:
                    continue
                shapes.append(BodyShape(link=name, kind=kind, centre=pos + rot @ xyz,
                                        rotation=rot @ _rpy_matrix(rpy), size=size))
        return shapes


@functools.lru_cache(maxsize=8)
def _tree(urdf: str) -> _Tree:
    return _Tree(urdf)


@functools.lru_cache(maxsize=8)
def _load(side: str, urdf: str) -> ArmGeometry:
    tree = _tree(urdf)
    joints, links, origin, axis = tree.joints, tree.links, tree.origin, tree.axis
    sign = 1 if side == "left" else -1
    names = tuple(f"{side}_arm_{j}_joint" for j in JOINTS)
    for n in names:
        _check(n in joints, f"no joint {n}")
    tilt, pan, twist, elbow = (joints[n] for n in names)
    ee_joint = joints.get(f"{side}_end_effector_joint")
    _check(ee_joint is not None, f"no joint {side}_end_effector_joint")
    chain = [tilt, pan, twist, elbow, ee_joint]
    for parent, child in zip(chain[1:], chain[:-1]):
        _check(parent.find("parent").get("link") == child.find("child").get("link"),
               f"{parent.get('name')} does not follow {child.get('name')}")

    tilt_xyz, tilt_rpy = origin(tilt)
    _check(np.allclose(tilt_rpy, 0, atol=_TOL), "tilt origin rotated")
    _check(np.allclose(axis(tilt), (0, -1, 0), atol=_TOL), "tilt axis not -y")
    for joint, ax in ((pan, (sign, 0, 0)), (twist, (0, 0, sign))):
        xyz, rpy = origin(joint)
        _check(np.allclose(xyz, 0, atol=_TOL) and np.allclose(rpy, 0, atol=_TOL),
               f"{joint.get('name')} origin not at the shoulder")
        _check(np.allclose(axis(joint), ax, atol=_TOL), f"{joint.get('name')} axis")
    elbow_xyz, elbow_rpy = origin(elbow)
    _check(np.allclose(elbow_xyz[:2], 0, atol=_TOL) and elbow_xyz[2] < 0, "elbow origin")
    _check(abs(elbow_rpy[0]) < _TOL and abs(elbow_rpy[2]) < _TOL, "elbow origin roll/yaw")
    _check(np.allclose(axis(elbow), (0, -1, 0), atol=_TOL), "elbow axis not -y")
    ee_xyz, ee_rpy = origin(ee_joint)
    _check(np.allclose(ee_xyz[:2], 0, atol=_TOL) and ee_xyz[2] < 0
           and np.allclose(ee_rpy, 0, atol=_TOL), "end-effector origin")

    # Shoulder in the base frame: up from the tilt joint through fixed/zero joints.
    trunk_link = tilt.find("parent").get("link")
    trunk_rot, trunk_pos = tree.link_pose(trunk_link)
    _check(np.allclose(trunk_rot, np.eye(3), atol=_TOL), "trunk frame rotated at zero")
    trunk_joint = tree.parent_of.get(trunk_link)
    if trunk_joint is not None and trunk_joint.get("type") != "fixed":
        _check(np.allclose(axis(trunk_joint), (0, 0, 1), atol=_TOL), "trunk axis not z")

    def limits(joint):
        lim = joint.find("limit")
        return float(lim.get("lower")), float(lim.get("upper"))

    lower, upper = np.array([limits(j) for j in (tilt, pan, twist, elbow)]).T
    # Ground and body front, from the links that are not part of either arm.
    ground_z = tree.link_pose("base_footprint")[1][2] if "base_footprint" in links else \
        -math.inf
    front = max((float(sh.centre[0]) + float(half_extents(sh)[0]) for sh in tree.body_shapes()),
                default=-math.inf)
    ee_link = links[ee_joint.find("child").get("link")]
    radius = 0.0
    for col in ee_link.findall("collision"):
        sph = col.find("geometry").find("sphere")
        if sph is not None:
            radius = float(sph.get("radius"))

    return ArmGeometry(
        side=side, sign=sign, joint_names=names,
        end_effector_frame=ee_joint.find("child").get("link"),
        shoulder=trunk_pos + tilt_xyz, upper_arm_length=float(-elbow_xyz[2]),
        forearm_length=float(-ee_xyz[2]), elbow_pitch=float(elbow_rpy[1]),
        lower=lower, upper=upper, ground_z=float(ground_z), body_front_x=front,
        end_effector_radius=radius)


def _resolve(urdf) -> str:
    if urdf is None:
        from ubot5_description.paths import urdf_path

        urdf = urdf_path()
    return str(Path(urdf).resolve())


def body_shapes(urdf: str | Path | None = None) -> list[BodyShape]:
    """The body's collision shapes (arms excluded) in the base frame, trunk at zero."""
    return list(_tree(_resolve(urdf)).body_shapes())


def load_arm(side: str = "right", urdf: str | Path | None = None) -> ArmGeometry:
    """The kinematic constants of the `side` arm, from `urdf` (default: the uBot-5 URDF)."""
    if side not in SIDES:
        raise ValueError(f"arm must be 'left' or 'right', not {side!r}")
    return _load(side, _resolve(urdf))


def _rotate_arm(sign, ct, st, cp, sp, cw, sw, x, y, z):
    """Ry(-tilt) Rx(s pan) Rz(s twist) applied to the vector (x, y, z), elementwise."""
    x, y = x * cw - sign * sw * y, sign * sw * x + cw * y
    y, z = y * cp - sign * sp * z, sign * sp * y + cp * z
    return x * ct - z * st, y, x * st + z * ct


def _forearm_direction(geom: ArmGeometry, elbow):
    """Unit forearm direction (x, z) in the upper-arm frame: Ry(phi0 - elbow) (0, 0, -1)."""
    a = geom.elbow_pitch - elbow
    return -np.sin(a), -np.cos(a)


def _parts(geom: ArmGeometry, q):
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 4:
        raise ValueError(f"arm configurations need 4 joint angles, got shape {q.shape}")
    t, p, w, e = np.moveaxis(q, -1, 0)
    trig = (np.cos(t), np.sin(t), np.cos(p), np.sin(p), np.cos(w), np.sin(w))
    dx, dz = _forearm_direction(geom, e)
    l1, l2 = geom.upper_arm_length, geom.forearm_length
    zero = np.zeros_like(t)
    forearm = np.stack(_rotate_arm(geom.sign, *trig, l2 * dx, zero, l2 * dz), axis=-1)
    elbow = np.stack(_rotate_arm(geom.sign, *trig, zero, zero, zero - l1), axis=-1)
    return trig, elbow, forearm


def forward_kinematics(geom: ArmGeometry, q) -> np.ndarray:
    """End-effector centre(s) in the base frame, shape (..., 3), for q of shape (..., 4)."""
    _, elbow, forearm = _parts(geom, q)
    return geom.shoulder + elbow + forearm


def elbow_position(geom: ArmGeometry, q) -> np.ndarray:
    """Elbow axis point(s) in the base frame, shape (..., 3)."""
    _, elbow, _ = _parts(geom, q)
    return geom.shoulder + elbow


def fk_and_jacobian(geom: ArmGeometry, q) -> tuple[np.ndarray, np.ndarray]:
    """End-effector positions (..., 3) and linear Jacobians (..., 3, 4) in the base axes.

    Column i is axis_i x (p - origin_i): tilt, pan and twist axes pass through the shoulder,
    the elbow axis through the elbow.
    """
    (ct, st, cp, sp, cw, sw), elbow, forearm = _parts(geom, q)
    s = geom.sign
    r = elbow + forearm  # shoulder to end-effector
    zero, one = np.zeros_like(ct), np.ones_like(ct)
    a_tilt = np.stack((zero, -one, zero), axis=-1)
    a_pan = np.stack((s * ct, zero, s * st), axis=-1)  # Ry(-tilt) (s, 0, 0)
    a_twist = np.stack(_rotate_arm(s, ct, st, cp, sp, one, zero, zero, zero, s * one), axis=-1)
    a_elbow = np.stack(_rotate_arm(s, ct, st, cp, sp, cw, sw, zero, -one, zero), axis=-1)
    jac = np.stack((np.cross(a_tilt, r), np.cross(a_pan, r), np.cross(a_twist, r),
                    np.cross(a_elbow, forearm)), axis=-1)
    return geom.shoulder + r, jac


def jacobian(geom: ArmGeometry, q) -> np.ndarray:
    """Linear end-effector Jacobian(s), shape (..., 3, 4), base axes (trunk at 0)."""
    return fk_and_jacobian(geom, q)[1]


def within_limits(geom: ArmGeometry, q, tol: float = 1e-12) -> np.ndarray:
    """Whether each configuration (..., 4) lies within the URDF joint limits."""
    q = np.asarray(q, dtype=float)
    return np.all((q >= geom.lower - tol) & (q <= geom.upper + tol), axis=-1)


def _tilt_frame_point(geom: ArmGeometry, elbow, pan, twist):
    """End-effector relative to the shoulder at tilt 0: (x, y, z) arrays."""
    dx, dz = _forearm_direction(geom, elbow)
    l1, l2 = geom.upper_arm_length, geom.forearm_length
    one = np.ones_like(np.asarray(elbow, dtype=float))
    return _rotate_arm(geom.sign, one, 0 * one, math.cos(pan), math.sin(pan), math.cos(twist),
                       math.sin(twist), l2 * dx, 0 * one, -l1 + l2 * dz)


def planar_ik(geom: ArmGeometry, dx, dz, pan: float = 0.0, twist: float = 0.0,
              iterations: int = 64):
    """Unique (tilt, elbow) putting the end-effector at (dx, dz) from the shoulder (section 4.3).

    (dx, dz) are base-frame x (forward) and z (up) offsets of the end-effector from the
    shoulder: with pan = twist = 0 the tilt and elbow axes are parallel to the base y axis and
    the arm moves in the sagittal x-z plane through the shoulder (the thesis's "(Y, Z)" plane).
    With other fixed pan and twist the end-effector's y offset is whatever they give, and
    (dx, dz) is its projection along the tilt axis.

    The elbow sets the distance from the tilt axis; because the forearm is shorter than the
    upper arm and the elbow spans [-pi/2, pi/2], that distance is monotonic in the elbow angle,
    so the elbow is unique (found by vectorised bisection to machine precision); the tilt is
    then the angle that rotates the point onto the target. `ValueError` if, for this pan and
    twist, the distance is not monotonic (the map would not be unique).

    Returns (tilt, elbow, reachable): arrays shaped like dx; unreachable entries are NaN.
    """
    dx, dz = np.broadcast_arrays(np.asarray(dx, float), np.asarray(dz, float))
    lo, hi = geom.lower[3], geom.upper[3]

    def radius_sq(e):
        x, _, z = _tilt_frame_point(geom, e, pan, twist)
        return x * x + z * z

    probe = radius_sq(np.linspace(lo, hi, 2001))
    steps = np.diff(probe)
    slack = 1e-9 * geom.reach**2
    decreasing = probe[-1] < probe[0]
    if (decreasing and np.any(steps > slack)) or (not decreasing and np.any(steps < -slack)):
        raise ValueError(f"pan={pan}, twist={twist}: the end-effector's distance from the tilt"
                         " axis is not monotonic in the elbow angle; planar IK is not unique")
    target = dx * dx + dz * dz
    r_lo, r_hi = radius_sq(np.array(lo)), radius_sq(np.array(hi))
    reachable = (target >= min(r_lo, r_hi)) & (target <= max(r_lo, r_hi))
    a, b = np.full(target.shape, lo), np.full(target.shape, hi)
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        beyond = (radius_sq(mid) > target) == decreasing  # target lies above mid
        a, b = np.where(beyond, mid, a), np.where(beyond, b, mid)
    elbow = 0.5 * (a + b)
    x0, _, z0 = _tilt_frame_point(geom, elbow, pan, twist)
    tilt = np.arctan2(dz, dx) - np.arctan2(z0, x0)
    t_lo, t_hi = geom.lower[0], geom.upper[0]
    tilt = np.where(tilt < t_lo, tilt + 2 * math.pi, tilt)  # atan2 difference: (-2pi, 2pi)
    tilt = np.where(tilt > t_hi, tilt - 2 * math.pi, tilt)
    reachable &= (tilt >= t_lo - 1e-12) & (tilt <= t_hi + 1e-12)
    return np.where(reachable, tilt, np.nan), np.where(reachable, elbow, np.nan), reachable
