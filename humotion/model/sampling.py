"""Sampling API: a partial canonical Motion (+ an optional action label) -> N full Motions.

>>> model = load_model()                     # the bundled checkpoint
>>> samples = model.sample(partial, n=5, action="bow", seed=0)

``partial.mask`` (T, 21) marks the given joints/frames; any T works (shorter inputs are padded,
longer ones are synthesized in overlapping 64-frame chunks, each chunk conditioned on the
end of the previous one). Given locations are copied into the output unchanged (to the bit);
the rest, root trajectory included, is synthesized in the input's world frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from humotion.errors import InputError, ModelError
from humotion.model import checkpoint as ckpt
from humotion.model.config import root_mode
from humotion.model.data import from_tensor, to_tensor
from humotion.model.features import anchor, fill_pelvis, from_features, to_features
from humotion.model.networks import cvae_from_config
from humotion.model.train import norm_from_dict
from humotion.motion.canonical import CANONICAL, to_canonical
from humotion.motion.motion import Motion

ASSETS = Path(__file__).resolve().parents[1] / "assets" / "model"
BUNDLED = ASSETS / "cvae.pt"
OVERLAP = 16  # frames a chunk shares with the previous one for inputs longer than a window


def blend_residuals(pred: np.ndarray, given: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Make a synthesized window meet its given locations continuously.

    The decoder reproduces the given frames only approximately, so pasting the given values
    back (M * X + (1 - M) * X_hat) leaves a jump at the edges of each gap. The residual
    ``given - pred`` at the given frames of each joint is interpolated linearly across the
    missing frames (held after the last / before the first given frame) and added.

    pred, given: (T, J, 3); mask: (T, J) bool. Returns (T, J, 3) float32.
    """
    out = pred.astype(np.float32).copy()
    t = np.arange(pred.shape[0])
    for j in range(pred.shape[1]):
        g = np.flatnonzero(mask[:, j])
        if g.size == 0 or g.size == len(t):
            continue
        r = given[g, j].astype(np.float64) - pred[g, j]
        out[:, j] += np.stack([np.interp(t, g, r[:, k]) for k in range(3)], axis=1).astype(np.float32)
    return out


