"""Bimanual manipulation benchmark: a Rust (Rapier) simulator of two Franka Pandas,
gymnasium environments after VoxAct-B, and the learning code.

Importing the package registers the four environments::

    import gymnasium as gym
    env = gym.make("bimanual:BimanualOpenJar-v0")   # or import bimanual; gym.make("BimanualOpenJar-v0")

Sub-packages: ``bimanual.kinematics`` (Panda FK / IK), ``bimanual.envs`` (the gymnasium
env), ``bimanual.perception`` (DINOv2 attention). The learning code is the separate
distribution in ``policies/`` (import ``bimanual_policies``).
"""

from bimanual._native import __version__
from bimanual.envs import ENV_IDS, TASKS, BimanualEnv, register_envs

register_envs()

__all__ = ["ENV_IDS", "TASKS", "BimanualEnv", "__version__", "register_envs"]
