"""The strokes' folded circulatory term: one read of the harmonic table for n = 1, 3, 5."""

from __future__ import annotations

import numpy as np
import pytest

from solver.gait import get_family
from solver.laws import gait_laws
from solver.laws.gait_harmonics import HARMONICS, harmonic_table, harmonic_table_error
from solver.laws.gait_laws import family_pack, folded_135, folded_constants, stroke_constants
from solver.laws.scaling import phi2
from solver.surrogate.integrator import net_force_call
from solver.surrogate.model import PACKED_SIZE, SurrogateModel, _tables


def test_column_one_is_psis_interpolant():
    """Column n = 1 reads as psi's own linear interpolant (the sinusoid's term unchanged)."""
    psi, _, w_max = _tables()
    table = harmonic_table().reshape(-1, len(HARMONICS))
    w = np.random.default_rng(0).uniform(0.0, w_max, 5000)
    fine = np.interp(w, np.linspace(0.0, w_max, table.shape[0]), table[:, 0])
    coarse = np.interp(w, np.linspace(0.0, w_max, psi.size), psi)
    np.testing.assert_allclose(fine, coarse, rtol=1e-14, atol=1e-16)


def test_harmonic_columns_against_theodorsen():
    """Columns 3 and 5 at their nodes are phi2(n k) itself, and between nodes their
    interpolation error is below that of psi read at x/n (the path they replace)."""
    _, _, w_max = _tables()
    table = harmonic_table().reshape(-1, len(HARMONICS))
    w = np.linspace(0.0, w_max, table.shape[0])[1:-1:97]
    x = w / (1.0 - w)
    for j, n in enumerate(HARMONICS[1:], start=1):
        np.testing.assert_allclose(table[1:-1:97, j] * (1 + x * x), phi2(n / x), rtol=1e-12)
    err = harmonic_table_error(samples=100001)
    for n in HARMONICS[1:]:
        assert err[f"n={n}"] < err[f"n={n} unfolded"]


@pytest.mark.parametrize("family", ["shaped", "fourier"])
def test_folded_thrust_matches_unfolded(family):
    """Thrust and drag with the folded constants and the harmonic table equal those of
    the four harmonic groups read from psi, to the tables' interpolation error."""
    fam = get_family(family)
    model = SurrogateModel(2.0, 0.1)
    mp, tabs = model.packed()
    p = tuple(float(v) for v in mp[2:11])
    c = mp[PACKED_SIZE - 6 : PACKED_SIZE]
    pack = family_pack(family)
    harm = np.ascontiguousarray(gait_laws.harmonics_of(pack))
    rng = np.random.default_rng(3)
    lo, hi = np.array([q.box for q in fam.shape]).T
    for _ in range(40):
        s = rng.uniform(lo, hi)
        s1 = s[1] if s.size > 1 else 0.0
        u, f, a = rng.uniform(0.01, 0.6), rng.uniform(0.5, 2.5), rng.uniform(0.2, 0.6)
        gt = stroke_constants(pack, c, a, s[0], s1)
        folded = folded_135(gt) if family == "fourier" else folded_constants(gt)
        t_ref, d_ref = net_force_call(u, f, a, p, gt, tabs[0], float(mp[0]))
        t, d = net_force_call(u, f, a, p, folded, harm, float(mp[0]))
        assert d == d_ref
        assert abs(t - t_ref) <= 1e-4 * max(abs(t_ref), 1e-3 * d_ref)


def test_fold_refuses_a_stroke_with_even_harmonics():
    """A descriptor table whose group 1 is not the third harmonic cannot be folded."""
    table = gait_laws._table("shaped").copy()
    table[5, 0, gait_laws._D["X1"]] = 0.5  # as if n = 2 carried the weight
    with pytest.raises(RuntimeError, match="group 1 is not n = 3"):
        gait_laws._check_fold("shaped", table)
    gait_laws._check_fold("shaped", gait_laws._table("shaped"))
    gait_laws._check_fold("fourier", gait_laws._table("fourier"))
