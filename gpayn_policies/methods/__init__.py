"""Registered learning methods. Each is one module: its config dataclass (paper defaults), where demonstrations go,
its update schedule and its loss. ``available()`` lists them; ``make_config(name, **fields)`` builds a config.
"""

from __future__ import annotations

from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods.base import Method

_REGISTRY: dict[str, type[Method]] = {}
_BY_CONFIG: dict[type[SACConfig], type[Method]] = {}
"""Config class -> its method: a config object knows its method without its name being looked up again."""


def register(cls: type[Method]) -> type[Method]:
    """Class decorator: make ``cls`` available as ``--method cls.name``."""
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise PolicyConfigError(f"method {cls.name!r} is already registered by {_REGISTRY[cls.name].__module__}")
    if cls.config_class.method != cls.name:
        raise PolicyConfigError(f"{cls.config_class.__name__}.method is {cls.config_class.method!r}, not {cls.name!r}")
    _REGISTRY[cls.name] = cls
    _BY_CONFIG[cls.config_class] = cls
    return cls


def available() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get(name: str) -> type[Method]:
    if name not in _REGISTRY:
        raise PolicyConfigError(f"unknown method {name!r}; valid choices: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


RENAMED_KEYS = {"offline_steps": "offline_updates"}
"""Config keys of earlier versions (config files, ``--offline-steps``, saved checkpoints) -> their current name."""


def make_config(name: str, **fields: object) -> SACConfig:
    """The config of method ``name`` with ``fields`` set (unknown fields are an error naming the valid ones)."""
    import dataclasses

    for old, new in RENAMED_KEYS.items():
        if old in fields:
            if new in fields:
                raise PolicyConfigError(f"{old} is the former name of {new}; give only {new}")
            fields[new] = fields.pop(old)
    cls = get(name).config_class
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(fields) - known - {"method"})
    if unknown:
        raise PolicyConfigError(f"unknown {name} config keys {unknown}; valid keys: {sorted(known)}")
    fields.pop("method", None)
    if "hidden_sizes" in fields:
        fields["hidden_sizes"] = tuple(fields["hidden_sizes"])  # type: ignore[arg-type]
    cfg = cls(**fields)  # type: ignore[arg-type]
    for_config(cfg)  # the method's own checks of the core's options
    return cfg


def method_class(cfg: SACConfig) -> type[Method]:
    """The registered method whose config ``cfg`` is (by its class: the name was looked up when it was made)."""
    cls = _BY_CONFIG.get(type(cfg))
    if cls is None:
        raise PolicyConfigError(f"{type(cfg).__name__} is no registered method's config; make one with "
                                f"make_config(name, ...), name one of {', '.join(_REGISTRY)}")
    return cls


def for_config(cfg: SACConfig) -> Method:
    """The method object that runs ``cfg`` (what a run builds once and its agent updates with)."""
    return method_class(cfg)(cfg)


# The built-in methods register themselves on import, in the paper's order.
from gpayn_policies.methods import sac  # noqa: E402, I001
from gpayn_policies.methods import gpayn  # noqa: E402
from gpayn_policies.methods import oerld  # noqa: E402
from gpayn_policies.methods import awac  # noqa: E402
from gpayn_policies.methods import rlpd  # noqa: E402  (beyond the paper)
from gpayn_policies.methods import ibrl  # noqa: E402  (beyond the paper)

__all__ = ["Method", "available", "awac", "for_config", "get", "gpayn", "ibrl", "make_config", "method_class",
           "oerld", "register", "rlpd", "sac"]
