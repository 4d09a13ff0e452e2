"""pomdpkit: planning under uncertainty with interchangeable problems, belief updaters and solvers."""

from .distributions import Categorical, Deterministic, Distribution, Gaussian, Particles, Uniform, UniformBox
from .environment import Environment, POMDPEnvironment, as_environment
from .policies import FunctionPolicy, Policy, RandomPolicy, RandomSolver
from .problem import POMDP, MissingMethodError, Step, as_step

__version__ = "0.1.0"

__all__ = [
    "POMDP", "Step", "as_step", "MissingMethodError",
    "Distribution", "Categorical", "Deterministic", "Uniform", "UniformBox", "Gaussian", "Particles",
    "Environment", "POMDPEnvironment", "as_environment",
    "Policy", "RandomPolicy", "FunctionPolicy", "RandomSolver",
]
