"""The gymnasium environments: registration, spaces, check_env, info, bad input,
determinism."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bimanual
from bimanual.envs import ENV_IDS

TOP_DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def hold_action(info: dict, **overrides: np.ndarray) -> np.ndarray:
    """An action that keeps both arms where they are (grippers open)."""
    parts = []
    for arm in ("left", "right"):
        pose = overrides.get(arm, info["ee_pose"][arm])
        parts.append(np.r_[pose, 1.0, 0.0])
    return np.concatenate(parts).astype(np.float32)


STATE = {"obs_mode": "state"}


@pytest.fixture
def env():
    e = gym.make("BimanualOpenJar-v0", **STATE)
    yield e
    e.close()


def test_four_ids_are_registered():
    assert sorted(ENV_IDS) == sorted(
        [
            "BimanualOpenJar-v0",
            "BimanualOpenDrawer-v0",
            "BimanualPutItemInDrawer-v0",
            "BimanualHandOverItem-v0",
        ]
    )
    for env_id in ENV_IDS:
        assert env_id in gym.envs.registry


def test_make_with_module_prefix_needs_no_import():
    code = (
        "import gymnasium as gym, sys\n"
        "assert 'bimanual' not in sys.modules\n"
        "env = gym.make('bimanual:BimanualHandOverItem-v0', attention_heads=())\n"
        "obs, info = env.reset(seed=1)\n"
        "print(info['acting_arm'])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "right"


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes(env_id):
    # The spaces do not depend on DINOv2's input size; its forward passes (16 observations of 3
    # cameras) were nearly all of check_env's time, so only open_jar checks the default 224 px.
    size = {} if env_id == "BimanualOpenJar-v0" else {"attention_input_size": 112}
    env = gym.make(env_id, dinov2="random-init", **size)
    if size:
        default = gym.make(env_id, dinov2="random-init")
        assert env.unwrapped.observation_space == default.unwrapped.observation_space
        default.close()
    check_env(env.unwrapped)
    env.close()


def test_check_env_passes_in_state_mode():
    check_env(gym.make("BimanualOpenJar-v0", **STATE).unwrapped)


def test_spaces_and_info(env):
    assert env.action_space.shape == (18,)
    assert env.action_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for key in ("success", "success_strict", "instruction", "acting_arm", "ee_pose", "joint_positions"):
        assert key in info
    assert info["success"] is False and info["success_strict"] is False
    assert info["acting_arm"] == "left"
    assert "left hand" in info["instruction"] and "right hand" in info["instruction"]
    for arm in ("left", "right"):
        assert info["ee_pose"][arm].shape == (7,)
        assert info["joint_positions"][arm].shape == (7,)
        base = env.unwrapped.base_pose(arm)
        assert base.shape == (7,)
    assert env.unwrapped.base_pose("left")[1] > 0 > env.unwrapped.base_pose("right")[1]


def test_acting_arm_option_and_seed_alternation(env):
    assert env.reset(seed=2)[1]["acting_arm"] == "left"
    assert env.reset(seed=3)[1]["acting_arm"] == "right"
    assert env.reset(seed=3, options={"acting_arm": "left"})[1]["acting_arm"] == "left"
    with pytest.raises(ValueError, match="acting_arm"):
        env.reset(seed=0, options={"acting_arm": "middle"})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"speed": 2})


def test_keyframe_move_reaches_target(env):
    obs, info = env.reset(seed=0)
    target = np.r_[0.45, 0.2, 0.2, TOP_DOWN]
    obs, reward, terminated, truncated, info = env.step(hold_action(info, left=target))
    assert info["outcome"]["left"] == "reached"
    assert info["outcome"]["right"] == "already_there"
    got = info["ee_pose"]["left"]
    assert np.linalg.norm(got[:3] - target[:3]) < 0.005
    angle = 2 * np.arccos(min(1.0, abs(float(np.dot(got[3:], target[3:])))))
    assert np.degrees(angle) < 2.0
    assert not terminated and not truncated


def test_gripper_closes_and_reports_in_low_dim(env):
    obs, info = env.reset(seed=0)
    assert obs["low_dim"][0] == 1.0 and obs["low_dim"][3] == 1.0
    action = hold_action(info)
    action[7] = 0.0  # close the left gripper
    obs, *_ = env.step(action)
    assert obs["low_dim"][0] == 0.0
    assert obs["low_dim"][1] < 0.005 and obs["low_dim"][2] < 0.005
    assert obs["low_dim"][4] > 0.035  # right fingers still open
    assert obs["low_dim"][6] < 1.0  # time moved on


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(17, dtype=np.float32), r"shape \(18,\)"),
        (np.zeros((2, 9), dtype=np.float32), r"shape \(18,\)"),
        (np.full(18, np.nan, dtype=np.float32), "must be finite"),
    ],
)
def test_malformed_actions_raise_and_leave_env_usable(env, action, message):
    obs, info = env.reset(seed=0)
    before = env.unwrapped.sim.state_vector()
    with pytest.raises(ValueError, match=message):
        env.step(action)
    np.testing.assert_array_equal(before, env.unwrapped.sim.state_vector())
    env.step(hold_action(info))


def test_zero_quaternion_raises_and_near_unit_is_normalised(env):
    obs, info = env.reset(seed=0)
    bad = hold_action(info)
    bad[3:7] = 0.0
    with pytest.raises(ValueError, match="quaternion has norm"):
        env.step(bad)
    scaled = hold_action(info, left=np.r_[0.45, 0.2, 0.2, TOP_DOWN * 1.02])
    obs, reward, terminated, truncated, info = env.step(scaled)
    assert info["outcome"]["left"] == "reached"


def test_target_outside_workspace_is_reported_and_ends_the_episode(env):
    obs, info = env.reset(seed=0)
    action = hold_action(info, left=np.r_[2.0, 0.0, 0.3, TOP_DOWN])
    obs, reward, terminated, truncated, info = env.step(action)
    assert "outside the workspace" in info["invalid_action"]
    assert terminated and reward == 0.0
    obs, info = env.reset(seed=0)  # usable afterwards
    env.step(hold_action(info))


def test_unreachable_pose_is_an_outcome_not_a_crash(env):
    obs, info = env.reset(seed=0)
    action = hold_action(info, left=np.r_[1.0, -0.75, 0.05, TOP_DOWN])
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["outcome"]["left"] == "unreachable"
    assert terminated
    assert "left arm unreachable" in info["failure"]


def test_episode_truncates_after_25_keyframes(env):
    obs, info = env.reset(seed=0)
    for k in range(25):
        obs, reward, terminated, truncated, info = env.step(hold_action(info))
        assert not terminated
        assert truncated == (k == 24)


def test_unknown_kwargs_and_tasks_fail_at_make():
    with pytest.raises(
        TypeError, match="valid keyword arguments: task, render_mode, obs_mode, attention_heads"
    ):
        gym.make("BimanualOpenJar-v0", voxel_sise=50)
    with pytest.raises(ValueError, match="valid tasks"):
        bimanual.BimanualEnv(task="open_door")
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make("BimanualOpenJar-v0", obs_mode="pixels")
    with pytest.raises(ValueError, match="render_mode"):
        bimanual.BimanualEnv(render_mode="human", **STATE)
    with pytest.raises(ValueError, match="attention_heads"):
        bimanual.BimanualEnv(attention_heads=(6,))
    with pytest.raises(ValueError, match="attention_heads"):
        bimanual.BimanualEnv(attention_heads=(1, 1))
    with pytest.raises(ValueError, match="voxel_size"):
        bimanual.BimanualEnv(attention_heads=(), voxel_size=0)


def test_jar_thread_is_an_explicit_open_jar_kwarg_off_by_default():
    assert gym.make("BimanualOpenJar-v0", **STATE).unwrapped.sim.jar_thread is False
    threaded = gym.make("BimanualOpenJar-v0", jar_thread=True, **STATE).unwrapped
    assert threaded.sim.jar_thread is True
    threaded.reset(seed=0)
    assert threaded.sim.jar_thread is True, "kept across resets"
    with pytest.raises(ValueError, match="jar_thread applies to open_jar only"):
        gym.make("BimanualOpenDrawer-v0", jar_thread=True, **STATE)
    with pytest.raises(ValueError, match="jar_thread must be a bool"):
        gym.make("BimanualOpenJar-v0", jar_thread="yes", **STATE)


@pytest.mark.parametrize("jar_thread", [False, True])
def test_the_jar_expert_succeeds_through_the_env_with_and_without_the_thread(jar_thread):
    env = gym.make("BimanualOpenJar-v0", jar_thread=jar_thread, **STATE)
    sim = env.unwrapped.sim
    _, info = env.reset(seed=3)
    terminated = truncated = False
    while not (terminated or truncated):
        action = sim.expert_action()
        assert action is not None, "the expert ran out of keyframes before success"
        _, reward, terminated, truncated, info = env.step(action)
    assert info["failure"] is None
    assert reward == 1.0 and info["success"] and info["success_strict"]
    assert info["held_objects"][info["acting_arm"]] == "lid"


def test_same_seed_same_episode_bit_for_bit():
    def run():
        env = gym.make("BimanualOpenDrawer-v0", **STATE)
        obs, info = env.reset(seed=7)
        for target in ([0.4, 0.15, 0.2], [0.5, 0.25, 0.3]):
            obs, *_ = env.step(hold_action(info, left=np.r_[target, TOP_DOWN]))
        return obs, env.unwrapped.sim.state_vector()

    (obs_a, state_a), (obs_b, state_b) = run(), run()
    np.testing.assert_array_equal(state_a, state_b)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])


def test_render_rgb_array_is_the_front_camera():
    env = gym.make("BimanualOpenJar-v0", render_mode="rgb_array", attention_heads=(), image_size=96)
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (96, 96, 3)
    assert img.std() > 10  # table, arms and background differ


def test_spec_declares_the_episode_length_and_the_env_exposes_the_expert():
    env = gym.make("BimanualHandOverItem-v0", obs_mode="state")
    assert env.spec.max_episode_steps == bimanual.envs.MAX_EPISODE_STEPS == 25
    obs, info = env.reset(seed=4)
    steps, truncated, terminated = 0, False, False
    while not (terminated or truncated):
        a = env.unwrapped.expert_action()
        assert a is not None and a.shape == (18,) and a.dtype == np.float32
        obs, r, terminated, truncated, info = env.step(a)
        steps += 1
    assert info["success"] and terminated and steps <= 25
    env.close()


def test_attention_device_is_chosen_and_checked():
    import torch

    env = bimanual.BimanualEnv(
        attention_heads=(0,), dinov2="random-init", attention_device="cpu", voxel_size=8
    )
    assert env.featuriser.device == torch.device("cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            bimanual.BimanualEnv(attention_heads=(0,), dinov2="random-init", attention_device="cuda")


def test_variation_is_reported_and_stored():
    from bimanual.demos.record import make_env, record_episode

    for env_id in ENV_IDS:
        env = gym.make(env_id, obs_mode="state")
        env.reset(seed=5)
        a = env.unwrapped.variation
        env.reset(seed=6)
        b = env.unwrapped.variation
        env.reset(seed=5)
        assert a and a == env.unwrapped.variation and a != b, (env_id, a, b)
        env.close()
    env = make_env("hand_over_item")
    demo = record_episode(env, 7, images=False)
    env.reset(seed=7)
    assert demo.variation == env.unwrapped.variation and demo.variation.startswith("cube ")
    env.close()
