"""humotion.model: the unified CVAE motion synthesis model (Cai et al., ICCV 2021).

``load_model(path=None) -> MotionModel`` (None: the bundled checkpoint) and
``MotionModel.sample(partial, n, action, seed) -> list[Motion]``; training in
:mod:`humotion.model.train`, metrics in :mod:`humotion.model.evaluate`.
"""

from humotion.model.sampling import MotionModel, load_model

__all__ = ["MotionModel", "load_model"]