class MotionModel:
    """A trained CVAE ready to sample.

    Attributes:
        fps: frame rate the model works at (25).
        window: frames per chunk (64).
        actions: the action labels it knows (empty list semantics: see ``uses_actions``).
        uses_actions: False for the model trained without labels.
        root_trajectory: whether the pelvis path is synthesized (else interpolated).
    """

    def __init__(self, export: dict, path=None):
        if export.get("kind") != "cvae":
            raise ModelError(f"{path}: not a CVAE checkpoint (kind={export.get('kind')!r})")
        cfg = export["config"]
        self.path = path
        self.config = cfg
        self.actions: list[str] = list(export["actions"])
        self.uses_actions = bool(cfg["model"]["actions"])
        self.root_mode = root_mode(cfg)
        self.root_trajectory = self.root_mode != "none"
        self.fps = float(cfg["data"]["fps"])
        self.window = int(cfg["data"]["window"])
        self.norm = norm_from_dict(export["normalizer"])
        self.net = cvae_from_config(cfg["model"], len(self.actions))
        state = export["state"]
        if "gen" in state:  # a training checkpoint (last.pt): take the generator
            state = state["gen"]
        missing, unexpected = self.net.load_state_dict(state, strict=False)
        if unexpected or any(not k.startswith("encoder_b.") for k in missing):
            raise ModelError(f"{path}: checkpoint does not match its config ({(unexpected or missing)[0]})")
        self.net.eval()
        self.blend = True  # residual blending at gap edges (see blend_residuals)

    # -- labels -------------------------------------------------------------------------
    def action_code(self, action: str | None) -> torch.Tensor | None:
        """(A,) one-hot code of ``action``; the uniform mixture for None; None without labels."""
        if not self.uses_actions:
            return None
        A = len(self.actions)
        if action is None:
            return torch.full((A,), 1.0 / A)
        if action not in self.actions:
            raise ModelError(f"unknown action label {action!r}; known: {', '.join(self.actions)}")
        return torch.nn.functional.one_hot(torch.tensor(self.actions.index(action)), A).float()

    # -- core: a batch of windows --------------------------------------------------------
    @torch.no_grad()
    def complete_windows(self, positions: np.ndarray, mask: np.ndarray, codes: torch.Tensor | None,
                         generator: torch.Generator | None = None) -> np.ndarray:
        """Fill B windows once each.

        Args:
            positions: (B, W, J, 3) world metres (missing entries ignored); mask: (B, W, J) bool.
            codes: (B, A) action codes or None.
        Returns:
            (B, W, J, 3) float32 world locations; given entries equal the input bit for bit.
        """
        B = positions.shape[0]
        frames, feats, known = [], [], []
        for b in range(B):
            fr = anchor(positions[b], mask[b])
            f, k = to_features(positions[b], mask[b], fr, root=self.root_mode)
            frames.append(fr); feats.append(f); known.append(k)
        x, m = to_tensor(np.stack(feats), np.stack(known), self.norm)
        out = from_tensor(self.net.generate(x, m, codes, generator, raw=self.blend), self.norm)
        world = np.empty_like(positions, dtype=np.float32)
        for b in range(B):
            pelvis = None if self.root_trajectory else fill_pelvis(positions[b], mask[b])
            world[b] = from_features(out[b], frames[b], self.root_mode, pelvis)
            if self.blend:
                world[b] = blend_residuals(world[b], positions[b], mask[b])
        return np.where(mask[..., None], positions.astype(np.float32), world)

    # -- public API ---------------------------------------------------------------------
    def sample(self, partial: Motion, n: int = 1, action: str | None = None, seed: int | None = None) -> list[Motion]:
        """``n`` full motions that keep what ``partial`` gives.

        Args:
            partial: a Motion on the canonical skeleton (or one ``to_canonical`` maps), at the
                model's fps; ``partial.mask`` (T, 21) True where a location is given.
            n: number of samples (batched).
            action: an action label of ``self.actions``; None uses ``partial.action`` when the
                model knows it, else an even mixture of all labels. Ignored by a model
                trained without labels.
            seed: makes the draw repeatable.
        Returns:
            n Motions (T, 21, 3) in the input's world frame, mask all True, ``meta["given"]``
            the input mask.
        """
        partial = self._check(partial, n)
        if action is None and partial.action in self.actions:
            action = partial.action
        code = self.action_code(action)
        gen = torch.Generator()
        gen.manual_seed(int(seed) if seed is not None else int(torch.randint(0, 2**62, (1,)).item()))
        T, J = partial.mask.shape
        W = self.window
        pos = np.repeat(partial.positions[None], n, axis=0)
        mask = np.repeat(partial.mask[None], n, axis=0)
        out = np.zeros((n, T, J, 3), np.float32)
        codes = None if code is None else code[None].expand(n, -1)
        start = 0
        while True:
            stop = min(start + W, T)
            wp = np.zeros((n, W, J, 3), np.float32)
            wm = np.zeros((n, W, J), bool)
            wp[:, : stop - start] = pos[:, start:stop]
            wm[:, : stop - start] = mask[:, start:stop]
            if start > 0:  # condition on the overlap already synthesized
                wp[:, :OVERLAP] = out[:, start:start + OVERLAP]
                wm[:, :OVERLAP] = True
            filled = self.complete_windows(wp, wm, codes, gen)
            out[:, start:stop] = filled[:, : stop - start]
            if stop >= T:
                break
            start = stop - OVERLAP
        out = np.where(partial.mask[None, :, :, None], partial.positions[None], out)
        label = action if self.uses_actions else partial.action
        return [Motion(out[i], self.fps, CANONICAL, action=label, source="model",
                       meta={"given": partial.mask.copy(), "checkpoint": str(self.path)}) for i in range(n)]

    def _check(self, partial: Motion, n: int) -> Motion:
        if not isinstance(partial, Motion):
            raise ModelError(f"partial must be a Motion, got {type(partial).__name__}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ModelError(f"n must be a positive integer, got {n!r}")
        if partial.skeleton != CANONICAL:
            try:
                partial = to_canonical(partial)
            except InputError as e:
                raise ModelError(f"partial motion is not on the canonical skeleton and cannot be mapped: {e}") from None
        T = partial.positions.shape[0]
        mask = np.asarray(partial.mask)
        if mask.shape != (T, CANONICAL.num_joints):
            raise ModelError(f"mask has shape {mask.shape}, expected (T, J) = ({T}, {CANONICAL.num_joints})")
        if abs(partial.fps - self.fps) > 1e-6:
            raise ModelError(f"partial motion is at {partial.fps:g} fps, the model works at {self.fps:g} fps; "
                             "resample it first (humotion.motion.preprocess.resample)")
        if T < 1:
            raise ModelError("partial motion has no frames")
        return partial


def load_model(path=None) -> MotionModel:
    """Load a CVAE checkpoint (None: the bundled ``humotion/assets/model/cvae.pt``)."""
    path = Path(path) if path is not None else BUNDLED
    if not path.is_file():
        hint = " (the bundled model is missing: train one with `humotion train --config humotion/model/configs/cvae.yaml`)" if path == BUNDLED else ""
        raise ModelError(f"{path}: model checkpoint not found{hint}")
    return MotionModel(ckpt.load(path), path)


def read_partial(path) -> Motion:
    """A partial motion from an ``.npz`` (positions (T,J,3), optional mask (T,J), fps, action)
    or any file ``humotion.motion.io.load_motion`` reads."""
    path = Path(path)
    if path.suffix == ".npz":
        try:
            z = np.load(path, allow_pickle=False)
            pos = z["positions"]
            fps = float(z["fps"]) if "fps" in z.files else 25.0
            mask = z["mask"] if "mask" in z.files else None
            action = str(z["action"]) if "action" in z.files and str(z["action"]) else None
        except (OSError, KeyError, ValueError) as e:
            raise InputError(f"not a motion .npz ({e})", path=path) from None
        if pos.ndim != 3 or pos.shape[1] != CANONICAL.num_joints:
            raise InputError(f"positions must be (T, {CANONICAL.num_joints}, 3), got {pos.shape}", path=path, field="positions")
        if mask is not None:
            pos = np.where(mask[..., None], pos, 0.0)
        return Motion(pos, fps, CANONICAL, action=action, mask=mask, source=str(path))
    from humotion.motion.io import load_motion

    return load_motion(path, canonical=True)
