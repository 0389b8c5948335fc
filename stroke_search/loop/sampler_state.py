"""A sampler's random state, kept in its study, so that a stopped search resumed asks the trials
an uninterrupted one would have.

A seeded sampler draws from random generators of its own (TPE's, the random sampler it starts
with, CMA-ES's); a new process would start them again from the seed, and a resumed search
would then ask other trials than the run it continues. After each batch the search writes the
generators' states to the study (``ATTR``), with the number of trials the study held then; a
resume restores them when the study holds that many still. It does not after a ``kill -9``
mid-batch (its lost trials are in the study too) or when other workers have asked since: the
search goes on from the seed's states, as before.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import optuna

try:
    # Optuna keeps a sampler's generators in private attributes and offers no public way to
    # read or set their state; the version is pinned (pyproject), and without this class the
    # states are neither kept nor restored: a resume then draws from the seed's, as it did.
    from optuna.samplers._lazy_random_state import LazyRandomState
except ImportError:  # pragma: no cover - another Optuna
    LazyRandomState = None  # type: ignore[assignment,misc]

ATTR = "sampler_random_state"
"""The study's user attribute holding the states and the trial count they belong to."""


def _generators(sampler: object, prefix: str = "") -> dict[str, np.random.RandomState]:
    """The sampler's random generators by attribute path, those of the samplers it holds too."""
    out: dict[str, np.random.RandomState] = {}
    if LazyRandomState is None:
        return out
    for name, value in sorted(vars(sampler).items()):
        if isinstance(value, LazyRandomState):
            out[prefix + name] = value.rng
        elif isinstance(value, optuna.samplers.BaseSampler) and not prefix:
            out.update(_generators(value, f"{name}."))
    return out


def _count(study: optuna.Study) -> int:
    # Every batch: counted without copying every trial (``study.trials`` deep-copies them).
    return len(study.get_trials(deepcopy=False))


def save(study: optuna.Study) -> None:
    """Keep the sampler's generators' states in ``study``, with its trial count."""
    states = {}
    for path, rng in _generators(study.sampler).items():
        kind, keys, pos, has_gauss, gauss = rng.get_state(legacy=True)
        states[path] = [kind, [int(k) for k in keys], int(pos), int(has_gauss), float(gauss)]
    if states:
        study.set_user_attr(ATTR, {"trials": _count(study), "states": states})


def restore(study: optuna.Study) -> bool:
    """Whether the states saved in ``study`` were restored (see the module's docstring)."""
    saved: Any = study.user_attrs.get(ATTR)
    if not isinstance(saved, dict) or saved.get("trials") != _count(study):
        return False
    gens = _generators(study.sampler)
    states = saved.get("states")
    if not isinstance(states, dict) or set(states) != set(gens):
        return False
    for path, (kind, keys, pos, has_gauss, gauss) in states.items():
        gens[path].set_state((kind, np.array(keys, dtype=np.uint32), pos, has_gauss, gauss))
    return True
