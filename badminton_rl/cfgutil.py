"""Strict config -> dataclass conversion: unknown keys fail at once, naming the valid ones."""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

T = TypeVar("T")

__all__ = ["ConfigError", "from_mapping", "to_plain"]


class ConfigError(ValueError):
    """A configuration value or key is wrong; the message names it and what would be right."""


def to_plain(cfg: Any) -> Any:
    """OmegaConf containers -> plain dict/list (leaves other values as they are)."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(cfg, (DictConfig, ListConfig)):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a hard dependency
        pass
    return cfg


def from_mapping(cls: type[T], cfg: Mapping[str, Any] | T | None, where: str) -> T:
    """Build dataclass ``cls`` from ``cfg``; nested dataclass fields are converted too.

    Raises:
        ConfigError: on a key that ``cls`` does not have (the message lists the valid keys).
    """
    if cfg is None:
        return cls()
    if isinstance(cfg, cls):
        return cfg
    cfg = to_plain(cfg)
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(cfg).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(cfg) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {unknown}; valid keys are {sorted(fields)}"
        )
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in cfg.items():
        hint = hints.get(key)
        if dataclasses.is_dataclass(hint) and isinstance(value, Mapping):
            value = from_mapping(hint, value, f"{where}.{key}")
        kwargs[key] = value
    obj = cls(**kwargs)
    post = getattr(obj, "validate", None)
    if callable(post):
        post(where)
    return obj
