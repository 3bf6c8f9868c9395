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
from scipy.ndimage import gaussian_filter1d

from humotion.errors import InputError, ModelError
from humotion.fileio import load_npz
from humotion.model import checkpoint as ckpt
from humotion.model.config import MAX_SMOOTHING_S, SMOOTHING_S, root_mode, with_defaults
from humotion.model.data import canonical_action, from_tensor, to_tensor
from humotion.model.features import anchor, fill_pelvis, from_features, to_features
from humotion.model.kinematics import set_bone_lengths
from humotion.model.networks import cvae_from_config
from humotion.model.proportions import BodyFit, window_lengths
from humotion.model.train import norm_from_dict
from humotion.motion.canonical import CANONICAL, to_canonical
from humotion.motion.motion import Motion

ASSETS = Path(__file__).resolve().parents[1] / "assets" / "model"
BUNDLED = ASSETS / "cvae.pt"
OVERLAP = 16  # frames a chunk shares with the previous one for inputs longer than a window


def interpolation_weights(mask: np.ndarray) -> np.ndarray:
    """Linear-interpolation operator of each joint's given frames.

    mask: (T, J) bool. Returns W (J, T, T) float32 with ``(W[j] @ v)[t]`` the value at frame t
    of the piecewise-linear curve through ``v`` at the frames where joint j is given (held
    before the first and after the last); all zeros for a joint never given.
    """
    T, J = mask.shape
    W = np.zeros((J, T, T), np.float32)
    t = np.arange(T)
    for j in range(J):
        g = np.flatnonzero(mask[:, j])
        if g.size == 0:
            continue
        i = np.searchsorted(g, t)
        right = g[np.minimum(i, g.size - 1)]
        left = g[np.maximum(np.minimum(i, g.size) - 1, 0)]
        left = np.where(t <= g[0], right, left)
        span = np.maximum(right - left, 1)
        w = np.where(right > left, (t - left) / span, 0.0)
        np.add.at(W[j], (t, left), 1.0 - w)
        np.add.at(W[j], (t, right), w)
    return W


def window_starts(T: int, window: int, overlap: int = OVERLAP) -> list[int]:
    """First frames of the windows a T-frame motion is synthesized in: as few as cover it with
    at least ``overlap`` frames shared by consecutive windows, spread evenly, the last ending at
    frame T. A window that ended short of the next key let the pelvis wander off (the G1's
    arms-up-down: 10 cm from where the keys hold it, then back), where one that reaches the
    key is a completion between two known frames."""
    if T <= window:
        return [0]
    n = int(np.ceil((T - overlap) / (window - overlap)))
    return [int(round(x)) for x in np.linspace(0, T - window, n)]


