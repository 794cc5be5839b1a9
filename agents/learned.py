"""Loading learned Stable-Baselines3 policies behind the baselines' ``predict(obs)``.

A training run (``training/learning/train.py``) leaves an SB3 model zip and, when observations were
normalised, the ``VecNormalize`` statistics (a pickle). :class:`LearnedAgent` wraps both so
that evaluation treats a learned policy and a physics baseline alike: it normalises the raw
env observation itself before asking the policy.

.. warning::
   SB3 model zips and VecNormalize ``.pkl`` files are Python pickles: loading one can run
   arbitrary code. Load only files you made or otherwise trust. VecNormalize statistics
   are read by :func:`load_vec_normalize`, which refuses any pickle that names a class
   outside :data:`VECNORMALIZE_CLASSES` (so a crafted ``vecnormalize.pkl`` is an error,
   not code run); the model zip has no such guard, hence the warning of
   :func:`warn_untrusted`, given once per load.
"""

from __future__ import annotations

import io
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ALGOS",
    "PICKLE_WARNING",
    "VECNORMALIZE_CLASSES",
    "LearnedAgent",
    "UnsafePickleError",
    "algo_class",
    "find_model",
    "load_agent",
    "load_vec_normalize",
    "warn_untrusted",
]

#: The algorithm registry: the SB3 algorithms a run can be made with (name -> class name
#: in ``stable_baselines3``). ``training.learning.train`` trains with these and this module loads
#: them: add an algorithm here and both know it.
ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}

PICKLE_WARNING = (
    "SB3 model zips (and replay buffers) hold pickles that can execute code when loaded: "
    "load only files you trust (VecNormalize statistics are read by a restricted unpickler)"
)


_NP_RANDOM = ("numpy.random._pickle", "numpy.random.bit_generator", "numpy.random._pcg64",
              "numpy.random._mt19937", "numpy.random._philox", "numpy.random._sfc64")  # fmt: skip
#: The (module, name) pairs a VecNormalize pickle may name: SB3's VecNormalize and
#: RunningMeanStd, Gymnasium spaces, NumPy arrays, dtypes and random generators. A pickle
#: asking for anything else (``os.system``, ``builtins.eval``, ...) is refused.
VECNORMALIZE_CLASSES = frozenset(
    {
        ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
        ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
        ("swimenv.envs.spaces", "ActionBox"),
        ("swimenv.envs.pitching_swimmer", "ActionBox"),  # its home in earlier files
        ("collections", "OrderedDict"),
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        *((m, n) for m in ("numpy.core.multiarray", "numpy._core.multiarray")
          for n in ("_reconstruct", "scalar")),
        *((f"gymnasium.spaces.{m}", c) for m, c in (
            ("box", "Box"), ("discrete", "Discrete"), ("multi_discrete", "MultiDiscrete"),
            ("multi_binary", "MultiBinary"), ("dict", "Dict"), ("tuple", "Tuple"))),
        *((m, n) for m in _NP_RANDOM
          for n in ("__generator_ctor", "__bit_generator_ctor", "__randomstate_ctor",
                    "__pyx_unpickle_SeedSequence", "SeedSequence", "PCG64", "PCG64DXSM",
                    "MT19937", "Philox", "SFC64", "Generator")),
    }
)  # fmt: skip


class UnsafePickleError(ValueError):
    """A pickle that names a class or function it has no business naming."""


class _StatisticsUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in VECNORMALIZE_CLASSES or (
            module == "numpy.dtypes" and name.endswith("DType")
        ):
            return super().find_class(module, name)
        raise UnsafePickleError(f"it names {module}.{name}, not a VecNormalize statistics class")


