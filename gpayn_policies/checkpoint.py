"""Checkpoint folders: weights as safetensors (no pickles), configs as JSON, optional training state for resume.

Layout of ``<dir>/``::

    model.safetensors        actor.*, critic.*, critic_target.*, log_alpha (+ actor_ema.*, the averaged actor;
                             bc_actor.*, IBRL's BC actor); critic.* stacks all n_critics members (RLPD: 10)
    config.json              policy architecture + observation contract (what ``from_pretrained`` must match)
    train_config.json        the full training config (method, env, dataset repo@revision, budget, ...)
    README.md                evaluation card (``card.py``)
    learning_curve.png       when training produced one
    training_state/          optional: optimizer tensors (safetensors) + counters/RNG (JSON), replay buffer

``from_pretrained`` loads strictly: a missing, unexpected or mis-shaped tensor is an error naming it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from envs.errors import GpaynError, writing
from gpayn_policies.agent import SACAgent
from gpayn_policies.methods import make_config

FORMAT = "gpayn-sac-checkpoint"
FORMAT_VERSION = 2
"""2: the ``sac`` section is the registered method's config (``method`` + its own fields)."""


class CheckpointError(GpaynError):
    """A checkpoint is missing, malformed, or does not match the requested architecture."""


def _model_tensors(agent: SACAgent) -> dict[str, torch.Tensor]:
    out = {f"{prefix}{k}": v for prefix, module in stored_modules(agent) for k, v in module.state_dict().items()}
    out["log_alpha"] = agent.log_alpha.detach().reshape(1)
    return {k: v.detach().contiguous().cpu() for k, v in out.items()}


def stored_modules(agent: SACAgent) -> list[tuple[str, torch.nn.Module]]:
    """The networks a checkpoint stores, by tensor-name prefix."""
    modules = [("actor.", agent.actor), ("critic.", agent.critic), ("critic_target.", agent.critic_target)]
    modules += [("actor_ema.", agent.actor_ema)] if agent.actor_ema is not None else []
    return modules + ([("bc_actor.", agent.bc_actor)] if agent.bc_actor is not None else [])


def policy_config(agent: SACAgent, obs_mode: str, obs_names: list[str]) -> dict:
    """``config.json``: the architecture, the inputs and, for a vision policy, which CLIP its features come from."""
    cfg = agent.cfg
    out = {"format": FORMAT, "format_version": FORMAT_VERSION, "obs_dim": agent.obs_dim,
           "action_dim": agent.action_dim, "obs_mode": obs_mode, "obs_names": obs_names, "sac": cfg.to_dict()}
    if obs_mode == "vision":
        from envs.perception.clip_flare import clip_identity

        out["clip"] = clip_identity()
    return out


def check_clip(config: dict, path: Path | str) -> None:
    """A vision policy acts on the features of the CLIP it was trained with: refuse (one line) any other."""
    if config.get("obs_mode") != "vision" or "clip" not in config:
        return
    from envs.perception.clip_flare import clip_identity

    here = clip_identity()
    if config["clip"] != here:
        raise CheckpointError(f"checkpoint {path} was trained on features of CLIP {config['clip']}; this machine's "
                              f"CLIP is {here} (set GPAYN_CLIP_WEIGHTS to the same weights)")


def save_pretrained(agent: SACAgent, path: str | Path, *, obs_mode: str, obs_names: list[str],
                    train_config: dict | None = None, training_state: bool = False,
                    extra_state: dict | None = None) -> Path:
    """Write a checkpoint folder (atomically: a temporary folder renamed into place; a failed write, e.g. a full
    disk, removes the temporary folder and leaves every earlier checkpoint as it was)."""
    from gpayn_data import faults

    path = Path(path)
    tmp = path.parent / f".{path.name}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        with writing(tmp / "model.safetensors"):  # safetensors' own error names no file
            save_file(_model_tensors(agent), tmp / "model.safetensors", metadata={"format": FORMAT})
        with faults.write_site("checkpoint", tmp):  # (the test point: weights written, configs not)
            (tmp / "config.json").write_text(json.dumps(policy_config(agent, obs_mode, obs_names), indent=2))
            if train_config is not None:
                (tmp / "train_config.json").write_text(json.dumps(train_config, indent=2, default=str))
            if training_state:
                _save_training_state(agent, tmp / "training_state", extra_state or {})
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if path.exists():
        shutil.rmtree(path)
    tmp.replace(path)
    return path


def _save_training_state(agent: SACAgent, path: Path, extra: dict) -> None:
    path.mkdir()
    tensors: dict[str, torch.Tensor] = {}
    groups: dict[str, list] = {}
    for name in ("actor_optimizer", "critic_optimizer", "alpha_optimizer"):
        sd = getattr(agent, name).state_dict()
        groups[name] = sd["param_groups"]
        for idx, st in sd["state"].items():
            for key, value in st.items():
                tensors[f"{name}.{idx}.{key}"] = torch.as_tensor(value).detach().contiguous().cpu()
    buffer = extra.pop("buffer", None)
    if buffer is not None:
        tensors.update({f"buffer.{k}": v.contiguous().cpu() for k, v in buffer.items()})
    save_file(tensors, path / "optimizers.safetensors")
    state = {"param_groups": groups, "num_updates": agent.num_updates,
             "generator": agent.generator.get_state().tolist(), **extra}
    (path / "state.json").write_text(json.dumps(state, default=str))