def blend_residuals(pred: np.ndarray, given: np.ndarray, mask: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Make synthesized windows meet their given locations continuously.

    The decoder reproduces the given frames only approximately, so pasting the given values
    back (M * X + (1 - M) * X_hat) would leave a jump at the edges of each gap. The residual
    ``given - pred`` at the given frames of each joint is interpolated linearly across the
    missing frames (held after the last / before the first given frame) and added.

    pred: (..., T, J, 3) (windows sharing one mask); given: (T, J, 3) or like pred;
    mask: (T, J) bool; weights: ``interpolation_weights(mask)`` where the caller has it already.
    Returns float32 like pred.
    """
    W = interpolation_weights(mask) if weights is None else weights
    T, J = mask.shape
    r = np.where(mask[..., None], given - pred, 0.0).astype(np.float32).reshape(-1, T, J, 3)
    fix = np.einsum("jts,nsjk->ntjk", W, r, optimize=True)
    return (pred + fix.reshape(pred.shape)).astype(np.float32, copy=False)


MAX_GUIDANCE = 20.0


def _number_in(value, lo: float, hi: float, what: str, field: str) -> float:
    """``value`` as a float in [lo, hi], else InputError: ``what`` must be <a number ...> in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not (
            np.isfinite(value) and lo <= value <= hi):
        raise InputError(f"{what} in [{lo:g}, {hi:g}], got {value!r}", field=field)
    return float(value)


def check_guidance(scale, field: str = "guidance") -> float:
    """``scale`` as a valid classifier-free guidance scale (0 to MAX_GUIDANCE), else InputError."""
    return _number_in(scale, 0.0, MAX_GUIDANCE, "guidance must be a number", field)


def check_smoothing(seconds, field: str = "smoothing") -> float:
    """``seconds`` as a valid ``MotionModel.smoothing`` (0 to MAX_SMOOTHING_S), else InputError."""
    return _number_in(seconds, 0.0, MAX_SMOOTHING_S, "smoothing must be a number of seconds", field)


def smooth_synthesized(pred: np.ndarray, given: np.ndarray, mask: np.ndarray, sigma: float,
                       weights: np.ndarray | None = None) -> np.ndarray:
    """Low-pass synthesized windows over time and make them meet their given locations again.

    pred: (..., T, J, 3) windows sharing one mask; given: (T, J, 3) or like pred; mask: (T, J)
    bool; sigma: Gaussian standard deviation in frames (<= 0: ``pred`` unchanged). Returns
    float32 like pred; the residual at the given entries is blended in as :func:`blend_residuals`
    does, so a gap still meets its edges continuously.
    """
    if sigma <= 0:
        return pred
    low = gaussian_filter1d(pred, sigma, axis=-3, mode="nearest")
    return blend_residuals(low, given, mask, weights)


class MotionModel:
    """A trained CVAE ready to sample.

    Attributes:
        fps: frame rate the model works at (25).
        window: frames per chunk (64).
        actions: the action labels it knows (empty list semantics: see ``uses_actions``).
        uses_actions: False for the model trained without labels.
        root_trajectory: whether the pelvis path is synthesized (else interpolated).
        smoothing: Gaussian sigma in seconds over the synthesized frames (``SMOOTHING_S``; 0 off).
    """

    def __init__(self, export: dict, path=None):
        if export.get("kind") != "cvae":
            raise ModelError(f"{path}: not a CVAE checkpoint (kind={export.get('kind')!r})")
        cfg = with_defaults(export["config"])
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
        bones = export.get("bone_lengths")
        # The training data's bone lengths: a partial on another body is fitted to them (BodyFit).
        self.bone_lengths = None if bones is None else np.asarray(bones, np.float64)
        self.fit_body = self.bone_lengths is not None
        # Synthesized bones laid at the window's lengths (kinematics.set_bone_lengths): the
        # network's bones stretch 2.7 % on the test split, some frames' wrists collapse onto the elbows.
        self.rigid = True
        self.smoothing = SMOOTHING_S

    # -- labels -------------------------------------------------------------------------
    @property
    def knows_no_label(self) -> bool:
        """Whether the model was trained with label dropout, so the all-zero code means
        "no label" (and classifier-free guidance has an unconditional branch to push from)."""
        return self.uses_actions and self.config["train"]["label_dropout"] > 0

    def label(self, action: str) -> str:
        """``action`` in the model's vocabulary: a model trained on merged synonyms takes
        either spelling (``walking`` is its ``walk``)."""
        return canonical_action(action, self.config["data"].get("merge_synonyms", False))

    def action_code(self, action: str | None) -> torch.Tensor | None:
        """(A,) one-hot code of ``action``; for None the no-label code (zeros) of a model
        trained with label dropout, else the uniform mixture; None without labels."""
        if not self.uses_actions:
            return None
        A = len(self.actions)
        if action is None:
            return torch.zeros(A) if self.knows_no_label else torch.full((A,), 1.0 / A)
        action = self.label(action)
        if action not in self.actions:
            raise ModelError(f"unknown action label {action!r}; known: {', '.join(self.actions)}")
        return torch.nn.functional.one_hot(torch.tensor(self.actions.index(action)), A).float()

    # -- core: a batch of windows --------------------------------------------------------
    @torch.no_grad()
    def complete_windows(self, positions: np.ndarray, mask: np.ndarray, codes: torch.Tensor | None,
                         generator: torch.Generator | None = None, temperature: float = 1.0,
                         guidance: float = 1.0) -> np.ndarray:
        """Fill B windows once each.

        Args:
            positions: (B, W, J, 3) world metres (missing entries ignored); mask: (B, W, J) bool.
            codes: (B, A) action codes or None; guidance: classifier-free guidance scale.
        Returns:
            (B, W, J, 3) float32 world locations; given entries equal the input bit for bit, the
            synthesized frames low-passed over time (``smoothing``, with ``blend``), the
            synthesized bones at the lengths the given entries give (``rigid``:
            :func:`~humotion.model.kinematics.set_bone_lengths`).
        """
        positions = np.where(mask[..., None], positions, 0.0).astype(np.float32)
        groups = _identical_groups(positions, mask)  # n draws from one input share the geometry
        B = positions.shape[0]
        frames = [None] * B
        feats = np.empty_like(positions)
        known = np.empty_like(mask)
        for rows in groups:
            b = rows[0]
            fr = anchor(positions[b], mask[b])
            f, k = to_features(positions[b], mask[b], fr, root=self.root_mode)
            for r in rows:
                frames[r] = fr
            feats[rows], known[rows] = f, k
        x, m = to_tensor(feats, known, self.norm)
        out = from_tensor(self.net.generate(x, m, codes, generator, raw=self.blend, temperature=temperature,
                                                guidance=guidance), self.norm)
        world = np.empty_like(positions)
        for rows in groups:
            b = rows[0]
            pelvis = None if self.root_trajectory else fill_pelvis(positions[b], mask[b])
            world[rows] = from_features(out[rows], frames[b], self.root_mode, pelvis)
            if self.blend:
                W = interpolation_weights(mask[b])
                world[rows] = blend_residuals(world[rows], positions[b], mask[b], W)
                world[rows] = smooth_synthesized(world[rows], positions[b], mask[b], self.smoothing * self.fps, W)
            if self.rigid:
                world[rows] = set_bone_lengths(world[rows], window_lengths(positions[b], mask[b], self.bone_lengths),
                                               mask[b])
        return np.where(mask[..., None], positions, world)

    # -- public API ---------------------------------------------------------------------
    def sample(self, partial: Motion, n: int = 1, action: str | None = None, seed: int | None = None,
               temperature: float = 1.0, guidance: float = 1.0) -> list[Motion]:
        """``n`` full motions that keep what ``partial`` gives.

        Args:
            partial: a Motion on the canonical skeleton (or one ``to_canonical`` maps), at the
                model's fps; ``partial.mask`` (T, 21) True where a location is given.
            n: number of samples (batched).
            action: an action label of ``self.actions``; None uses ``partial.action`` when the
                model knows it, else an even mixture of all labels. Ignored by a model
                trained without labels.
            seed: makes the draw repeatable.
            temperature: scale of the prior's spread: 1 draws as trained (the bundled model's
                draws differ little at 1; see MODEL_CARD.md).
            guidance: classifier-free guidance scale w: the decoder's output is
                D(z, none) + w (D(z, action) - D(z, none)); 1 is the plain conditional model,
                above 1 pushes the motion further towards ``action``. Meant for models trained
                with label dropout (``train.label_dropout``); costs a second decoder pass.

        A model that knows its training data's bone lengths (``bone_lengths`` in the
        checkpoint; ``fit_body``) samples the partial carried onto that body and carries the
        draws back onto the partial's own (:class:`~humotion.model.proportions.BodyFit`).
        Returns:
            n Motions (T, 21, 3) in the input's world frame, mask all True, ``meta["given"]``
            the input mask.
        """
        partial = self._check(partial, n)
        if not (np.isfinite(temperature) and temperature > 0):
            raise InputError(f"temperature must be a positive number, got {temperature}", field="temperature")
        check_guidance(guidance)
        if action is None and partial.action and self.label(partial.action) in self.actions:
            action = partial.action
        code = self.action_code(action)
        gen = torch.Generator()
        gen.manual_seed(int(seed) if seed is not None else int(torch.randint(0, 2**62, (1,)).item()))
        T, J = partial.mask.shape
        W = self.window
        fit = BodyFit.between(partial.positions, partial.mask, self.bone_lengths) if self.fit_body else None
        given = partial.positions if fit is None else fit.to_model(partial.positions, partial.mask)
        pos = np.repeat(given[None], n, axis=0)
        mask = np.repeat(partial.mask[None], n, axis=0)
        out = np.zeros((n, T, J, 3), np.float32)
        codes = None if code is None else code[None].expand(n, -1)
        done = 0  # frames synthesized so far
        for start in window_starts(T, W):
            stop = min(start + W, T)
            wp = np.zeros((n, W, J, 3), np.float32)
            wm = np.zeros((n, W, J), bool)
            wp[:, : stop - start] = pos[:, start:stop]
            wm[:, : stop - start] = mask[:, start:stop]
            if start > 0:  # condition on the overlap already synthesized
                wp[:, : done - start] = out[:, start:done]
                wm[:, : done - start] = True
            filled = self.complete_windows(wp, wm, codes, gen, temperature, guidance)
            out[:, start:stop] = filled[:, : stop - start]
            done = stop
        if fit is not None:
            out = blend_residuals(fit.to_user(out), partial.positions, partial.mask)
        out = np.where(partial.mask[None, :, :, None], partial.positions[None], out)
        label = self.label(action) if self.uses_actions and action else partial.action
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


def _identical_groups(positions: np.ndarray, mask: np.ndarray) -> list[list[int]]:
    """Indices of the batch grouped by identical (positions, mask) windows, in order."""
    groups: dict[bytes, list[int]] = {}
    for b in range(positions.shape[0]):
        groups.setdefault(positions[b].tobytes() + mask[b].tobytes(), []).append(b)
    return list(groups.values())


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
            z = load_npz(path)
            pos = z["positions"]
            fps = float(z["fps"]) if "fps" in z else 25.0
            mask = z["mask"] if "mask" in z else None
            action = str(z["action"]) if "action" in z and str(z["action"]) else None
        except (OSError, KeyError, ValueError) as e:
            raise InputError(f"not a motion .npz ({e})", path=path) from None
        if pos.ndim != 3 or pos.shape[1] != CANONICAL.num_joints:
            raise InputError(f"positions must be (T, {CANONICAL.num_joints}, 3), got {pos.shape}", path=path, field="positions")
        if mask is not None:
            pos = np.where(mask[..., None], pos, 0.0)
        return Motion(pos, fps, CANONICAL, action=action, mask=mask, source=str(path))
    from humotion.motion.io import load_motion

    return load_motion(path, canonical=True)
