"""YAML with line numbers: load a document and remember where every mapping key and list item sits, so a schema
error can name `file:line` and the field path."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from orchestrator.errors import PipelineError, dotted


@dataclass
class YamlDoc:
    file: str
    text: str
    data: Any
    lines: dict[tuple, int] = field(default_factory=dict)  # path -> 1-based line
    node: yaml.Node | None = None

    def line(self, path: tuple) -> int | None:
        """Line of `path`, or of its closest ancestor present in the file (a missing field → its parent)."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return self.lines.get((), 1)

    def error(self, path: tuple, message: str, field_name: str | None = None) -> PipelineError:
        return PipelineError(message, self.file, self.line(path), dotted(path) if field_name is None else field_name)


def _walk(node: yaml.Node, path: tuple, lines: dict[tuple, int], file: str) -> None:
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key, value in node.value:
            if key.tag == "tag:yaml.org,2002:merge":
                continue
            name = key.value
            if name in seen:
                raise PipelineError(f"duplicate key {name!r} (first at line {seen[name]})", file,
                                    key.start_mark.line + 1)
            seen[name] = key.start_mark.line + 1
            lines[(*path, name)] = key.start_mark.line + 1
            _walk(value, (*path, name), lines, file)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[(*path, i)] = item.start_mark.line + 1
            _walk(item, (*path, i), lines, file)


def parse_yaml(text: str, file: str) -> YamlDoc:
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        lines: dict[tuple, int] = {}
        if node is not None:  # before construction, which flattens `<<` merges into the mapping (an override of a
            _walk(node, (), lines, file)  # merged key would read as a duplicate)
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        what = " ".join(str(p) for p in (e.context, e.problem) if p)
        raise PipelineError(f"YAML syntax error: {what}", file, mark.line + 1 if mark else None) from None
    except yaml.YAMLError as e:
        raise PipelineError(f"YAML error: {e}", file) from None
    finally:
        loader.dispose()
    return YamlDoc(file=file, text=text, data=data, lines=lines, node=node)


def load_yaml(path: Path) -> YamlDoc:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise PipelineError(f"cannot read: {e.strerror or e}", str(path)) from None
    return parse_yaml(text, str(path))
