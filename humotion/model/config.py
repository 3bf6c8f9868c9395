"""Training configuration: a small YAML file, validated on load against :data:`DEFAULTS`.

Every key is optional; a missing key takes its default, an unknown key or a value of the
wrong type or range is a :class:`~humotion.errors.ConfigError` naming the file and the field
(``model.channels``). ``kind`` selects what is trained: ``cvae`` (the synthesis model) or
``classifier`` (the ST-GCN action classifier, for the loss or for evaluation).
"""

from __future__ import annotations

import copy
from pathlib import Path


from humotion.errors import ConfigError
from humotion.yamlfile import load_yaml

# Sampling temperature of `sample` and `plan`. The model bundled until session 15 had a
# collapsed latent and was drawn at 3; the v2-recipe model's latent is alive (APD 73 mm of 50
# prediction draws, MODEL_CARD), so its prior is drawn as trained. Pass 3 to an old-recipe checkpoint.
SAMPLING_TEMPERATURE = 1.0
# Gaussian sigma (seconds) of the low-pass over synthesized frames (``MotionModel.smoothing``).
# The decoder's frames jitter (8.6 mm/frame^2 against the data's 6.0); 0.06 s (1.5 frames at
# 25 fps) was chosen on 400 *train* windows among 0.04-0.12 s (docs/model.md).
SMOOTHING_S = 0.06
MAX_SMOOTHING_S = 0.5  # beyond this a gesture's own motion (a 2 Hz wave) is smoothed away

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

DEFAULTS: dict = {
    "kind": "cvae",
    "seed": 0,
    "device": "cpu",  # cpu | cuda | auto
    "data": {
        "root": None,  # default: ../shared/data
        "datasets": ["cmu", "bandai1", "bandai2"],
        "fps": 25.0,
        "window": 64,
        "stride": 16,
        "min_frames": 24,  # shorter clips are dropped; clips shorter than a window are padded by holding the last pose
        "max_clips_per_action": None,  # for tiny test runs
        "cache": None,  # folder for the preprocessed windows (.npz)
        "pack": None,  # a data pack (humotion.model.datapack) read instead of the clips under root
        # issue 12 (all off by default, so older configs mean what they meant):
        "merge_synonyms": False,  # one vocabulary: walking -> walk, running -> run (data.SYNONYMS)
        "speeds": [1.0],  # speed augmentation: each clip is also windowed played this many times faster
        "holdout_styles": [],  # Bandai 1 styles left out of training: the style-disjoint test split
    },
    "model": {
        "channels": 64,
        "latent_channels": 16,
        "levels": 3,
        "heads": 4,
        "embed_dim": 32,
        "actions": True,  # False: the model without action labels (no AAM / classifier / label conditioning)
        "cross_attention": True,
        "root_trajectory": True,
        "root_representation": "velocity",  # velocity | position (pelvis slot; see humotion.model.features)
        "disc_channels": 64,
        "classifier_channels": 16,
        "concat_condition": True,  # decoder input = z and encoder-A features (False: z only; X_i by cross-attention)
        "residual": False,  # decoder output is a correction to the linear interpolation of the given entries
        "residual_root": "linear",  # linear | constant: root velocities bridged by a constant (a straight pelvis path)
    },
    "loss": {
        "lambda_kl": 20.0,
        "lambda_ad": 1.0,
        "lambda_m": 20.0,
        "lambda_c": 1.0,
        "mu": 0.5,  # Eq. (2) trade-off between the reconstructive and generative likelihood terms
        "sigma_min": 0.1,  # sigma(m) = sigma_min + (1 - sigma_min) * missing ratio
        "reduction": "entry",  # entry: per-entry means (as trained before); sample: per-sample sums (an ELBO)
        "beta_schedule": "constant",  # constant | linear (0 -> 1 over beta_steps) | cyclical (period beta_steps)
        "beta_steps": 10000,
        "free_bits": 0.0,  # nats per latent channel (summed over the latent frames) below which KL is not pushed
        "lambda_bone": 0.0,  # bone lengths of the composited output against the window's own
        "lambda_floor": 0.0,  # feet below the floor (metres)
        "recon_missing_only": False,  # the reconstructive L1 on the missing entries only (visible ones need no z)
        "lambda_relabel": None,  # weight of the relabelled windows' -log CL[requested] (None: lambda_c)
        "lambda_prior": 0.0,  # KL(stop-grad q || p) fitting the prior to the posterior, not under the beta schedule
    },
    "train": {
        "batch_size": 32,
        "lr": 1e-4,
        "betas": [0.5, 0.999],
        "max_steps": 100000,
        "max_minutes": None,  # stop after this wall time (checkpoint written)
        "checkpoint_every": 200,
        "log_every": 10,
        "out_dir": "runs/cvae",
        "classifier": None,  # CVAE: checkpoint of the pre-trained loss classifier
        "threads": 1,
        "balance": 0.5,  # class-balanced sampling: weight = count ** -balance
        "progress": True,
        "amp": True,  # mixed precision (bfloat16 autocast) when training on CUDA
        "label_dropout": 0.0,  # share of windows trained without a label (for classifier-free guidance)
        "relabel": 0.0,  # share of windows whose generative path is asked for another label
        "relabel_max_given": 1.0,  # only windows with at most this share of their entries given are relabelled
        "short_prefix": 0.0,  # share of prediction masks with 0-5 given frames
        "mirror": 0.0,  # share of windows mirrored left/right (labels swapped)
        "bone_scale": 0.0,  # windows scaled by a factor in [1 - bone_scale, 1 + bone_scale]
    },
}

