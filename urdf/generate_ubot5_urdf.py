#!/usr/bin/env python3
"""Generate urdf/ubot5.urdf, the single robot description for PyBullet and Pinocchio.

Frames follow REP 103 (x forward, y left, z up). Dimensions and masses are plausible
values for a uBot-5-sized robot (the thesis gives none); they are written here once.
Run `python3 urdf/generate_ubot5_urdf.py` after editing; a test checks the committed
URDF matches this script's output.

Arm convention (both arms, positive directions mirrored so that they mean the same):
  tilt  + swings the arm forward,   axis -y
  pan   + abducts the arm outward,  axis +x (left) / -x (right)
  twist + turns the bent forearm outward, axis along the upper arm
  elbow + flexes; -pi/2 = straight, 0 = right angle, +pi/2 = folded (unique planar IK).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

WHEEL_RADIUS_M = 0.10
WHEEL_WIDTH_M = 0.035
WHEEL_SEPARATION_M = 0.38
WHEEL_MASS_KG = 0.8
CHASSIS_SIZE_M = (0.16, 0.28, 0.34)  # x, y, z; bottom at the axle
CHASSIS_MASS_KG = 9.0
TRUNK_JOINT_HEIGHT_M = 0.32  # above the axle
TRUNK_SIZE_M = (0.14, 0.26, 0.30)
TRUNK_MASS_KG = 4.0
SHOULDER_HEIGHT_M = 0.22  # above the trunk joint
SHOULDER_HALF_WIDTH_M = 0.17
UPPER_ARM_LENGTH_M = 0.22
FOREARM_LENGTH_M = 0.18  # elbow axis to end-effector centre
ARM_RADIUS_M = 0.025
END_EFFECTOR_RADIUS_M = 0.04
SHOULDER_MASS_KG = 0.35  # tilt and pan motor housings, each
UPPER_ARM_MASS_KG = 0.60
FOREARM_MASS_KG = 0.30
END_EFFECTOR_MASS_KG = 0.12
RUBBER_LATERAL_FRICTION = 1.0
WHEEL_LATERAL_FRICTION = 0.9  # rubber tyre on a floor
# The wheels' collision cylinder is the tyre's crown, a narrow band at the wheel's mid-plane:
# PyBullet puts a flat cylinder's floor contact on one of its rims, which would move the
# contact across the tyre width (and the track width by +-9 %) as the wheel rolls.
WHEEL_CROWN_WIDTH_M = 0.004
# Skid spheres in front of and behind the axle: in the simulator's "drive" mode they touch the
# floor (with the wheels) so the base cannot pitch over; "balance" mode disables their
# collisions. Nearly frictionless, so the base turns and rolls freely on them. They touch the
# floor when the base is level; the simulator gives them a sprung contact (the caster
# suspension), so the wheels keep their load when the base rocks.
CASTER_RADIUS_M = 0.03
CASTER_OFFSET_X_M = 0.07  # the spheres end where the wheels do: the body front stays put
CASTER_MASS_KG = 0.05
CASTER_LATERAL_FRICTION = 0.01

ARM_JOINT_LIMITS_RAD = {
    "tilt": (-math.pi / 2, math.pi),
    "pan": (-0.35, math.pi / 2),
    "twist": (-math.pi / 2, math.pi / 2),
    "elbow": (-math.pi / 2, math.pi / 2),
}
ARM_JOINT_MAX_TORQUE_NM = {"tilt": 12.0, "pan": 5.0, "twist": 4.0, "elbow": 5.0}
ARM_JOINT_MAX_VELOCITY_RAD_S = {"tilt": 3.0, "pan": 3.0, "twist": 4.0, "elbow": 4.0}


def _box_inertia(mass, sx, sy, sz):
    return (mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12, mass * (sx**2 + sy**2) / 12)


def _cylinder_inertia_z(mass, radius, length):
    across = mass * (3 * radius**2 + length**2) / 12
    return (across, across, mass * radius**2 / 2)


def _sphere_inertia(mass, radius):
    i = 2 * mass * radius**2 / 5
    return (i, i, i)


def _f(values):
    return " ".join(f"{v:.6g}" for v in values)


def _inertial(mass, inertia_diag, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    ixx, iyy, izz = inertia_diag
    return (
        f'    <inertial>\n      <origin xyz="{_f(xyz)}" rpy="{_f(rpy)}"/>\n'
        f'      <mass value="{mass:.6g}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0"'
        f' izz="{izz:.6g}"/>\n'
        f"    </inertial>\n"
    )


def _shape(kind, geometry, xyz=(0, 0, 0), rpy=(0, 0, 0), material=None):
    mat = f'\n      <material name="{material}"/>' if material and kind == "visual" else ""
    return (
        f"    <{kind}>\n      <origin xyz=\"{_f(xyz)}\" rpy=\"{_f(rpy)}\"/>\n"
        f"      <geometry>{geometry}</geometry>{mat}\n    </{kind}>\n"
    )


def _link(name, inertial="", shapes=(), extra=""):
    return f'  <link name="{name}">\n{inertial}{"".join(shapes)}{extra}  </link>\n'


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limit=None,
           dynamics=None):
    body = f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    body += f'    <origin xyz="{_f(xyz)}" rpy="{_f(rpy)}"/>\n'
    if axis is not None:
        body += f'    <axis xyz="{_f(axis)}"/>\n'
    if limit is not None:
        lower, upper, effort, velocity = limit
        bounds = "" if lower is None else f'lower="{lower:.9g}" upper="{upper:.9g}" '
        body += f'    <limit {bounds}effort="{effort:.6g}" velocity="{velocity:.6g}"/>\n'
    if dynamics is not None:
        body += f'    <dynamics damping="{dynamics[0]:.6g}" friction="{dynamics[1]:.6g}"/>\n'
    return f'  <joint name="{name}" type="{kind}">\n{body}  </joint>\n'


def _contact(lateral_friction, rolling=0.001):
    return ('    <contact>\n'
            f'      <lateral_friction value="{lateral_friction:.6g}"/>\n'
            f'      <rolling_friction value="{rolling:.6g}"/>\n    </contact>\n')


def _box(size):
    return f'<box size="{_f(size)}"/>'


def _cylinder(radius, length):
    return f'<cylinder radius="{radius:.6g}" length="{length:.6g}"/>'


def _sphere(radius):
    return f'<sphere radius="{radius:.6g}"/>'


def _both(geometry, xyz=(0, 0, 0), rpy=(0, 0, 0), material=None):
    return (_shape("visual", geometry, xyz, rpy, material), _shape("collision", geometry, xyz, rpy))


def _base():
    sx, sy, sz = CHASSIS_SIZE_M
    tx, ty, tz = TRUNK_SIZE_M
    # base_link (the root, at the wheel axle) first: PyBullet takes the first link as its base.
    out = _link("base_link", _inertial(CHASSIS_MASS_KG, _box_inertia(CHASSIS_MASS_KG, sx, sy, sz),
                                        xyz=(0, 0, sz / 2)),
                 _both(_box((sx, sy, sz)), xyz=(0, 0, sz / 2), material="dark"))
    out += _joint("base_footprint_joint", "fixed", "base_link", "base_footprint",
                  xyz=(0, 0, -WHEEL_RADIUS_M))
    out += _link("base_footprint", _inertial(1e-4, (1e-8, 1e-8, 1e-8)))
    for side, sign in (("left", 1), ("right", -1)):
        out += _joint(f"{side}_wheel_joint", "continuous", "base_link", f"{side}_wheel_link",
                      xyz=(0, sign * WHEEL_SEPARATION_M / 2, 0), axis=(0, 1, 0),
                      limit=(None, None, 6.0, 20.0))
        out += _link(f"{side}_wheel_link",
                     _inertial(WHEEL_MASS_KG, _cylinder_inertia_z(WHEEL_MASS_KG, WHEEL_RADIUS_M,
                                                                  WHEEL_WIDTH_M),
                               rpy=(math.pi / 2, 0, 0)),
                     (_shape("visual", _cylinder(WHEEL_RADIUS_M, WHEEL_WIDTH_M),
                             rpy=(math.pi / 2, 0, 0), material="rubber"),
                      _shape("collision", _cylinder(WHEEL_RADIUS_M, WHEEL_CROWN_WIDTH_M),
                             rpy=(math.pi / 2, 0, 0))),
                     extra=_contact(WHEEL_LATERAL_FRICTION))
    for name, sign in (("front", 1), ("rear", -1)):
        out += _joint(f"{name}_caster_joint", "fixed", "base_link", f"{name}_caster_link",
                      xyz=(sign * CASTER_OFFSET_X_M, 0, CASTER_RADIUS_M - WHEEL_RADIUS_M))
        out += _link(f"{name}_caster_link",
                     _inertial(CASTER_MASS_KG, _sphere_inertia(CASTER_MASS_KG, CASTER_RADIUS_M)),
                     _both(_sphere(CASTER_RADIUS_M), material="grey"),
                     extra=_contact(CASTER_LATERAL_FRICTION, rolling=0.0))
    out += _joint("trunk_joint", "revolute", "base_link", "trunk_link",
                  xyz=(0, 0, TRUNK_JOINT_HEIGHT_M), axis=(0, 0, 1),
                  limit=(-math.pi / 2, math.pi / 2, 10.0, 2.0))
    out += _link("trunk_link", _inertial(TRUNK_MASS_KG, _box_inertia(TRUNK_MASS_KG, tx, ty, tz),
                                         xyz=(0, 0, tz / 2)),
                 _both(_box((tx, ty, tz)), xyz=(0, 0, tz / 2), material="grey"))
    return out


def _arm(side, sign):
    lim = ARM_JOINT_LIMITS_RAD
    out = ""

    def joint(name, parent, child, xyz, rpy, axis):
        return _joint(f"{side}_arm_{name}_joint", "revolute", parent, child, xyz=xyz, rpy=rpy,
                      axis=axis, limit=(*lim[name], ARM_JOINT_MAX_TORQUE_NM[name],
                                        ARM_JOINT_MAX_VELOCITY_RAD_S[name]))

    housing = _inertial(SHOULDER_MASS_KG, _sphere_inertia(SHOULDER_MASS_KG, 0.035))
    out += joint("tilt", "trunk_link", f"{side}_shoulder_tilt_link",
                 (0, sign * SHOULDER_HALF_WIDTH_M, SHOULDER_HEIGHT_M), (0, 0, 0), (0, -1, 0))
    out += _link(f"{side}_shoulder_tilt_link", housing,
                 (_shape("visual", _cylinder(0.035, 0.05), rpy=(math.pi / 2, 0, 0),
                         material="grey"),))
    out += joint("pan", f"{side}_shoulder_tilt_link", f"{side}_shoulder_pan_link",
                 (0, 0, 0), (0, 0, 0), (sign, 0, 0))
    out += _link(f"{side}_shoulder_pan_link", housing,
                 (_shape("visual", _cylinder(0.03, 0.05), rpy=(0, math.pi / 2, 0),
                         material="grey"),))
    out += joint("twist", f"{side}_shoulder_pan_link", f"{side}_upper_arm_link",
                 (0, 0, 0), (0, 0, 0), (0, 0, sign))
    half = UPPER_ARM_LENGTH_M / 2
    out += _link(f"{side}_upper_arm_link",
                 _inertial(UPPER_ARM_MASS_KG,
                           _cylinder_inertia_z(UPPER_ARM_MASS_KG, ARM_RADIUS_M, UPPER_ARM_LENGTH_M),
                           xyz=(0, 0, -half)),
                 _both(_cylinder(ARM_RADIUS_M, UPPER_ARM_LENGTH_M - 0.06), xyz=(0, 0, -half),
                       material="grey"))
    # Elbow frame: rotated -pi/2 about y so that q = 0 puts the forearm at a right angle.
    out += joint("elbow", f"{side}_upper_arm_link", f"{side}_forearm_link",
                 (0, 0, -UPPER_ARM_LENGTH_M), (0, -math.pi / 2, 0), (0, -1, 0))
    fhalf = FOREARM_LENGTH_M / 2
    out += _link(f"{side}_forearm_link",
                 _inertial(FOREARM_MASS_KG,
                           _cylinder_inertia_z(FOREARM_MASS_KG, ARM_RADIUS_M * 0.8,
                                               FOREARM_LENGTH_M),
                           xyz=(0, 0, -fhalf)),
                 _both(_cylinder(ARM_RADIUS_M * 0.8, FOREARM_LENGTH_M - 2 * END_EFFECTOR_RADIUS_M),
                       xyz=(0, 0, -fhalf + 0.01), material="grey"))
    out += _joint(f"{side}_end_effector_joint", "fixed", f"{side}_forearm_link",
                  f"{side}_end_effector", xyz=(0, 0, -FOREARM_LENGTH_M))
    out += _link(f"{side}_end_effector",
                 _inertial(END_EFFECTOR_MASS_KG, _sphere_inertia(END_EFFECTOR_MASS_KG,
                                                                 END_EFFECTOR_RADIUS_M)),
                 _both(_sphere(END_EFFECTOR_RADIUS_M), material="rubber"),
                 extra=_contact(RUBBER_LATERAL_FRICTION))
    return out


def generate() -> str:
    materials = (
        '  <material name="dark"><color rgba="0.15 0.15 0.18 1"/></material>\n'
        '  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>\n'
        '  <material name="rubber"><color rgba="0.9 0.45 0.1 1"/></material>\n'
    )
    header = ('<?xml version="1.0"?>\n<!-- Generated by urdf/generate_ubot5_urdf.py: edit that, '
              'not this. -->\n<robot name="ubot5">\n')
    return header + materials + _base() + _arm("left", 1) + _arm("right", -1) + "</robot>\n"


def main(argv: list[str]) -> int:
    target = Path(argv[1]) if len(argv) > 1 else Path(__file__).with_name("ubot5.urdf")
    target.write_text(generate())
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
