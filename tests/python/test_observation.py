"""The voxel observation: spaces for every number of heads, the Rust voxeliser against a
NumPy scatter-mean on the env's own points, crop bounds, cameras, missing weights."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bimanual  # noqa: F401
from bimanual.perception.attention import DinoWeightsNotFoundError


def numpy_voxelize(points, rgb, att, lo, hi, size):
    """Reference scatter-mean with the documented channel order and empty-voxel zeros."""
    k = att.shape[1]
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    p = points.astype(np.float64)
    inside = np.all((p >= lo) & (p < hi), axis=1)
    p, rgb, att = p[inside], rgb[inside], att[inside]
    idx = np.minimum(np.floor((p - lo) * (size / (hi - lo))).astype(int), size - 1)
    flat = (idx[:, 0] * size + idx[:, 1]) * size + idx[:, 2]
    count = np.bincount(flat, minlength=size**3).astype(np.float64)
    out = np.zeros((10 + k, size**3))
    feats = np.concatenate([rgb, att, p], axis=1)
    for c in range(3 + k + 3):
        out[c] = np.bincount(flat, weights=feats[:, c], minlength=size**3)
    occ = count > 0
    out[: 6 + k, occ] /= count[occ]
    grid = np.stack(np.meshgrid(*[np.arange(size)] * 3, indexing="ij"), 0).reshape(3, -1) / size
    out[6 + k : 9 + k] = grid * occ
    out[9 + k] = occ
    return out.reshape(10 + k, size, size, size)


@pytest.mark.parametrize("heads", [(), (0,), (0, 2, 4), (1, 2, 3, 4, 5)])
def test_observation_matches_its_space_for_0_1_3_5_heads(heads):
    env = gym.make("BimanualPutItemInDrawer-v0", dinov2="random-init", attention_heads=heads, voxel_size=32)
    obs, info = env.reset(seed=3)
    assert obs["voxels"].shape == (10 + len(heads), 32, 32, 32)
    assert env.observation_space.contains(obs)
    occupancy = obs["voxels"][-1]
    assert 0 < occupancy.sum() < occupancy.size
    assert np.all(obs["voxels"][:, occupancy == 0] == 0)  # empty voxels zero everywhere
    if heads:
        att = obs["voxels"][3 : 3 + len(heads)]
        assert att.min() >= 0.0 and att.max() <= 1.0 and att.max() > 0.0
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)


def test_rust_voxels_match_numpy_on_the_envs_points():
    env = gym.make("BimanualOpenJar-v0", attention_heads=(), voxel_size=40).unwrapped
    env.reset(seed=0)
    sim = env.sim
    images = sim.render_cameras()
    clouds = sim.point_clouds()
    rng = np.random.default_rng(0)
    n, h, w = images["depth"].shape
    att_maps = rng.random((n, 2, h, w), dtype=np.float32)
    voxels, bounds = sim.voxelize(40, False, att_maps)
    points = np.concatenate([c["points"] for c in clouds])
    rgb = np.concatenate([c["rgb"] for c in clouds])
    att = np.concatenate([att_maps[i].reshape(2, -1)[:, c["pixel"]].T for i, c in enumerate(clouds)])
    ref = numpy_voxelize(points, rgb, att, bounds[0], bounds[1], 40)
    np.testing.assert_allclose(voxels, ref, rtol=1e-5, atol=1e-6)


def test_crop_follows_the_task_object_and_crop_false_is_the_workspace():
    env = gym.make("BimanualOpenJar-v0", attention_heads=(), crop=False)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["voxel_bounds"], [[-0.1, -0.5, -0.1], [0.9, 0.5, 0.9]], atol=1e-6)
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=())
    _, info = env.reset(seed=0)
    lo, hi = info["voxel_bounds"]
    np.testing.assert_allclose(hi - lo, 0.8, atol=1e-5)  # 0.4 m half-width
    jar = gym.make("BimanualOpenJar-v0", attention_heads=())
    _, info = jar.reset(seed=0)
    np.testing.assert_allclose(np.diff(info["voxel_bounds"], axis=0), 0.6, atol=1e-5)
    # The crop is fixed for the episode.
    _, _, _, _, info2 = jar.step(jar.action_space.sample())
    np.testing.assert_array_equal(info["voxel_bounds"], info2["voxel_bounds"])


def test_rgbd_mode_adds_cameras():
    env = gym.make("BimanualHandOverItem-v0", attention_heads=(), obs_mode="voxels+rgbd", image_size=64)
    obs, _ = env.reset(seed=0)
    assert obs["rgb"].shape == (3, 64, 64, 3) and obs["depth"].shape == (3, 64, 64)
    hit = obs["depth"] > 0
    # Organised point clouds: a world point exactly where the depth image has a hit.
    assert np.all(np.any(obs["points"] != 0, axis=-1) == hit)
    names = env.unwrapped.sim.segment_names()
    assert names[:4] == ["background", "table", "left_arm", "right_arm"]
    seen = set(np.unique(obs["segmentation"][0]).tolist())
    assert {1, 2, 3} <= seen  # the front camera sees the table and both arms


def test_missing_weights_fail_at_make_with_instructions(tmp_path):
    with pytest.raises(DinoWeightsNotFoundError, match="random-init"):
        gym.make("BimanualOpenJar-v0", dinov2=str(tmp_path / "dinov2_vits14_pretrain.pth"))


def test_state_mode_renders_nothing_and_loads_no_model():
    env = gym.make("BimanualOpenJar-v0", obs_mode="state").unwrapped
    assert env.featuriser is None
    obs, info = env.reset(seed=0)
    assert "voxels" not in obs and "voxel_bounds" not in info


def test_auto_precision_follows_the_cpu(monkeypatch):
    from bimanual.perception import attention

    monkeypatch.setattr(attention, "native_bf16_supported", lambda: False)
    assert attention.resolve_precision("auto") == "float32"
    monkeypatch.setattr(attention, "native_bf16_supported", lambda: True)
    assert attention.resolve_precision("auto") == "bfloat16"
    assert attention.resolve_precision("float32") == "float32"
    with pytest.raises(ValueError, match="precision"):
        attention.resolve_precision("fp8")


def test_a_step_invalidates_the_render():
    """A stale image can never reach the voxeliser: after a step, voxelize needs a new render."""
    from bimanual import _native

    sim = _native.Sim("open_drawer")
    sim.reset(3, None)
    sim.render_cameras()
    sim.voxelize(16, True)
    sim.step_physics(1)
    with pytest.raises(ValueError, match="render_cameras"):
        sim.voxelize(16, True)
    sim.render_cameras()
    sim.voxelize(16, True)


def test_render_keeps_the_images_in_the_simulator_and_camera_images_copies_them_out():
    """``render()`` (what the env's voxel observation uses) renders what ``render_cameras()``
    returns; ``camera_images()`` copies the last render out, and only while it is current."""
    from bimanual import _native

    sim = _native.Sim("put_item_in_drawer")
    sim.reset(5, None)
    with pytest.raises(ValueError, match="render"):
        sim.camera_images()
    state = sim.get_state()
    expected = sim.render_cameras()
    grid = sim.voxelize(16, True)[0]
    sim.step_physics(1)
    sim.set_state(state)  # back where the images were taken
    sim.render()
    np.testing.assert_array_equal(sim.voxelize(16, True)[0], grid)
    got = sim.camera_images()
    assert sorted(got) == sorted(expected)
    for key, value in expected.items():
        np.testing.assert_array_equal(np.asarray(got[key]), np.asarray(value), err_msg=key)
    sim.step_physics(1)
    with pytest.raises(ValueError, match="render"):
        sim.camera_images()
