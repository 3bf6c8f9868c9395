from pathlib import Path

import pytest

from humotion.errors import ConfigError
from humotion.model.config import CONFIG_DIR, DEFAULTS, load_config, validate


def test_defaults_are_the_paper_weights():
    cfg = validate({})
    assert cfg["loss"]["lambda_kl"] == 20 and cfg["loss"]["lambda_ad"] == 1
    assert cfg["loss"]["lambda_m"] == 20 and cfg["loss"]["lambda_c"] == 1
    assert cfg["model"]["heads"] == 4 and cfg["train"]["lr"] == 1e-4
    assert cfg == validate(None) and cfg is not DEFAULTS


@pytest.mark.parametrize("name", sorted(p.name for p in CONFIG_DIR.glob("*.yaml")))
def test_bundled_configs_validate(name):
    cfg = load_config(CONFIG_DIR / name)
    assert cfg["kind"] in ("cvae", "classifier")


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"model": {"chanels": 8}}, "model.chanels"),
        ({"model": {"channels": "wide"}}, "model.channels"),
        ({"model": {"channels": -4}}, "model.channels"),
        ({"model": {"actions": 1}}, "model.actions"),
        ({"kind": "gan"}, "kind"),
        ({"loss": {"mu": 2}}, "loss.mu"),
        ({"data": {"window": 60}}, "data.window"),
        ({"data": {"datasets": ["h36"]}}, "data.datasets"),
        ({"train": {"batch_size": 2.5}}, "train.batch_size"),
    ],
)
def test_bad_values_name_the_field(tmp_path, raw, field):
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert e.value.field == field
    assert str(path) in str(e.value)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: [1, 2\n")
    with pytest.raises(ConfigError) as e:
        load_config(bad)
    assert Path(e.value.path) == bad


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"loss": {"reduction": "elbo"}}, "loss.reduction"),
        ({"loss": {"free_bits": -1}}, "loss.free_bits"),
        ({"train": {"label_dropout": 1.5}}, "train.label_dropout"),
        ({"train": {"bone_scale": 0.7}}, "train.bone_scale"),
        ({"data": {"speeds": [3.0]}}, "data.speeds"),
        ({"data": {"holdout_styles": [1]}}, "data.holdout_styles"),
        ({"data": {"pack": 3}}, "data.pack"),
        ({"data": {"pack": ""}}, "data.pack"),
        ({"data": {"cache": ["runs"]}}, "data.cache"),
    ],
)
def test_issue_12_fields_are_checked(raw, field):
    with pytest.raises(ConfigError) as e:
        validate(raw)
    assert e.value.field == field


# The config stored in checkpoints trained before issue 12's fields existed (the model bundled
# until session 15), as it was saved.
PRE_ISSUE_12 = {
    "kind": "cvae", "seed": 0, "device": "cpu",
    "data": {"root": None, "datasets": ["cmu", "bandai1", "bandai2"], "fps": 25.0, "window": 64, "stride": 16,
             "min_frames": 24, "max_clips_per_action": None, "cache": "/work/runs/cache"},
    "model": {"channels": 64, "latent_channels": 16, "levels": 3, "heads": 4, "embed_dim": 32, "actions": True,
              "cross_attention": True, "root_trajectory": True, "root_representation": "velocity",
              "disc_channels": 64, "classifier_channels": 16},
    "loss": {"lambda_kl": 20.0, "lambda_ad": 1.0, "lambda_m": 20.0, "lambda_c": 1.0, "mu": 0.5, "sigma_min": 0.1},
    "train": {"batch_size": 32, "lr": 0.0004, "betas": [0.5, 0.999], "max_steps": 100000, "max_minutes": 97,
              "checkpoint_every": 200, "log_every": 10, "out_dir": "/work/runs/cvae",
              "classifier": "/work/runs/classifier/model.pt", "threads": 1, "balance": 0.5, "progress": True},
}


def test_old_checkpoint_configs_get_the_new_fields_off():
    from humotion.model.config import with_defaults

    old = PRE_ISSUE_12
    cfg = with_defaults(old)
    assert cfg["model"]["residual"] is False and cfg["model"]["concat_condition"] is True
    assert cfg["loss"]["reduction"] == "entry" and cfg["train"]["label_dropout"] == 0.0
    assert cfg["loss"]["lambda_kl"] == old["loss"]["lambda_kl"]
