"""``TrainConfig``: everything a training run needs, loadable from a YAML/JSON file and overridable by CLI flags.

Defaults are the paper's (``obs: vision`` is the paper's setting). ``method`` is one registered method config (the
SAC core + the method's own fields, ``gpayn_policies.methods``); in a file it is a name or a mapping::

    method: oerld                                   # the method's paper defaults
    method: {name: oerld, demo_batch: 16, n_step: 3}

Earlier versions spelled the fields as a separate ``sac:`` section next to ``method: NAME``; ``from_dict`` reads that
spelling (old config files, ``train_config.json`` of existing runs and checkpoints) as the method's fields.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Literal

from gpayn_policies import methods
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError

log = logging.getLogger(__name__)

Budget = Literal["paper", "cpu", "custom"]
LEGACY_METHOD_FIELDS = "sac"
"""The former key of the method's fields (``method: NAME`` + ``sac: {...}``); ``from_dict`` migrates it."""


def method_config(spec: SACConfig | str | dict) -> SACConfig:
    """A registered method config from a config object, a name or a mapping ``{"name": NAME, **fields}``; an unknown
    name or field is an error listing the valid ones."""
    if isinstance(spec, SACConfig):
        methods.method_class(spec)  # a registered method's config
        return spec
    if isinstance(spec, str):
        return methods.make_config(spec)
    if isinstance(spec, dict):
        fields_ = dict(spec)
        name = fields_.pop("name", None)
        if not isinstance(name, str):
            raise PolicyConfigError(f"method needs its name, e.g. method: {{name: gpayn, ...}}; got {spec!r} "
                                    f"(valid names: {', '.join(methods.available())})")
        return methods.make_config(name, **fields_)
    raise PolicyConfigError(f"method must be a name, a mapping {{name: ..., field: value}} or a method config; got "
                            f"{type(spec).__name__}")


def _plain(value: object) -> object:
    return list(value) if isinstance(value, tuple | list) else value


def migrate_legacy_method(data: dict) -> dict:
    """``{"method": NAME, "sac": {...}}`` (the spelling before issue 28) -> ``{"method": {"name": NAME, ...}}``.

    A field given in both places with two values is an error; so is a ``sac`` section whose own ``method`` (as
    checkpoints' ``config.json`` store it) names another method than ``method``.
    """
    if LEGACY_METHOD_FIELDS not in data:
        return data
    data = dict(data)
    legacy = dict(data.pop(LEGACY_METHOD_FIELDS) or {})
    spec = data.get("method", TrainConfig.method)
    if isinstance(spec, SACConfig):
        spec = {"name": spec.name, **{f.name: getattr(spec, f.name) for f in fields(spec)}}
    spec = {"name": spec} if isinstance(spec, str) else dict(spec)
    named = legacy.pop("method", spec.get("name"))
    if named != spec.get("name"):
        raise PolicyConfigError(f"the sac section is method {named!r}'s config but method is {spec.get('name')!r}")
    clash = sorted(k for k in set(legacy) & set(spec) if _plain(legacy[k]) != _plain(spec[k]))
    if clash:
        raise PolicyConfigError(f"{clash} given twice with different values, in method and in the former sac "
                                "section; give them in method only")
    log.info("read the former sac: section as method %r's fields (now spelt method: {name: %s, ...})",
             spec.get("name"), spec.get("name"))
    data["method"] = {**legacy, **spec}
    return data


