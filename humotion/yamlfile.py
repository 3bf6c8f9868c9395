"""YAML loading that remembers line numbers, so validation errors can name the line.

``load_yaml(path)`` returns plain dicts and lists, except that every mapping is a
:class:`LineDict` whose ``line_of(key)`` gives the 1-based line of that key.

Untrusted input: only a regular UTF-8 file within ``limits.MAX_YAML_BYTES`` is read, and a
document nested deeper than ``limits.MAX_YAML_DEPTH`` or with more than
``limits.MAX_YAML_NODES`` nodes (aliases expanded: no "billion laughs") is refused before it
is built. Numbers: YAML 1.1 reads ``1e-9`` (no dot) as a string; here it is the float it looks
like, as in YAML 1.2.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from humotion import limits
from humotion.errors import ConfigError, InputError
from humotion.fileio import read_text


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
# YAML 1.2 floats without a dot (1e-9, 2E+3), after YAML 1.1's own float and int patterns.
_Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                              re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
                              list("-+0123456789."))


def load_yaml(path):
    """Parse a YAML file; ConfigError naming the file (and line) when it is missing, not a
    regular file, too large, not UTF-8, nested too deeply or not valid YAML."""
    path = Path(path)
    try:
        text = read_text(path, max_bytes=limits.MAX_YAML_BYTES)
    except InputError as e:
        raise ConfigError(e.reason, path=path, line=e.line, field=e.field) from None
    return parse_yaml(text, path=path)


def _check_shape(text: str) -> None:
    """Refuse a document nested deeper than MAX_YAML_DEPTH or larger than MAX_YAML_NODES
    (aliases counted as what they expand to), reading only the event stream, which needs no
    recursion, before anything is built."""
    sizes: dict[str, int] = {}  # anchor -> nodes it expands to
    stack = [[None, 0]]  # per open collection: [anchor, nodes so far]
    for ev in yaml.parse(text, Loader=_Loader):
        if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            stack.append([ev.anchor, 1])
            if len(stack) - 1 > limits.MAX_YAML_DEPTH:
                raise ConfigError(f"nested deeper than {limits.MAX_YAML_DEPTH} levels", line=ev.start_mark.line + 1)
            continue
        if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            anchor, n = stack.pop()
            if anchor is not None:
                sizes[anchor] = n
        elif isinstance(ev, yaml.ScalarEvent):
            n = 1
        elif isinstance(ev, yaml.AliasEvent):
            n = sizes.get(ev.anchor, 1)
        else:
            continue
        stack[-1][1] += n
        if stack[-1][1] > limits.MAX_YAML_NODES:
            raise ConfigError(f"has more than {limits.MAX_YAML_NODES} values (aliases expanded)",
                              line=ev.start_mark.line + 1)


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
        _check_shape(text)
        return yaml.load(text, Loader=_Loader)
    except ConfigError as e:
        raise ConfigError(e.reason, path=path, line=e.line, field=e.field) from None
    except yaml.MarkedYAMLError as e:
        line = e.problem_mark.line + 1 if e.problem_mark else None
        raise ConfigError(f"not valid YAML ({e.problem})", path=path, line=line) from None
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML ({e})", path=path) from None