_CHOICES = {"kind": ("cvae", "classifier"), "device": ("cpu", "cuda", "auto"),
            "model.root_representation": ("velocity", "position"), "loss.reduction": ("entry", "sample"),
            "loss.beta_schedule": ("constant", "linear", "cyclical"),
            "model.residual_root": ("linear", "constant")}
_SHARES = ("train.label_dropout", "train.relabel", "train.relabel_max_given", "train.short_prefix", "train.mirror")
_NON_NEGATIVE = ("loss.free_bits", "loss.lambda_bone", "loss.lambda_floor", "loss.lambda_prior")
_POSITIVE = {
    "data.fps", "data.window", "data.stride", "model.channels", "model.latent_channels", "model.heads",
    "model.embed_dim", "model.disc_channels", "model.classifier_channels", "train.batch_size", "train.lr",
    "train.max_steps", "train.checkpoint_every", "train.log_every", "train.threads", "loss.beta_steps",
}


def _check(value, default, name: str, path):
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise ConfigError(f"must be a mapping, got {type(value).__name__}", path=path, field=name)
        out = {}
        for key in value:
            if key not in default:
                raise ConfigError(f"unknown key; known: {', '.join(default)}", path=path, field=f"{name}.{key}" if name else key)
        for key, d in default.items():
            sub = f"{name}.{key}" if name else key
            out[key] = _check(value[key], d, sub, path) if key in value else copy.deepcopy(d)
        return out
    if value is None or default is None:
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"must be true or false, got {value!r}", path=path, field=name)
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"must be a number, got {value!r}", path=path, field=name)
        if isinstance(default, int) and not isinstance(default, bool) and not float(value).is_integer():
            raise ConfigError(f"must be an integer, got {value!r}", path=path, field=name)
        value = type(default)(value)
        if name in _POSITIVE and value <= 0:
            raise ConfigError(f"must be positive, got {value!r}", path=path, field=name)
        return value
    if isinstance(default, list):
        if not isinstance(value, list):
            raise ConfigError(f"must be a list, got {value!r}", path=path, field=name)
        return list(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"must be a string, got {value!r}", path=path, field=name)
        if name in _CHOICES and value not in _CHOICES[name]:
            raise ConfigError(f"must be one of {', '.join(_CHOICES[name])}, got {value!r}", path=path, field=name)
        return value
    return value


