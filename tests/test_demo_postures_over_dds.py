"""The demo's posture sequence moves the simulated arms, over DDS."""

import time

from conftest import ROOT, NodeProcess


def test_posture_player_moves_the_arms(sim, probe):
    start = probe.wait_for("/joint_states")[-1]
    tilt = list(start.name).index("right_arm_tilt_joint")
    player = NodeProcess(ROOT / "scripts" / "bin" / "ros2", "run", "ubot5_driver",
                         "posture_player", "--ros-args", "-p", "loop:=false",
                         log_name="posture_player")
    try:
        deadline = time.monotonic() + 15.0
        reached = False
        while time.monotonic() < deadline and not reached:
            time.sleep(0.2)
            reached = probe.messages("/joint_states")[-1].position[tilt] > 0.5
        assert reached, "right arm tilt did not reach the first posture (0.6 rad):\n" + (
            player.output())
        assert "-> reach forward" in player.output()
    finally:
        player.stop()
