"""curio.Planner over worlds written in Python: a gymnasium-style environment, and the errors."""

import numpy as np
import pytest

import curio


class PointMaze:
    """A gymnasium-style environment (reset/step, with get_state/set_state as MuJoCo's and
    pybullet's environments offer): a point in the unit square pushed by bounded steps, a wall
    across the middle with a gap at the left, the goal in the top right corner."""

    def reset(self, seed=None):
        self.pos = np.array([0.9, 0.1])
        return self.pos.astype(np.float32), {}

    def get_state(self):
        return tuple(self.pos)

    def set_state(self, state):
        self.pos = np.array(state)

    def step(self, action):
        new = np.clip(self.pos + 0.15 * np.clip(action, -1, 1), 0.0, 1.0)
        crosses = (self.pos[1] - 0.5) * (new[1] - 0.5) <= 0 and min(self.pos[0], new[0]) > 0.2
        blocked = crosses and not (self.pos[1] == new[1] == 0.5)
        if not blocked:
            self.pos = new
        goal = bool(self.pos[0] > 0.85 and self.pos[1] > 0.85)
        return self.pos.astype(np.float32), (1.0 if goal else -0.2), goal, False, {"blocked": blocked}


class GymWorld:
    """curio's world protocol over an environment with reset/step/get_state/set_state: the
    adapter a user writes once for their environment family."""

    def __init__(self, env, obs_dim, action_dim):
        self.env, self.obs_dim, self.action_dim = env, obs_dim, action_dim
        self.calls = {"observe": 0, "expand": 0, "is_goal": 0}

    def observe(self, state):
        self.calls["observe"] += 1
        return np.asarray(state, dtype=np.float32)

    def expand(self, state, raw_action, seed):
        self.calls["expand"] += 1
        self.env.set_state(state)
        _, _, _, _, info = self.env.step(raw_action)
        return None if info["blocked"] else self.env.get_state()

    def is_goal(self, state):
        self.calls["is_goal"] += 1
        return state[0] > 0.85 and state[1] > 0.85


def maze_world():
    env = PointMaze()
    env.reset()
    return GymWorld(env, 2, 2), env.get_state()


def test_a_gymnasium_style_environment_is_planned_and_its_plan_replays_in_python():
    world, start = maze_world()
    planner = curio.Planner(world, start, seed=3)
    result = planner.solve(max_samples=50_000)
    assert result.solved, result
    assert result.status == "solved"
    assert len(result.plan) >= 6  # the wall forces a detour through the gap
    assert result.start_obs.tolist() == pytest.approx(list(start))
    state = start
    for step in result.plan:
        assert step.raw_action.dtype == np.float32 and step.raw_action.shape == (2,)
        state = world.expand(state, step.raw_action, step.seed)
        assert state == step.state
        assert np.array_equal(step.obs, world.observe(state))
    assert world.is_goal(state)
    assert world.calls["expand"] >= result.samples


def test_the_same_seed_gives_the_same_plan_bit_for_bit_and_another_seed_another():
    def plan(seed):
        world, start = maze_world()
        r = curio.Planner(world, start, seed=seed).solve(max_samples=50_000)
        assert r.solved
        return r.samples, [s.raw_action.tobytes() for s in r.plan]

    assert plan(5) == plan(5)
    assert plan(5) != plan(6)


def test_solve_spends_exactly_its_sample_budget_and_continues_the_same_search():
    class Nowhere:
        obs_dim, action_dim = 1, 1

        def observe(self, s):
            return [s]

        def expand(self, s, a, seed):
            return float(np.clip(s + a[0], -1, 1))

        def is_goal(self, s):
            return False

    planner = curio.Planner(Nowhere(), 0.0, seed=1, policy="random", curiosity="none")
    first = planner.solve(max_samples=300)
    assert (first.solved, first.status, first.samples) == (False, "budget:samples", 300)
    second = planner.solve(max_samples=200)
    assert second.samples == 500 and planner.samples == 500
    assert planner.nodes == second.nodes > 1
    tree = planner.tree()
    assert len(tree["nodes"]) == planner.nodes


def test_an_exception_in_a_callback_is_raised_from_solve_and_the_planner_is_then_refused():
    world, start = maze_world()

    class Failing(GymWorld):
        def expand(self, state, raw_action, seed):
            if self.calls["expand"] == 40:
                raise RuntimeError("the simulator lost its connection")
            return super().expand(state, raw_action, seed)

    failing = Failing(world.env, 2, 2)
    planner = curio.Planner(failing, start, seed=3)
    with pytest.raises(RuntimeError, match="lost its connection"):
        planner.solve(max_samples=10_000)
    # The kernel stopped at the failure rather than running on with the budget.
    assert failing.calls["expand"] <= 41 + 128
    with pytest.raises(curio.CurioError, match="unusable after an earlier failure"):
        planner.solve(max_samples=10)


def test_a_world_whose_expand_is_not_a_function_of_its_arguments_is_reported():
    class Noisy(GymWorld):
        rng = np.random.default_rng()

        def expand(self, state, raw_action, seed):
            child = super().expand(state, raw_action, seed)
            return None if child is None else tuple(np.clip(np.array(child) + self.rng.normal(0, 1e-3, 2), 0, 1))

    world, start = maze_world()
    with pytest.raises(curio.NotDeterministicError):
        curio.Planner(Noisy(world.env, 2, 2), start, seed=3).solve(max_samples=50_000)


def test_bad_worlds_and_settings_are_refused_with_one_line_errors():
    world, start = maze_world()

    class NoSizes:
        def observe(self, s):
            return s

    with pytest.raises(TypeError, match="no `obs_dim`"):
        curio.Planner(NoSizes(), start)
    world.obs_dim = 0
    with pytest.raises(ValueError, match="positive integer"):
        curio.Planner(world, start)
    world.obs_dim = 3
    with pytest.raises(ValueError, match="observe\\(state\\) has 2 values, expected 3"):
        curio.Planner(world, start)
    world.obs_dim = 2
    for mask in ([0, 2], [1, 1], [], "xy"):
        world.predict_mask = mask
        with pytest.raises(ValueError, match="predict_mask"):
            curio.Planner(world, start)
    world.predict_mask = [1]
    assert curio.Planner(world, start).solve(max_samples=10).samples == 10
    del world.predict_mask
    for kwargs, message in [
        ({"profile": "fast"}, "unknown profile"),
        ({"curiosity": "telepathy"}, "telepathy"),
        ({"policy": "oracle"}, "oracle"),
        ({"batch_size": 0}, "batch"),
    ]:
        with pytest.raises(curio.CurioError, match=message) as e:
            curio.Planner(world, start, **kwargs)
        assert "\n" not in str(e.value)
    planner = curio.Planner(world, start)
    for bad in (-1.0, float("nan")):
        with pytest.raises(curio.CurioError, match="max_seconds"):
            planner.solve(max_seconds=bad)
    assert planner.solve(max_samples=5, max_seconds=float("inf")).samples == 5


def test_non_finite_observations_are_infeasible_samples_never_nodes():
    class Wild(GymWorld):
        def observe(self, state):
            return [np.nan, 0.0] if state[0] < 0.8 else state

    world, start = maze_world()
    planner = curio.Planner(Wild(world.env, 2, 2), start, seed=2)
    r = planner.solve(max_samples=2_000)
    assert r.samples == 2_000 and r.feasible < r.samples
    assert all(np.isfinite(n["obs"]).all() for n in planner.tree()["nodes"])
    with pytest.raises(curio.CurioError, match="start"):
        curio.Planner(Wild(world.env, 2, 2), (0.5, 0.5))
