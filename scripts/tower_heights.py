#!/usr/bin/env python3
"""Where a stacking search spent its samples, by tower height.

Reads a run folder written by `curio plan <N>-stack ... --tree json --out DIR` and prints, for
each height of the tallest tower in a node (1 = no two cubes stacked), how many nodes the tree
holds, their share of the final selection probability, their share of all expansions, the
feasible fraction of those expansions and the batch that inserted the first such node.

    python3 scripts/tower_heights.py DIR

Heights are counted from the cubes' centres: a cube whose centre is at z is on level
round((z - 0.05) / 0.1) + 1 (0.1 m cubes on a floor at z = 0), which is the height of the tower
it tops when the cubes below it are stacked. Only the stacking tasks (orientations left out of
the state: x, y, z per cube) are understood.
"""

import json
import sys
from collections import Counter
from pathlib import Path


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: tower_heights.py RUN_DIR", file=sys.stderr)
        return 2
    run = Path(sys.argv[1])
    try:
        task = json.loads((run / "run.json").read_text())["task"]
        tree = json.loads((run / "tree.json").read_text())
    except (OSError, KeyError, json.JSONDecodeError) as e:
        print(f"error: {run} is not a run folder with run.json and tree.json ({e})", file=sys.stderr)
        return 2
    counts = {"two-stack": 2, "three-stack": 3, "four-stack": 4, "five-stack": 5}
    if task not in counts or tree["obs_dim"] != 3 * counts[task]:
        print(f"error: task '{task}' is not one of {', '.join(counts)}", file=sys.stderr)
        return 2
    k = counts[task]
    nodes, share, tried, feasible, first = Counter(), Counter(), Counter(), Counter(), {}
    for node in tree["nodes"]:
        obs = node["obs"]
        h = max(round((obs[3 * i + 2] - 0.05) / 0.1) + 1 for i in range(k))
        nodes[h] += 1
        share[h] += node["probability"]
        tried[h] += node["expansions"]["tried"]
        feasible[h] += node["expansions"]["feasible"]
        first.setdefault(h, node["batch"])
    total = max(1, sum(tried.values()))
    print(f"{task}: {len(tree['nodes'])} nodes, {sum(tried.values())} expansions")
    print("height  nodes  selection  expansions  feasible  first batch")
    for h in sorted(nodes):
        print(
            f"{h:>6}  {nodes[h]:>5}  {share[h]:>9.3f}  {tried[h] / total:>10.3f}  "
            f"{feasible[h] / max(1, tried[h]):>8.2f}  {first[h]:>11}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
