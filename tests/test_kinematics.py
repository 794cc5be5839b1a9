"""Pitch schedules and frame maps."""

import numpy as np
import pytest

from solver.panel.kinematics import CallablePitch, SinusoidalPitch, amplitude_to_theta0, rotation_z


def test_theta0_gives_peak_to_peak_amplitude():
    for a in (0.1, 0.4, 1.2):
        th = amplitude_to_theta0(a)
        # the trailing edge of a unit chord pitching about the LE sweeps 2 sin(theta0)
        assert np.isclose(2 * np.sin(th), a, rtol=1e-14)


@pytest.mark.parametrize("a", [0.0, -0.1, 2.0, np.nan])
def test_bad_amplitude(a):
    with pytest.raises(ValueError, match="amplitude"):
        amplitude_to_theta0(a)


def test_sinusoid_starts_at_zero_and_rate_is_derivative():
    s = SinusoidalPitch.from_amplitude(0.4, 2.0, t_start=0.3)
    assert s.theta(0.3) == 0.0 and s.rate(0.3) > 0
    t = np.linspace(0.3, 0.8, 17)
    h = 1e-6
    fd = np.array([(s.theta(x + h) - s.theta(x - h)) / (2 * h) for x in t])
    np.testing.assert_allclose([s.rate(x) for x in t], fd, rtol=1e-6, atol=1e-8)
    # one period later the angle repeats
    assert np.isclose(s.theta(0.3 + 0.5 + 0.1), s.theta(0.3 + 0.1), atol=1e-14)


def test_callable_pitch_central_difference():
    c = CallablePitch(lambda t: 0.2 * np.sin(3 * t) ** 2)
    for t in (0.1, 0.7, 1.3):
        exact = 0.2 * 2 * np.sin(3 * t) * np.cos(3 * t) * 3
        assert np.isclose(c.rate(t), exact, rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError):
        CallablePitch(3.0)


def test_rotation_lifts_trailing_edge():
    r = rotation_z(0.3)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    te = r @ np.array([1.0, 0.0, 0.0])
    assert te[1] > 0 and np.isclose(np.arctan2(te[1], te[0]), 0.3)
