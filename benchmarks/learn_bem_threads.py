"""Which thread counts change the BEM's numbers (why ``learn --backend bem`` pins them).

Five BEM cycles (AR 2, Li 0.1, the ``rl`` preset, one fixed random action sequence) in a
fresh process per setting: OpenBLAS threads 1 or 2 (the panel method's LU solves), numba
threads 1 or 2 (its parallel loops), and OpenBLAS started at 2 then set to 1 by
:func:`training.learning.learn_bem_stages.pinned_threads` (what ``learn`` does in its own
process). Per setting: a digest of the observations and rewards and the last speed to 17
digits; settings with one digest compute the same bits. Writes ``<out>/threads.json``
(``--out`` defaults to ``swimenv_learn_bem_threads``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from training.common.io import atomic_write_json

PROBE = """
import hashlib, json, sys
import numpy as np, gymnasium as gym, swimenv
if sys.argv[1] == "pin":
    from training.learning.learn_bem_stages import pinned_threads
    pin = pinned_threads()  # held: a dropped context manager would restore the threads
    pin.__enter__()
env = gym.make(swimenv.ENV_ID, backend="bem", aspect_ratio=2.0, lighthill=0.1,
               coefficients="bem", resolution="rl", target_speed=0.3, initial_speed=0.3)
obs, _ = env.reset(seed=0)
rng, h, speed = np.random.default_rng(1), hashlib.sha256(), None
for _ in range(5):
    a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
    obs, r, term, trunc, info = env.step(a)
    h.update(np.asarray(obs, dtype=np.float64).tobytes() + np.float64(r).tobytes())
    speed = float(info["speed"])
print(json.dumps({"digest": h.hexdigest()[:16], "speed": repr(speed)}))
"""

#: (name, OPENBLAS threads, numba threads, pinned in the process)
SETTINGS = (
    ("blas1_numba1", 1, 1, False),
    ("blas2_numba1", 2, 1, False),
    ("blas1_numba2", 1, 2, False),
    ("blas2_numba2", 2, 2, False),
    ("blas2_pinned1", 2, 1, True),
)


def main(argv: list[str] | None = None) -> int:
    """Run the probe per setting and write the digests; returns the exit status."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="swimenv_learn_bem_threads", help="output folder")
    args = p.parse_args(argv)
    rows = {}
    for name, blas, numba, pin in SETTINGS:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": str(blas), "OMP_NUM_THREADS": str(blas),
               "NUMBA_NUM_THREADS": str(numba)}  # fmt: skip
        res = subprocess.run([sys.executable, "-c", PROBE, "pin" if pin else "-"], env=env,
                             capture_output=True, text=True, check=True)  # fmt: skip
        rows[name] = json.loads(res.stdout.strip().splitlines()[-1])
        print(name, rows[name])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    digests = {r["digest"] for r in rows.values()}
    summary = {
        "settings": rows,
        "distinct_results": len(digests),
        "blas_threads_change_bits": rows["blas1_numba1"]["digest"]
        != rows["blas2_numba1"]["digest"],
        "numba_threads_change_bits": rows["blas1_numba1"]["digest"]
        != rows["blas1_numba2"]["digest"],
        "pinning_restores": rows["blas2_pinned1"]["digest"] == rows["blas1_numba1"]["digest"],
        "cpu_count": os.cpu_count(),
    }
    atomic_write_json(out / "threads.json", summary)
    print(f"wrote {out / 'threads.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
