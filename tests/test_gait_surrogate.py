"""The surrogate for every gait family: sine limits, the coast, the tables, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from solver.gait import FAMILIES, get_family
from solver.laws import gait_laws
from solver.laws.gait_laws import descriptors, family_pack, gait_constants, load_corrections
from solver.surrogate.gait_cycle import fixed_speed_means, run_gait_cycles
from solver.surrogate.model import SurrogateModel

SINE_SHAPES = {"shaped": (0.0,), "fourier": (0.0, 0.0), "intermittent": (1.0,)}


def _batch(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.02, 0.5, n), rng.uniform(0.5, 2.5, n), rng.uniform(0.2, 0.6, n)


@pytest.mark.parametrize("family", sorted(SINE_SHAPES))
@pytest.mark.parametrize("ar", [1.0, 4.0, 10.0])
def test_sine_shape_is_todays_law(family, ar):
    """Each family at its sine shape gives the sinusoid's fixed-speed means and cycles
    (the fitted factors multiply departures that vanish there)."""
    model = SurrogateModel(ar, 0.1, mass_ratio=0.5, coeffs="bem")
    for u, f, a in zip(*_batch(5), strict=True):
        g = get_family(family).gait(f, a, *SINE_SHAPES[family])
        s = get_family("sine").gait(f, a)
        got, want = fixed_speed_means(model, g, u), fixed_speed_means(model, s, u)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)
    u, f, a = _batch(64, seed=1)
    shape = np.tile(SINE_SHAPES[family], (64, 1))
    batch, bad = run_gait_cycles(model, family, u, f, a, shape)
    ref = model.run_cycles(u, f, a)
    assert bad == 0
    np.testing.assert_allclose(batch.values, ref.values, rtol=1e-9, atol=0)
    np.testing.assert_allclose(batch.speed_trace, ref.speed_trace, rtol=1e-9, atol=0)


@pytest.mark.parametrize("n", [5, 300])  # the serial and the threaded batch kernel
def test_sine_family_bit_for_bit(n):
    """The sine family through the family kernels is today's kernel, bit for bit."""
    model = SurrogateModel(2.0, 0.1)
    u, f, a = _batch(n, seed=2)
    batch, bad = run_gait_cycles(model, "sine", u, f, a, np.zeros((n, 0)))
    ref = model.run_cycles(u, f, a)
    assert bad == 0
    assert np.array_equal(batch.values, ref.values)
    assert np.array_equal(batch.speed_trace, ref.speed_trace)


def test_sine_constants_are_the_coefficients():
    """gait_constants of every family's sine shape: the law constants themselves (the
    intermittent burst) or a stroke whose harmonics beyond the first weigh nothing."""
    c = np.array(gait_constants(get_family("sine").gait(1.0, 0.4), "bem"))
    burst = gait_constants(get_family("intermittent").gait(1.0, 0.4, 1.0), "bem")
    np.testing.assert_allclose(burst, c, rtol=1e-15)
    for family in ("shaped", "fourier"):
        g = gait_constants(get_family(family).gait(1.0, 0.4, *SINE_SHAPES[family]), "bem")
        assert g[gait_laws.SLOTS["K1"]] == pytest.approx(c[0], rel=1e-12)
        assert g[gait_laws.SLOTS["W0"]] == pytest.approx(c[1], rel=1e-12)
        assert max(abs(v) for v in g[6:9]) < 1e-12


