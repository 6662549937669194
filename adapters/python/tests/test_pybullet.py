"""curio's kernel plans a simulator nobody here wrote: the released 3-Stack on pybullet.

pybullet comes from PyPI. `scripts/python-tests.sh` installs it and sets CURIO_REQUIRE_PYBULLET=1,
so there a missing pybullet fails the test instead of skipping it.
"""

import os

import numpy as np
import pytest

import curio

if os.environ.get("CURIO_REQUIRE_PYBULLET") != "1":
    pytest.importorskip("pybullet")

from pybullet_stack import PybulletThreeStack  # noqa: E402

# The start and planner seed: the first of examples/pybullet_three_stack.py's sweep, which measures
# the distribution over seeds (pybullet takes ~5 ms a sample, so CI plans one).
SEED = int(os.environ.get("CURIO_PYBULLET_SEED", "0"))


@pytest.fixture
def world():
    w = PybulletThreeStack()
    yield w
    w.close()


def test_expand_is_a_pure_function_of_state_and_action(world):
    start = world.start_state(SEED)
    a = np.linspace(-1, 1, world.action_dim, dtype=np.float32)
    first = world.expand(start, a, 0)
    world.expand(world.start_state(SEED + 1), -a, 0)
    assert world.expand(start, a, 0) == first
    assert not world.is_goal(start)


def test_three_stack_on_pybullet_is_solved_through_the_protocol_and_replays_there(world):
    start = world.start_state(SEED)
    planner = curio.Planner(world, start, seed=SEED, profile="reference", curiosity="rnd", policy="random")
    result = planner.solve(max_samples=20_000)
    assert result.solved, result
    state = start
    for step in result.plan:
        state = world.expand(state, step.raw_action, step.seed)
        assert state == step.state
    assert world.is_goal(state)
    z = sorted(state[2::7])
    assert z[2] > 0.2  # a real tower: one cube on another on another
