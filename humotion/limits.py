"""Every size limit humotion puts on its input, in one place.

A hostile or broken file must end in a one-line error, not in a runaway allocation, a hang
or a plan that silently drops what was asked. Readers check these before they read (file
sizes, the sizes a zip directory declares, the frame count a header states) and loaders check
rates, durations and frame counts before anything is allocated from them. The README's
keyframe reference lists them.
"""

from __future__ import annotations

import math

from humotion.errors import InputError

MiB = 1 << 20

# -- file sizes (bytes) ------------------------------------------------------------------
MAX_YAML_BYTES = 8 * MiB  # keyframe files, robot / training configs, servo maps
MAX_MOTION_FILE_BYTES = 1024 * MiB  # BVH and CMU text (a 90-minute BVH is about 200 MB)
MAX_NPZ_BYTES = 1024 * MiB  # an .npz, counted as the uncompressed sizes its zip directory states
MAX_CHECKPOINT_BYTES = 1024 * MiB  # a model or training checkpoint
MAX_YAML_DEPTH = 64  # nested mappings / lists in one YAML document
MAX_YAML_NODES = 1_000_000  # nodes of one YAML document, aliases expanded
OUT_MIN_FREE_BYTES = 16 * MiB  # free space an output folder needs before a run starts

# -- motion ------------------------------------------------------------------------------
FPS_RANGE = (1.0, 1000.0)  # frames per second of any motion, plan or keyframe file
MAX_FRAMES = 1_000_000  # frames of any motion (90 minutes at 120 fps is 648,000)
KEYFRAME_DURATION_S = (0.1, 600.0)  # the duration a keyframe file may ask for
MAX_PLAN_DURATION_S = 3600.0  # a plan or robot motion to play or stream (repair may slow a plan 4x)
MAX_BVH_VALUE = 1.0e6  # |OFFSET| and |channel value| in BVH file units or degrees
MAX_BVH_JOINTS = 512  # joints of one BVH hierarchy (a mocap skeleton with fingers has about 70)


def check_fps(fps: float, *, path=None, line: int | None = None, field: str | None = "fps") -> float:
    """``fps`` as a float when it lies in FPS_RANGE; InputError naming where otherwise."""
    lo, hi = FPS_RANGE
    if not (math.isfinite(fps) and lo <= fps <= hi):
        raise InputError(f"frame rate {fps:g} fps is outside the supported {lo:g}..{hi:g} fps",
                         path=path, line=line, field=field)
    return float(fps)


def check_frames(frames: int, *, path=None, line: int | None = None, field: str | None = "frames") -> int:
    """``frames`` when it is at most MAX_FRAMES; InputError naming where otherwise."""
    if frames > MAX_FRAMES:
        raise InputError(f"{frames} frames is more than the {MAX_FRAMES} humotion reads", path=path, line=line,
                         field=field)
    return int(frames)


def check_plan_duration(seconds: float, *, path=None, field: str | None = "duration") -> float:
    """``seconds`` when a plan that long may be played or streamed; InputError otherwise."""
    if not (math.isfinite(seconds) and seconds <= MAX_PLAN_DURATION_S):
        raise InputError(f"a {seconds:g} s motion is longer than the {MAX_PLAN_DURATION_S:g} s a plan may last",
                         path=path, field=field)
    return float(seconds)
