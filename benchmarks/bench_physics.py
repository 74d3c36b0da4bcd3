"""Physics steps per second: our Rapier simulator against PyBullet, same scene, one process.

Both worlds hold two Franka Pandas (the same URDF, ``robots/panda/panda.urdf``, at our base poses
and our reset configuration) under position control at 240 Hz over a table, with the task's
objects resting on it. Ours is each task's scene after ``Sim.reset`` stepped by
``Sim.step_physics``; PyBullet's is the two Pandas, the table and a cube (our hand-over item),
stepped by ``stepSimulation`` with the joint targets set once (they hold), PyBullet's defaults
otherwise (50 solver iterations, no sub-steps). Each side is timed in alternating rounds, so
that load on the machine falls on both alike; the median and the best round and their ratios are
printed.

PyBullet is a benchmark-only dependency: ``pip install -e ".[bench]"``.

Usage::

    python benchmarks/bench_physics.py [--steps 2000] [--rounds 7] [--tasks open_drawer ...]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import statistics
import time
from pathlib import Path

from bimanual import _native

URDF = Path(__file__).resolve().parents[1] / "robots" / "panda" / "panda.urdf"
# Our table (env_core/src/scene.rs): x in [-0.25, 1.05], y in [-0.8, 0.8], 5 cm thick, top at z = 0.
TABLE_CENTRE, TABLE_HALF = (0.4, 0.0, -0.025), (0.65, 0.8, 0.025)


@contextlib.contextmanager
def _quiet_stdout():
    """Silences what C code prints to fd 1 (PyBullet's URDF importer warns about inertia-less links)."""
    saved = os.dup(1)
    with open(os.devnull, "w") as devnull:
        os.dup2(devnull.fileno(), 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def pybullet_world(sim: _native.Sim):
    """PyBullet's two Pandas, table and cube, posed as ``sim`` (a hand_over_item scene)."""
    import pybullet as p

    client = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    p.setTimeStep(1.0 / 240.0, physicsClientId=client)
    table = p.createCollisionShape(p.GEOM_BOX, halfExtents=TABLE_HALF, physicsClientId=client)
    p.createMultiBody(0, table, basePosition=TABLE_CENTRE, physicsClientId=client)
    cube = sim.object_poses()["cube"]
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[cube[2]] * 3, physicsClientId=client)
    p.createMultiBody(0.1, shape, basePosition=cube[:3].tolist(), physicsClientId=client)
    for arm in _native.ARMS:
        base = sim.base_pose(arm)
        with _quiet_stdout():
            robot = p.loadURDF(
                str(URDF), base[:3].tolist(), base[3:].tolist(), useFixedBase=True, physicsClientId=client
            )
        q = list(sim.joint_positions(arm)) + list(sim.finger_positions(arm))
        movable = [
            j
            for j in range(p.getNumJoints(robot, physicsClientId=client))
            if p.getJointInfo(robot, j, physicsClientId=client)[2] != p.JOINT_FIXED
        ]
        if len(movable) != len(q):
            raise RuntimeError(f"PyBullet sees {len(movable)} movable Panda joints, expected {len(q)}")
        for j, v in zip(movable, q, strict=True):
            p.resetJointState(robot, j, v, physicsClientId=client)
        p.setJointMotorControlArray(
            robot, movable, p.POSITION_CONTROL, targetPositions=q, physicsClientId=client
        )
    return p, client


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000, help="physics steps per timed round")
    parser.add_argument("--rounds", type=int, default=7, help="alternating timed rounds per simulator")
    parser.add_argument("--tasks", nargs="*", default=[name for name, _ in _native.TASKS])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    reference = _native.Sim("hand_over_item")
    reference.reset(args.seed)
    with _quiet_stdout():  # and its build banner
        p, client = pybullet_world(reference)
    sims = {}
    for task in args.tasks:
        sims[task] = _native.Sim(task)
        sims[task].reset(args.seed)
        sims[task].step_physics(100)  # settle, as PyBullet below
    for _ in range(100):
        p.stepSimulation(physicsClientId=client)

    times: dict[str, list[float]] = {task: [] for task in args.tasks}
    times["pybullet"] = []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        for _ in range(args.steps):
            p.stepSimulation(physicsClientId=client)
        times["pybullet"].append(time.perf_counter() - t0)
        for task, sim in sims.items():
            t0 = time.perf_counter()
            sim.step_physics(args.steps)
            times[task].append(time.perf_counter() - t0)
    p.disconnect(physicsClientId=client)

    # The median round, and the best (fastest) round: on a machine whose speed drifts (a shared
    # VM), the best rounds are the least disturbed, and the two ratios bracket the truth.
    rate = {k: args.steps / statistics.median(v) for k, v in times.items()}
    best = {k: args.steps / min(v) for k, v in times.items()}
    version = importlib.metadata.version("pybullet")
    print(f"{args.steps} steps x {args.rounds} alternating rounds, median (best) round; PyBullet {version}")
    print("| scene | ours steps/s | PyBullet steps/s (2 Pandas, table, cube) | ours / PyBullet |")
    print("|---|---|---|---|")
    for task in args.tasks:
        ratio = rate[task] / rate["pybullet"]
        best_ratio = best[task] / best["pybullet"]
        print(
            f"| {task} | {rate[task]:,.0f} ({best[task]:,.0f})"
            f" | {rate['pybullet']:,.0f} ({best['pybullet']:,.0f}) | {ratio:.2f}x ({best_ratio:.2f}x) |"
        )


if __name__ == "__main__":
    main()