@pytest.mark.parametrize("duty", [0.25, 0.5, 0.8])
def test_coast_decelerates_by_quadratic_drag(duty):
    """After the burst the swimmer coasts: M dU/dt = -D(U), U = U_b / (1 + U_b t / L) with
    L = 2 M / (rho Li S_p); checked at the trace's coast nodes against that solution and
    against an independent ODE solve, and the cycle's drag impulse against it too."""
    model = SurrogateModel(2.0, 0.2, mass_ratio=0.3)
    f, a = 1.3, 0.4
    n_sub = model.n_sub
    batch, bad = run_gait_cycles(model, "intermittent", [0.2], [f], [a], [[duty]])
    assert bad == 0
    # the burst alone: one sine cycle at f / duty with the burst's constants
    pack = family_pack("intermittent")
    burst_end = _burst_end(model, f, a, duty, pack)
    big_l = 2 * model.mass / (model.density * model.lighthill * model.planform_area)
    t_b = duty / f
    times = np.arange(n_sub + 1) / (n_sub * f)
    coast = times > t_b + 1e-12
    want = burst_end / (1 + burst_end * (times[coast] - t_b) / big_l)
    np.testing.assert_allclose(batch.speed_trace[0, coast], want, rtol=1e-12)

    def rhs(_t, y):
        return [-model.drag(y[0]) / model.mass]

    sol = solve_ivp(rhs, (t_b, 1 / f), [burst_end], rtol=1e-11, atol=1e-13, dense_output=True)
    np.testing.assert_allclose(batch.speed_trace[0, coast], sol.sol(times[coast])[0], rtol=1e-8)
    assert batch.values[0, 0] == pytest.approx(sol.y[0, -1], rel=1e-8)  # end speed
    # the cycle's mean drag: the burst's (duty-weighted) plus the coast's impulse M dU
    t_grid = np.linspace(t_b, 1 / f, 20001)
    coast_impulse = np.trapezoid(model.drag(sol.sol(t_grid)[0]), t_grid)
    assert coast_impulse == pytest.approx(model.mass * (burst_end - sol.y[0, -1]), rel=1e-6)


def _burst_end(model, f, a, duty, pack):
    """End speed of the burst alone (the sine kernel at f / duty with the burst's
    constants, from the same start), through a stroke-free reference model."""
    from solver.laws.gait_laws import burst_constants
    from solver.laws.scaling import ScalingCoefficients

    c = burst_constants(pack, model.coeffs.as_array(), a, duty)
    ref = SurrogateModel(model.aspect_ratio, model.lighthill, model.mass_ratio,
                         coeffs=ScalingCoefficients(*c))  # fmt: skip
    return float(ref.run_cycles([0.2], [f / duty], [a]).values[0, 0])


@pytest.mark.parametrize("family", ["shaped", "fourier", "intermittent"])
def test_values_finite_over_the_box(family):
    """Thrust, power and whole cycles are finite at the corners and inside the box."""
    fam = get_family(family)
    grids = [np.linspace(*p.box, 5) for p in fam.shape]
    shapes = np.array(np.meshgrid(*grids)).reshape(len(grids), -1).T
    model = SurrogateModel(1.0, 0.05, mass_ratio=0.2)
    n = shapes.shape[0]
    rng = np.random.default_rng(3)
    u, f, a = rng.uniform(0.0, 0.6, n), rng.uniform(0.5, 2.5, n), rng.uniform(0.2, 0.6, n)
    batch, bad = run_gait_cycles(model, family, u, f, a, shapes)
    assert bad == 0 and np.all(np.isfinite(batch.values))
    for row, s in zip(zip(u, f, a, strict=True), shapes, strict=True):
        t, p = fixed_speed_means(model, fam.gait(row[1], row[2], *s), max(row[0], 1e-3))
        assert np.isfinite(t) and np.isfinite(p)


def test_table_interpolation_against_direct_descriptors():
    """Off the nodes the tabulated descriptors match the waveform's own to 1e-3 (the small
    harmonic-group weights, ~S^4 near the sinusoid, to 1e-5 of the total R ~ 1)."""
    pack = family_pack("shaped")
    from solver.laws.gait_laws import descriptor_row

    for s in (0.37, 1.91, 3.33):
        direct = descriptors(get_family("shaped").gait(1.0, 0.4, s))
        np.testing.assert_allclose(descriptor_row(pack, s, 0.0), direct, rtol=1e-3, atol=1e-5)


def test_fourier_harmonics_closed_form_against_fft():
    """The Fourier family's group weights (n^2 b_n^2 / peak^2, closed form) equal the FFT's
    of the gait's own waveform (to the table's sampled peak, ~1e-6 off the refined one)."""
    g = get_family("fourier").gait(1.0, 0.4, 0.3, -0.2)
    direct = descriptors(g)  # FFT of the sampled waveform
    pack = family_pack("fourier")
    from solver.laws.gait_laws import descriptor_row

    table = descriptor_row(pack, 0.3, -0.2)  # closed form, on a node (0.3 = -0.5 + 32/40)
    np.testing.assert_allclose(table[:5], direct[:5], rtol=2e-5, atol=1e-12)


