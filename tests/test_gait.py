"""The gait families: waveforms against finite differences, the action map, descriptors."""

from __future__ import annotations

import numpy as np
import pytest

from solver.gait import FAMILIES, fourier_peak, get_family
from solver.panel.kinematics import SinusoidalPitch

F_RANGE, A_RANGE = (0.5, 2.5), (0.2, 0.6)


def _random_gaits(rng: np.random.Generator, n: int = 8):
    """n random gaits of every family (f, A*, shape drawn uniformly over the action box)."""
    for fam in FAMILIES.values():
        for _ in range(n):
            yield fam.from_action(rng.uniform(-1, 1, fam.width), F_RANGE, A_RANGE)


def test_rate_and_acceleration_match_central_differences():
    rng = np.random.default_rng(3)
    for gait in _random_gaits(rng):
        period = 1.0 / gait.frequency
        t = rng.uniform(0.0, period, 64)
        if gait.family == "intermittent":  # stay off the burst's ends (rate jumps there)
            edge = gait.shape[0] * period
            t = t[(np.abs(t - edge) > 1e-3 * period) & (t > 1e-3 * period)]
        h = 1e-5 * period
        fd_rate = (gait.theta(t + h) - gait.theta(t - h)) / (2 * h)
        fd_acc = (gait.rate(t + h) - gait.rate(t - h)) / (2 * h)
        scale_r = gait.theta0 * gait.frequency * 2 * np.pi * 20
        scale_a = scale_r * gait.frequency * 2 * np.pi * 20
        np.testing.assert_allclose(gait.rate(t), fd_rate, rtol=0, atol=1e-7 * scale_r)
        np.testing.assert_allclose(gait.acceleration(t), fd_acc, rtol=0, atol=1e-7 * scale_a)


def test_theta_is_continuous_and_zero_at_cycle_ends():
    rng = np.random.default_rng(4)
    for gait in _random_gaits(rng, 4):
        period = 1.0 / gait.frequency
        assert abs(float(gait.theta(0.0))) < 1e-15
        assert abs(float(gait.theta(period))) < 1e-12
        t = np.linspace(0.0, period, 20001)
        jumps = np.abs(np.diff(gait.theta(t)))
        # a continuous curve: no sample step beyond its steepest rate times the spacing
        bound = np.max(np.abs(gait.rate(t))) * (t[1] - t[0]) * 1.001
        assert jumps.max() <= bound


def test_descriptor_amplitude_is_the_requested_one():
    rng = np.random.default_rng(5)
    for gait in _random_gaits(rng):
        d = gait.descriptors()
        assert d["amplitude"] == pytest.approx(gait.amplitude, rel=1e-9, abs=0)
        assert d["theta_max"] == pytest.approx(gait.theta0, rel=1e-9, abs=0)


def test_descriptors_of_the_sinusoid_and_the_burst():
    sine = get_family("sine").gait(2.0, 0.4)
    d = sine.descriptors(speed=0.5, chord=0.1)
    w = 2 * np.pi * 2.0
    assert d["rms_rate"] == pytest.approx(sine.theta0 * w / np.sqrt(2), rel=1e-12)
    assert d["rms_acceleration"] == pytest.approx(sine.theta0 * w * w / np.sqrt(2), rel=1e-12)
    assert d["strouhal"] == pytest.approx(2.0 * 0.4 * 0.1 / 0.5, rel=1e-9)
    assert d["reduced_frequency"] == pytest.approx(2.0 * 0.1 / 0.5)
    # a burst of duty d is a sine at f/d for a fraction d: RMS rate sqrt(1/d), acc d^-3/2
    burst = get_family("intermittent").gait(2.0, 0.4, 0.5)
    db = burst.descriptors()
    assert db["rate_ratio"] == pytest.approx(np.sqrt(2.0), rel=1e-3)
    assert db["acceleration_ratio"] == pytest.approx(2.0**1.5, rel=1e-3)
    # the square-like stroke pitches faster at the same (f, A*) than the sinusoid
    assert get_family("shaped").gait(2.0, 0.4, 3.0).descriptors()["rate_ratio"] > 1.2


def test_sine_family_is_sinusoidal_pitch_bit_for_bit():
    rng = np.random.default_rng(6)
    for _ in range(20):
        f, a = rng.uniform(0.5, 2.5), rng.uniform(0.2, 1.5)
        gait = get_family("sine").gait(f, a)
        ref = SinusoidalPitch.from_amplitude(a, f)
        assert gait.theta0 == ref.theta0
        for t in rng.uniform(0, 3 / f, 20):
            assert gait.theta(t) == ref.theta(t)
            assert gait.rate(t) == ref.rate(t)


def test_limits_of_the_shape_families():
    t = np.linspace(0, 1, 101)
    sine = get_family("sine").gait(1.0, 0.5)
    # S = 0 is the sinusoid; S -> 0 tends to it; the unit duty burst is the sinusoid
    np.testing.assert_array_equal(get_family("shaped").gait(1.0, 0.5, 0.0).theta(t), sine.theta(t))
    near = get_family("shaped").gait(1.0, 0.5, 1e-4).theta(t)
    np.testing.assert_allclose(near, sine.theta(t), atol=1e-8)
    for fam in FAMILIES.values():  # the declared sinusoid limit lies in the box and is one
        low, high = fam.box(F_RANGE, A_RANGE)
        assert np.all(low[2:] <= fam.sine_shape) and np.all(fam.sine_shape <= high[2:])
        limit = fam.gait(1.0, 0.5, *fam.sine_shape).theta(t)
        np.testing.assert_allclose(limit, sine.theta(t), rtol=0, atol=1e-15)
    full = get_family("intermittent").gait(1.0, 0.5, 1.0).theta(t)
    np.testing.assert_allclose(full, sine.theta(t), atol=1e-15)
    np.testing.assert_allclose(
        get_family("fourier").gait(1.0, 0.5, 0.0, 0.0).theta(t), sine.theta(t), atol=1e-15
    )
    burst = get_family("intermittent").gait(1.0, 0.5, 0.3)
    assert np.all(burst.theta(np.linspace(0.3, 1.0, 50)) == 0.0)  # coasting