def validate(raw: dict | None, path=None) -> dict:
    """Merge ``raw`` over the defaults and check every field. Returns a new dict."""
    cfg = _check(raw or {}, DEFAULTS, "", path)
    if not 0.0 <= cfg["loss"]["mu"] <= 1.0:
        raise ConfigError("must lie in [0, 1]", path=path, field="loss.mu")
    if not 0.0 < cfg["loss"]["sigma_min"] <= 1.0:
        raise ConfigError("must lie in (0, 1]", path=path, field="loss.sigma_min")
    if cfg["data"]["window"] % (2 ** cfg["model"]["levels"]):
        raise ConfigError(f"window must be divisible by 2**levels = {2 ** cfg['model']['levels']}", path=path, field="data.window")
    if cfg["model"]["channels"] % cfg["model"]["heads"]:
        raise ConfigError("channels must be divisible by heads", path=path, field="model.channels")
    unknown = set(cfg["data"]["datasets"]) - {"cmu", "bandai1", "bandai2"}
    if unknown:
        raise ConfigError(f"unknown dataset {sorted(unknown)[0]!r}; known: cmu, bandai1, bandai2", path=path, field="data.datasets")
    if len(cfg["train"]["betas"]) != 2:
        raise ConfigError("must be two numbers", path=path, field="train.betas")
    if cfg["train"]["max_minutes"] is not None and cfg["train"]["max_minutes"] <= 0:
        raise ConfigError("must be positive", path=path, field="train.max_minutes")
    for name in _SHARES:
        section, key = name.split(".")
        if not 0.0 <= cfg[section][key] <= 1.0:
            raise ConfigError("must lie in [0, 1]", path=path, field=name)
    for name in _NON_NEGATIVE:
        section, key = name.split(".")
        if cfg[section][key] < 0:
            raise ConfigError("must not be negative", path=path, field=name)
    w = cfg["loss"]["lambda_relabel"]
    if w is not None and (isinstance(w, bool) or not isinstance(w, (int, float)) or w < 0):
        raise ConfigError(f"must be a non-negative number or null, got {w!r}", path=path, field="loss.lambda_relabel")
    if not 0.0 <= cfg["train"]["bone_scale"] < 0.5:
        raise ConfigError("must lie in [0, 0.5)", path=path, field="train.bone_scale")
    speeds = cfg["data"]["speeds"]
    if not speeds or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.5 <= v <= 2.0 for v in speeds):
        raise ConfigError("must be a non-empty list of numbers in [0.5, 2]", path=path, field="data.speeds")
    if any(not isinstance(v, str) for v in cfg["data"]["holdout_styles"]):
        raise ConfigError("must be a list of style names", path=path, field="data.holdout_styles")
    for name in ("root", "cache", "pack"):
        v = cfg["data"][name]
        if v is not None and (not isinstance(v, str) or not v):
            raise ConfigError(f"must be a path or null, got {v!r}", path=path, field=f"data.{name}")
    return cfg


def load_config(path) -> dict:
    """Read and validate a YAML training config."""
    path = Path(path)
    raw = load_yaml(path)
    if raw is not None and not isinstance(raw, dict):
        raise ConfigError("top level must be a mapping", path=path)
    return validate(raw, path)


def root_mode(cfg: dict) -> str:
    """Pelvis-slot representation of a (validated) config: "velocity", "position" or "none".
    Classifiers always see root positions; configs older than ``root_representation`` used
    positions."""
    if cfg["kind"] == "classifier":
        return "position"
    if not cfg["model"]["root_trajectory"]:
        return "none"
    return cfg["model"].get("root_representation", "position")


def with_defaults(cfg: dict) -> dict:
    """A config stored in a checkpoint, with every key added since filled with its default
    (which keeps what the checkpoint was trained as: every new feature defaults to off)."""

    def fill(value, default):
        if not isinstance(default, dict) or not isinstance(value, dict):
            return value
        out = {k: fill(value[k], d) if k in value else copy.deepcopy(d) for k, d in default.items()}
        out.update({k: v for k, v in value.items() if k not in default})
        return out

    return fill(cfg, DEFAULTS)
