"""pomdpkit: planning under uncertainty with interchangeable problems, belief updaters and solvers.

The contract a problem implements is :class:`POMDP`; solvers are found by name with :func:`make_solver`, problems
with :func:`make_problem`, worlds with :func:`make_env`; :func:`simulate` and :func:`evaluate` run the decision loop.
"""

from ._version import __version__ as __version__
from .check import CheckError, CheckReport, check
from .compiled import CompiledLeaf, CompiledModel
from .distributions import (
    Categorical,
    Deterministic,
    Distribution,
    Gaussian,
    Normal,
    Particles,
    Uniform,
    UniformBox,
)
from .environment import Environment, POMDPEnvironment, as_environment
from .experiment.evaluate import EpisodeRecord, Evaluation, episode_seeds, evaluate
from .experiment.executors import SerialExecutor, TaskError, make_executor, map_unordered
from .experiment.progress import Progress
from .experiment.results import ResultsFile, ResultsFileError, read_records
from .experiment.runner import derive_seed, plan_tasks, run_episodes
from .imm import IMM, IMMState, KalmanFilter, constant_acceleration_dynamics, constant_velocity_dynamics
from .kernel_problem import KernelPOMDP
from .policies import FunctionPolicy, Policy, RandomPolicy, RandomSolver
from .pomdp_format import ExplicitPOMDP, PomdpFileError, read_pomdp, write_pomdp
from .problem import POMDP, MissingMethodError, Step, as_step
from .registry import UnknownNameError, make_env, make_problem, make_solver
from .simulate import History, simulate
from .updaters import (
    BeliefCollapseError,
    BootstrapParticleFilter,
    DiscreteBayesUpdater,
    RejectionParticleFilter,
    Updater,
)

__all__ = [
    "POMDP", "Step", "as_step", "MissingMethodError", "CompiledModel", "CompiledLeaf", "KernelPOMDP",
    "Distribution", "Categorical", "Deterministic", "Uniform", "UniformBox", "Gaussian", "Normal", "Particles",
    "Environment", "POMDPEnvironment", "as_environment",
    "Policy", "RandomPolicy", "FunctionPolicy", "RandomSolver",
    "Updater", "DiscreteBayesUpdater", "BootstrapParticleFilter", "RejectionParticleFilter", "BeliefCollapseError",
    "History", "simulate", "EpisodeRecord", "Evaluation", "evaluate", "episode_seeds",
    "make_problem", "make_solver", "make_env", "UnknownNameError",
    "check", "CheckError", "CheckReport",
    "make_executor", "SerialExecutor", "map_unordered", "TaskError", "Progress",
    "ResultsFile", "ResultsFileError", "run_episodes", "plan_tasks", "derive_seed", "read_records",
    "read_pomdp", "write_pomdp", "ExplicitPOMDP", "PomdpFileError",
    "KalmanFilter", "IMM", "IMMState", "constant_velocity_dynamics", "constant_acceleration_dynamics",
]
