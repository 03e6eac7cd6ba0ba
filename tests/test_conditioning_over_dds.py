"""The best-sensing-posture service over DDS (issue 4)."""

import numpy as np
from conftest import ROOT, NodeProcess
from ubot5_interfaces.srv import GetSensingPosture


def test_get_sensing_posture_service(probe):
    node = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_force",
                       "conditioning_node", log_name="conditioning")
    try:
        request = GetSensingPosture.Request(arm="right", mode="force",
                                            resolution_rad=np.radians(10.0))
        response = probe.call(GetSensingPosture, "/get_sensing_posture", request,
                              timeout_s=30.0)
        assert response.success, response.message + node.output()
        assert len(response.joint_names) == 4 and len(response.positions_rad) == 4
        assert response.joint_names[0] == "right_arm_tilt_joint"
        assert 0 < response.minor_axis <= response.major_axis
        bumper = probe.call(GetSensingPosture, "/get_sensing_posture",
                            GetSensingPosture.Request(arm="left", mode="bumper"), timeout_s=30.0)
        assert bumper.success, bumper.message
        bad = probe.call(GetSensingPosture, "/get_sensing_posture",
                         GetSensingPosture.Request(arm="middle", mode="force"))
        assert not bad.success and "middle" in bad.message
        assert node.alive()
    finally:
        node.stop()
