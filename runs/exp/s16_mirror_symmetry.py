"""Is an expert's behaviour the mirror image of itself? Per role, each demo's keyframe positions
(the hand's achieved pose at its keyframes) in the task object's frame (the cabinet's, from the
demo's variation; otherwise the crop centre, the task object's mean point, unrotated), with the y axis flipped for
left-acting demos, so that a mirror-symmetric expert gives the same rows for both sides (up to the
scene's own variation: scale, position, yaw).

    python runs/exp/s16_mirror_symmetry.py data/open_drawer_10.h5
"""

from __future__ import annotations

import json
import re
import sys

import h5py
import numpy as np

ARMS = ("left", "right")


def main(path: str) -> None:
    f = h5py.File(path)
    rows: dict[tuple[str, str], list[np.ndarray]] = {}
    for name in sorted(f["data"], key=lambda s: int(s.split("_")[1])):
        d = f["data"][name]
        acting = d.attrs["acting_arm"]
        m = re.search(r"scale ([\d.]+), at \(([-\d.]+), ([-\d.]+)\), yaw ([-\d.]+) deg", d.attrs["variation"])
        if m is not None:
            scale, x, y, yaw = (float(v) for v in m.groups())
            th = np.pi + np.radians(yaw)  # the cabinet frame's yaw in the world (Cabinet::build)
        else:  # no cabinet: the crop centre, axes as the world's
            centre = json.loads(d.attrs["crop_centre"])
            scale, x, y, th = 1.0, centre[0], centre[1], 0.0
        rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])  # world -> cabinet
        for arm in ARMS:
            role = "acting" if arm == acting else "stabilizing"
            kfs = np.asarray(d["keyframes"][arm])
            p = np.asarray(d["frames"]["tcp_pose"])[kfs, ARMS.index(arm), :3]
            local = np.c_[(p[:, :2] - [x, y]) @ rot.T, p[:, 2]] / [scale, scale, 1.0]
            if acting == "left":
                local[:, 1] *= -1
            rows.setdefault((role, acting), []).append(local)
    for role in ("acting", "stabilizing"):
        print(f"{role} (the object's frame, x y z cm; left-acting demos mirrored):")
        for acting in ARMS:
            for r in rows[(role, acting)]:
                print(f"  {acting:5s}-acting: " + "  ".join(f"({a * 100:5.1f},{b * 100:5.1f},{c * 100:5.1f})" for a, b, c in r))


if __name__ == "__main__":
    main(sys.argv[1])
