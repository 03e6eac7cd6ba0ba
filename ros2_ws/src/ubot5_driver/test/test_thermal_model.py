"""Winding-temperature model and thermal current limit (thesis 2.5.3)."""

import numpy as np
import pytest
from ubot5_description.actuators import load_actuator_table
from ubot5_driver.thermal_model import ThermalModel, ThermalModelError

ARM = [f"right_arm_{j}_joint" for j in ("tilt", "pan", "twist", "elbow")]
DT = 0.01


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def test_first_order_step_response(table):
    model = ThermalModel(table, ARM)
    current = np.array([2.0, 1.0, 0.5, 1.4])
    for _ in range(int(20.0 / DT)):
        model.update(current, DT)
    sub = table.subset(ARM)
    rise = current ** 2 * sub.winding_resistance_ohm * sub.winding_thermal_resistance_k_per_w
    expected = 25.0 + rise * (1.0 - np.exp(-20.0 / sub.winding_thermal_time_constant_s))
    np.testing.assert_allclose(model.temperatures_c, expected, rtol=1e-9)


def test_continuous_rating_is_sustainable_forever(table):
    model = ThermalModel(table, ARM)
    rating = model.continuous_current_a.copy()  # tilt 5 A is above the 3 A H-bridge
    drawn = np.minimum(rating, model.hbridge_limit_a)
    for _ in range(int(400.0 / DT)):  # > 10 thermal time constants
        allowed = model.allowed_current_a()
        assert np.all(allowed >= drawn - 1e-6)
        model.update(drawn, DT)
    assert np.all(model.temperatures_c <= model.limit_temperature_c + 1e-6)
    assert np.all(model.temperatures_c <= model.max_temperature_c)


def test_twice_the_rating_for_the_closed_form_time_then_limited(table):
    model = ThermalModel(table, ARM)
    pan = ARM.index("right_arm_pan_joint")
    demand = np.zeros(4)
    demand[pan] = 2.0 * model.continuous_current_a[pan]  # 2.8 A
    allowed0 = model.allowed_current_a()
    assert allowed0[pan] >= demand[pan]  # cold: more than the rating is fine for a while
    assert np.all(allowed0 <= 3.0)  # never above the H-bridge
    t_expected = model.time_to_limit_s(demand)[pan]
    assert 0.5 < t_expected < 60.0
    t, limited_at = 0.0, None
    for _ in range(int(200.0 / DT)):
        allowed = model.allowed_current_a()
        if limited_at is None and allowed[pan] < demand[pan]:
            limited_at = t
        drawn = np.minimum(demand, allowed)
        model.update(drawn, DT)
        t += DT
        assert model.temperatures_c[pan] <= model.limit_temperature_c[pan] + 1e-6
    assert limited_at == pytest.approx(t_expected, abs=2 * DT)
    # after 10 time constants the allowance has fallen back to the continuous rating
    assert model.allowed_current_a()[pan] == pytest.approx(model.continuous_current_a[pan],
                                                           rel=1e-3)


def test_closed_form_by_hand(table):
    """Pan: R 2.9 ohm, Rth 9 K/W, tau 20 s; limit = 25 + 1.4^2 * 26.1 = 76.16 C; horizon 5 s."""
    model = ThermalModel(table, ["right_arm_pan_joint"], horizon_s=5.0)
    k, tau, a = 2.9 * 9.0, 20.0, np.exp(-5.0 / 20.0)
    limit_rise = 1.4 ** 2 * k
    assert model.limit_temperature_c[0] == pytest.approx(25.0 + limit_rise)
    rise_star = (limit_rise - 2.8 ** 2 * k * (1 - a)) / a
    t_star = -tau * np.log(1.0 - rise_star / (2.8 ** 2 * k))
    assert model.time_to_limit_s([2.8])[0] == pytest.approx(t_star)


def test_over_the_limit_allows_cooling_only(table):
    model = ThermalModel(table, ARM)
    model.reset(np.full(4, 130.0))
    np.testing.assert_allclose(model.allowed_current_a(), 0.0)


def test_bad_input(table):
    model = ThermalModel(table, ARM)
    with pytest.raises(ThermalModelError):
        model.update([1.0, 2.0], DT)
    with pytest.raises(ThermalModelError):
        model.update([1.0, np.nan, 0.0, 0.0], DT)
    with pytest.raises(ThermalModelError):
        model.update(np.zeros(4), 0.0)


def test_limit_currents_clips_to_the_allowance():
    from ubot5_driver.thermal_model import limit_currents

    limited, mask = limit_currents([2.0, -3.0, 0.5], [1.4, 1.4, 5.0])
    assert limited.tolist() == [1.4, -1.4, 0.5]
    assert mask.tolist() == [True, True, False]
    with pytest.raises(ValueError, match="NaN"):
        limit_currents([float("nan")], [1.0])
    with pytest.raises(ValueError, match="limits"):
        limit_currents([1.0, 2.0], [1.0])