def load_vec_normalize(path: str | Path, venv: Any = None) -> Any:
    """The ``VecNormalize`` pickled at ``path`` (SB3's ``VecNormalize.save``), read by a
    restricted unpickler that refuses anything outside :data:`VECNORMALIZE_CLASSES`;
    with ``venv`` it is attached to that VecEnv (as ``VecNormalize.load`` does).

    Raises ValueError naming the file when it is refused, truncated or not such a pickle,
    FileNotFoundError when it is missing.
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        obj = _StatisticsUnpickler(io.BytesIO(data)).load()
    except UnsafePickleError as exc:
        raise UnsafePickleError(f"{path}: refused to load: {exc}") from None
    except Exception as exc:  # truncated or foreign bytes: any unpickling error
        raise ValueError(f"{path}: not a VecNormalize pickle ({type(exc).__name__})") from None
    if not hasattr(obj, "obs_rms") or not hasattr(obj, "set_venv"):
        raise ValueError(f"{path}: not a VecNormalize pickle ({type(obj).__name__})")
    if venv is not None:
        obj.set_venv(venv)
    return obj


def warn_untrusted(path: str | Path, stacklevel: int = 2) -> None:
    """Warn that the SB3 model pickles of ``path`` (a run folder or model file) can run code
    when loaded: :data:`PICKLE_WARNING` naming the file. Every loader of a run folder's
    pickles calls this once per load (``load_agent``, ``swimenv train --resume``)."""
    warnings.warn(f"{PICKLE_WARNING} ({path})", UserWarning, stacklevel=stacklevel + 1)


def algo_class(algo: str) -> type:
    """The SB3 class of algorithm ``algo`` (a key of :data:`ALGOS`, any case).

    Raises ValueError naming the known algorithms when ``algo`` is not one of them.
    """
    import stable_baselines3

    try:
        return getattr(stable_baselines3, ALGOS[algo.lower()])
    except KeyError:
        raise ValueError(f"algo must be one of {sorted(ALGOS)}, got {algo!r}") from None


_algo_class = algo_class  # the former private name


class LearnedAgent:
    """A trained SB3 policy with the baselines' interface: ``predict(raw_obs)``.

    ``obs_mean``/``obs_var`` (from VecNormalize) and ``clip_obs``/``epsilon`` reproduce
    VecNormalize's observation transform; with ``obs_mean=None`` the raw observation goes
    to the policy unchanged.
    """

    def __init__(
        self,
        model: Any,
        obs_mean: np.ndarray | None = None,
        obs_var: np.ndarray | None = None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
        name: str = "learned",
    ) -> None:
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.name = name

    @classmethod
    def from_vec_normalize(cls, model: Any, vec_normalize: Any, name: str = "learned"):
        """Agent from a model and a (loaded) ``VecNormalize``; ``None`` means raw obs."""
        if vec_normalize is None or not getattr(vec_normalize, "norm_obs", False):
            return cls(model, name=name)
        rms = vec_normalize.obs_rms
        return cls(
            model,
            rms.mean.copy(),
            rms.var.copy(),
            vec_normalize.clip_obs,
            vec_normalize.epsilon,
            name=name,
        )

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """VecNormalize's transform of a raw observation (6,) or batch (n, 6)."""
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_mean is None:
            return obs.astype(np.float32)
        out = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(out, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action(s) for a raw observation (6,) or batch (n, 6), as SB3's ``predict``."""
        action, state = self.model.predict(
            self.normalize(observation),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        return np.clip(action, -1.0, 1.0), state


def find_model(path: str | Path) -> tuple[Path, Path | None]:
    """Model zip and VecNormalize pickle of a run folder or a model file.

    A run folder (``runs/<algo>/<env>_<n>``) gives ``model.zip`` (else ``best_model.zip``)
    with ``vecnormalize.pkl`` (``best_vecnormalize.pkl`` for the best model); a zoo run
    folder gives its single ``<env>.zip`` with ``<env>/vecnormalize.pkl``; a ``.zip`` path
    gives itself with the ``vecnormalize.pkl`` next to it, or the checkpoint's
    ``*_vecnormalize_<n>_steps.pkl``, if present.
    """
    p = Path(path)
    if p.is_dir():
        for name in ("model.zip", "best_model.zip"):
            if (p / name).is_file():
                zip_path = p / name
                break
        else:  # an rl-baselines3-zoo run folder: <env>.zip and <env>/vecnormalize.pkl
            zips = sorted(p.glob("*.zip"))
            if len(zips) != 1:
                raise FileNotFoundError(f"no model.zip or best_model.zip in {p}")
            zip_path = zips[0]
            zoo_norm = p / zip_path.stem / "vecnormalize.pkl"
            return zip_path, zoo_norm if zoo_norm.is_file() else None
    elif p.is_file():
        zip_path = p
    else:
        raise FileNotFoundError(f"no model at {p}")
    stem = zip_path.stem
    candidates = [zip_path.parent / "vecnormalize.pkl"]
    if stem == "best_model":
        candidates.insert(0, zip_path.parent / "best_vecnormalize.pkl")
    if stem.endswith("_steps") and "_" in stem:
        prefix, _, rest = stem.partition("_model_")  # rl_model_<n>_steps
        candidates.insert(0, zip_path.parent / f"{prefix}_model_vecnormalize_{rest}.pkl")
    norm = next((c for c in candidates if c.is_file()), None)
    return zip_path, norm


def load_agent(
    path: str | Path,
    algo: str | None = None,
    name: str | None = None,
    trusted: bool = False,
) -> LearnedAgent:
    """Load a learned policy (SB3 zip + VecNormalize statistics) as a :class:`LearnedAgent`.

    ``path`` is a run folder or a model zip (see :func:`find_model`); ``algo`` is read from
    the run's ``config.yml`` when omitted (default ppo). The files are found first (a
    missing model is FileNotFoundError, no warning); the model zip holds pickles that can
    run code, so a warning is issued (once per call) unless ``trusted=True`` says you made
    it yourself. The VecNormalize statistics are read by :func:`load_vec_normalize`, which
    refuses a pickle naming anything but statistics classes, trusted or not.
    """
    zip_path, norm_path = find_model(path)
    if algo is None:
        algo = _algo_from_config(zip_path.parent) or "ppo"
    cls = algo_class(algo)
    vec_normalize = None if norm_path is None else load_vec_normalize(norm_path)
    if not trusted:
        warn_untrusted(zip_path, stacklevel=2)
    model = cls.load(zip_path, device="cpu")
    return LearnedAgent.from_vec_normalize(model, vec_normalize, name=name or algo)


def _algo_from_config(folder: Path) -> str | None:
    import yaml

    for cand in (folder / "config.yml", folder.parent / "config.yml"):
        if cand.is_file():
            try:
                cfg = yaml.safe_load(cand.read_text())
            except yaml.YAMLError as exc:
                raise ValueError(f"{cand}: not valid YAML ({exc})") from None
            algo = cfg.get("algo") if isinstance(cfg, dict) else None
            return algo if isinstance(algo, str) else None
    return None
