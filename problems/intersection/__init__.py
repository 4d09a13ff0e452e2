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

This file only re-exports the public names for users; nothing inside the package imports from it.
"""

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
