"""YAML loading that remembers line numbers, so validation errors can name the line.

``load_yaml(path)`` returns plain dicts and lists, except that every mapping is a
:class:`LineDict` whose ``line_of(key)`` gives the 1-based line of that key.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from humotion.errors import ConfigError


class LineDict(dict):
    """A dict that knows the line of each of its keys (and of itself: ``line``)."""

    line: int | None = None
    lines: dict

    def line_of(self, key) -> int | None:
        return getattr(self, "lines", {}).get(key, self.line)


class _Loader(yaml.SafeLoader):
    pass


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> LineDict:
    loader.flatten_mapping(node)
    d = LineDict()
    d.line = node.start_mark.line + 1
    d.lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in d:
            raise ConfigError("duplicate key", line=key_node.start_mark.line + 1, field=str(key))
        d[key] = loader.construct_object(value_node, deep=True)
        d.lines[key] = key_node.start_mark.line + 1
    return d


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(path):
    """Parse a YAML file; ConfigError naming the file and line on a syntax error."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError("no such file", path=path) from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read this as YAML ({type(e).__name__})", path=path) from None
    return parse_yaml(text, path=path)


def line_index(node, key: tuple = (), lines: dict | None = None) -> dict[tuple, int]:
    """{(key, path, ...) tuple: 1-based line} for every mapping key under ``node`` (keys as str)."""
    lines = {} if lines is None else lines
    if isinstance(node, LineDict):
        if node.line is not None:
            lines.setdefault(key, node.line)
        for k, v in node.items():
            sub = key + (str(k),)
            if node.line_of(k) is not None:
                lines[sub] = node.line_of(k)
            line_index(v, sub, lines)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            line_index(v, key + (str(i),), lines)
    return lines


def parse_yaml(text: str, path=None):
    """Parse YAML ``text`` (mappings become LineDicts); errors name ``path`` and the line."""
    try:
        return yaml.load(text, Loader=_Loader)
    except ConfigError as e:
        raise ConfigError(e.reason, path=path, line=e.line, field=e.field) from None
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else None
        raise ConfigError(f"not valid YAML ({e.problem})", path=path, line=line) from None
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML ({e})", path=path) from None
