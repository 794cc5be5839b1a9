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
    "ALGO_KEYS",
    "ALLOWED_NAMES",
    "HYPERPARAMS_DIR",
    "RUN_KEYS",
    "check_hyperparams",
    "hyperparam_item",
    "load_hyperparams",
    "parse_data_expr",
    "parse_key_values",
    "split_hyperparams",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "hyperparams"
#: Keys of a hyperparameter entry that configure the run rather than the algorithm.
RUN_KEYS = ("n_envs", "n_timesteps", "normalize", "env_kwargs", "noise_type", "noise_std")

#: The SB3 keywords a hyperparameter entry may set, per algorithm (the constructors'
#: arguments less those the training sets itself: env, seed, device, verbosity, logging,
#: buffer classes, action noise, which ``noise_type``/``noise_std`` build).
_COMMON = (
    "policy",
    "learning_rate",
    "batch_size",
    "gamma",
    "use_sde",
    "sde_sample_freq",
    "stats_window_size",
    "policy_kwargs",
)
_OFF_POLICY = (
    "buffer_size",
    "learning_starts",
    "tau",
    "train_freq",
    "gradient_steps",
    "replay_buffer_kwargs",
    "optimize_memory_usage",
    "n_steps",
)
ALGO_KEYS: dict[str, tuple[str, ...]] = {
    "ppo": (*_COMMON, "n_steps", "n_epochs", "gae_lambda", "clip_range", "clip_range_vf",
            "normalize_advantage", "ent_coef", "vf_coef", "max_grad_norm",
            "rollout_buffer_kwargs", "target_kl"),
    "sac": (*_COMMON, *_OFF_POLICY, "ent_coef", "target_update_interval", "target_entropy",
            "use_sde_at_warmup"),
    "td3": (*_COMMON[:4], "stats_window_size", "policy_kwargs", *_OFF_POLICY, "policy_delay",
            "target_policy_noise", "target_noise_clip"),
}  # fmt: skip
_INF = float("inf")
#: Allowed values of the numeric keys: (kind, low, high, low open); ints are closed ranges.
_RANGES: dict[str, tuple[str, float, float, bool]] = {
    "gamma": ("float", 0.0, 1.0, True),
    "gae_lambda": ("float", 0.0, 1.0, False),
    "learning_rate": ("float", 0.0, 1.0, True),
    "clip_range": ("float", 0.0, 1.0, True),
    "clip_range_vf": ("float", 0.0, _INF, True),
    "ent_coef": ("float", 0.0, 1e3, False),
    "vf_coef": ("float", 0.0, 1e3, False),
    "max_grad_norm": ("float", 0.0, _INF, True),
    "target_kl": ("float", 0.0, _INF, True),
    "tau": ("float", 0.0, 1.0, True),
    "target_policy_noise": ("float", 0.0, 1e3, False),
    "target_noise_clip": ("float", 0.0, 1e3, False),
    "noise_std": ("float", 0.0, 1e3, False),
    "n_steps": ("int", 1, 10**7, False),
    "batch_size": ("int", 1, 10**7, False),
    "n_epochs": ("int", 1, 10**4, False),
    "buffer_size": ("int", 1, 10**9, False),
    "learning_starts": ("int", 0, 10**10, False),
    "gradient_steps": ("int", -1, 10**4, False),
    "policy_delay": ("int", 1, 10**4, False),
    "train_freq": ("int", 1, 10**7, False),
    "sde_sample_freq": ("int", -1, 10**7, False),
    "stats_window_size": ("int", 1, 10**7, False),
    "target_update_interval": ("int", 1, 10**7, False),
    "n_envs": ("int", 1, 4096, False),
    "n_timesteps": ("int", 1, 10**10, False),
}
_BOOLS = ("use_sde", "normalize_advantage", "optimize_memory_usage", "use_sde_at_warmup")
#: Keys whose value may also be a ``lin_<x>`` schedule string, or ``auto[_<x>]`` (SAC).
_SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")
_AUTO = ("ent_coef", "target_entropy")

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


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"hyperparameter {key}: expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"hyperparameter {key}: expected a number, got {value!r}") from None


def _check_value(key: str, value: Any) -> None:
    """ValueError naming ``key`` and its allowed values unless ``value`` is one."""
    if key == "policy":
        if value != "MlpPolicy":  # the observation is a flat vector
            raise ValueError(f"hyperparameter policy: expected 'MlpPolicy', got {value!r}")
        return
    if key == "policy_kwargs":
        _check_policy_kwargs(parse_data_expr(value, key) if isinstance(value, str) else value)
        return
    if key in _BOOLS:
        if not isinstance(value, bool):
            raise ValueError(f"hyperparameter {key}: expected true or false, got {value!r}")
        return
    if key in _AUTO and isinstance(value, str) and re.fullmatch(r"auto(_[0-9.eE+-]+)?", value):
        return
    if key == "target_entropy":
        _number(key, value)
        return
    if key in _SCHEDULES and isinstance(value, str) and value.startswith("lin_"):
        value = _schedule_start(value)
    if key in ("clip_range_vf", "target_kl") and value is None:
        return
    if key == "train_freq":  # n, or [n, "step" | "episode"]
        pair = isinstance(value, list | tuple) and len(value) == 2
        freq, unit = value if pair else (value, "step")
        if unit not in ("step", "episode") or isinstance(freq, bool) or not isinstance(freq, int):
            raise ValueError(
                "hyperparameter train_freq: expected an integer >= 1 or [n, 'step' | "
                f"'episode'], got {value!r}"
            )
        value = freq
    if key == "noise_type":
        if value is not None and value not in ("normal", "ornstein-uhlenbeck"):
            raise ValueError(f"hyperparameter noise_type: expected 'normal' or "
                             f"'ornstein-uhlenbeck', got {value!r}")  # fmt: skip
        return
    if key not in _RANGES:
        return
    kind, lo, hi, lo_open = _RANGES[key]
    if kind == "int" and isinstance(value, str) and key != "n_timesteps":  # SB3 needs a number
        raise ValueError(f"hyperparameter {key}: expected an integer, got {value!r}")
    number = _number(key, value)
    if kind == "int":
        ok = number == number and number.is_integer() and lo <= number <= hi
        if key == "gradient_steps":
            ok = ok and number != 0
        what = f"an integer in [{int(lo)}, {int(hi)}]" + " other than 0" * (key == "gradient_steps")
    else:
        ok = (lo < number if lo_open else lo <= number) and number <= hi
        what = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    if not ok:
        raise ValueError(f"hyperparameter {key} must be {what}, got {value!r}")


