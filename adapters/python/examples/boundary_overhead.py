"""What the Python boundary costs per sample, beyond the callbacks themselves.

    python adapters/python/examples/boundary_overhead.py [--samples 200000]

Plans a world whose callbacks do nothing (they return preallocated values) with no curiosity and
uniform actions, so that a sample costs the kernel's loop plus the boundary: taking the GIL back,
wrapping the raw action as a NumPy array, reading the observation. The world counts its calls; the
same calls are then timed in a plain Python loop, and the difference per sample is the overhead.
Two cases: every expansion infeasible (no tree growth), and every one a new node.
"""

import argparse
import time

import numpy as np

import curio


class Trivial:
    obs_dim, action_dim = 4, 2

    def __init__(self, feasible):
        self.feasible = feasible
        self.obs = np.zeros(4, dtype=np.float32)
        self.calls = {"observe": 0, "expand": 0, "is_goal": 0}

    def observe(self, state):
        self.calls["observe"] += 1
        return self.obs

    def expand(self, state, raw_action, seed):
        self.calls["expand"] += 1
        return state if self.feasible else None

    def is_goal(self, state):
        self.calls["is_goal"] += 1
        return False


def callbacks_alone(world):
    a = np.zeros(2, dtype=np.float32)
    calls = dict(world.calls)
    t = time.perf_counter()
    for _ in range(calls["observe"]):
        world.observe(0)
    for _ in range(calls["expand"]):
        world.expand(0, a, 7)
    for _ in range(calls["is_goal"]):
        world.is_goal(0)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    for feasible in (False, True):
        best = None
        for _ in range(args.repeats):
            world = Trivial(feasible)
            planner = curio.Planner(world, 0, seed=1, curiosity="none", policy="random", node_capacity=args.samples + 1)
            t = time.perf_counter()
            r = planner.solve(max_samples=args.samples)
            total = time.perf_counter() - t
            alone = callbacks_alone(world)
            per = (total - alone) / r.samples * 1e6
            best = per if best is None else min(best, per)
            print(f"feasible={feasible}: {r.samples} samples, {r.nodes} nodes, {total / r.samples * 1e6:.2f} us/sample in all, "
                  f"callbacks alone {alone / r.samples * 1e6:.2f} us/sample, overhead {per:.2f} us/sample", flush=True)
        print(f"feasible={feasible}: best overhead {best:.2f} us/sample")


if __name__ == "__main__":
    main()
