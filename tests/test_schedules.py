"""Schedules: known values of the linear, exponential and constant schedules and of eq. (7)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from portdock.learn.schedules import ConstantSchedule, ExponentialSchedule, LinearSchedule, PaperEpsilon, dynamic_epsilon


# -- the simple schedules ------------------------------------------------------------
def test_constant_schedule():
    s = ConstantSchedule(0.1)
    assert s(0) == 0.1 and s(10**9) == 0.1
    np.testing.assert_array_equal(s(np.arange(4)), np.full(4, 0.1))


def test_linear_schedule_falls_then_stays_flat():
    s = LinearSchedule(1.0, 0.05, 100)
    assert s(0) == 1.0
    assert s(50) == pytest.approx(0.525)
    assert s(100) == pytest.approx(0.05)
    assert s(10**6) == pytest.approx(0.05)  # flat after the end, never below it
    np.testing.assert_allclose(s(np.array([0, 25, 100, 200])), [1.0, 0.7625, 0.05, 0.05])


def test_linear_schedule_may_rise_and_duration_zero_is_the_end_value():
    assert LinearSchedule(0.0, 2.0, 10)(5) == pytest.approx(1.0)
    assert LinearSchedule(1.0, 0.3, 0)(0) == 0.3


def test_exponential_schedule():
    s = ExponentialSchedule(1.0, 0.1, 0.5)
    assert s(0) == 1.0
    assert s(1) == pytest.approx(0.1 + 0.9 * 0.5)
    assert s(3) == pytest.approx(0.1 + 0.9 / 8)
    assert s(10_000) == pytest.approx(0.1)
    np.testing.assert_allclose(s(np.array([0, 1, 2])), [1.0, 0.55, 0.325])
    jump = ExponentialSchedule(1.0, 0.2, 0.0)  # 0**0 = 1: start, then end at once
    assert jump(0) == 1.0 and jump(1) == pytest.approx(0.2)


def test_scalar_step_gives_a_float_and_array_step_an_array():
    for s in (ConstantSchedule(1), LinearSchedule(1, 0, 5), ExponentialSchedule(1, 0, 0.9),
              PaperEpsilon(36, 200)):
        assert type(s(3)) is float and type(s(np.int64(3))) is float
        out = s(np.arange(6).reshape(2, 3))
        assert isinstance(out, np.ndarray) and out.shape == (2, 3)
        assert out[1, 0] == pytest.approx(s(3))


def test_reprs_name_their_parameters():
    assert repr(ConstantSchedule(0.25)) == "ConstantSchedule(value=0.25)"
    assert repr(LinearSchedule(1, 0.05, 5000)) == "LinearSchedule(start=1, end=0.05, duration=5000)"
    assert repr(ExponentialSchedule(1, 0.01, 0.999)) == "ExponentialSchedule(start=1, end=0.01, decay=0.999)"
    r = repr(PaperEpsilon(delta=2, v=300, eps_min=0.02))
    for part in ("PaperEpsilon(", "delta=2", "v=300", "eps_min=0.02", "eps_max=1", "scale=1"):
        assert part in r


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        LinearSchedule(1, 0, -1)
    with pytest.raises(ValueError):
        ExponentialSchedule(1, 0, 1.5)
    with pytest.raises(ValueError):
        PaperEpsilon(delta=-1, v=1)
    with pytest.raises(ValueError):
        LinearSchedule(1, 0, 10)(-1)


# -- the paper's eq. (7) -------------------------------------------------------------
def test_eq7_at_known_points():
    # raw(t) = (t + delta)^3 / v * exp(-sqrt(t + delta))
    assert PaperEpsilon(delta=0, v=1).raw(36) == pytest.approx(36**3 * math.exp(-6))
    assert PaperEpsilon(delta=1, v=1).raw(0) == pytest.approx(math.exp(-1))
    assert PaperEpsilon(delta=0, v=2).raw(4) == pytest.approx(64 / 2 * math.exp(-2))
    assert PaperEpsilon(delta=0, v=1).raw(0) == 0.0


def test_eq7_function_at_known_points_and_the_schedule_calls_it():
    # eq. (7): (t + δ)^3 / v * exp(-sqrt(t + δ))
    assert dynamic_epsilon(36.0, 0.0, 1.0) == pytest.approx(36**3 * math.exp(-6), rel=1e-15)
    assert dynamic_epsilon(3.0, 1.0, 8.0) == pytest.approx(64 / 8 * math.exp(-2), rel=1e-15)
    assert dynamic_epsilon(0.0, 0.0, 5.0) == 0.0
    np.testing.assert_allclose(dynamic_epsilon(np.array([0.0, 8.0]), 1.0, 1.0), [math.exp(-1), 729 * math.exp(-3)],
                               rtol=1e-15)
    eps = PaperEpsilon.fitted(1_000, eps_min=0.05)
    steps = np.array([0.0, 10.0, 500.0, 999.0])
    assert np.array_equal(eps.raw(steps), dynamic_epsilon(eps.scale * steps, eps.delta, eps.v))


def test_eq7_peaks_at_36():
    e = PaperEpsilon(delta=0, v=1)
    assert e.peak == 36
    assert PaperEpsilon.PEAK_HEIGHT == pytest.approx(36**3 * math.exp(-6))  # 115.65
    x = np.linspace(0, 400, 400_001)
    assert x[np.argmax(e.raw(x))] == pytest.approx(36.0, abs=1e-3)
    assert e.raw(36) == pytest.approx(e.raw(x).max())
    assert PaperEpsilon(delta=10, v=1).peak_step == 26  # the peak in steps moves with delta


def test_eq7_exceeds_one_unless_v_is_large_enough_and_the_clip_holds():
    small_v = PaperEpsilon(delta=0, v=100)
    assert small_v.raw(36) == pytest.approx(1.1565, abs=1e-4) and small_v.raw(36) > 1
    assert small_v(36) == 1.0  # clipped to eps_max
    assert PaperEpsilon(delta=0, v=PaperEpsilon.PEAK_HEIGHT).raw(36) == pytest.approx(1.0)
    late = PaperEpsilon(delta=0, v=1, eps_min=0.02)
    assert late.raw(10_000) < 0.02 and late(10_000) == 0.02  # clipped to eps_min


def test_eq7_rises_before_the_peak_when_delta_is_small():
    e = PaperEpsilon(delta=0, v=PaperEpsilon.PEAK_HEIGHT, eps_min=0.0)
    assert e(1) < e(10) < e(36)  # the paper says epsilon decreases; with delta < 36 it first rises
    f = PaperEpsilon(delta=36, v=PaperEpsilon.PEAK_HEIGHT, eps_min=0.0)
    values = f(np.arange(0, 2000))
    assert np.all(np.diff(values) <= 0)  # from the peak on it only falls


@pytest.mark.parametrize("duration, eps_min", [(1000, 0.01), (2_000_000, 0.05), (37, 0.5)])
def test_fitted_eq7_falls_from_one_to_eps_min_over_duration(duration, eps_min):
    e = PaperEpsilon.fitted(duration, eps_min=eps_min)
    assert e.delta == 36 and e.v == pytest.approx(36**3 * math.exp(-6))
    assert e(0) == pytest.approx(1.0, abs=1e-12) and e.raw(0) == pytest.approx(1.0, abs=1e-12)
    assert e.raw(duration) == pytest.approx(eps_min, rel=1e-9)
    assert e(duration) == pytest.approx(eps_min, rel=1e-9)
    t = np.linspace(0, 3 * duration, 1001)
    values = e(t)
    assert np.all(np.diff(values) <= 1e-15)  # monotone: starts at the peak
    assert np.all(values[t >= duration] == eps_min)  # then held by the clip
    assert np.all(values[t < duration] > eps_min)


def test_fitted_scale_is_t_over_step():
    # t counts scaled env steps: eq. (7) at the fitted step equals eq. (7) at t = scale * step
    e = PaperEpsilon.fitted(500, eps_min=0.01)
    plain = PaperEpsilon(delta=36, v=e.v)
    assert e.raw(123) == pytest.approx(plain.raw(e.scale * 123))
    # the end of the fall, x > 36 with x**3 exp(-sqrt x) = 0.01 * v, found by bisection
    # rather than by the Lambert W the package uses: x = 281.35
    x_end = brentq(lambda x: x**3 * math.exp(-math.sqrt(x)) - 0.01 * e.v, 36, 10_000)
    assert x_end == pytest.approx(281.346, abs=1e-3)
    assert e.scale == pytest.approx((x_end - 36) / 500, rel=1e-9)
