"""Hyperparameter files in the rl-baselines3-zoo layout: loading, overrides, parsing.

``training/hyperparams/<algo>.yml`` holds one entry per env id (or ``default``). Some
values are Python-looking strings, as in the zoo: ``policy_kwargs: "dict(net_arch=[64,
64], activation_fn=nn.ReLU)"`` and ``normalize: "{'norm_obs': True}"``. These are parsed
as *data* by :func:`parse_data_expr`, never evaluated: literals, ``dict(key=value)`` calls
and the names in :data:`ALLOWED_NAMES` (activation functions and optimisers) only.
"""

from __future__ import annotations

import ast
import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import swimenv
from agents.learned import ALGOS

__all__ = [
    "ALLOWED_NAMES",
    "HYPERPARAMS_DIR",
    "RUN_KEYS",
    "load_hyperparams",
    "parse_data_expr",
    "parse_key_values",
    "split_hyperparams",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: Keys of a hyperparameter entry that configure the run rather than the algorithm.
RUN_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "noise_type", "noise_std")

_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SELU", "SiLU", "GELU", "Sigmoid",
                "Softplus", "Mish", "Identity")  # fmt: skip
_OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
#: The names a hyperparameter string may use (the zoo's spellings ``nn.``, ``th.nn.``,
#: ``torch.nn.``, ``th.optim.``, ``torch.optim.``), mapped to (torch module, attribute).
ALLOWED_NAMES: dict[str, tuple[str, str]] = {
    **{f"{p}{a}": ("torch.nn", a) for p in ("nn.", "th.nn.", "torch.nn.") for a in _ACTIVATIONS},
    **{f"{p}{o}": ("torch.optim", o) for p in ("th.optim.", "torch.optim.") for o in _OPTIMIZERS},
}


def load_hyperparams(
    algo: str, env_id: str = swimenv.ENV_ID, path: str | Path | None = None
) -> dict[str, Any]:
    """The hyperparameter entry for ``env_id`` in ``<algo>.yml`` (or the file ``path``).

    Falls back to the file's ``default`` entry like the zoo; raises ValueError when the
    algorithm is unknown or the file has no entry for the env.
    """
    algo = algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {tuple(ALGOS)}, got {algo!r}")
    file = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    entries = yaml.safe_load(file.read_text()) or {}
    if env_id in entries:
        return copy.deepcopy(entries[env_id])
    if "default" in entries:
        return copy.deepcopy(entries["default"])
    raise ValueError(f"no hyperparameters for {env_id!r} in {file}")


def parse_key_values(items: list[str] | None) -> dict[str, Any]:
    """``["key:value", ...]`` (the zoo's ``--env-kwargs``/``--hyperparams`` syntax) to a dict;
    values are parsed as YAML (numbers, booleans, lists like ``[0.5,2.5]``, strings)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"expected key:value, got {item!r}")
        out[key] = yaml.safe_load(value) if value else None
    return out


def _dotted(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _resolve(name: str) -> Any:
    import importlib

    module, attr = ALLOWED_NAMES[name]
    return getattr(importlib.import_module(module), attr)


def _data(node: ast.AST, key: str, text: str) -> Any:
    def bad(what: str) -> ValueError:
        return ValueError(
            f"hyperparameter {key!r}: {what} is not allowed in {text!r} (only literals, "
            f"dict(...) and the names {sorted(ALLOWED_NAMES)[:4]}...; see "
            "training.hyperparameters.ALLOWED_NAMES)"
        )

    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        value = _data(node.operand, key, text)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad("a sign before a non-number")
        return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.List):
        return [_data(v, key, text) for v in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_data(v, key, text) for v in node.elts)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise bad("'**' unpacking")
        pairs = zip(node.keys, node.values, strict=True)
        return {_data(k, key, text): _data(v, key, text) for k, v in pairs}
    if isinstance(node, ast.Call):
        if _dotted(node.func) != "dict" or node.args:
            raise bad(f"the call {ast.unparse(node.func)}(...)")
        if any(kw.arg is None for kw in node.keywords):
            raise bad("'**' unpacking")
        return {kw.arg: _data(kw.value, key, text) for kw in node.keywords}
    name = _dotted(node)
    if name is not None:
        if name in ALLOWED_NAMES:
            return _resolve(name)
        raise bad(f"the name {name!r}")
    raise bad(f"the expression {ast.unparse(node)!r}")


def parse_data_expr(text: str, key: str = "value") -> Any:
    """Parse a zoo-style hyperparameter string as data, without evaluating any code.

    Accepts Python literals (numbers, strings, booleans, None, lists, tuples, dicts),
    ``dict(name=value, ...)`` with such values, and the torch classes named in
    :data:`ALLOWED_NAMES` (e.g. ``nn.ReLU``). Anything else (other names, attributes,
    calls, operators, comprehensions) raises ValueError naming ``key``: the string comes
    from a config file or a run folder, so it is never executed.
    """
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pass
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"hyperparameter {key!r}: cannot parse {text!r}: {exc.msg}") from None
    return _data(tree.body, key, text)


def _schedule(value: Any) -> Any:
    if isinstance(value, str):
        match = re.fullmatch(r"lin_([-+0-9.eE]+)", value)
        if not match:
            raise ValueError(f"unknown schedule {value!r} (use lin_<initial value>)")
        start = float(match.group(1))
        return lambda progress_remaining: progress_remaining * start
    return value


def split_hyperparams(
    hyperparams: dict[str, Any], n_actions: int = 2
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a zoo entry into (algorithm keywords, run settings).

    Run settings: ``n_envs`` (default 1), ``n_timesteps``, ``normalize`` (VecNormalize
    keywords or ``{}`` when off: ``None``), ``env_kwargs``. Algorithm keywords get their
    ``policy_kwargs`` strings parsed (:func:`parse_data_expr`), ``lin_`` schedules and
    action noise built.
    """
    hp = copy.deepcopy(hyperparams)
    run = {
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps", 0))),
        "env_kwargs": dict(hp.pop("env_kwargs", None) or {}),
    }
    normalize = hp.pop("normalize", False)
    if isinstance(normalize, str):
        normalize = parse_data_expr(normalize, "normalize")
    if normalize is True:
        normalize = {}
    if isinstance(normalize, dict) and "gamma" in hp:
        normalize.setdefault("gamma", hp["gamma"])
    run["normalize"] = normalize if isinstance(normalize, dict) else None
    noise_type, noise_std = hp.pop("noise_type", None), hp.pop("noise_std", None)
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = parse_data_expr(hp["policy_kwargs"], "policy_kwargs")
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in hp:
            hp[key] = _schedule(hp[key])
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    if noise_type:
        from stable_baselines3.common.noise import (
            NormalActionNoise,
            OrnsteinUhlenbeckActionNoise,
        )

        sigma = float(noise_std or 0.1) * np.ones(n_actions)
        noise_cls = NormalActionNoise if "normal" in noise_type else OrnsteinUhlenbeckActionNoise
        hp["action_noise"] = noise_cls(mean=np.zeros(n_actions), sigma=sigma)
    hp.setdefault("policy", "MlpPolicy")
    return hp, run
