"""A kinematic tree of named joints: the shape every joint-location sequence refers to."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from humotion.errors import InputError


@dataclass(frozen=True)
class Skeleton:
    """Joint names, parent indices and rest offsets.

    Attributes:
        names: J joint names, unique.
        parents: (J,) int parent index of each joint, -1 for the root; a parent comes before
            its children.
        offsets: (J, 3) float32 rest offset of each joint from its parent, metres, z-up.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        names = tuple(self.names)
        parents = np.asarray(self.parents, dtype=np.int64)
        if len(set(names)) != len(names):
            dup = [n for n in names if names.count(n) > 1][0]
            raise InputError("duplicate joint name", field=dup)
        if parents.shape != (len(names),):
            raise InputError(f"parents has shape {parents.shape}, expected ({len(names)},)")
        for j, p in enumerate(parents):
            if p >= j or p < -1:
                raise InputError(f"parent index {p} must be -1 or come before joint {j}", field=names[j])
        offsets = np.zeros((len(names), 3), np.float32) if self.offsets is None else np.asarray(self.offsets, np.float32)
        if offsets.shape != (len(names), 3):
            raise InputError(f"offsets has shape {offsets.shape}, expected ({len(names)}, 3)")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint ``name``; InputError naming it when absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(f"unknown joint; known: {', '.join(self.names)}", field=name) from None

    def children(self, j: int) -> list[int]:
        return [k for k, p in enumerate(self.parents) if p == j]

    def bone_lengths(self, positions: np.ndarray) -> np.ndarray:
        """Per-frame bone lengths.

        Args:
            positions: (T, J, 3) joint locations.
        Returns:
            (T, J) distance of each joint to its parent (0 for the root).
        """
        p = np.asarray(positions)
        parent = np.where(self.parents < 0, np.arange(self.num_joints), self.parents)
        return np.linalg.norm(p - p[:, parent], axis=-1)

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Skeleton)
            and self.names == other.names
            and np.array_equal(self.parents, other.parents)
            and np.allclose(self.offsets, other.offsets)
        )

    def __hash__(self):
        return hash(self.names)
