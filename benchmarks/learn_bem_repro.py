"""The BEM fine-tune twice with one seed: the same weights to the last bit?

Two fine-tunes of ``--steps`` env steps (``training/hyperparams/ppo_bem.yml``: two BEM
swimmers in forkserver processes) from the same surrogate run ``INIT_RUN`` (a ``bem+memory``
run folder of ``swimenv learn --backend bem``), one BLAS and one torch thread in every
process (:func:`training.learning.learn_bem_stages.pinned_threads`); the digest of each policy's
parameters. Writes ``<out>/finetune_repro.json`` (``--out`` defaults to
``swimenv_learn_bem_repro``; the run folders go under ``<out>/runs``).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

from training.common.io import atomic_write_json


def main(argv: list[str] | None = None) -> int:
    """Fine-tune twice and compare; returns the exit status."""
    from stable_baselines3 import PPO

    from training.learning.learn_bem import FINETUNE_CONF
    from training.learning.learn_bem_stages import pinned_threads
    from training.learning.train import train

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("init_run", help="the surrogate run folder the fine-tunes start from")
    p.add_argument("--steps", type=int, default=512, help="env steps per fine-tune")
    p.add_argument("--out", default="swimenv_learn_bem_repro", help="output folder")
    args = p.parse_args(argv)
    out = Path(args.out)
    result: dict = {"steps": args.steps}
    with pinned_threads():
        for k in range(2):
            start = time.perf_counter()
            res = train("ppo", env_kwargs={"aspect_ratio": 2.0, "lighthill": 0.1,
                                           "coefficients": "bem"},
                        n_timesteps=args.steps, runs_root=out / "runs", seed=0,
                        conf_file=FINETUNE_CONF, init_from=args.init_run, trust=True,
                        eval_freq=0, save_freq=0, progress_bar=False)  # fmt: skip
            digest = hashlib.sha256()
            for param in PPO.load(res.model_path, device="cpu").policy.parameters():
                digest.update(param.detach().numpy().tobytes())
            result[f"run{k}"] = {"digest": digest.hexdigest()[:16], "timesteps": res.timesteps,
                                 "wall_s": time.perf_counter() - start}  # fmt: skip
            print(result[f"run{k}"], flush=True)
    result["identical"] = result["run0"]["digest"] == result["run1"]["digest"]
    atomic_write_json(out / "finetune_repro.json", result)
    print(f"identical: {result['identical']}; wrote {out / 'finetune_repro.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