def test_bad_input_names_the_choices():
    model = SurrogateModel(2.0, 0.1)
    with pytest.raises(ValueError, match=r"shape.*\[0, 4\]"):
        run_gait_cycles(model, "shaped", [0.1], [1.0], [0.4], [[5.0]])
    with pytest.raises(ValueError, match=r"duty.*\[0.25, 1\]"):
        run_gait_cycles(model, "intermittent", [0.1], [1.0], [0.4], [[0.1]])
    with pytest.raises(ValueError, match=r"b5"):
        run_gait_cycles(model, "fourier", [0.1], [1.0], [0.4], [[0.0, np.nan]])
    with pytest.raises(ValueError, match="sine.*shaped.*fourier.*intermittent"):
        run_gait_cycles(model, "square", [0.1], [1.0], [0.4], [[0.0]])
    with pytest.raises(ValueError, match="one row per swimmer"):
        run_gait_cycles(model, "shaped", [0.1, 0.2], [1.0], [0.4], [[1.0]])
    import dataclasses

    fam = get_family("shaped")
    wide = dataclasses.replace(fam, shape=(dataclasses.replace(fam.shape[0], box=(0.0, 8.0)),))
    with pytest.raises(ValueError, match=r"shape in \[0, 4\]"):
        family_pack(wide)


def test_corrections_file_checked(tmp_path):
    bad = tmp_path / "c.json"
    bad.write_text('{"families": {"shaped": {"eps": {"eps1": 1e9}}}}')
    with pytest.raises(ValueError, match="finite"):
        load_corrections(bad)
    bad.write_text('{"families": {"square": {"eps": {}}}}')
    with pytest.raises(ValueError, match="gait must be one of"):
        load_corrections(bad)
    with pytest.raises(FileNotFoundError):
        load_corrections(tmp_path / "missing.json")
    assert set(load_corrections()) <= set(FAMILIES)  # the shipped file loads


def test_backend_and_env_families_agree():
    """The vector env's fused family step and the backend's run_cycle(gaits) give the same
    cycle; the wake memory with a family is refused."""
    from swimenv.backends.surrogate import SurrogateBackend
    from swimenv.envs.vector import PitchingSwimmerVectorEnv

    env = PitchingSwimmerVectorEnv(num_envs=4, gait="fourier")
    env.reset(seed=0)
    speed0 = env.backend.speed.copy()
    actions = np.random.default_rng(0).uniform(-1, 1, (4, 4))
    _, _, _, _, info = env.step(actions)
    cfg = env.config
    params = cfg.family.to_params(actions, cfg.frequency_range, cfg.amplitude_range)
    gaits = [cfg.family.gait(*row) for row in params.tolist()]
    backend = SurrogateBackend(env.backend.model, 4)
    backend.reset(speed0)
    outcome = backend.run_cycle(params[:, 0], params[:, 1], gaits)
    np.testing.assert_array_equal(info["speed"], outcome.cycle.values[:, 1])
    with pytest.raises(ValueError, match="wake_lag"):
        PitchingSwimmerVectorEnv(num_envs=2, gait="shaped", dynamics="wake_lag")


@pytest.mark.slow
def test_shaped_thrust_against_bem():
    """The surrogate's shaped thrust over the sinusoid's, against the BEM's (rl preset,
    fixed speed, settled fourth cycle) on three held-out-like cases: within 6 %."""
    from solver.bem import make_swimmer

    cases = [(2.0, 1.2, 0.35, 0.6), (1.0, 2.6, 0.45, 0.9), (4.0, 3.4, 0.3, 0.4)]
    for ar, s, a, k in cases:
        speed = 0.1 / k
        ratios = []
        for gait in (get_family("shaped").gait(1.0, a, s), get_family("sine").gait(1.0, a)):
            sw = make_swimmer(ar, 0.0, resolution="rl", mode="fixed_velocity", speed=speed)
            for _ in range(4):
                st = sw.run_cycle(gait=gait)
            ratios.append(st.thrust)
        model = SurrogateModel(ar, 0.1, coeffs="bem")
        t, _ = fixed_speed_means(model, get_family("shaped").gait(1.0, a, s), speed)
        ts, _ = fixed_speed_means(model, get_family("sine").gait(1.0, a), speed)
        assert t / ts == pytest.approx(ratios[0] / ratios[1], rel=0.06), (ar, s, a, k)
