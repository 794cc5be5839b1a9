"""Robustness of the physics surfaces: the cruise search, its progress, the wake-memory
data, and the numerics and seeding inputs that used to be accepted silently."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from solver.bem import Resolution, Swimmer, make_swimmer
from solver.panel import cycles
from solver.panel.cycles import CruiseWarning, CycleStats

C = 0.1
#: The friction-only swimmer of the reproduction: rl preset, AR 2, f 1 Hz, A* 0.313, m* 1,
#: the wing's own skin friction as its only drag (Li = 0), started at 0.3 m/s.
FRICTION_ONLY = dict(mass_ratio=1.0, chord=C, initial_speed=0.3, drag_model="skin_friction")
#: Its cruise stepped plainly cycle by cycle, both levels (no speed jumps, 100 cycles):
#: 0.33229 m/s at cycle 58, 0.33262 at 73, 0.33278 at 98 (|C_T,net| 1.6e-6), still creeping
#: up by ~2e-6 m/s a cycle.
STEPPED_CRUISE = 0.3328


# -- the cruise search uses the drag model it runs ---------------------------------------
def test_friction_only_cruise_converges_where_plain_stepping_goes():
    """With Li = 0 and skin friction the old Newton slope -2 (C_T,net + Li)/U pointed the
    wrong way and the search ran to 2.2 m/s; the slope of the cycle's own drag converges."""
    sw = make_swimmer(2.0, 0.0, resolution="rl", **FRICTION_ONLY)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CruiseWarning)
        res = sw.run_to_cruise(1.0, 0.313, tol=1e-5, max_cycles=40, progress=False)
    assert res.converged and res.cycles < 20
    assert res.stats.speed == pytest.approx(STEPPED_CRUISE, rel=0.01)
    assert max(abs(j) for j in res.speed_jumps) < 0.1 * STEPPED_CRUISE


@pytest.mark.slow
def test_the_stepped_friction_only_cruise_is_the_reference():
    """Plain cycles (no speed jumps) of the same swimmer settle where the search stops."""
    sw = make_swimmer(2.0, 0.0, resolution="rl", **FRICTION_ONLY)
    with pytest.warns(CruiseWarning):  # plain stepping does not reach 1e-7 in 100 cycles
        res = sw.run_to_cruise(1.0, 0.313, tol=1e-7, max_cycles=100, accelerate=False,
                               progress=False)  # fmt: skip
    speeds = [h.speed for h in res.history[-8:]]
    assert max(speeds) - min(speeds) < 2e-4 * STEPPED_CRUISE  # settled
    assert np.mean(speeds) == pytest.approx(STEPPED_CRUISE, rel=1e-3)


def test_lighthill_is_not_the_slope_of_a_friction_swimmer():
    """The skin-friction model ignores Li: so must the cruise search's step."""
    kw = dict(FRICTION_ONLY, resolution=Resolution(6, 3, 2, chordwise="half_cosine"))
    runs = [
        Swimmer(2.0, li, steps_per_cycle=12, free_wake_cycles=1.0, **kw).run_to_cruise(
            1.0, 0.313, tol=1e-4, max_cycles=12, progress=False
        )
        for li in (0.0, 0.1)
    ]
    assert runs[0].speed_jumps == runs[1].speed_jumps
    assert runs[0].converged and runs[0].stats.speed < 1.0


def _stats(speed: float, c_t_net: float, thrust: float = 0.01) -> CycleStats:
    nan = float("nan")
    return CycleStats(0, 1.0, 0.3, 20, speed, speed, speed, thrust, thrust, 0.01, nan, nan,
                      nan, nan, nan, c_t_net, 0.0, 0)  # fmt: skip


def test_diagnosis_names_a_runaway_a_slow_transient_and_no_thrust():
    u = 0.3 * 1.2 ** np.arange(6)
    runaway = [_stats(v, -0.5) for v in u]
    jumps = [cycles.MAX_SPEED_JUMP * v for v in u]
    assert "ran away" in cycles.diagnose(runaway, jumps)
    slow = [_stats(0.3, 1e-3 / (i + 1)) for i in range(6)]
    assert "still falling" in cycles.diagnose(slow, [0.0] * 6)
    flip = [_stats(0.3, (-1) ** i * 1e-3) for i in range(6)]
    assert "oscillates" in cycles.diagnose(flip, [0.0] * 6)
    assert "thrust is not positive" in cycles.diagnose([_stats(0.3, -1.0, -0.01)], [0.0])


