"""The released code's 3-Stack task on pybullet, written against curio's world protocol.

A simulator nobody on this project wrote, driven the way the released CSP code drives it
(neuroailab/CuriousSamplePlanner, `tasks/three_block_stack.py` and `tasks/macroactions.py`): three
0.1 m cubes of 0.1 kg on a plane under gravity -10 with Bullet's default friction, a teleporting pick-place whose raw action is three object logits
and four pose values wrapped into the placement annulus, settling in chunks of five 240 Hz steps
until the configuration moves less than 1e-4, and the released goal (the sorted heights in the
bands below 0.06, 0.06-0.16 and above 0.16 m).

A state is a tuple of the cubes' poses (x, y, z and a quaternion each). `expand` rebuilds the
world from it on a freshly reset pybullet simulation, so that nothing cached from an earlier
expansion (contact points, solver warm starts) changes the result: curio re-simulates the plan it
finds and requires the same children bit for bit.
"""

import math

import numpy as np
import pybullet as pb

CUBES = 3
HALF = 0.05
MASS = 0.1
THETA = (-math.pi, math.pi)
RADIUS = (0.45, 0.65)
HEIGHT = (0.1, 0.8)
YAW = (-math.pi, math.pi)


def wrap(x, lo, hi):
    """The released reparameterisation: any real lands in [lo, hi), x = 1 on lo."""
    return ((x + 1.0) / 2.0) % 1.0 * (hi - lo) + lo


class PybulletThreeStack:
    """ThreeBlocks on pybullet (DIRECT mode)."""

    obs_dim = 6 * CUBES
    action_dim = CUBES + 4
    # The released `predict_mask`: curiosity predicts the cubes' positions, not their angles.
    predict_mask = [6 * i + j for i in range(CUBES) for j in range(3)]

    def __init__(self):
        self.client = pb.connect(pb.DIRECT)
        self.expansions = 0

    def close(self):
        pb.disconnect(self.client)

    def start_state(self, seed):
        """Cubes on the annulus at rest height, unrotated, apart (the released rejection sampler)."""
        rng = np.random.default_rng(seed)
        while True:
            xy = []
            for _ in range(CUBES):
                theta = wrap(rng.uniform(-1, 1), *THETA)
                r = wrap(rng.uniform(-1, 1), *RADIUS)
                xy.append((r * math.cos(theta), r * math.sin(theta)))
            if all(math.dist(a, b) > 2 * HALF * math.sqrt(2) + 0.001 for i, a in enumerate(xy) for b in xy[i + 1 :]):
                return tuple(v for x, y in xy for v in (x, y, HALF, 0.0, 0.0, 0.0, 1.0))

    def _build(self, state):
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -10, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        pb.createMultiBody(0, plane, physicsClientId=c)
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[HALF] * 3, physicsClientId=c)
        return [
            pb.createMultiBody(MASS, box, basePosition=state[7 * i : 7 * i + 3], baseOrientation=state[7 * i + 3 : 7 * i + 7], physicsClientId=c)
            for i in range(CUBES)
        ]

    def _poses(self, cubes):
        out = []
        for b in cubes:
            p, q = pb.getBasePositionAndOrientation(b, physicsClientId=self.client)
            out.extend(p)
            out.extend(q)
        return tuple(out)

    def observe(self, state):
        obs = np.empty(self.obs_dim, dtype=np.float32)
        for i in range(CUBES):
            obs[6 * i : 6 * i + 3] = state[7 * i : 7 * i + 3]
            obs[6 * i + 3 : 6 * i + 6] = pb.getEulerFromQuaternion(state[7 * i + 3 : 7 * i + 7])
        return obs

    def expand(self, state, raw_action, seed):
        self.expansions += 1
        a = [float(v) for v in raw_action]
        obj = int(np.argmax(a[:CUBES]))
        theta, r, h, yaw = (wrap(a[CUBES + j], *rng) for j, rng in enumerate((THETA, RADIUS, HEIGHT, YAW)))
        cubes = self._build(state)
        roll, pitch, _ = pb.getEulerFromQuaternion(state[7 * obj + 3 : 7 * obj + 7])
        goal = (r * math.cos(theta), r * math.sin(theta), min(h, 1.0))
        pb.resetBasePositionAndOrientation(cubes[obj], goal, pb.getQuaternionFromEuler((roll, pitch, yaw)), physicsClientId=self.client)
        previous = np.array(self._poses(cubes))
        for _ in range(1002):
            for _ in range(5):
                pb.stepSimulation(physicsClientId=self.client)
            now = np.array(self._poses(cubes))
            if np.linalg.norm(now - previous) < 1e-4:
                break
            previous = now
        child = self._poses(cubes)
        # A cube knocked off the world is not a state worth keeping.
        return child if all(math.isfinite(v) for v in child) and min(child[2::7]) > -1.0 else None

    def is_goal(self, state):
        z = sorted(state[2::7])
        return z[0] < 0.06 and 0.06 < z[1] < 0.16 and z[2] > 0.16