def test_fourier_peak_against_a_dense_grid():
    rng = np.random.default_rng(7)
    x = np.linspace(0, 2 * np.pi, 400001)
    for b3, b5 in rng.uniform(-0.5, 0.5, (10, 2)):
        dense = np.max(np.abs(np.sin(x) + b3 * np.sin(3 * x) + b5 * np.sin(5 * x)))
        assert fourier_peak(b3, b5) == pytest.approx(dense, rel=1e-9)
        assert fourier_peak(b3, b5) >= dense  # the refined peak is never below a sample


@pytest.mark.parametrize("name", list(FAMILIES))
def test_action_map_covers_the_box(name):
    fam = get_family(name)
    low, high = fam.box(F_RANGE, A_RANGE)
    assert fam.width == len(fam.param_names) == low.size
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * fam.width)).reshape(fam.width, -1).T
    params = fam.to_params(corners, F_RANGE, A_RANGE)
    np.testing.assert_array_equal(params, np.where(corners < 0, low, high))
    np.testing.assert_array_equal(fam.to_params(corners * 7, F_RANGE, A_RANGE), params)  # clip
    rng = np.random.default_rng(8)
    actions = rng.uniform(-1, 1, (50, fam.width))
    back = fam.to_action(fam.to_params(actions, F_RANGE, A_RANGE), F_RANGE, A_RANGE)
    np.testing.assert_allclose(back, actions, atol=1e-14)
    for row in fam.to_params(actions, F_RANGE, A_RANGE):
        assert fam.gait(*row).params == tuple(row)  # every point of the box is a valid gait


def test_sine_action_map_is_the_env_kernels():
    # the env's compiled map: f = lo + 0.5 (g + 1)(hi - lo) of the clipped action
    rng = np.random.default_rng(9)
    a = rng.uniform(-1.3, 1.3, (100, 2))
    g = np.clip(a, -1, 1)
    f = F_RANGE[0] + 0.5 * (g[:, 0] + 1.0) * (F_RANGE[1] - F_RANGE[0])
    amp = A_RANGE[0] + 0.5 * (g[:, 1] + 1.0) * (A_RANGE[1] - A_RANGE[0])
    params = get_family("sine").to_params(a, F_RANGE, A_RANGE)
    np.testing.assert_array_equal(params[:, 0], f)
    np.testing.assert_array_equal(params[:, 1], amp)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: get_family("square"), r"gait must be one of \('sine', 'shaped'"),
        (lambda: get_family(3), "gait must be one of"),
        (lambda: get_family("shaped").gait(1.0, 0.4, -0.1), r"shape must lie in \[0, 20\]"),
        (lambda: get_family("shaped").gait(1.0, 0.4, np.nan), "shape must be finite"),
        (lambda: get_family("fourier").gait(1.0, 0.4, 0.6, 0.0), r"b3 must lie in \[-0.5"),
        (lambda: get_family("intermittent").gait(1.0, 0.4, 0.0), r"duty must lie in \(0, 1\]"),
        (lambda: get_family("intermittent").gait(1.0, 0.4, 1.2), r"duty must lie in \(0, 1\]"),
        (lambda: get_family("intermittent").gait(1.0, 0.4), "takes shape parameters"),
        (lambda: get_family("sine").gait(1.0, 0.4, 2.0), "takes shape parameters"),
        (lambda: get_family("sine").gait(-1.0, 0.4), "frequency must be positive"),
        (lambda: get_family("sine").gait(1.0, 2.0), r"amplitude A\* must lie in \(0, 2\)"),
        (lambda: get_family("shaped").to_params([0.0, 0.0], F_RANGE, A_RANGE), "3 components"),
        (lambda: get_family("sine").to_params([np.inf, 0.0], F_RANGE, A_RANGE), "finite"),
        (lambda: get_family("sine").to_action([9.0, 0.3], F_RANGE, A_RANGE), "box"),
        (lambda: get_family("sine").box((2.0, 1.0), A_RANGE), "frequency_range"),
        (lambda: get_family("sine").gait(1.0, 0.4).descriptors(speed=0.3), "chord"),
    ],
)
def test_bad_input_is_a_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_harmonics():
    np.testing.assert_allclose(get_family("sine").gait(1.0, 0.4).harmonics(5), [1, 0, 0, 0, 0],
                               atol=1e-12)  # fmt: skip
    four = get_family("fourier").gait(1.0, 0.4, 0.3, -0.2)
    expected = np.array([1, 0, 0.3, 0, 0.2, 0]) / four.norm
    np.testing.assert_allclose(four.harmonics(6), expected, atol=1e-12)
    square = get_family("shaped").gait(1.0, 0.4, 4.0).harmonics(4)
    assert square[0] > 1.0 and square[1] < 1e-12 and square[2] > 0.1  # odd, square-like