def test_an_unconverged_search_warns_with_its_cause():
    sw = Swimmer(2.0, 0.1, chord=C, initial_speed=0.2, resolution=Resolution(6, 3, 2),
                 steps_per_cycle=12, free_wake_cycles=1.0)  # fmt: skip
    with pytest.warns(CruiseWarning, match=r"cruise \(6x3\) did not converge.*after 2 cycles; "):
        res = sw.run_to_cruise(1.0, 0.4, tol=1e-9, max_cycles=2, progress=False)
    assert not res.converged and res.cycles == 2
    with pytest.raises(ValueError, match="max_cycles"):
        sw.run_to_cruise(1.0, 0.4, max_cycles=0, progress=False)
    with pytest.raises(ValueError, match="tol"):
        sw.run_to_cruise(1.0, 0.4, tol=-1.0, progress=False)


# -- one labelled progress bar per cruise, showing the extrapolated speed ----------------
def test_the_rl_cruise_shows_one_labelled_bar_with_the_extrapolated_speed(monkeypatch):
    bars = []

    class Bar:
        def __init__(self, label, progress):
            self.label, self.updates, self.postfix = label, 0, {}
            bars.append(self)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def update(self, n):
            self.updates += n

        def set_postfix(self, **kw):
            self.postfix = kw

    monkeypatch.setattr(cycles, "cruise_bar", Bar)
    sw = make_swimmer(2.0, 0.1, chord=C, initial_speed=0.2, resolution="rl")
    res = sw.run_to_cruise(1.0, 0.4, tol=1e-3, max_cycles=8, progress=True)
    (bar,) = bars
    assert bar.label == "cruise rl (12x6 | 16x8)"
    assert bar.updates == res.cycles
    assert float(bar.postfix["U"]) == pytest.approx(res.stats.speed, rel=1e-4)


# -- numerics that used to be accepted silently ------------------------------------------
@pytest.mark.parametrize("te", [1.0 + 1e-9, 1.5, 1e6, float("inf")])
def test_a_kutta_panel_longer_than_one_step_of_wake_is_refused(te):
    from solver.panel.numerics import Numerics

    with pytest.raises(ValueError, match=r"te_factor must .*(\(0, 1\].*carries about U dt|fin)"):
        Numerics(te_factor=te)
    with pytest.raises(ValueError, match="te_factor"):
        Swimmer(2.0, 0.1, initial_speed=0.2, te_factor=te)


def test_the_kutta_panel_range_keeps_the_validated_values():
    from solver.panel.numerics import TE_PANEL_FACTOR, Numerics

    for te in (0.01, 0.1, TE_PANEL_FACTOR, 1.0):
        assert Numerics(resolution="coarse", te_factor=te).te_factor == te


def test_a_free_wake_longer_than_the_kept_wake_is_refused():
    from solver.panel.numerics import Numerics

    with pytest.raises(ValueError, match=r"free_wake_cycles = 5.0 exceeds wake_cycles = 2.0"):
        Numerics(free_wake_cycles=5.0, wake_cycles=2.0)
    with pytest.raises(ValueError, match="free_wake_cycles"):
        Swimmer(2.0, 0.1, initial_speed=0.2, free_wake_cycles=12.0)  # wake_cycles 10
    num = Numerics(resolution="coarse", steps_per_cycle=50, free_wake_cycles=2.0, wake_cycles=2.0)
    assert num.wake_params(C).free_steps == 100
    assert (
        Numerics(resolution="coarse", free_wake_cycles=20.0, wake_cycles=None).wake_cycles is None
    )


# -- transfer cache records go through the case files' schema ------------------------------
_CRUISE_KW = dict(aspect_ratio=2.0, lighthill=0.1, chord=C, resolution="coarse",
                  steps_per_cycle=8)  # fmt: skip


@pytest.mark.parametrize(
    "field, value",
    [("k", "abc"), ("speed", -0.2), ("power", None), ("cycles", 1.5), ("converged", "yes"),
     ("status", "done"), ("stats", [1]), ("wall_time_s", "1 s"), ("first_cruise", {"a": "b"})],
)  # fmt: skip
def test_a_bad_cruise_cache_record_is_recomputed_with_a_warning(tmp_path, field, value):
    from training.common.cases import CacheRecordWarning
    from training.transfer.study import bem_cruise

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CruiseWarning)  # two cycles: no cruise, on purpose
        good = bem_cruise(0.3, 1.5, _CRUISE_KW, 5e-2, 2, tmp_path, False, 1)
        (path,) = tmp_path.glob("cruise_*.json")
        import json

        rec = json.loads(path.read_text())
        rec[field] = value
        path.write_text(json.dumps(rec))
        with pytest.warns(CacheRecordWarning, match=rf"{path.name} ignored and recomputed: "):
            again = bem_cruise(0.3, 1.5, _CRUISE_KW, 5e-2, 2, tmp_path, False, 1)
    assert not again["cached"] and again["speed"] == good["speed"]
    assert bem_cruise(0.3, 1.5, _CRUISE_KW, 5e-2, 2, tmp_path, False, 1)["cached"]


