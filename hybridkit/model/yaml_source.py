"""Safe YAML loading that remembers the line of every key, for errors that point at it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..errors import SpecError, quoted

__all__ = ["YamlSource", "key_path"]


def _expected(what: str, fmt: str) -> str:
    return f"a {what} is a YAML mapping with 'format: {fmt}'"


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
    def load(cls, file: str | Path, document: tuple[str, str] | None = None) -> "YamlSource":
        """Parse ``file``; with ``document`` = (what, format), first refuse a file that is
        not one (:meth:`check_document`), quoting none of it."""
        file = Path(file)
        hint = "" if document is None else f"; {_expected(*document)}"
        try:
            raw = file.read_bytes()
        except FileNotFoundError:
            raise SpecError(file, "", "file not found") from None
        except OSError as exc:
            raise SpecError(file, "", f"cannot be read ({exc.strerror})") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SpecError(file, "", f"expected UTF-8 text, got the byte {raw[exc.start]:#04x}"
                            f"{hint}", raw.count(b"\n", 0, exc.start) + 1) from None
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
        except RecursionError:
            raise SpecError(file, "", f"not valid YAML for hybridkit: nested too deeply{hint}") \
                from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            position = getattr(exc, "position", None)  # a ReaderError (bad character) has no mark
            line = mark.line + 1 if mark is not None else \
                (text.count("\n", 0, position) + 1 if position is not None else None)
            problem = ", ".join(filter(None, (getattr(exc, "context", None),
                                              getattr(exc, "problem", None)))) \
                or str(exc).splitlines()[0]
            raise SpecError(file, "", f"not valid YAML: {problem}{hint}", line) from None
        if document is not None:
            cls.check_document(file, node, *document)
        lines: dict[tuple, int] = {}
        try:
            data = cls._convert(file, node, (), lines) if node is not None else None
        except RecursionError:
            raise SpecError(file, "", "not valid YAML for hybridkit: nested too deeply") from None
        return cls(file, data, lines)

    @staticmethod
    def check_document(file: Path, node: yaml.Node | None, what: str, fmt: str) -> None:
        """Refuse a document that is not a ``what`` (a mapping whose ``format`` is ``fmt``):
        not a mapping, without ``format``, or with a format string not of hybridkit's (one
        not starting with ``hybridkit.``). The message quotes nothing of the file, which may
        be anyone's (a hybridkit format string is checked, and quoted, by its reader)."""
        expected = _expected(what, fmt)
        line = None if node is None else node.start_mark.line + 1
        if not isinstance(node, yaml.MappingNode):
            got = ("nothing (null)" if node is None else "list"
                   if isinstance(node, yaml.SequenceNode) else "text (a YAML scalar)")
            raise SpecError(file, "", f"expected a mapping, got {got}; {expected}", line)
        value = next((v for k, v in node.value
                      if isinstance(k, yaml.ScalarNode) and k.value == "format"), None)
        if value is None:
            raise SpecError(file, "", f"missing key 'format'; {expected}", line)
        if (isinstance(value, yaml.ScalarNode) and value.tag == yaml.resolver.BaseResolver
                .DEFAULT_SCALAR_TAG and not value.value.startswith("hybridkit.")):
            raise SpecError(file, "format", f"expected '{fmt}', got the format of another kind "
                            f"of file; {expected}", value.start_mark.line + 1)

    @classmethod
    def _convert(cls, file: Path, node: yaml.Node, path: tuple, lines: dict,
                 parents: tuple = ()) -> Any:
        if any(node is parent for parent in parents):  # line of its key, else of the anchor
            raise SpecError(file, key_path(path), "expected a tree, got an alias of an enclosing "
                            "node (a recursive alias)", lines.get(path, node.start_mark.line + 1))
        lines[path] = node.start_mark.line + 1
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            kind, tag = (("mapping", yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG)
                         if isinstance(node, yaml.MappingNode) else
                         ("list", yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG))
            if node.tag != tag:
                raise SpecError(file, key_path(path), f"expected a plain {kind}, got one tagged "
                                f"{node.tag}", node.start_mark.line + 1)
            parents = parents + (node,)
        if isinstance(node, yaml.MappingNode):
            out = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise SpecError(file, key_path(path), "expected a name as key, got a "
                                    f"{'mapping' if isinstance(key_node, yaml.MappingNode) else 'list'}",
                                    key_node.start_mark.line + 1)
                key = key_node.value
                if key in out:
                    raise SpecError(file, key_path(path + (key,)), "duplicate key; expected each "
                                    f"key once (first at line {lines[path + (key,)]})",
                                    key_node.start_mark.line + 1)
                lines[path + (key,)] = key_node.start_mark.line + 1
                out[key] = cls._convert(file, value_node, path + (key,), lines, parents)
                lines[path + (key,)] = key_node.start_mark.line + 1
            return out
        if isinstance(node, yaml.SequenceNode):
            return [cls._convert(file, item, path + (i,), lines, parents)
                    for i, item in enumerate(node.value)]
        loader = yaml.SafeLoader("")
        try:
            return loader.construct_object(node, deep=True)
        except Exception as exc:  # noqa: BLE001 - PyYAML's scalar constructors raise ValueError,
            # KeyError, AttributeError, ConstructorError on a value that does not fit its tag
            problem = getattr(exc, "problem", None) or f"{type(exc).__name__}: {exc}"
            raise SpecError(file, key_path(path), f"invalid value for the tag {node.tag} "
                            f"({problem}), got {quoted(node.value)}", node.start_mark.line + 1) \
                from None

    def error(self, path: tuple, message: str) -> SpecError:
        """A :class:`SpecError` at ``path`` (the nearest known line is used)."""
        probe = tuple(path)
        while probe and probe not in self.lines:
            probe = probe[:-1]
        return SpecError(self.file, key_path(path), message, self.lines.get(probe))
