"""Define a new POMDP in under 60 lines, check it, and run it.

A robot in a corridor of 5 cells wants to reach the door at cell 4. Its position sensor is right 80 % of the time.
Run: python examples/define_a_problem.py
"""

import attrs
import numpy as np

import pomdpkit as pk


@attrs.frozen
class Corridor(pk.POMDP):
    """Walk left or right along a corridor; stop at the door for +10."""

    length: int = 5
    door: int = 4
    sensor_accuracy: float = 0.8
    discount: float = 0.95

    def states(self):
        return tuple(range(self.length)) + ("done",)

    def actions(self):
        return ("left", "right", "stop")

    def initial_state(self):
        return pk.Uniform(tuple(range(self.length)))

    def is_terminal(self, state):
        return state == "done"

    def transition(self, state, action):
        if action == "stop":
            return pk.Deterministic("done")
        move = -1 if action == "left" else 1
        return pk.Deterministic(min(max(state + move, 0), self.length - 1))

    def observation(self, action, next_state):
        if next_state == "done":
            return pk.Deterministic(-1)
        others = [c for c in range(self.length) if c != next_state]
        wrong = (1 - self.sensor_accuracy) / len(others)
        return pk.Categorical([next_state, *others], [self.sensor_accuracy] + [wrong] * len(others))

    def reward(self, state, action, next_state):
        if action == "stop":
            return 10.0 if state == self.door else -10.0
        return -1.0


if __name__ == "__main__":
    problem = Corridor()
    print(pk.check(problem))  # raises with every violation and its fix if the model is inconsistent

    def go_to_door(belief):  # a hand-written policy on the exact belief
        best = max(belief.support(), key=belief.pdf)
        if belief.pdf(best) < 0.9:
            return "right"  # walking right pins the robot against the wall at the door's end
        return "stop" if best == problem.door else ("right" if best < problem.door else "left")

    result = pk.evaluate(problem, pk.FunctionPolicy(go_to_door), episodes=200, max_steps=30, seed=0)
    print("hand-written policy:", result)
    print("random policy:      ", pk.evaluate(problem, pk.RandomPolicy(problem), episodes=200, max_steps=30, seed=0))
    assert np.isfinite(result.mean)
