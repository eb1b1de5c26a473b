"""Reward terms (``loco``, ``hit``, ``regularizers`` = the paper's r_global), their registry,
the :class:`RewardManager` that weights them and the S2 :class:`SigmaCurriculum`.

Importing the package registers every term; ``tools/list_terms.py`` prints a stage's table and
``docs/rewards.md`` gives every formula.
"""

from . import hit, loco, regularizers  # noqa: F401  (importing registers the terms)
from .curriculum import SigmaCurriculum
from .manager import LOG_PREFIX, RewardManager
from .registry import TermSpec, get_term, registered_terms, reward_term

__all__ = [
    "LOG_PREFIX",
    "RewardManager",
    "SigmaCurriculum",
    "TermSpec",
    "get_term",
    "registered_terms",
    "reward_term",
]
