"""BEM samples of the gait families at fixed swimming speed, for ``swimenv fit-gait``.

Each sample is one gait of a family (shape, A*, reduced frequency k = f c / U) at one aspect
ratio, run on the BEM at a fixed speed for a few cycles, beside the sinusoid of the same
(f, A*, U) (and, for the intermittent family, the steady sinusoid at the burst's own
frequency f / duty, the burst's quasi-steady reference). The design is seeded: the same
arguments give the same gaits. Samples are stored as they finish (atomically), so an
interrupted run resumes where it stopped.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from solver.gait import get_family

__all__ = ["FAMILIES", "design", "run_sample", "run_samples"]

#: The families fitted (the sinusoid is every sample's reference, not a family of its own).
FAMILIES = ("shaped", "fourier", "intermittent")
#: Reduced-frequency range of the design (log-uniform), at the cycle frequency f.
K_RANGE = (0.3, 1.5)
#: Amplitude range A* of the design (the env's default action box).
A_RANGE = (0.2, 0.6)
#: The cycle frequency [Hz] and chord [m] of every sample (the BEM is inviscid in
#: fixed-velocity mode: only k, A*, shape and AR matter).
FREQUENCY, CHORD = 1.0, 0.1


def design(
    family: str, aspect_ratio: float, n_fit: int, n_held: int, seed: int = 0
) -> list[dict[str, Any]]:
    """The seeded gait design of one family at one AR: ``n_fit`` fit and ``n_held``
    held-out gaits (separate random streams), each a dict of family, shape, A*, k, U."""
    fam = get_family(family)
    rows = []
    for split, n, stream in (("fit", n_fit, 0), ("held_out", n_held, 1)):
        key = [seed, stream, int(1000 * aspect_ratio), FAMILIES.index(family)]
        rng = np.random.default_rng(key)
        for _ in range(n):
            k = float(np.exp(rng.uniform(*np.log(K_RANGE))))
            amp = float(rng.uniform(*A_RANGE))
            shape = [float(rng.uniform(*p.box)) for p in fam.shape]
            rows.append(
                {
                    "family": family,
                    "aspect_ratio": float(aspect_ratio),
                    "split": split,
                    "shape": shape,
                    "amplitude": amp,
                    "k": k,
                    "frequency": FREQUENCY,
                    "speed": FREQUENCY * CHORD / k,
                }
            )
    return rows


def _settled(gait, aspect_ratio: float, speed: float, cycles: int, resolution: str):
    """Per-cycle mean thrust [N] and power [W] of ``gait`` at a fixed speed."""
    from solver.bem import make_swimmer

    s = make_swimmer(
        aspect_ratio, 0.0, resolution=resolution, mode="fixed_velocity", speed=speed, chord=CHORD
    )
    thrust, power = [], []
    for _ in range(cycles):
        st = s.run_cycle(gait=gait)
        thrust.append(float(st.thrust))
        power.append(float(st.power))
    return thrust, power


def run_sample(row: dict[str, Any], cycles: int, resolution: str = "rl") -> dict[str, Any]:
    """``row`` with the BEM's per-cycle thrust and power of its gait and references."""
    fam = get_family(row["family"])
    f, amp, ar, u = row["frequency"], row["amplitude"], row["aspect_ratio"], row["speed"]
    out = dict(row)
    out["thrust"], out["power"] = _settled(fam.gait(f, amp, *row["shape"]), ar, u, cycles,
                                           resolution)  # fmt: skip
    sine = get_family("sine")
    out["sine_thrust"], out["sine_power"] = _settled(sine.gait(f, amp), ar, u, cycles, resolution)
    if row["family"] == "intermittent":
        burst = sine.gait(f / row["shape"][0], amp)
        out["burst_thrust"], out["burst_power"] = _settled(burst, ar, u, cycles, resolution)
    out["cycles"], out["resolution"] = cycles, resolution
    return out


def _key(row: dict[str, Any]) -> tuple:
    return (row["family"], row["aspect_ratio"], row["split"], tuple(row["shape"]),
            row["amplitude"], row["k"])  # fmt: skip


def run_samples(
    rows: list[dict[str, Any]], path: str | Path, cycles: int, resolution: str = "rl"
) -> list[dict[str, Any]]:
    """Run every row not yet stored in ``path`` (a JSON list), storing each as it ends; a
    sample the BEM cannot run (:class:`solver.bem.SimulationError`) is stored with its
    reason under ``"failed"`` (and left out of fits)."""
    from solver.bem import SimulationError
    from training.common.io import atomic_write_json

    path = Path(path)
    done = json.loads(path.read_text()) if path.exists() else []
    have = {_key(r) for r in done}
    for row in rows:
        if _key(row) in have:
            continue
        t0 = time.perf_counter()
        try:
            done.append(run_sample(row, cycles, resolution))
        except SimulationError as exc:  # stored as failed, so that a rerun skips it too
            done.append({**row, "failed": str(exc)})
        have.add(_key(row))
        atomic_write_json(path, done)
        last = done[-1]
        if "failed" in last:
            print(f"{row['family']:12s} AR {row['aspect_ratio']:4g} failed: {last['failed']}")
            continue
        print(f"{row['family']:12s} AR {row['aspect_ratio']:4g} {row['split']:8s} "
              f"k {row['k']:.3f} A* {row['amplitude']:.3f} shape {row['shape']} T/T_sin "
              f"{last['thrust'][-1] / last['sine_thrust'][-1]:.3f} P/P_sin "
              f"{last['power'][-1] / last['sine_power'][-1]:.3f} "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)  # fmt: skip
    return done


if __name__ == "__main__":
    import sys

    ars = [float(v) for v in sys.argv[2].split(",")]
    design_rows = [r for ar in ars for fam in FAMILIES for r in design(fam, ar, 16, 8)]
    run_samples(design_rows, sys.argv[1], cycles=6)
