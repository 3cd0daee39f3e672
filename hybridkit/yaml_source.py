"""Safe YAML loading that remembers the line of every key, for errors that point at it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import SpecError

__all__ = ["YamlSource", "key_path"]


def key_path(path: tuple) -> str:
    """``("modes", "stance", "transitions", 0)`` -> ``"modes.stance.transitions[0]"``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


class YamlSource:
    """A parsed YAML document plus the line number (1-based) of each key path."""

    def __init__(self, file: str | Path, data: Any, lines: dict[tuple, int]):
        self.file = str(file)
        self.data = data
        self.lines = lines

    @classmethod
    def load(cls, file: str | Path) -> "YamlSource":
        file = Path(file)
        try:
            text = file.read_text()
        except FileNotFoundError:
            raise SpecError(file, "", "file not found") from None
        except OSError as exc:
            raise SpecError(file, "", f"cannot be read ({exc.strerror})") from None
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = mark.line + 1 if mark is not None else None
            problem = getattr(exc, "problem", None) or str(exc)
            raise SpecError(file, "", f"not valid YAML: {problem}", line) from None
        lines: dict[tuple, int] = {}
        data = cls._convert(file, node, (), lines) if node is not None else None
        return cls(file, data, lines)

    @classmethod
    def _convert(cls, file: Path, node: yaml.Node, path: tuple, lines: dict) -> Any:
        lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            out = {}
            for key_node, value_node in node.value:
                key = key_node.value
                if key in out:
                    raise SpecError(file, key_path(path + (key,)), "duplicate key",
                                    key_node.start_mark.line + 1)
                out[key] = cls._convert(file, value_node, path + (key,), lines)
                lines[path + (key,)] = key_node.start_mark.line + 1
            return out
        if isinstance(node, yaml.SequenceNode):
            return [cls._convert(file, item, path + (i,), lines) for i, item in enumerate(node.value)]
        loader = yaml.SafeLoader("")
        try:
            return loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            raise SpecError(file, key_path(path), f"invalid value ({exc})",
                            node.start_mark.line + 1) from None

    def error(self, path: tuple, message: str) -> SpecError:
        """A :class:`SpecError` at ``path`` (the nearest known line is used)."""
        probe = tuple(path)
        while probe and probe not in self.lines:
            probe = probe[:-1]
        return SpecError(self.file, key_path(path), message, self.lines.get(probe))
