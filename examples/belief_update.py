"""A belief update step by step on Tiger: exact Bayes next to a particle filter.

Run: python examples/belief_update.py
"""

import numpy as np

import pomdpkit as pk
from pomdpkit.problems.tiger import HEAR_LEFT, HEAR_RIGHT, LEFT, LISTEN

problem = pk.make_problem("tiger")
exact = pk.DiscreteBayesUpdater(problem)
particles = pk.BootstrapParticleFilter(problem, n_particles=2000, rng=np.random.default_rng(0))
b_exact = exact.initialize(problem.initial_state())
b_particles = particles.initialize(problem.initial_state())
print(f"{'step':<28} P(tiger left)  exact   particles")
print(f"{'start':<28} {'':13} {b_exact.pdf(LEFT):.4f}  {b_particles.pdf(LEFT):.4f}")
for observation in (HEAR_LEFT, HEAR_LEFT, HEAR_RIGHT, HEAR_LEFT):
    b_exact = exact.update(b_exact, LISTEN, observation)
    b_particles = particles.update(b_particles, LISTEN, observation)
    # Bayes by hand: P(left | o) = P(o | left) P(left) / P(o)
    print(f"listen, {observation:<20} {'':13} {b_exact.pdf(LEFT):.4f}  {b_particles.pdf(LEFT):.4f}")
