"""The keyframe files that ship with humotion, by name (``wave``, ``bow``, ...)."""

from __future__ import annotations

from pathlib import Path

KEYFRAMES_DIR = Path(__file__).resolve().parents[1] / "assets" / "keyframes"


def bundled_keyframes() -> list[str]:
    """Names of the bundled keyframe files."""
    return sorted(f.stem for f in KEYFRAMES_DIR.glob("*.yaml"))


def resolve_keyframes(name_or_path) -> Path:
    """A keyframe file's path: ``name_or_path`` itself when it exists or names a YAML file, else
    the bundled file of that name (when there is one)."""
    p = Path(name_or_path)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    bundled = KEYFRAMES_DIR / f"{name_or_path}.yaml"
    return bundled if bundled.exists() else p
