"""YAML with line numbers: load a document and remember where every mapping key and list item sits, so a schema
error can name `file:line` and the field path."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from orchestrator.errors import PipelineError, dotted

# A pipeline is a few kB (the largest in the repository: 16 kB, ~1000 YAML nodes once aliases are expanded). The
# bounds keep a hostile file (random bytes, an alias-expansion "billion laughs" bomb) a one-line error in well under a
# second instead of a traceback or minutes of expansion.
MAX_BYTES = 1 << 20
MAX_NODES = 100_000
MAX_DEPTH = 64  # nested mappings and lists; the deepest pipeline nests 8


class _Loader(yaml.SafeLoader):
    """SafeLoader that refuses nesting deeper than MAX_DEPTH: PyYAML's scanner slows quadratically with the depth of
    `[[[…` (its simple-key look-ahead, 1.5 s for 1000 levels) and its composer recurses once a level."""

    def fetch_flow_collection_start(self, TokenClass):
        self._check_depth(self.flow_level)
        super().fetch_flow_collection_start(TokenClass)

    def compose_node(self, parent, index):
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            self._check_depth(self._depth)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def _check_depth(self, depth: int) -> None:
        if depth > MAX_DEPTH:
            raise PipelineError(f"YAML nested too deeply (more than {MAX_DEPTH} levels)", self.name,
                                self.get_mark().line + 1)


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


def _expanded_size(node: yaml.Node, file: str) -> int:
    """Nodes in the document with every alias expanded, counted once per anchored node (linear in the file, however
    far the aliases would expand); a recursive alias is an error."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()

    def size(n: yaml.Node) -> int:
        if id(n) in sizes:
            return sizes[id(n)]
        if id(n) in open_:
            raise PipelineError("recursive YAML alias: an anchor used inside itself", file, n.start_mark.line + 1)
        open_.add(id(n))
        children = [c for kv in n.value for c in kv] if isinstance(n, yaml.MappingNode) else \
            n.value if isinstance(n, yaml.SequenceNode) else []
        sizes[id(n)] = 1 + sum(size(c) for c in children)
        open_.discard(id(n))
        return sizes[id(n)]

    return size(node)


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
    if len(text) > MAX_BYTES:
        raise PipelineError(f"{len(text)} characters: a pipeline file is at most {MAX_BYTES} bytes", file)
    loader = _Loader(text)
    loader.name = file
    try:
        node = loader.get_single_node()
        lines: dict[tuple, int] = {}
        if node is not None and _expanded_size(node, file) > MAX_NODES:
            raise PipelineError(f"YAML aliases expand to more than {MAX_NODES} nodes (an alias bomb?); a pipeline "
                                f"has a few thousand at most", file)
        if node is not None:  # before construction, which flattens `<<` merges into the mapping (an override of a
            _walk(node, (), lines, file)  # merged key would read as a duplicate)
        data = loader.construct_document(node) if node is not None else None
    except RecursionError:
        raise PipelineError("YAML nested too deeply", file) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        what = " ".join(str(p) for p in (e.context, e.problem) if p)
        raise PipelineError(f"YAML syntax error: {what}", file, mark.line + 1 if mark else None) from None
    except yaml.YAMLError as e:
        raise PipelineError(f"YAML error: {e}", file) from None
    except ValueError as e:  # a scalar construction refuses, e.g. an integer of more digits than Python converts
        if isinstance(e, PipelineError):
            raise
        raise PipelineError(f"YAML value error: {e}", file) from None
    finally:
        loader.dispose()
    return YamlDoc(file=file, text=text, data=data, lines=lines, node=node)


def load_yaml(path: Path) -> YamlDoc:
    path = Path(path)
    try:
        with path.open("rb") as f:  # at most one byte past the bound: /dev/zero or a huge file is not read whole
            raw = f.read(MAX_BYTES + 1)
        if len(raw) > MAX_BYTES:
            raise PipelineError(f"more than {MAX_BYTES} bytes: a pipeline file is at most {MAX_BYTES} bytes", str(path))
        text = raw.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")  # as read_text's newline handling
    except OSError as e:
        raise PipelineError(f"cannot read: {e.strerror or e}", str(path)) from None
    except UnicodeDecodeError as e:
        raise PipelineError(f"not a UTF-8 text file (byte {e.start} is {e.object[e.start]:#04x})", str(path)) from None
    return parse_yaml(text, str(path))
