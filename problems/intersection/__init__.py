"""The unsignalized T-junction of Bouton, Cosgun and Kochenderfer (IEEE IV 2017).

The planning model is :class:`TJunction` (entry point ``tjunction``); its belief is exact ego plus one IMM track per
car (:class:`TJunctionUpdater`); :class:`TTCPolicy` is the paper's baseline and :func:`paper_planner` the POMCP-DPW
planner with the paper's parameters. The SUMO world is ``sumo.env.SumoIntersectionEnv`` (imported lazily).

The package in wings, each importing only those before it (``tests/test_architecture.py`` checks):

- ``geometry.py``, ``observation.py``, ``reward.py``, ``gym_spaces.py``: shared by the planner and the SUMO world;
- ``planning/``: the planner's model (state, dynamics, scene, model, IMM belief, compiled kernels, reference);
- ``policies/``: the baselines, the rollouts, the planner presets and their compiled kernels;
- ``sumo/``: the SUMO world (network and routes, environment, metrics, export); it knows nothing of ``planning/``;
- ``experiments/``: the paper's experiments on top (definitions, rows, tables, plots, render, viewer, CLI).

This file only re-exports the public names for users; nothing inside the package imports from it. It also drops
the compiled kernels' disk cache when any source they inline changed (``pomdpkit.numba_cache``): the kernels of
``planning/`` and ``policies/`` inline each other and the model vector's layout across files.
"""

import importlib.util as _util
import pathlib as _pathlib

from pomdpkit.numba_cache import drop_stale as _drop_stale

from .planning.belief import TJunctionBelief, TJunctionUpdater
from .planning.dynamics import MotionModel, SensorModel
from .planning.model import TJunction
from .planning.scene import InitialScene
from .planning.state import TJunctionState
from .policies.baselines import IDMParameters, RandomTJunctionPolicy, TTCPolicy
from .policies.presets import (
    PLANNER_PRESETS,
    courteous_planner,
    improved_planner,
    occluded_planner,
    paper_planner,
    pomcpow_planner,
)
from .policies.rollouts import (
    RandomRolloutPolicy,
    TTCRolloutEstimator,
    TTCRolloutPolicy,
    YieldingParameters,
    YieldingRolloutEstimator,
    YieldingRolloutPolicy,
)

__all__ = [
    "TJunction", "InitialScene", "TJunctionState", "MotionModel", "SensorModel",
    "TJunctionBelief", "TJunctionUpdater",
    "TTCPolicy", "TTCRolloutPolicy", "TTCRolloutEstimator", "IDMParameters", "RandomRolloutPolicy",
    "RandomTJunctionPolicy", "paper_planner", "improved_planner", "pomcpow_planner", "occluded_planner",
    "courteous_planner",
    "YieldingParameters",
    "YieldingRolloutPolicy", "YieldingRolloutEstimator", "PLANNER_PRESETS",
]

# before any kernel runs (numba loads a kernel's cache at its first call, not at import)
_HERE = _pathlib.Path(__file__).parent
_drop_stale([_HERE / "planning" / "__pycache__", _HERE / "policies" / "__pycache__"],
            [*(_HERE / "planning").glob("*.py"), *(_HERE / "policies").glob("*.py"), _HERE / "visibility.py",
             _pathlib.Path(_util.find_spec("pomdpkit.compiled_random").origin)],
            _HERE / "planning" / "__pycache__" / "kernel-sources.sha1")