def test_a_bad_episode_cache_record_is_rerun_with_a_warning(tmp_path):
    import json

    from agents import FixedGaitAgent
    from swimenv.envs.task import SwimmerConfig
    from training.common.cases import CacheRecordWarning, episode_record_problems
    from training.transfer.policy import policy_episode

    agent = FixedGaitAgent(SwimmerConfig(), 2.0, 0.3)
    first = policy_episode(agent, 0.3, {}, cycles=3, settle=1, label="fixed", cache_dir=tmp_path)
    assert episode_record_problems(first) == []
    (path,) = tmp_path.glob("episode_*.json")
    empty = {"speed": [], "frequency": [], "amplitude": []}
    for bad in ({"traces": {"speed": ["x"]}}, {"settled": {"speed": "abc"}}, {"target": 0},
                {"failure": 3}, {"traces": empty}):  # fmt: skip
        path.write_text(json.dumps({**first, **bad}))
        with pytest.warns(CacheRecordWarning, match="ignored and recomputed"):
            again = policy_episode(agent, 0.3, {}, cycles=3, settle=1, label="fixed",
                                   cache_dir=tmp_path)  # fmt: skip
        assert not again["cached"] and again["settled"] == first["settled"]
    path.write_text("{not json")
    with pytest.warns(CacheRecordWarning, match="unreadable"):
        policy_episode(agent, 0.3, {}, cycles=3, settle=1, label="fixed", cache_dir=tmp_path)


# -- wake-memory data: validated physically, not only by magnitude -----------------------
def _memory_file(tmp_path, blocks):
    import json

    from solver.surrogate.wake_memory import DATA_FILE

    data = json.loads(DATA_FILE.read_text())
    data["aspect_ratios"] = blocks
    path = tmp_path / "memory.json"
    path.write_text(json.dumps(data))
    return path, data


def _shipped_block(ar="2"):
    import json

    from solver.surrogate.wake_memory import DATA_FILE

    return dict(json.loads(DATA_FILE.read_text())["aspect_ratios"][ar])


def test_wake_memory_refuses_booleans_and_duplicate_aspect_ratios(tmp_path):
    from solver.surrogate.wake_memory import load_wake_memory

    path, _ = _memory_file(tmp_path, {"2": {**_shipped_block(), "a1": True}})
    with pytest.raises(ValueError, match=r"AR 2: wake memory a1 must be a finite number"):
        load_wake_memory(2.0, path)
    path, _ = _memory_file(tmp_path, {"2": _shipped_block(), "2.0": _shipped_block()})
    with pytest.raises(ValueError, match=r"AR keys '2' and '2.0' name the same aspect ratio"):
        load_wake_memory(2.0, path)


@pytest.mark.parametrize(
    "edit", [{"b1": 155.5}, {"a2": 10.0}, {"b5": -50.0}, {"b4": 100.0}, {"a1": 5.0}]
)
def test_wake_memory_that_creates_energy_is_refused(tmp_path, edit):
    """Inside the magnitude bound, coefficient sets that hand back more energy than the
    fluid held (negative power past the added-mass release, efficiency > 1) are refused."""
    from solver.surrogate.wake_memory import load_wake_memory

    path, _ = _memory_file(tmp_path, {"2": {**_shipped_block(), **edit}, "4": _shipped_block("4")})
    with pytest.raises(ValueError, match=r"creates energy at \d+ gait switches"):
        load_wake_memory(2.0, path)


@pytest.mark.parametrize("ar", [1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 10.0])
def test_the_shipped_wake_memory_is_physical_across_its_range(ar):
    from solver.surrogate.wake_memory import WakeMemory, energy_violations, load_wake_memory

    assert energy_violations(load_wake_memory(ar)) == []
    assert energy_violations(WakeMemory.zero(ar)) == []


#: The fast/slow alternation f 2.5 Hz, A* 0.6 <-> 0.5 Hz, 0.2 on the BEM (rl preset, AR 2,
#: Li 0.1, m* 1, from the law's cruise speed of the fast gait; loaded 2-core box, 14 s):
#: every slow cycle has negative mean power, -0.00764 / -0.00756 / -0.00757 / -0.00752 W
#: (thrust -0.023 to -0.012 N), the fast cycles 0.70-0.81 W. The wing is driven by the
#: added-mass energy its fast pitching left in the fluid (1/2 I theta'^2 ~ 0.05 J in strip
#: theory, of which ~0.015 J come back over the 2 s slow cycle).
BEM_SLOW_CYCLE_POWER = -0.0076


