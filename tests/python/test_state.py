"""State snapshots: get_state / set_state restore the simulation bit for bit (in the middle of a
grasp, after 500 physics steps), so the env pickles and deep-copies, and the copies go on with
the same episode."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from bimanual import _native


def _held(sim) -> bool:
    return any(sim.held_object(arm) for arm in ("left", "right"))


def _to_first_grasp(env) -> None:
    env.reset(seed=11)
    u = env.unwrapped
    while not _held(u.sim):
        a = u.expert_action()
        assert a is not None, "the expert grasps something"
        env.step(a)


def _same_obs(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in a)


def test_set_state_mid_grasp_gives_the_same_rest_of_the_episode():
    env = gym.make("BimanualHandOverItem-v0", attention_heads=(), voxel_size=20)
    _to_first_grasp(env)
    u = env.unwrapped
    state = u.get_state()
    before = u.sim.state_vector()
    actions, runs = [], []
    for _ in range(2):
        a = u.expert_action()
        actions.append(a)
        runs.append(env.step(a))
    u.set_state(state)
    assert np.array_equal(u.sim.state_vector(), before)
    for a, (obs, r, term, trunc, info) in zip(actions, runs, strict=True):
        obs2, r2, term2, trunc2, info2 = env.step(a)
        assert _same_obs(obs, obs2) and (r, term, trunc) == (r2, term2, trunc2)
        assert (
            info["move"] == info2["move"]
            and info["ee_pose"]["left"].tolist() == info2["ee_pose"]["left"].tolist()
        )
    env.close()


def test_the_sim_pickles_after_500_physics_steps():
    sim = _native.Sim("open_jar")
    sim.reset(4, None)
    a = sim.expert_action()
    sim.step(a)
    sim.step_physics(500)
    clone = pickle.loads(pickle.dumps(sim))
    assert np.array_equal(clone.state_vector(), sim.state_vector())
    assert clone.get_state() == sim.get_state() and clone.episode_step == sim.episode_step
    a1, a2 = sim.expert_action(), clone.expert_action()
    assert np.array_equal(a1, a2)
    assert str(sim.step(a1)) == str(clone.step(a2))
    assert np.array_equal(clone.state_vector(), sim.state_vector())


def test_the_env_pickles_and_deep_copies():
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=(), voxel_size=20)
    env.reset(seed=2)
    env.step(env.unwrapped.expert_action())
    for make in (copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))):
        clone = make(env)
        a = env.unwrapped.expert_action()
        b = clone.unwrapped.expert_action()
        assert np.array_equal(a, b)
        out1, out2 = env.step(a), clone.step(b)
        assert _same_obs(out1[0], out2[0]) and out1[1:4] == out2[1:4]
        clone.close()
    env.close()


def test_bad_states_are_refused():
    sim = _native.Sim("open_drawer")
    with pytest.raises(ValueError, match="not a simulator state"):
        sim.set_state(b"nonsense")
    jar = _native.Sim("open_jar")
    with pytest.raises(ValueError, match="open_jar"):
        sim.set_state(jar.get_state())
