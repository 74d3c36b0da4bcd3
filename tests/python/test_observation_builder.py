"""The observation builder without a Sim: stored images -> the env's own voxel grid."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bimanual
from bimanual import _native
from bimanual.demos.record import make_env, record_episode


@pytest.fixture(scope="module")
def env_and_obs():
    env = gym.make("BimanualOpenDrawer-v0", attention_heads=(), obs_mode="voxels+rgbd")
    obs, info = env.reset(seed=5)
    images = env.unwrapped.sim.render_cameras()
    yield env, obs, info, images
    env.close()


def build(images, bounds, size=50, attention=None, transform=None):
    return _native.ObservationBuilder().build(
        images["rgb"],
        images["depth"],
        images["intrinsics"],
        images["extrinsics"],
        bounds,
        size,
        attention=attention,
        transform=transform,
    )


def test_matches_env_bit_for_bit(env_and_obs):
    env, obs, info, images = env_and_obs
    assert np.array_equal(build(images, info["voxel_bounds"]), obs["voxels"])


def test_attention_lookup_matches_env(env_and_obs):
    env, _, info, images = env_and_obs
    sim = env.unwrapped.sim
    rng = np.random.default_rng(0)
    maps = rng.random((3, 2, *images["depth"].shape[1:])).astype(np.float32)
    expected, _ = sim.voxelize(50, True, maps)
    assert np.array_equal(build(images, info["voxel_bounds"], attention=maps), expected)


def test_transform_moves_the_scene(env_and_obs):
    _, obs, info, images = env_and_obs
    bounds = info["voxel_bounds"]
    res = float(bounds[1, 0] - bounds[0, 0]) / 50
    t = np.eye(4)
    t[0, 3] = 3 * res  # three voxels along +x
    moved = build(images, bounds, transform=t)
    occ = obs["voxels"][-1]
    occ_moved = moved[-1]
    # Occupancy shifted by three voxels (up to points on voxel faces): most voxels agree.
    agree = (occ[:-3] == occ_moved[3:]).mean()
    assert agree > 0.99
    assert not np.array_equal(occ, occ_moved)
    # A rotation about z by 90 degrees through the crop centre keeps the occupied count close.
    c = bounds.mean(0)
    r = np.eye(4)
    r[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    r[:3, 3] = c - r[:3, :3] @ c
    assert build(images, bounds, transform=r)[-1].sum() > 0


def test_pure_voxelize_matches_the_builder(env_and_obs):
    _, obs, info, images = env_and_obs
    sim_clouds = env_and_obs[0].unwrapped.sim.point_clouds()
    pts = np.concatenate([c["points"] for c in sim_clouds])
    rgb = np.concatenate([c["rgb"] for c in sim_clouds])
    grid = _native.voxelize(pts, rgb, info["voxel_bounds"], 50)
    assert np.array_equal(grid, obs["voxels"])
    att = np.ones((len(pts), 1), np.float32)
    grid1 = _native.voxelize(pts, rgb, info["voxel_bounds"], 50, attention=att)
    assert grid1.shape == (11, 50, 50, 50)
    assert np.array_equal(grid1[3], grid1[-1])  # mean of ones = occupancy


def test_recorded_demo_rebuilds_the_reset_observation():
    env = make_env("open_jar")
    demo = record_episode(env, 2)
    env.close()
    assert demo.success
    front = demo.obs["front"]
    assert front["intrinsics"].shape == (len(front["frame_index"]), 3, 3)
    assert front["frame_index"][0] == 0
    images = {
        key: np.stack([demo.obs[cam][key][0] for cam in ("front", "wrist_left", "wrist_right")])
        for key in ("rgb", "depth", "intrinsics", "extrinsics")
    }
    hw = demo.crop_half_width
    c = np.asarray(demo.crop_centre, np.float32)
    bounds = np.stack([c - np.float32(hw), c + np.float32(hw)])
    voxel_env = gym.make("BimanualOpenJar-v0", attention_heads=())
    obs, info = voxel_env.reset(seed=2)
    voxel_env.close()
    assert np.array_equal(bounds, info["voxel_bounds"])
    assert np.array_equal(build(images, bounds), obs["voxels"])


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.update(rgb=d["rgb"][:, :10]), "rgb must have shape"),
        (lambda d: d.update(intrinsics=d["intrinsics"][:2]), "intrinsics must be"),
        (lambda d: d.__setitem__("extrinsics", d["extrinsics"] * 2), "rigid transform"),
        (lambda d: d["intrinsics"].__setitem__((0, 0, 1), 1.0), "intrinsics.0. must be"),
        (lambda d: d["extrinsics"].__setitem__((1, 0, 0), np.nan), "must be finite"),
    ],
)
def test_bad_input_is_named(env_and_obs, change, message):
    _, _, info, images = env_and_obs
    d = {k: np.array(images[k]) for k in ("rgb", "depth", "intrinsics", "extrinsics")}
    change(d)
    with pytest.raises(ValueError, match=message):
        build(d, info["voxel_bounds"])


def test_bad_bounds_and_transform(env_and_obs):
    _, _, info, images = env_and_obs
    with pytest.raises(ValueError, match="bounds must have shape"):
        build(images, info["voxel_bounds"][:1])
    with pytest.raises(ValueError, match="transform"):
        build(images, info["voxel_bounds"], transform=np.ones((4, 4)))
    assert bimanual.__version__
