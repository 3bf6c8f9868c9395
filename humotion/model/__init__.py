"""humotion.model: the unified CVAE motion synthesis model (Cai et al., ICCV 2021).

``load_model(path=None) -> MotionModel`` (None: the bundled checkpoint) and
``MotionModel.sample(partial, n, action, seed) -> list[Motion]``; training in
:mod:`humotion.model.train`, metrics in :mod:`humotion.model.evaluate`. The names are imported
on first use, so ``import humotion.model`` (and ``humotion --help``) loads no torch.
"""

from humotion import lazy_attributes

__all__ = ["MotionModel", "load_model"]
__getattr__, __dir__ = lazy_attributes(__name__, {name: f"humotion.model.sampling:{name}" for name in __all__})
