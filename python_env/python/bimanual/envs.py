"""The gymnasium environments of the four bimanual tasks.

One class, :class:`BimanualEnv`, parameterised by the task; the Rust simulator does
the physics, planning and task logic, this file only adapts it to gymnasium.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bimanual import _native

ARMS: tuple[str, ...] = tuple(_native.ARMS)
#: task name -> gymnasium id, from the Rust core (the single source of truth).
TASKS: dict[str, str] = dict(_native.TASKS)
ENV_IDS: dict[str, str] = {env_id: task for task, env_id in TASKS.items()}
OBS_MODES: tuple[str, ...] = ("voxels", "voxels+rgbd", "state")
CAMERAS: tuple[str, ...] = tuple(_native.CAMERAS)
#: ``obs["low_dim"]`` entry by entry (Rust's ``env_core::observation::LOW_DIM_FIELDS``).
LOW_DIM_FIELDS: tuple[str, ...] = tuple(_native.LOW_DIM_FIELDS)
ACTION_DIM: int = int(_native.ACTION_DIM)
#: Keyword arguments ``gymnasium.make`` accepts for these envs.
VALID_KWARGS: tuple[str, ...] = (
    "task",
    "render_mode",
    "obs_mode",
    "attention_heads",
    "dinov2",
    "image_size",
    "voxel_size",
    "crop",
    "attention_input_size",
    "attention_precision",
    "attention_device",
    "jar_thread",
)
#: DINOv2 ViT-S/14 has six heads in its last block.
NUM_HEADS: int = 6

MAX_EPISODE_STEPS: int = _native.MAX_EPISODE_STEPS
#: Joint velocities are reported clipped to this (rad/s; the Panda's limits are 2.2-2.6).
MAX_JOINT_SPEED: float = 10.0


def low_dim_vector(gripper_open: Any, fingers: Any, time: float) -> np.ndarray:
    """``obs["low_dim"]`` in ``LOW_DIM_FIELDS`` order from per-arm (left first) gripper states,
    finger positions and the time feature, clipped to [-1, 1]; the env and the training data
    (``bimanual_policies.data``) both build it here."""
    values = {"time": float(time)}
    for a, arm in enumerate(ARMS):
        values[f"{arm}_gripper_open"] = float(gripper_open[a])
        for j, q in enumerate(fingers[a]):
            values[f"{arm}_finger_{j}"] = float(q)
    return np.clip(np.asarray([values[f] for f in LOW_DIM_FIELDS], dtype=np.float32), -1.0, 1.0)


def _action_space() -> spaces.Box:
    lo = np.array([*_native.WORKSPACE_MIN, -1, -1, -1, -1, 0, 0], dtype=np.float32)
    hi = np.array([*_native.WORKSPACE_MAX, 1, 1, 1, 1, 1, 1], dtype=np.float32)
    return spaces.Box(np.tile(lo, 2), np.tile(hi, 2), dtype=np.float32)


class BimanualEnv(gym.Env):
    """A bimanual Franka Panda task with the keyframe action interface of PerAct / VoxAct-B.

    Action (``Box(18,)``, float32, world frame), per arm, left arm first:
    ``[x, y, z, qx, qy, qz, qw, gripper_open, ignore_collisions]``. Each arm in turn
    (left, then right) moves its tool centre point to the pose, planning a collision-
    free path unless ``ignore_collisions > 0.5``, then opens (``gripper_open > 0.5``)
    or closes its gripper. Quaternions are normalised.

    Bad input: an action of the wrong shape, with NaN/inf, or with a zero quaternion
    raises ``ValueError`` and changes nothing. A target outside the workspace box (the
    action space bounds) is reported in ``info["invalid_action"]``, nothing moves, and
    the episode terminates as a failure; so does an unreachable pose or a failed plan
    (``info["failure"]`` says which arm and why). Episodes are truncated after
    ``MAX_EPISODE_STEPS`` (25) keyframes and terminate on success.

    Observation, ``obs_mode="voxels"`` (default): ``voxels`` float32 ``(10 + k, S, S, S)``,
    channels RGB (3, in [0, 1]), DINOv2 attention (k = ``len(attention_heads)``), mean world
    xyz (3), normalised grid position (3), occupancy (1), empty voxels all zero, over
    VoxAct-B's crop (a cube around the task object, fixed at reset; ``crop=False``: the fixed
    workspace cube), bounds in ``info["voxel_bounds"]``; and ``low_dim`` (7,): per arm gripper
    open and the two finger positions, then the episode time scaled to [-1, 1].
    ``"voxels+rgbd"`` adds the three cameras' ``rgb`` (3, H, W, 3) uint8, ``depth``
    (3, H, W) float32 metres (0 = no hit), ``segmentation`` (3, H, W) uint16 and ``points``
    (3, H, W, 3) float32 (organised world-frame point clouds). ``"state"``: ``low_dim`` and
    ``joint_positions``, ``joint_velocities``, ``tcp_poses`` (14,) each, no rendering.

    Perception kwargs: ``attention_heads`` (default ``(0,)``; ``()`` gives VoxAct-B's
    10-channel RGB-only grid and loads no model), ``dinov2`` (weights: a Hugging Face id,
    default ``facebook/dinov2-small``, a local directory or official ``.pth`` checkpoint, or
    the explicit ``"random-init"``), ``attention_input_size`` (224; the paper's 1036 is ~20x
    slower on a CPU), ``attention_precision`` (``"auto"``: bfloat16 on CPUs with native
    bfloat16, else float32; or ``"float32"`` / ``"bfloat16"``), ``attention_device`` (``"cpu"``,
    or ``"cuda"`` where PyTorch sees a GPU), ``image_size`` (128),
    ``voxel_size`` (50), ``crop`` (True).

    Scene kwarg: ``jar_thread`` (default False; open_jar only, ``ValueError`` for the other
    tasks): the lid is screwed on and comes free only after a 90 degree anti-clockwise
    turn (checked every physics step). The reference benchmark has no thread: its lid
    lifts straight off, which is the default here.

    Info: ``success`` is the reference benchmark's check (also the reward and what ends
    the episode); ``success_strict`` the stricter one (``docs/tasks.md``: the lid really
    unscrewed, the cabinet really held down, the item let go, the cube handed over).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        task: str = "open_jar",
        render_mode: str | None = None,
        obs_mode: str = "voxels",
        attention_heads: tuple[int, ...] | list[int] = (0,),
        dinov2: str = "facebook/dinov2-small",
        image_size: int = 128,
        voxel_size: int = 50,
        crop: bool = True,
        attention_input_size: int = 224,
        attention_precision: str = "auto",
        attention_device: str = "cpu",
        jar_thread: bool = False,
        **kwargs: Any,
    ):
        unknown = sorted(set(kwargs) - set(VALID_KWARGS))
        if unknown:
            raise TypeError(
                f"unknown keyword argument(s) {', '.join(unknown)} for BimanualEnv; "
                f"valid keyword arguments: {', '.join(VALID_KWARGS)}"
            )
        if task in ENV_IDS:
            task = ENV_IDS[task]
        if task not in TASKS:
            raise ValueError(f"unknown task '{task}'; valid tasks: {', '.join(TASKS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        if obs_mode not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {obs_mode!r}; valid: {', '.join(OBS_MODES)}")
        heads = tuple(int(h) for h in attention_heads)
        if len(set(heads)) != len(heads) or any(not 0 <= h < NUM_HEADS for h in heads):
            raise ValueError(f"attention_heads must be distinct ints in 0..{NUM_HEADS - 1}, got {heads}")
        max_image, max_voxel = int(_native.MAX_IMAGE_SIDE), int(_native.MAX_VOXEL_SIZE)
        if not isinstance(image_size, int) or not 8 <= image_size <= max_image:
            raise ValueError(f"image_size must be an int in [8, {max_image}], got {image_size!r}")
        if not isinstance(voxel_size, int) or not 1 <= voxel_size <= max_voxel:
            raise ValueError(f"voxel_size must be an int in [1, {max_voxel}], got {voxel_size!r}")
        # What __init__ was given, for pickling (the native Sim and the featuriser are rebuilt).
        self._init_kwargs = dict(
            task=task,
            render_mode=render_mode,
            obs_mode=obs_mode,
            attention_heads=heads,
            dinov2=dinov2,
            image_size=image_size,
            voxel_size=voxel_size,
            crop=crop,
            attention_input_size=attention_input_size,
            attention_precision=attention_precision,
            attention_device=attention_device,
            jar_thread=jar_thread,
        )
        self.task = task
        self.obs_mode = obs_mode
        self.render_mode = render_mode
        self.attention_heads = heads
        self.image_size = image_size
        self.voxel_size = voxel_size
        self.crop = bool(crop)
        if not isinstance(jar_thread, bool):
            raise ValueError(f"jar_thread must be a bool, got {jar_thread!r}")
        self.sim = _native.Sim(task, jar_thread=jar_thread)
        self.sim.set_image_size(image_size, image_size)
        self.featuriser = None
        if heads and obs_mode != "state":
            from bimanual.perception.attention import shared_featuriser

            self.featuriser = shared_featuriser(
                dinov2, heads, attention_input_size, attention_precision, device=attention_device
            )
        # The last render: done (kept in the simulator, for the voxeliser) and, when asked
        # for, copied out as arrays (attention, rgbd observations, env.render()).
        self._rendered = False
        self._images: dict[str, np.ndarray] | None = None
        self._attention: np.ndarray | None = None
        self._bounds: np.ndarray | None = None
        self.action_space = _action_space()
        self.observation_space = self._observation_space()
        self._last_report: dict[str, Any] | None = None

    # -- state ---------------------------------------------------------------------

    def get_state(self) -> bytes:
        """The whole simulation state as bytes (``Sim.get_state``); ``set_state`` restores it
        bit for bit, so the same actions then give the same episode."""
        return self.sim.get_state()

    def set_state(self, state: bytes) -> None:
        """Restores a state from ``get_state`` of an env of the same task (``ValueError``
        otherwise). The next observation is rendered from the restored state."""
        self.sim.set_state(state)
        self._images = None
        self._rendered = False
        self._attention = None
        self._last_report = None

    def __getstate__(self) -> dict[str, Any]:
        return {
            "kwargs": self._init_kwargs,
            "sim": self.sim.get_state(),
            "last_report": self._last_report,
            "np_random": self._np_random,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])
        self.sim.set_state(state["sim"])
        self._last_report = state["last_report"]
        self._np_random = state["np_random"]

    # -- gymnasium API -------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        acting = options.pop("acting_arm", None)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; valid: acting_arm")
        if acting is not None and acting not in ARMS:
            raise ValueError(f"acting_arm must be 'left' or 'right', got {acting!r}")
        # Without a seed, draw one from the env's generator (seeded by the last reset).
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**63))
        self.sim.reset(int(episode_seed), acting)
        self._last_report = None
        return self._obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (ACTION_DIM,):
            raise ValueError(
                f"action must have shape ({ACTION_DIM},) (per arm: x, y, z, qx, qy, qz, qw, "
                f"gripper_open, ignore_collisions; left arm first), got {a.shape}"
            )
        report = self.sim.step(np.ascontiguousarray(a))
        self._last_report = report
        success = self.sim.success
        terminated = success or report["failure"] is not None
        truncated = (not terminated) and self.sim.truncated
        return self._obs(), float(success), terminated, truncated, self._info()

    def current_info(self) -> dict[str, Any]:
        """The ``info`` of the current state (what the last ``reset`` / ``step`` returned)."""
        return self._info()

    def expert_action(self) -> np.ndarray | None:
        """The scripted expert's next action (18,) from the current state, or None when the
        expert has no further step (``env.unwrapped.expert_action()``)."""
        a = self.sim.expert_action()
        return None if a is None else np.asarray(a, dtype=np.float32)

    def render(self) -> np.ndarray | None:
        """The front camera's RGB image (H, W, 3) uint8 with ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        return self._render()["rgb"][0].copy()

    # -- perception ------------------------------------------------------------------

    def _ensure_rendered(self) -> None:
        if not self._rendered:
            self.sim.render()
            self._rendered = True

    def _render(self) -> dict[str, np.ndarray]:
        if self._images is None:
            self._ensure_rendered()
            self._images = self.sim.camera_images()
        return self._images

    def attention_maps(self) -> np.ndarray:
        """The attention maps of the current camera images, (3, k, H, W) float32 in [0, 1]."""
        if self._attention is None:
            if self.featuriser is None:
                size = self.image_size
                self._attention = np.zeros((3, 0, size, size), dtype=np.float32)
            else:
                self._attention = self.featuriser(self._render()["rgb"])
        return self._attention

    def _voxels(self) -> np.ndarray:
        self._ensure_rendered()
        attention = self.attention_maps() if self.featuriser is not None else None
        voxels, bounds = self.sim.voxelize(self.voxel_size, self.crop, attention)
        self._bounds = bounds
        return voxels

    def _observation_space(self) -> spaces.Dict:
        low_dim = spaces.Box(-1.0, 1.0, shape=(len(LOW_DIM_FIELDS),), dtype=np.float32)
        if self.obs_mode == "state":
            q_lo = np.tile(np.asarray(_native.JOINT_LOWER, dtype=np.float32), 2)
            q_hi = np.tile(np.asarray(_native.JOINT_UPPER, dtype=np.float32), 2)
            return spaces.Dict(
                {
                    "low_dim": low_dim,
                    # Joint limits, widened by the motors' tracking tolerance.
                    "joint_positions": spaces.Box(q_lo - 0.05, q_hi + 0.05, dtype=np.float32),
                    "joint_velocities": spaces.Box(
                        -MAX_JOINT_SPEED, MAX_JOINT_SPEED, shape=(14,), dtype=np.float32
                    ),
                    "tcp_poses": spaces.Box(-2.0, 2.0, shape=(14,), dtype=np.float32),
                }
            )
        s, n = self.voxel_size, self.image_size
        c = _native.voxel_channels(len(self.attention_heads))["total"]
        # Mean xyz can be anywhere in the grid's bounds; RGB, attention, positions in [0, 1].
        out = {
            "voxels": spaces.Box(-2.0, 2.0, shape=(c, s, s, s), dtype=np.float32),
            "low_dim": low_dim,
        }
        if self.obs_mode == "voxels+rgbd":
            out["rgb"] = spaces.Box(0, 255, shape=(3, n, n, 3), dtype=np.uint8)
            out["depth"] = spaces.Box(0.0, 20.0, shape=(3, n, n), dtype=np.float32)
            out["segmentation"] = spaces.Box(0, 65535, shape=(3, n, n), dtype=np.uint16)
            out["points"] = spaces.Box(-20.0, 20.0, shape=(3, n, n, 3), dtype=np.float32)
        return spaces.Dict(out)

    # -- helpers ---------------------------------------------------------------------

    @property
    def variation(self) -> str:
        """This episode's variation as the task drew it (colour, scale, placement)."""
        return self.sim.variation

    def base_pose(self, arm: str) -> np.ndarray:
        """World pose of the arm's base: (x, y, z, qx, qy, qz, qw)."""
        return self.sim.base_pose(arm)

    def _obs(self) -> dict[str, np.ndarray]:
        sim = self.sim
        self._images = None
        self._rendered = False
        self._attention = None
        low_dim = low_dim_vector(
            [sim.gripper_open(arm) for arm in ARMS],
            [sim.finger_positions(arm) for arm in ARMS],
            # PerAct's time feature: 1 at the first keyframe, -1 at the last.
            (1.0 - sim.episode_step / (MAX_EPISODE_STEPS - 1)) * 2.0 - 1.0,
        )

        def both(f):
            return np.concatenate([f(arm) for arm in ARMS]).astype(np.float32)

        if self.obs_mode != "state":
            obs = {"voxels": self._voxels(), "low_dim": low_dim}
            if self.obs_mode == "voxels+rgbd":
                images = self._render()
                for key in ("rgb", "depth", "segmentation", "points"):
                    obs[key] = images[key]
            return obs
        space = self.observation_space
        return {
            "low_dim": low_dim,
            "joint_positions": np.clip(
                both(sim.joint_positions),
                space["joint_positions"].low,
                space["joint_positions"].high,
            ),
            "joint_velocities": np.clip(both(sim.joint_velocities), -MAX_JOINT_SPEED, MAX_JOINT_SPEED),
            "tcp_poses": both(sim.tcp_pose),
        }

    def _info(self) -> dict[str, Any]:
        sim = self.sim
        info: dict[str, Any] = {
            "success": sim.success,
            "success_strict": sim.success_strict,
            "instruction": sim.instruction,
            "acting_arm": sim.acting_arm,
            "task": sim.task,
            "seed": sim.seed,
            "episode_step": sim.episode_step,
            "ee_pose": {arm: sim.tcp_pose(arm) for arm in ARMS},
            "joint_positions": {arm: sim.joint_positions(arm) for arm in ARMS},
            "held_objects": {arm: sim.held_object(arm) for arm in ARMS},
            "task_object": sim.task_object,
            "invalid_action": None,
            "failure": None,
        }
        if self._bounds is not None:
            info["voxel_bounds"] = self._bounds
        r = self._last_report
        if r is not None:
            info["invalid_action"] = r["invalid_action"]
            info["failure"] = r["failure"]
            info["outcome"] = {arm: r[arm]["outcome"] for arm in ARMS}
            info["move"] = {arm: r[arm] for arm in ARMS}
            info["physics_steps"] = r["physics_steps"]
        return info


def register_envs() -> None:
    """Registers the four ``Bimanual*-v0`` ids with gymnasium (idempotent)."""
    for task, env_id in TASKS.items():
        if env_id not in gym.envs.registry:
            gym.register(
                id=env_id,
                entry_point="bimanual.envs:BimanualEnv",
                kwargs={"task": task},
                # The env truncates at MAX_EPISODE_STEPS itself; declaring it lets wrappers that read
                # env.spec.max_episode_steps (TimeLimit, SB3's monitors) see the episode length.
                max_episode_steps=MAX_EPISODE_STEPS,
                disable_env_checker=False,
            )
