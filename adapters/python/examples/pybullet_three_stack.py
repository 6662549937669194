"""Samples to goal of curio's kernel on the released code's own simulator: 3-Stack on pybullet.

    python adapters/python/examples/pybullet_three_stack.py --seeds 0..9 --profile reference \
        --policy random --max-samples 20000 --out pybullet.jsonl

Each seed draws its start state and seeds the planner; one JSON line per trial (profile, policy,
curiosity, seed, solved, samples, nodes, wall_s) is appended to --out, and the median and range are
printed at the end. The world is tests/pybullet_stack.py (needs `pip install pybullet`).
"""

import argparse
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

import curio  # noqa: E402
from pybullet_stack import PybulletThreeStack  # noqa: E402


def seeds(text):
    lo, _, hi = text.partition("..")
    return range(int(lo), int(hi or lo) + 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=seeds, default=seeds("0..9"))
    ap.add_argument("--profile", default="reference")
    ap.add_argument("--curiosity", default="rnd")
    ap.add_argument("--policy", default="random")
    ap.add_argument("--max-samples", type=int, default=20000)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    world = PybulletThreeStack()
    found = []
    for seed in args.seeds:
        start = world.start_state(seed)
        t = time.time()
        planner = curio.Planner(world, start, seed=seed, profile=args.profile, curiosity=args.curiosity, policy=args.policy)
        r = planner.solve(max_samples=args.max_samples)
        row = dict(profile=args.profile, curiosity=args.curiosity, policy=args.policy, seed=seed, solved=r.solved,
                   samples=r.samples, nodes=r.nodes, wall_s=round(time.time() - t, 2))
        with open(args.out, "a") as f:
            f.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)
        found.append(r.samples if r.solved else float("inf"))
    solved = [s for s in found if s != float("inf")]
    med = statistics.median(found)
    print(f"solved {len(solved)}/{len(found)}; median {med} samples; range {min(found)}-{max(found)}")


if __name__ == "__main__":
    main()
