"""The policies of a ``learn --backend bem`` run swum in the numerical laws' env.

A policy trained with ``coefficients="bem"`` sees speeds, power and thrust scaled by that
set's fastest cruise; swum in the numerical laws' env it sees them scaled otherwise (3 %
in speed at AR 2, 7 % at AR 3) and settles off its target. This reruns (b) and (c) of a
run at its targets in that env (30 cycles from U_0 = U_t, the last 10 settled, one BLAS
thread) next to their errors in their own env from ``learn.json``. Run it from the folder
the learn run was started in (its run folders are stored relative to it)::

    python benchmarks/learn_bem_env_check.py OUT/learn.json --out OUT

Writes ``<out>/evaluation_env.json`` (``--out`` defaults to ``swimenv_learn_bem_env``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from training.common.io import atomic_write_json, read_json


def main(argv: list[str] | None = None) -> int:
    """Evaluate and write the comparison; returns the exit status."""
    from solver.bem import default_steps
    from swimenv.envs.task import SwimmerConfig
    from training.learning.learn_bem_stages import pinned_threads
    from training.transfer.policy import env_kwargs, load_policy, policy_episode

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("learn_json", help="learn.json of `swimenv learn --backend bem`")
    p.add_argument("--out", default="swimenv_learn_bem_env", help="output folder")
    args = p.parse_args(argv)
    summary = read_json(args.learn_json)
    if not isinstance(summary, dict) or "policies" not in summary:
        p.error(f"{args.learn_json}: no readable learn.json")
    task = summary["task"]
    config = SwimmerConfig(aspect_ratio=task["aspect_ratio"], lighthill=task["lighthill"],
                           coefficients="numerical")  # fmt: skip
    kw = env_kwargs(config, backend="bem", resolution="rl",
                    steps_per_cycle=default_steps("rl", None))  # fmt: skip
    out = Path(args.out)
    result = {}
    with pinned_threads():
        for name in ("bem-finetuned", "bem+memory"):
            pol = summary["policies"].get(name)
            if pol is None:
                continue
            agent, label = load_policy(pol["run_dir"], trusted=True)
            targets = [r["target"] for r in pol["per_target"]]
            result[name] = {
                "targets": targets,
                "own_env": [r["speed_error"] for r in pol["per_target"]],
                "numerical_env": [
                    policy_episode(agent, t, kw, 30, 10, f"{label}|numerical env", out / "cache")[
                        "speed_error"
                    ]  # fmt: skip
                    for t in targets
                ],
            }
            print(name, result[name])
    atomic_write_json(out / "evaluation_env.json", {"task": task, "policies": result})
    print(f"wrote {out / 'evaluation_env.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
