import numpy as np
from ubot5_force.arm_kinematics import forward_kinematics, load_arm, within_limits
from ubot5_grasp.ready_posture import load_ready_posture


def test_ready_posture_waits_beside_and_behind_the_largest_bucket():
    posture = load_ready_posture()
    for arm in ("left", "right"):
        geom = load_arm(arm)
        q = np.array([posture[name] for name in geom.joint_names])
        assert within_limits(geom, q)
        p = forward_kinematics(geom, q)
        # A 0.30 m bucket 5 cm (+ 3 cm offset) in front of the torso: centre x >= 0.25 m.
        distance = np.hypot(p[0] - 0.25, p[1])
        assert distance > 0.15 + 0.04 + 0.01
        assert abs(p[1]) > 0.2 and 0.4 < p[2] < 0.55
