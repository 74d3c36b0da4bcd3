"""Stable-Baselines3 around the env: check_env with the wrappers, a PPO smoke run on the state and
the voxel observation, and evaluate_policy driving the keyframe policies through SB3's predict."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("bimanual_policies")
sb3 = pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from bimanual import _native  # noqa: E402
from bimanual_policies.evaluate import ExpertPolicy  # noqa: E402
from bimanual_policies.sb3 import SB3PolicyAdapter, TCPDeltaAction, VoxelExtractor  # noqa: E402


def _env(obs_mode: str = "voxels", **kw) -> gym.Env:
    return gym.make("BimanualOpenDrawer-v0", obs_mode=obs_mode, attention_heads=(), voxel_size=16, **kw)


@pytest.mark.parametrize("obs_mode", ["state", "voxels"])
def test_check_env_passes_with_the_normalised_action(obs_mode):
    env = TCPDeltaAction(_env(obs_mode))
    assert env.action_space.shape == (10,) and env.action_space.low.min() == -1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SB3 notes the voxel grid's "unconventional shape"
        check_env(env, warn=True, skip_render_check=True)
    env.close()


def test_the_normalised_action_moves_each_tcp_by_a_bounded_delta():
    env = TCPDeltaAction(_env("state"), max_translation=0.04, max_yaw_deg=10.0)
    env.reset(seed=2)
    sim = env.unwrapped.sim
    before = {arm: np.asarray(sim.tcp_pose(arm)) for arm in ("left", "right")}
    a = env.action(np.array([1, -1, 0.5, 1, 1, 0, 0, 0, 0, -1], np.float32))
    left, right = a[:9], a[9:]
    assert np.allclose(left[:3], before["left"][:3] + [0.04, -0.04, 0.02], atol=1e-6)
    assert np.allclose(right[:3], before["right"][:3], atol=1e-6)
    angle = np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(left[3:7], before["left"][3:7]))))))
    assert abs(angle - 10.0) < 1e-3 and left[7] == 1.0 and right[7] == 0.0 and left[8] == right[8] == 0.0
    far = env.action(np.full(10, 1.0, np.float32) * 1e6)  # clipped to [-1, 1], then to the workspace
    assert np.all(far[:3] <= np.asarray(_native.WORKSPACE_MAX) + 1e-6)
    with pytest.raises(ValueError, match="shape"):
        env.action(np.zeros(18, np.float32))
    env.close()


@pytest.mark.parametrize("obs_mode", ["state", "voxels"])
def test_ppo_smoke_run(obs_mode):
    env = TCPDeltaAction(_env(obs_mode))
    kwargs = {"features_extractor_class": VoxelExtractor} if obs_mode == "voxels" else {}
    model = sb3.PPO(
        "MultiInputPolicy",
        env,
        n_steps=64,
        batch_size=32,
        n_epochs=1,
        seed=0,
        policy_kwargs=kwargs,
        device="cpu",
    )
    model.learn(total_timesteps=128)
    assert model.num_timesteps >= 128
    if obs_mode == "voxels":
        assert isinstance(model.policy.features_extractor, VoxelExtractor)
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (10,)
    env.close()


def test_evaluate_policy_runs_the_expert_through_sb3_predict_and_gets_its_success():
    env = _env("state")
    env.reset(seed=123)  # later unseeded resets draw their seeds from this: a fixed set of episodes
    n = 3
    rewards, lengths = evaluate_policy(
        SB3PolicyAdapter(ExpertPolicy(), env), env, n_eval_episodes=n, return_episode_rewards=True, warn=False
    )
    assert rewards == [1.0] * n  # reward 1 on the success step, and the expert succeeds
    assert all(0 < k <= 25 for k in lengths)
    # The same through an explicit DummyVecEnv of two envs.
    vec = DummyVecEnv([lambda: _env("state"), lambda: _env("state")])
    vec.seed(7)
    mean, _ = evaluate_policy(SB3PolicyAdapter(ExpertPolicy(), vec), vec, n_eval_episodes=4, warn=False)
    assert mean == 1.0
    with pytest.raises(ValueError, match="in-process"):

        class Remote:
            num_envs = 2

        SB3PolicyAdapter(ExpertPolicy(), Remote())
