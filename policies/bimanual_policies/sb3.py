"""Stable-Baselines3 where it fits: an extractor for the voxel observation, a normalised action
for RL algorithms, and SB3's ``predict`` for the keyframe policies.

* :class:`VoxelExtractor`: a ``BaseFeaturesExtractor`` for the env's ``Dict`` observation: a
  Conv3d encoder of ``voxels`` (C, S, S, S) beside an MLP of every other entry (``low_dim``, ...).
  ``PPO("MultiInputPolicy", env, policy_kwargs={"features_extractor_class": VoxelExtractor})``.
* :class:`TCPDeltaAction`: an ``ActionWrapper`` for RL algorithms that expect a normalised
  ``Box(-1, 1)``: per arm (left first) ``[dx, dy, dz, dyaw, gripper]``, mapped to the env's
  absolute keyframe action: the TCP moved by at most ``max_translation`` metres per axis and
  rotated by at most ``max_yaw_deg`` about the world z axis, clipped to the workspace, the gripper
  open when ``gripper > 0``, collision-checked moves.
* :class:`SB3PolicyAdapter`: SB3's ``predict(observation, state, episode_start, deterministic)``
  for a policy with ``reset(env)`` / ``act(obs, info)`` (a trained :class:`BimanualPolicy`, or
  the scripted expert), so ``stable_baselines3.common.evaluation.evaluate_policy`` runs it. The
  keyframe policies read what the observation lacks (the instruction, the acting arm, the TCP
  poses) from the env's ``info``, so the adapter holds the envs it acts in (in-process envs: a
  ``gymnasium.Env`` or a ``DummyVecEnv``).

Needs ``pip install "bimanual-policies[sb3]"``.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from bimanual import _native
from bimanual.envs import ARMS

_ARM_ACTION = int(_native.ARM_ACTION_DIM)


class VoxelExtractor(BaseFeaturesExtractor):
    """Conv3d over ``voxels`` + an MLP over the other (flattened) entries, concatenated."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        features_dim: int = 256,
        channels: tuple[int, ...] = (16, 32, 64),
        vector_dim: int = 64,
    ):
        if not isinstance(observation_space, spaces.Dict) or "voxels" not in observation_space.spaces:
            raise ValueError("VoxelExtractor needs a Dict observation with 'voxels' (obs_mode='voxels')")
        super().__init__(observation_space, features_dim)
        vox = observation_space["voxels"]
        layers: list[torch.nn.Module] = []
        c_in = vox.shape[0]
        for c in channels:
            layers += [torch.nn.Conv3d(c_in, c, kernel_size=4, stride=2, padding=1), torch.nn.ReLU()]
            c_in = c
        layers += [torch.nn.AdaptiveAvgPool3d(2), torch.nn.Flatten()]
        self.cnn = torch.nn.Sequential(*layers)
        self.vector_keys = sorted(k for k in observation_space.spaces if k != "voxels")
        n_vec = sum(int(np.prod(observation_space[k].shape)) for k in self.vector_keys)
        self.mlp = torch.nn.Sequential(torch.nn.Linear(n_vec, vector_dim), torch.nn.ReLU()) if n_vec else None
        n_in = c_in * 8 + (vector_dim if n_vec else 0)
        self.head = torch.nn.Sequential(torch.nn.Linear(n_in, features_dim), torch.nn.ReLU())

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        parts = [self.cnn(observations["voxels"])]
        if self.mlp is not None:
            vec = torch.cat([observations[k].flatten(1) for k in self.vector_keys], dim=1)
            parts.append(self.mlp(vec))
        return self.head(torch.cat(parts, dim=1))


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


class TCPDeltaAction(gym.ActionWrapper):
    """A normalised ``Box(-1, 1, (10,))`` action: per arm ``[dx, dy, dz, dyaw, gripper]``."""

    PER_ARM = 5

    def __init__(self, env: gym.Env, max_translation: float = 0.05, max_yaw_deg: float = 15.0):
        super().__init__(env)
        if max_translation <= 0 or max_yaw_deg < 0:
            raise ValueError("max_translation must be > 0 and max_yaw_deg >= 0")
        self.max_translation, self.max_yaw = float(max_translation), np.radians(max_yaw_deg)
        self.action_space = spaces.Box(-1.0, 1.0, (self.PER_ARM * len(ARMS),), dtype=np.float32)
        self._lo = np.asarray(_native.WORKSPACE_MIN, np.float64)
        self._hi = np.asarray(_native.WORKSPACE_MAX, np.float64)

    def action(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        a = np.clip(a, -1.0, 1.0)
        sim = self.env.unwrapped.sim
        out = np.zeros(_ARM_ACTION * len(ARMS), np.float32)
        for i, arm in enumerate(ARMS):
            d = a[self.PER_ARM * i : self.PER_ARM * (i + 1)]
            pose = np.asarray(sim.tcp_pose(arm), np.float64)
            pos = np.clip(pose[:3] + d[:3] * self.max_translation, self._lo, self._hi)
            half = 0.5 * d[3] * self.max_yaw
            quat = _quat_mul(np.array([0.0, 0.0, np.sin(half), np.cos(half)]), pose[3:7])
            part = out[_ARM_ACTION * i : _ARM_ACTION * (i + 1)]
            part[:3], part[3:7] = pos, quat / np.linalg.norm(quat)
            part[7], part[8] = float(d[4] > 0.0), 0.0
        return out


class SB3PolicyAdapter:
    """SB3's ``predict`` for a keyframe policy (``reset(env)``, ``act(obs, info)``) acting in
    ``env``: a ``gymnasium.Env`` (``evaluate_policy`` wraps it in a ``DummyVecEnv`` of that same
    object) or a ``DummyVecEnv``."""

    def __init__(self, policy: Any, env: Any):
        envs = getattr(env, "envs", None)
        if envs is None and hasattr(env, "num_envs"):
            raise ValueError(
                "SB3PolicyAdapter needs in-process envs (a gymnasium.Env or a DummyVecEnv): the keyframe "
                "policies read the env's info (instruction, acting arm, TCP poses)"
            )
        self.envs = list(envs) if envs is not None else [env]
        # One shallow copy per env: a policy that binds its env at reset (the expert) keeps one
        # binding per env, while a trained policy's networks are shared, not copied.
        self.policies = [copy.copy(policy) for _ in self.envs]
        self._started = [False] * len(self.envs)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        n = len(self.envs)
        first = np.asarray(observation[next(iter(observation))])
        if first.shape[0] != n:
            raise ValueError(f"a batch of {first.shape[0]} observations for {n} env(s)")
        actions = []
        for i, env in enumerate(self.envs):
            policy = self.policies[i]
            if not self._started[i] or (episode_start is not None and bool(episode_start[i])):
                policy.reset(env)
                self._started[i] = True
            obs = {k: np.asarray(v)[i] for k, v in observation.items()}
            actions.append(np.asarray(policy.act(obs, env.unwrapped.current_info()), np.float32))
        return np.stack(actions), state
