"""Stacking odds of a random PickPlace in tests/pybullet_stack.py's world (see
docs/search-efficiency.md, "The same loop on pybullet").

    python adapters/python/examples/pybullet_stack_odds.py [--floor plane|box]

Prints P(two-stack | scattered), over 50 unsettled starts x 100 random actions, and P(three-block
tower | a neat two-stack), over 3,000 random actions; `--floor box` replaces the plane by the 8 x 8
m box that scripts/stack_odds_pybullet.py stands its cubes on.
"""

import argparse
import os
import sys

import numpy as np
import pybullet as pb

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from pybullet_stack import CUBES, HALF, MASS, PybulletThreeStack  # noqa: E402


class BoxFloor(PybulletThreeStack):
    def _build(self, state):
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -10, physicsClientId=c)
        floor = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[4, 4, 0.05], physicsClientId=c)
        pb.createMultiBody(0, floor, basePosition=[0, 0, -0.05], physicsClientId=c)
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[HALF] * 3, physicsClientId=c)
        return [
            pb.createMultiBody(MASS, box, basePosition=state[7 * i : 7 * i + 3], baseOrientation=state[7 * i + 3 : 7 * i + 7], physicsClientId=c)
            for i in range(CUBES)
        ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floor", choices=["plane", "box"], default="plane")
    args = ap.parse_args()
    world = BoxFloor() if args.floor == "box" else PybulletThreeStack()
    rng = np.random.default_rng(7)
    if args.floor == "plane":
        two = n = 0
        for k in range(50):
            start = world.start_state(1000 + k)
            for _ in range(100):
                child = world.expand(start, rng.uniform(-1, 1, 7).astype(np.float32), 0)
                n += 1
                two += child is not None and max(child[2::7]) > 0.1
        print(f"P(two-stack | scattered) = {two / n:.4f} ({n} samples)")
    stack = (0.55, 0, 0.05, 0, 0, 0, 1, 0.55, 0, 0.15, 0, 0, 0, 1, -0.55, 0, 0.05, 0, 0, 0, 1)
    n, three = 3000, 0
    for _ in range(n):
        child = world.expand(stack, rng.uniform(-1, 1, 7).astype(np.float32), 0)
        three += child is not None and max(child[2::7]) > 0.2
    print(f"P(three-block tower | two-stack) = {three / n:.4f} ({n} samples, {three} towers, {args.floor} floor)")


if __name__ == "__main__":
    main()