def test_the_memory_returns_energy_where_the_bem_does_and_no_more_than_was_stored():
    from solver.laws.cruise import start_speed
    from solver.surrogate.model import SurrogateModel
    from solver.surrogate.wake_memory import load_wake_memory, released_energy
    from swimenv.backends.surrogate import SurrogateBackend

    be = SurrogateBackend(SurrogateModel(2.0, 0.1, 1.0, C), 1, load_wake_memory(2.0))
    be.reset(np.array([start_speed(2.0, 0.6, 0.1, 2.5, C)]))
    fast, slow = (2.5, 0.6), (0.5, 0.2)
    released = float(released_energy(C, 2.0 * C, 1000.0, *fast, *slow))
    for f, a in [fast, fast, fast, *[slow, fast] * 3]:
        out = be.run_cycle(np.array([f]), np.array([a]))
        assert out.failure[0] is None
        power = out.cycle.values[0, 6]
        if (f, a) == slow:
            assert power < 0 and power == pytest.approx(BEM_SLOW_CYCLE_POWER, rel=0.5)
            assert -power / f < released


@pytest.mark.parametrize("mass_ratio", [0.01, 0.05])
def test_a_light_swimmer_pushed_backwards_by_the_memory_fails_like_a_reversal(mass_ratio):
    from solver.laws.cruise import start_speed
    from solver.surrogate.model import FAIL_REVERSED, FAILURE_REASONS, SurrogateModel
    from solver.surrogate.wake_memory import load_wake_memory
    from swimenv.backends.surrogate import SurrogateBackend

    be = SurrogateBackend(SurrogateModel(2.0, 0.1, mass_ratio, C), 1, load_wake_memory(2.0))
    be.reset(np.array([start_speed(2.0, 0.2, 0.1, 0.5, C)]))
    failures = []
    for f, a in [(0.5, 0.2), (2.5, 0.6)] * 3:
        out = be.run_cycle(np.array([f]), np.array([a]))
        v = out.cycle.values[0]
        assert out.failure[0] is not None or (v[0] > 0 and v[2] > 0)  # never unflagged
        failures.append(out.failure[0])
        if out.failure[0] is not None:  # a new episode, as the env would start
            be.reset(np.array([0.05]))
    assert FAILURE_REASONS[FAIL_REVERSED] in failures


# -- SB3 seeding: sub-env i is seeded with seed + i, as in SB3's own VecEnvs ---------------
def test_swimmer_vec_env_seeds_like_sb3_dummy_vec_env():
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    import swimenv
    from swimenv.sb3 import SwimmerVecEnv

    kw = dict(target_changes=2, target_horizon=6)
    ours = SwimmerVecEnv(num_envs=3, max_episode_steps=6, **kw)
    theirs = DummyVecEnv(
        [lambda: gym.make(swimenv.ENV_ID, max_episode_steps=6, **kw) for _ in range(3)]
    )
    for venv in (ours, theirs):
        venv.seed(7)
    obs = [ours.reset(), theirs.reset()]
    np.testing.assert_allclose(obs[0], obs[1], rtol=1e-6)
    assert len({tuple(o) for o in obs[0]}) == 3  # three different episodes
    action = np.tile([0.3, -0.2], (3, 1))
    for _ in range(8):  # across the target switches and the time-limit resets
        steps = [venv.step(action) for venv in (ours, theirs)]
        np.testing.assert_allclose(steps[0][0], steps[1][0], rtol=1e-5, atol=1e-7)
        np.testing.assert_array_equal(steps[0][2], steps[1][2])
    ours.close()
    theirs.close()


def test_the_vector_env_takes_one_seed_per_sub_env_or_one_for_the_batch():
    from swimenv.envs.vector import PitchingSwimmerVectorEnv

    venv = PitchingSwimmerVectorEnv(num_envs=2)
    batch, _ = venv.reset(seed=3)
    again, _ = venv.reset(seed=3)
    np.testing.assert_array_equal(batch, again)
    per_env, _ = venv.reset(seed=[3, 4])
    assert not np.array_equal(per_env, batch)
    for bad in ([3], [3, -1], [3, 1.5], [True, 2]):
        with pytest.raises(ValueError, match="list of 2 non-negative ints"):
            venv.reset(seed=bad)
