"""Adapter from a pomdpkit :class:`Environment` (or POMDP) to the gymnasium ``Env`` API (optional dependency).

    env = pomdpkit.gym.GymnasiumAdapter(pomdpkit.make_problem("tiger"))
    observation, info = env.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(env.action_space.sample())

Finite action sets become ``Discrete(n)`` (the action index); observations are passed through unchanged unless an
``observation_space`` is given. ``max_steps`` sets ``truncated``.
"""

from __future__ import annotations

from typing import Any


def _gymnasium():
    try:
        import gymnasium
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("the gymnasium adapter needs gymnasium: pip install 'pomdpkit[gym]'") from e
    return gymnasium


def GymnasiumAdapter(env_or_problem: Any, actions: Any = None, observation_space: Any = None,
                     max_steps: int | None = None):
    """A ``gymnasium.Env`` driving ``env_or_problem``; ``actions`` defaults to the problem's ``actions()``."""
    gymnasium = _gymnasium()
    from .environment import as_environment

    class _Adapter(gymnasium.Env):
        metadata = {"render_modes": []}

        def __init__(self):
            self.env = as_environment(env_or_problem)
            problem = getattr(self.env, "problem", None)
            acts = actions if actions is not None else problem.actions()
            self.actions = tuple(acts)
            self.action_space = gymnasium.spaces.Discrete(len(self.actions))
            self.observation_space = observation_space
            self.max_steps = max_steps
            self.t = 0

        def reset(self, *, seed: int | None = None, options: dict | None = None):
            super().reset(seed=seed)
            self.t = 0
            if seed is None:
                seed = int(self.np_random.integers(2**31))
            return self.env.reset(seed), {}

        def step(self, action):
            obs, reward, done, info = self.env.step(self.actions[int(action)])
            self.t += 1
            truncated = self.max_steps is not None and self.t >= self.max_steps and not done
            return obs, float(reward), bool(done), bool(truncated), dict(info)

        def close(self):
            self.env.close()

    return _Adapter()