def load_training_state(agent: SACAgent, path: str | Path) -> dict:
    """Restore optimizers, counters and RNG into ``agent``; returns the extra state (step, rng, buffer tensors)."""
    path = Path(path) / "training_state"
    if not path.is_dir():
        raise CheckpointError(f"{path.parent} has no training_state/ to resume from")
    tensors = load_file(path / "optimizers.safetensors", device=str(agent.device))
    state = json.loads((path / "state.json").read_text())
    for name in ("actor_optimizer", "critic_optimizer", "alpha_optimizer"):
        opt = getattr(agent, name)
        per_param: dict[int, dict] = {}
        prefix = f"{name}."
        for key, value in tensors.items():
            if key.startswith(prefix):
                idx, field = key[len(prefix):].split(".", 1)
                per_param.setdefault(int(idx), {})[field] = value.cpu() if field == "step" else value
        opt.load_state_dict({"state": per_param, "param_groups": state["param_groups"][name]})
    agent.num_updates = int(state["num_updates"])
    agent.generator.set_state(torch.tensor(state["generator"], dtype=torch.uint8))
    state["buffer"] = {k.removeprefix("buffer."): v for k, v in tensors.items() if k.startswith("buffer.")}
    return state


def checkpoint_obs_mode(config: dict) -> str:
    """The observation mode a checkpoint's policy reads. Before the 42-d Markov ``state`` existed, ``state`` named
    today's 23-d ``proprio`` inputs: such a checkpoint (its ``obs_names`` say which) evaluates in ``proprio`` mode."""
    from envs.observation import mode_of_names

    mode = config.get("obs_mode")
    if mode == "state" and config.get("obs_names") and mode_of_names(config["obs_names"]) == "proprio":
        return "proprio"
    return mode


def _norm(v: object) -> object:
    return list(v) if isinstance(v, (list, tuple)) else v


def resolve(spec: str | Path, hub_dir: str | Path | None = None) -> Path:
    """A checkpoint folder, a training output folder (its ``checkpoints/last``), or ``hub:ns/name[@rev]`` (pulled
    from the local hub into ``outputs/hub/<ns>/<name>@<rev>`` once)."""
    text = str(spec)
    if text.startswith("hub:"):
        from gpayn_data import hub

        repo, rev = hub.resolve(text.removeprefix("hub:"))
        rev = rev or "latest"
        if rev == "latest":
            rev = hub.list_revisions(repo, repo_type="model", hub=hub_dir)[-1].name
        dest = Path("outputs/hub") / f"{repo}@{rev}"
        if not (dest / "config.json").is_file():
            hub.pull(repo, revision=rev, dest=dest, repo_type="model", hub=hub_dir)
        return dest
    path = Path(text)
    if (path / "checkpoints" / "last").exists():
        path = (path / "checkpoints" / "last").resolve()
    return path


def load_weights(agent: SACAgent, path: str | Path) -> None:
    """Load the weights of checkpoint folder ``path`` into ``agent`` strictly: a missing, unexpected or mis-shaped
    tensor is an error naming it (a resumed run loads into its own agent this way)."""
    path = Path(path)
    tensors = load_file(path / "model.safetensors", device=str(agent.device))
    expected = _model_tensors(agent)
    missing, unexpected = sorted(set(expected) - set(tensors)), sorted(set(tensors) - set(expected))
    bad_shape = sorted(k for k in set(expected) & set(tensors) if expected[k].shape != tensors[k].shape)
    if missing or unexpected or bad_shape:
        raise CheckpointError(f"checkpoint {path} does not match the architecture: missing {missing[:5]}, "
                              f"unexpected {unexpected[:5]}, wrong shape {bad_shape[:5]}")
    for prefix, module in stored_modules(agent):
        module.load_state_dict({k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}, strict=True)
    with torch.no_grad():
        agent.log_alpha.copy_(tensors["log_alpha"].reshape(()))


def from_pretrained(path: str | Path, *, device: str | torch.device = "cpu", expect: dict | None = None,
                    hub_dir: str | Path | None = None) -> tuple[SACAgent, dict]:
    """Load a checkpoint (folder, run folder or ``hub:ns/name[@rev]``) strictly; returns (agent, config).

    ``expect`` may pin ``obs_dim``, ``action_dim``, ``obs_mode`` or ``hidden_sizes``: any difference is refused.
    """
    path = resolve(path, hub_dir)
    cfg_path, weights = path / "config.json", path / "model.safetensors"
    if not cfg_path.is_file() or not weights.is_file():
        raise CheckpointError(f"{path} is not a checkpoint folder (needs config.json and model.safetensors)")
    config = json.loads(cfg_path.read_text())
    if config.get("format") != FORMAT:
        raise CheckpointError(f"{cfg_path} is not a {FORMAT} config")
    config["obs_mode"] = checkpoint_obs_mode(config)
    for key, want in (expect or {}).items():
        have = config["sac"]["hidden_sizes"] if key == "hidden_sizes" else config.get(key)
        if _norm(have) != _norm(want):
            raise CheckpointError(f"checkpoint {path} has {key}={have}, expected {want}")
    if config.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{cfg_path} is format version {config.get('format_version')}; this gpayn reads "
                              f"version {FORMAT_VERSION} (retrain, or load it with the gpayn version that wrote it)")
    sac = make_config(config["sac"]["method"], **{k: v for k, v in config["sac"].items() if k != "method"})
    agent = SACAgent(config["obs_dim"], config["action_dim"], sac, device=device)
    load_weights(agent, path)
    return agent, config