@dataclass
class TrainConfig:
    method: SACConfig | str | dict = "gpayn"
    """The registered method and its config (``gpayn_policies.methods.available()``: sac, gpayn, oerld, awac, rlpd,
    ibrl): a config object (``methods.make_config("oerld", demo_batch=16)``), a name (that method's paper
    defaults) or a mapping ``{"name": "oerld", "demo_batch": 16}``. Always the config object after construction;
    ``method.name`` is the name."""
    env: str = "gpayn/ICubGrasp-v0"
    """Gymnasium env id. The iCub grasping env by default; any Box-observation/Box-action id (e.g. Pendulum-v1) runs
    through the same loop (actions rescaled from [-1, 1]), which is how the SAC core is checked on a known task."""
    dataset: str | None = None
    """Demo dataset repo id (gpayn, oerld, awac); e.g. local/icub_sugar."""
    dataset_root: str | None = None
    """Dataset directory (default: datasets/<repo> or $HF_LEROBOT_HOME/<repo>)."""
    dataset_revision: str | None = None
    """Hub revision of the dataset (pulled from the local hub); None = the local copy as it is."""
    object: str = "004_sugar_box"
    """Object name (``envs.objects.object_names()``) or a mesh file (``object_mass`` then required)."""
    object_mass: float | None = None
    """Mass [kg] of a mesh-file ``object`` (a named object keeps its own unless this is given)."""
    generator: str = "superquadric"
    obs: Literal["state", "proprio", "vision"] = "vision"
    """Policy observation (``envs.observation``): "vision" (the paper's 23 + 2560 CLIP/Flare), "state" (the 42-d
    Markov state: object pose as the camera's stand-in, IK target offset) or "proprio" (the paper's 23 non-visual
    inputs alone, the ablation)."""
    steps: int = 5_000_000
    """Online environment steps."""
    eval_every: int = 100_000
    """Environment steps between evaluations (and checkpoints)."""
    eval_episodes: int = 5
    seed: int = 0
    device: str = "cpu"
    output: str = "outputs/train"
    resume: bool = False
    num_envs: int = 1
    """Parallel training environments (gymnasium vector env; > 1 uses one process per env)."""
    max_episode_steps: int = 2000
    reward: str = "paper"
    """Reward variant: "paper" (-1 on every non-success end, IK failure included) or "reference" (the reference
    code: IK failure ends without a penalty)."""
    env_processes: bool | None = None
    """Run the training envs in worker processes (True) or step them in this process (False: no pipe traffic, but
    they share the GIL with the learner thread). None: in this process for one env (measured 451-461 vs 413-417 env
    steps/s at the CPU budget), one process per env otherwise."""
    learner: str | None = None
    """Where update rounds run while the envs step: "process" (a spawned learner process; the default on the CPU:
    the env, acting and the update no longer share one GIL) or "thread" (the default on CUDA). See ``learner.py``."""
    learner_lag: int = 1
    """Update rounds the learner may have in flight; the acting policy is at most this many rounds old (1: strict
    alternation, the acting actor one round old). See ``learner.py``."""
    rotation: bool = True
    """The policy commands wrist rotation (the paper's 15-D action). False: 12-D, rotation fixed at 0 as in every
    scripted demonstration (``--no-rotation``; not the paper's, see ``docs/learning.md``)."""
    eval_videos: str = "none"
    """MP4s of the first successful and the first failed evaluation episode, linked from the checkpoint's card:
    "none", "final" (the last evaluation) or "all" (every one; rendering costs ~0.15 s per frame on a CPU)."""
    eval_envs: int = 2
    """Evaluation episodes run in this many parallel env processes (1: in the training process)."""
    fast_resets: bool = True
    """Grasping env: a helper process computes the next training reset while an episode runs (one training env in
    this process only), and the evaluation envs remember the resets of their fixed seeds (``envs.fast_resets``;
    episodes are bit-identical either way). False: every reset is computed when it is asked for."""
    threads: int | None = None
    """Torch intra-op threads of the learner; None picks 1 (env work runs in its own processes; see ``threads.py``)."""
    budget: Budget = "paper"
    """Label shown on plots and cards: "paper" (the paper's settings), "cpu" (reduced), or "custom"."""
    save_buffer_max_mb: float = 512.0
    """Replay buffers up to this size are saved with the training state, so a resume continues exactly."""

    def __post_init__(self) -> None:
        self.method = method_config(self.method)  # unknown names and fields: an error listing the valid ones
        if self.uses_demos and not self.dataset and not self.dataset_root:
            raise PolicyConfigError(f"method {self.method.name!r} needs demonstrations: pass --dataset REPO_ID")
        for name in ("steps", "eval_every", "eval_episodes", "num_envs", "max_episode_steps", "eval_envs"):
            if getattr(self, name) < (0 if name == "eval_episodes" else 1):
                raise PolicyConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.eval_videos not in ("none", "final", "all"):
            raise PolicyConfigError(f"eval_videos must be none, final or all, got {self.eval_videos!r}")
        if self.learner not in (None, "thread", "process"):
            raise PolicyConfigError(f"learner must be thread or process, got {self.learner!r}")
        if self.learner_lag < 1:
            raise PolicyConfigError(f"learner_lag must be >= 1, got {self.learner_lag}")
        if self.method.n_step > 1 and self.num_envs > 1:  # the envs' rows interleave: no two consecutive rows chain
            raise PolicyConfigError(f"method.n_step {self.method.n_step} sums consecutive buffer rows and needs "
                                    f"num_envs 1, got {self.num_envs}")
        if self.threads is not None and self.threads < 1:
            raise PolicyConfigError(f"threads must be >= 1, got {self.threads}")
        if self.is_grasp_env:
            from envs.mesh_import import is_mesh_path
            from envs.objects import PROXIES, check_object

            check_object(self.object, self.object_mass)
            if self.object not in PROXIES and is_mesh_path(self.object):  # resumes and evaluations run from anywhere
                self.object = str(Path(self.object).resolve())
        from envs.observation import OBS_MODES

        if self.obs not in OBS_MODES:
            raise PolicyConfigError(f"obs must be one of {', '.join(OBS_MODES)}; got {self.obs!r}")
        if self.device.startswith("cuda"):
            import torch

            if not torch.cuda.is_available():
                raise PolicyConfigError("device 'cuda' requested but no CUDA device is available; use --device cpu")

    @property
    def is_grasp_env(self) -> bool:
        from envs import ENV_ID

        return self.env == ENV_ID

    @property
    def uses_demos(self) -> bool:
        """Whether the method learns from the demo dataset (``--dataset``)."""
        return methods.method_class(self.method).demos != "none"

    def to_dict(self) -> dict:
        """JSON-ready fields; ``method`` as the mapping ``{"name": ..., **fields}`` that ``from_dict`` reads."""
        d = asdict(self)
        method = self.method.to_dict()
        d["method"] = {"name": method.pop("method"), **method}
        return d

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        """The config of a file's (or ``train_config.json``'s) keys; the former ``sac:`` section is migrated."""
        data = migrate_legacy_method(data)
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise PolicyConfigError(f"unknown config keys {unknown}; valid keys: {sorted(known)}")
        return cls(**data)


def load_config_file(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise PolicyConfigError(f"config file not found: {path}")
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        data = yaml.safe_load(text) or {}
    else:
        data = json.loads(text)
    if not isinstance(data, dict):
        raise PolicyConfigError(f"{path} must hold a mapping of config keys")
    return data
