"""The BEM driven by the gait families (``run_cycle(gait=...)``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.bem import Swimmer, make_swimmer
from solver.gait import get_family


def _stats(st) -> dict:
    return {k: v for k, v in dataclasses.asdict(st).items() if not isinstance(v, list)}


def _fixed(n: int) -> Swimmer:
    return Swimmer(2.0, 0.0, resolution="coarse", steps_per_cycle=n, mode="fixed_velocity",
                   speed=0.3)  # fmt: skip


@pytest.mark.parametrize("resolution", ["coarse", "rl"])
def test_sine_gait_is_todays_path_bit_for_bit(resolution):
    kw = {"steps_per_cycle": 8} if resolution == "coarse" else {}
    a = make_swimmer(2.0, 0.1, resolution=resolution, initial_speed=0.2, **kw)
    b = make_swimmer(2.0, 0.1, resolution=resolution, initial_speed=0.2, **kw)
    for f, amp in [(1.0, 0.4), (1.7, 0.25)]:
        old = a.run_cycle(f, amp)
        new = b.run_cycle(gait=get_family("sine").gait(f, amp))
        assert _stats(old) == _stats(new)
        assert a.U == b.U


def test_each_familys_sine_limit_through_the_generic_path_is_the_sinusoid():
    # the schedule path (analytic rate from the gait) against today's SinusoidalPitch path:
    # the same physics to rounding (the rate is computed in another order)
    ref = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
    sts = [ref.run_cycle(1.0, 0.4) for _ in range(2)]
    for name in ("shaped", "fourier", "intermittent"):
        fam = get_family(name)
        s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
        for st in sts:
            got = s.run_cycle(gait=fam.gait(1.0, 0.4, *fam.sine_shape))
            for key in ("speed", "thrust", "power", "drag"):
                assert getattr(got, key) == pytest.approx(getattr(st, key), rel=1e-9)


def test_every_family_runs_and_ends_its_cycle_at_zero_pitch():
    for name, shape in [("shaped", (3.0,)), ("fourier", (0.3, -0.2)), ("intermittent", (0.5,))]:
        s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
        gait = get_family(name).gait(1.0, 0.4, *shape)
        st = s.run_cycle(gait=gait)
        assert np.isfinite(st.thrust) and np.isfinite(st.power) and st.power > 0
        assert abs(s.schedule.theta(s.t)) < 1e-12  # theta continuous into the next cycle
        assert st.frequency == 1.0 and st.amplitude == 0.4


def test_gait_argument_errors():
    s = Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=8, initial_speed=0.2)
    gait = get_family("shaped").gait(1.0, 0.4, 2.0)
    with pytest.raises(ValueError, match="frequency 2.0 differs from the gait's 1.0"):
        s.run_cycle(2.0, gait=gait)
    with pytest.raises(ValueError, match="a gait or a schedule, not both"):
        s.run_cycle(None, None, np.sin, gait=gait)
    with pytest.raises(ValueError, match="gait must be a solver.gait.Gait"):
        s.run_cycle(gait="shaped")


@pytest.mark.slow
def test_shaped_stroke_cycle_means_converge_under_dt_halving():
    # fixed velocity, coarse mesh, 32/64/128 steps per cycle, the third cycle's means.
    # Measured (2026-12): thrust 0.1239, 0.1150, 0.1109 N; power 0.1197, 0.1074, 0.1059 W
    gait = get_family("shaped").gait(1.0, 0.4, 3.0)
    means = []
    for n in (32, 64, 128):
        s = _fixed(n)
        for _ in range(3):
            st = s.run_cycle(gait=gait)
        means.append((st.thrust, st.power))
    d = np.abs(np.diff(np.array(means), axis=0))
    assert np.all(d[1] < 0.6 * d[0])  # the differences shrink: converging
    assert np.all(d[1] / np.array(means[-1]) < 0.05)