#: Largest layer width of ``net_arch``.
MAX_LAYER = 4096


def _check_policy_kwargs(kwargs: Any) -> None:
    """ValueError unless ``policy_kwargs`` is a mapping whose ``net_arch`` (if any) is a
    list of layer widths, or a dict of such lists (``pi``, ``vf``, ``qf``), each an integer
    in [1, MAX_LAYER], and whose ``log_std_init`` (if any) is finite."""
    if not isinstance(kwargs, dict):
        raise ValueError(f"hyperparameter policy_kwargs: expected dict(...), got {kwargs!r}")
    arch = kwargs.get("net_arch")
    if arch is not None:
        lists = list(arch.values()) if isinstance(arch, dict) else [arch]
        for layers in lists:
            if not isinstance(layers, list | tuple) or not all(
                isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_LAYER
                for w in layers
            ):
                raise ValueError(
                    f"hyperparameter policy_kwargs: net_arch must list layer widths in [1, "
                    f"{MAX_LAYER}] (or a dict of such lists), got {arch!r}"
                )
    if "log_std_init" in kwargs:
        value = kwargs["log_std_init"]
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (-20 <= value <= 20)
        ):
            raise ValueError(f"hyperparameter policy_kwargs: log_std_init must be a number in "
                             f"[-20, 20], got {value!r}")  # fmt: skip


def check_hyperparams(hyperparams: dict[str, Any], algo: str | None = None) -> None:
    """ValueError unless every key of ``hyperparams`` is one ``algo`` takes (any of
    :data:`ALGO_KEYS` when None, or a run key :data:`RUN_KEYS`), listing the valid keys,
    and every value lies in its allowed range (e.g. ``gamma`` in (0, 1], ``n_steps`` and
    ``batch_size`` integers >= 1), naming the key and the range."""
    if algo is not None and algo.lower() not in ALGO_KEYS:
        raise ValueError(f"algo must be one of {tuple(ALGO_KEYS)}, got {algo!r}")
    if algo is None:
        valid = {k for keys in ALGO_KEYS.values() for k in keys}
    else:
        valid = set(ALGO_KEYS[algo.lower()])
    valid |= set(RUN_KEYS)
    for key, value in hyperparams.items():
        if key not in valid:
            for_algo = f" for {algo}" if algo is not None else ""
            raise ValueError(f"unknown hyperparameter {key!r}{for_algo}; valid keys: "
                             f"{', '.join(sorted(valid))}")  # fmt: skip
        _check_value(key, value)


def hyperparam_item(text: str) -> str:
    """An argparse ``type`` for one ``--hyperparams KEY:VALUE``: the text unchanged when
    the key is a known hyperparameter and the value in its range (:func:`check_hyperparams`,
    any algorithm), else a parse error naming the valid keys or the range."""
    import argparse

    try:
        check_hyperparams(parse_key_values([text]))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def key_value_item(text: str) -> str:
    """An argparse ``type`` for one ``KEY:VALUE`` (``--env-kwargs``): the text unchanged
    when it has that form, else a parse error."""
    import argparse

    try:
        parse_key_values([text])
    except (ValueError, yaml.YAMLError) as exc:
        raise argparse.ArgumentTypeError(" ".join(str(exc).split())) from None
    return text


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
            "training.learning.hyperparameters.ALLOWED_NAMES)"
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


def _schedule_start(value: str) -> float:
    match = re.fullmatch(r"lin_([-+0-9.eE]+)", value)
    try:
        if match:
            return float(match.group(1))
    except ValueError:
        pass
    raise ValueError(f"unknown schedule {value!r} (use lin_<initial value>)")


def _schedule(value: Any) -> Any:
    if isinstance(value, str):
        start = _schedule_start(value)
        return lambda progress_remaining: progress_remaining * start
    return value


def split_hyperparams(
    hyperparams: dict[str, Any], n_actions: int = 2, algo: str | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a zoo entry into (algorithm keywords, run settings).

    The entry is checked first (:func:`check_hyperparams`: known keys, of ``algo`` when
    given, and values in range). Run settings: ``n_envs`` (default 1), ``n_timesteps``,
    ``normalize`` (VecNormalize keywords or ``{}`` when off: ``None``), ``env_kwargs``.
    Algorithm keywords get their ``policy_kwargs`` strings parsed (:func:`parse_data_expr`),
    ``lin_`` schedules and action noise built.
    """
    check_hyperparams(hyperparams, algo)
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
