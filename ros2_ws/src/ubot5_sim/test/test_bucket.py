import numpy as np
import pybullet
import pytest
from ubot5_sim.pybullet_world import WorldError
from ubot5_sim.simulator import DEFAULT_BUCKET_POSITION_M, SimConfig, Ubot5Simulator


@pytest.fixture(scope="module")
def sim():
    s = Ubot5Simulator(SimConfig(seed=0))
    yield s
    s.close()


def test_default_bucket_rests_on_its_pedestal_in_reach(sim):
    sim.reset()
    assert sim.bucket_pose() is None
    name = sim.spawn_bucket()
    sim.step(2000)
    got, position, orientation = sim.bucket_pose()
    assert got == name
    x, y, base_z = DEFAULT_BUCKET_POSITION_M
    assert position == pytest.approx([x, y, base_z + 0.25 / 2], abs=2e-3)
    assert np.allclose(orientation, [0, 0, 0, 1], atol=1e-3)
    # The end-effectors (shoulders 0.65 m up, arm 0.40 m) reach its sides.
    shoulder = sim.world.link_pose("left_shoulder_tilt_link")[0]
    side = np.array([x, y + 0.2032 / 2 + 0.04, position[2]])
    assert np.linalg.norm(side - shoulder) < 0.35
    assert sim.remove_objects([name]) == 1
    assert sim.world.object_names() == []


def test_bucket_parameters_take_effect(sim):
    sim.reset()
    name = sim.spawn_bucket(diameter_m=0.3, height_m=0.2, mass_kg=0.5, lateral_friction=0.6,
                            position_m=(0.6, 0.6, 0.3))
    body = sim.world._objects[name][0]
    p = sim.world._p
    assert p.getDynamicsInfo(body, -1)[0] == pytest.approx(0.5)
    assert p.getDynamicsInfo(body, -1)[1] == pytest.approx(0.6)
    aabb_min, aabb_max = p.getAABB(body)
    assert aabb_max[0] - aabb_min[0] == pytest.approx(0.3, abs=0.01)
    sim.step(1000)
    assert sim.bucket_pose()[1] == pytest.approx([0.6, 0.6, 0.4], abs=2e-3)
    # A push of 2 N cannot slide 0.5 kg at friction 0.6 (2.9 N); 6 N does.
    sim.world._p.applyExternalForce(body, -1, (2.0, 0.0, 0.0), (0.6, 0.6, 0.4),
                                    pybullet.WORLD_FRAME)
    sim.step(1)
    before = sim.bucket_pose()[1]
    for _ in range(200):
        p.applyExternalForce(body, -1, (2.0, 0.0, 0.0), tuple(sim.bucket_pose()[1]),
                             pybullet.WORLD_FRAME)
        sim.step(1)
    assert np.linalg.norm(sim.bucket_pose()[1] - before) < 1e-3
    for _ in range(200):
        p.applyExternalForce(body, -1, (6.0, 0.0, 0.0), tuple(sim.bucket_pose()[1]),
                             pybullet.WORLD_FRAME)
        sim.step(1)
    assert sim.bucket_pose()[1][0] - before[0] > 0.005


def test_a_floor_bucket_has_no_pedestal_and_bad_values_raise(sim):
    sim.reset()
    name = sim.spawn_bucket(position_m=(0.6, 0.8, 0.0))
    assert len(sim.world._objects[name]) == 1
    for bad in (dict(diameter_m=0.0), dict(mass_kg=-1.0), dict(lateral_friction=float("nan")),
                dict(position_m=(0.3, 0.0, -0.1))):
        with pytest.raises(WorldError):
            sim.spawn_bucket(**bad)
