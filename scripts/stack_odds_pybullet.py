"""The stacking odds of `cargo run --release -p curio-rapier --example stack_odds`, on pybullet.

The released CSP's three-stack world as its account describes it: an 8 x 8 m floor with its top at
z = 0, three 0.1 m cubes of 0.1 kg with Bullet's default friction (0.5, multiplied between bodies),
gravity -10, 240 Hz, the released settle rule (5-step chunks until the state vector changes by
less than 1e-4, at most 1002 chunks) and PickPlace as a teleport to (r cos t, r sin t, h) with the
object's roll and pitch kept. Needs `pip install pybullet numpy`. See docs/search-efficiency.md.
"""

import math

import numpy as np
import pybullet as p


def wrap(x, lo, hi):
    return ((x + 1) / 2 % 1.0) * (hi - lo) + lo


p.connect(p.DIRECT)
p.setGravity(0, 0, -10)
p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=[4, 4, 0.05]), basePosition=[0, 0, -0.05])
CUBE = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.05] * 3)
BLOCKS = [p.createMultiBody(0.1, CUBE, basePosition=[i, 3, 0.05]) for i in range(3)]


def state():
    out = []
    for b in BLOCKS:
        pos, q = p.getBasePositionAndOrientation(b)
        out += list(pos) + list(p.getEulerFromQuaternion(q))
    return np.array(out)


def load(c):
    for i, b in enumerate(BLOCKS):
        p.resetBasePositionAndOrientation(b, c[6 * i:6 * i + 3], p.getQuaternionFromEuler(c[6 * i + 3:6 * i + 6]))
        p.resetBaseVelocity(b, [0, 0, 0], [0, 0, 0])


def settle():
    prev, chunks = state(), 0
    while True:
        for _ in range(5):
            p.stepSimulation()
        c = state()
        if np.linalg.norm(c - prev) < 1e-4 or chunks > 1000:
            return c
        prev, chunks = c, chunks + 1


def place(c, obj, xyz, yaw):
    load(c)
    roll, pitch, _ = p.getEulerFromQuaternion(p.getBasePositionAndOrientation(BLOCKS[obj])[1])
    p.resetBasePositionAndOrientation(BLOCKS[obj], xyz, p.getQuaternionFromEuler([roll, pitch, yaw]))
    return settle()


def random_place(c, a):
    t, r, h, yaw = wrap(a[3], -math.pi, math.pi), wrap(a[4], 0.45, 0.65), wrap(a[5], 0.1, 0.8), wrap(a[6], -math.pi, math.pi)
    return place(c, int(np.argmax(a[:3])), [r * math.cos(t), r * math.sin(t), min(h, 1.0)], yaw)


def start(rng):
    while True:
        c = np.zeros(18)
        for i in range(3):
            u = rng.uniform(-1, 1, 2)
            t, r = wrap(u[0], -math.pi, math.pi), wrap(u[1], 0.45, 0.65)
            c[6 * i:6 * i + 3] = [r * math.cos(t), r * math.sin(t), 0.05]
        if all(np.linalg.norm(c[6 * i:6 * i + 2] - c[6 * j:6 * j + 2]) > 0.143 for i in range(3) for j in range(i + 1, 3)):
            return c


rng = np.random.default_rng(7)
two = 0
for _ in range(50):
    s0 = start(rng)
    load(s0)
    s0 = settle()
    two += sum(max(random_place(s0, rng.uniform(-1, 1, 7))[2::6]) > 0.1 for _ in range(200))
stack = np.zeros(18)
stack[0:3], stack[6:9], stack[12:15] = [0.55, 0, 0.05], [0.55, 0, 0.15], [-0.55, 0, 0.05]
N = 5000
three = sum(max(random_place(stack, rng.uniform(-1, 1, 7))[2::6]) > 0.2 for _ in range(N))
print(f"pybullet: P(two-stack | scattered) = {two / 10000:.4f} (50 starts x 200), P(three-block tower | two-stack) = {three / N:.4f} ({N})")
base = np.zeros(18)
base[0:3], base[6:9], base[12:15] = [0.55, 0, 0.05], [-0.55, 0, 0.05], [0, 0.55, 0.05]
for h in [0.3, 0.7]:
    kept = " ".join(f"{dx}:{'yes' if place(base, 1, [0.55 + dx / 100, 0, h], 0.3)[8] > 0.1 else 'no'}" for dx in [2.5, 3.0, 3.5, 4.0, 4.5, 5.0])
    print(f"  cube dropped from {h} m onto another, yaw 0.3, offset (cm) kept: {kept}")
