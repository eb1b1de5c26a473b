"""Registry of reward terms: name -> pure function + its parameters, read from the signature.

A term is a plain function ``term(s: MdpState, *, p1: float = d1, ...) -> Tensor (N,)`` decorated
with :func:`reward_term`. The registry introspects the keyword-only parameters once at import, so
the :class:`~badminton_rl.rewards.manager.RewardManager` can reject a config with an unknown term
or parameter at start-up and name the valid ones (legged_gym finds ``_reward_<name>`` by
``getattr`` and fails late and cryptically instead).

``kind`` says which way is good and so which weight sign is expected:

* ``"cost"``: returns a non-negative cost; takes a negative weight (the paper's Table V sign).
* ``"reward"``: larger is better; takes a positive weight. Mostly bounded kernels in ``[0, 1]``;
  ``hold`` is the one reward whose values are ``<= 0`` (the paper's own definition, see hit.py).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import torch

__all__ = ["REQUIRED", "TermSpec", "get_term", "registered_terms", "reward_term"]

Kind = Literal["reward", "cost"]
REQUIRED = inspect.Parameter.empty  # default of a parameter the config must give

# the paper's grouping (r_loco, r_hit, r_global), by module
_GROUPS = {"loco": "loco", "hit": "hit", "regularizers": "global"}


@dataclass(frozen=True)
class TermSpec:
    """One registered term."""

    name: str
    fn: Callable[..., torch.Tensor]
    params: dict[str, Any]  # parameter name -> default (REQUIRED where there is none)
    kind: Kind
    group: str  # loco | hit | global
    summary: str  # first docstring line

    def __call__(self, state: Any, **params: Any) -> torch.Tensor:
        return self.fn(state, **params)


_REGISTRY: dict[str, TermSpec] = {}


def reward_term(*, kind: Kind, name: str | None = None) -> Callable:
    """Register ``fn`` as reward term ``name`` (default: the function's name).

    The function must take the state as its only positional parameter and everything else as
    keyword-only parameters (``def f(s, *, sigma: float = 0.5)``); a bad signature, a duplicate
    name or an unknown ``kind`` raises at import time.
    """
    if kind not in ("reward", "cost"):
        raise ValueError(f"reward_term: kind must be 'reward' or 'cost', got {kind!r}")

    def deco(fn: Callable[..., torch.Tensor]) -> Callable[..., torch.Tensor]:
        term = name or fn.__name__
        if term in _REGISTRY:
            raise ValueError(f"reward term {term!r} registered twice "
                             f"({_REGISTRY[term].fn.__module__} and {fn.__module__})")
        sig = inspect.signature(fn)
        plist = list(sig.parameters.values())
        if not plist or plist[0].kind not in (inspect.Parameter.POSITIONAL_ONLY,
                                              inspect.Parameter.POSITIONAL_OR_KEYWORD):
            raise TypeError(f"reward term {term!r}: first parameter must be the MdpState")
        bad = [p.name for p in plist[1:] if p.kind is not inspect.Parameter.KEYWORD_ONLY]
        if bad:
            raise TypeError(f"reward term {term!r}: parameters {bad} must be keyword-only "
                            f"(put them after '*')")
        module = fn.__module__.rsplit(".", 1)[-1]
        doc = inspect.getdoc(fn) or ""
        _REGISTRY[term] = TermSpec(
            name=term,
            fn=fn,
            params={p.name: p.default for p in plist[1:]},
            kind=kind,
            group=_GROUPS.get(module, module),
            summary=doc.splitlines()[0] if doc else "",
        )
        return fn

    return deco


def registered_terms() -> dict[str, TermSpec]:
    """All registered terms (the term modules are imported by ``badminton_rl.rewards``)."""
    return dict(_REGISTRY)


def get_term(name: str) -> TermSpec:
    """The spec of term ``name``; an unknown name raises ``KeyError`` listing the valid ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown reward term {name!r}; valid terms are {sorted(_REGISTRY)}") from None
