"""Type stubs of the Rust extension ``bimanual._native`` (python_env/src/lib.rs)."""

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Sim",
    "ObservationBuilder",
    "voxelize",
    "VOXEL_BASE_CHANNELS",
    "fk",
    "ik",
    "IKError",
    "ACTION_DIM",
    "ARM_ACTION_DIM",
    "MAX_EPISODE_STEPS",
    "WORKSPACE_MIN",
    "WORKSPACE_MAX",
    "PHYSICS_DT",
    "HOME_Q",
    "JOINT_LOWER",
    "JOINT_UPPER",
    "FINGER_MAX",
    "TASKS",
    "ARMS",
    "CAMERAS",
    "MAX_IMAGE_SIDE",
    "MAX_VOXEL_SIZE",
    "DEFAULT_VOXEL_SIZE",
    "LOW_DIM_FIELDS",
    "FRAME_FIELDS",
    "CROP_HALF_WIDTH",
    "voxel_channels",
    "__version__",
]
__version__: str
ACTION_DIM: int
ARM_ACTION_DIM: int
MAX_EPISODE_STEPS: int
WORKSPACE_MIN: list[float]
WORKSPACE_MAX: list[float]
PHYSICS_DT: float
HOME_Q: list[float]
JOINT_LOWER: list[float]
JOINT_UPPER: list[float]
FINGER_MAX: float
TASKS: list[tuple[str, str]]
ARMS: list[str]
CAMERAS: list[str]
LOW_DIM_FIELDS: list[str]
FRAME_FIELDS: list[tuple[str, str, list[int]]]
CROP_HALF_WIDTH: dict[str, float]
MAX_IMAGE_SIDE: int
MAX_VOXEL_SIZE: int
DEFAULT_VOXEL_SIZE: int

VOXEL_BASE_CHANNELS: int

def voxel_channels(k: int) -> dict[str, int]: ...

class IKError(ValueError): ...

def voxelize(
    points: NDArray[np.float32],
    rgb: NDArray[np.float32],
    bounds: NDArray[np.float32],
    size: int,
    attention: NDArray[np.float32] | None = None,
) -> NDArray[np.float32]: ...

@final
class ObservationBuilder:
    """Stored camera images -> the env's voxel grid (same back-projection, attention lookup
    and voxeliser as ``Sim.voxelize``); ``transform`` (4, 4) moves the points first."""

    def __init__(self) -> None: ...
    def build(
        self,
        rgb: NDArray[np.uint8],
        depth: NDArray[np.float32],
        intrinsics: NDArray[np.float64],
        extrinsics: NDArray[np.float64],
        bounds: NDArray[np.float32],
        size: int,
        attention: NDArray[np.float32] | None = None,
        transform: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float32]: ...

def fk(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def ik(
    position: NDArray[np.float64],
    quaternion: NDArray[np.float64],
    q_seed: NDArray[np.float64],
    *,
    seed: int = 0,
) -> NDArray[np.float64]: ...

@final
class Sim:
    def __new__(cls, task: str, *, jar_thread: bool = False) -> Sim: ...
    def reset(self, seed: int, acting_arm: str | None = None) -> None: ...
    def step(self, action: NDArray[np.float64]) -> dict[str, Any]: ...
    def step_physics(self, n: int) -> None: ...
    def set_record_every(self, n: int) -> None: ...
    def set_capture_frames(self, ordinals: list[int]) -> None: ...
    def take_captures(self) -> dict[str, NDArray[Any]]: ...
    def crop(self) -> tuple[NDArray[np.float32], float]: ...
    def take_frames(self) -> dict[str, NDArray[Any]]: ...
    def current_frame(self) -> dict[str, NDArray[Any]]: ...
    def expert_action(self) -> NDArray[np.float64] | None: ...
    def set_image_size(self, width: int, height: int) -> None: ...
    def render_cameras(self) -> dict[str, Any]: ...
    def point_clouds(self) -> list[dict[str, NDArray[Any]]]: ...
    def voxelize(
        self, size: int, crop: bool, attention: NDArray[np.float32] | None = None
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]: ...
    def segment_names(self) -> list[str]: ...
    def joint_positions(self, arm: str) -> NDArray[np.float64]: ...
    def joint_velocities(self, arm: str) -> NDArray[np.float64]: ...
    def finger_positions(self, arm: str) -> NDArray[np.float64]: ...
    def gripper_open(self, arm: str) -> bool: ...
    def tcp_pose(self, arm: str) -> NDArray[np.float64]: ...
    def base_pose(self, arm: str) -> NDArray[np.float64]: ...
    def link_positions(self, arm: str) -> NDArray[np.float64]: ...
    def object_poses(self) -> dict[str, NDArray[np.float64]]: ...
    def held_object(self, arm: str) -> str | None: ...
    def max_slip(self, arm: str) -> float: ...
    def state_vector(self) -> NDArray[np.float64]: ...
    @property
    def task(self) -> str: ...
    @property
    def task_object(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def acting_arm(self) -> str: ...
    @property
    def instruction(self) -> str: ...
    @property
    def success(self) -> bool: ...
    @property
    def success_strict(self) -> bool: ...
    @property
    def jar_thread(self) -> bool: ...
    @property
    def episode_step(self) -> int: ...
    @property
    def truncated(self) -> bool: ...
    @property
    def time(self) -> float: ...
    @property
    def physics_steps(self) -> int: ...
