"""`Motion`: a human joint-location sequence, the currency between the model and the retargeter.

Frame: metres, z-up, right-handed, +x forward (the figure faces +x at rest), floor at z = 0
when the source says where the floor is.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from humotion.errors import InputError
from humotion.motion.skeleton import Skeleton


@dataclass
class Motion:
    """A sequence of joint locations.

    Attributes:
        positions: (T, J, 3) float32 joint locations, metres, z-up, +x forward.
        fps: frames per second.
        skeleton: the J joints the columns refer to.
        action: optional action label (e.g. "bow", "walking").
        mask: (T, J) bool, True where the location is given (known); False where it is
            missing in the source or to be synthesized. Missing entries of ``positions`` hold 0.
        source: where it came from (a file path, "model", "keyframes", ...).
    """

    positions: np.ndarray
    fps: float
    skeleton: Skeleton
    action: str | None = None
    mask: np.ndarray | None = None
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float32)
        if self.positions.ndim != 3 or self.positions.shape[2] != 3:
            raise InputError(f"positions must be (T, J, 3), got {self.positions.shape}", path=self.source or None)
        if self.positions.shape[1] != self.skeleton.num_joints:
            raise InputError(
                f"positions has {self.positions.shape[1]} joints, skeleton has {self.skeleton.num_joints}",
                path=self.source or None,
            )
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InputError(f"fps must be positive, got {self.fps}", path=self.source or None, field="fps")
        self.fps = float(self.fps)
        if self.mask is None:
            self.mask = np.ones(self.positions.shape[:2], dtype=bool)
        else:
            self.mask = np.asarray(self.mask, dtype=bool)
            if self.mask.shape != self.positions.shape[:2]:
                raise InputError(
                    f"mask has shape {self.mask.shape}, expected {self.positions.shape[:2]}",
                    path=self.source or None,
                    field="mask",
                )
        bad = ~np.isfinite(self.positions).all(axis=-1) & self.mask
        if bad.any():
            t, j = np.argwhere(bad)[0]
            raise InputError(f"non-finite position at frame {t}", path=self.source or None, field=self.skeleton.names[j])

    @property
    def num_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def duration(self) -> float:
        """Seconds from the first to one frame past the last frame."""
        return self.num_frames / self.fps

    def joint(self, name: str) -> np.ndarray:
        """(T, 3) locations of joint ``name``."""
        return self.positions[:, self.skeleton.index(name)]

    def slice(self, start: int, stop: int) -> "Motion":
        return replace(self, positions=self.positions[start:stop].copy(), mask=self.mask[start:stop].copy())

    def copy(self) -> "Motion":
        return replace(self, positions=self.positions.copy(), mask=self.mask.copy(), meta=dict(self.meta))
