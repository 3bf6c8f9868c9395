import yaml

from humotion.model import checkpoint as ckpt
from humotion.model import load_model
from humotion.model.bundle import bundle


def test_bundle_writes_checkpoints_config_and_card(tiny_models, tmp_path):
    dest = bundle({"cvae": tiny_models["cvae"], "noaction": tiny_models["noaction"],
                   "classifier": tiny_models["classifier"], "classifier_eval": tiny_models["classifier_eval"]},
                  dest=tmp_path / "assets")
    card = (dest / "MODEL_CARD.md").read_text()
    assert ckpt.sha256(dest / "cvae.pt") in card and "CC BY-NC 4.0" in card and "non-commercial" in card
    assert yaml.safe_load((dest / "config.yaml").read_text())["kind"] == "cvae"
    model = load_model(dest / "cvae.pt")
    assert model.actions == load_model(tiny_models["cvae"]).actions
