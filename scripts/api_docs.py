"""Write docs/api.md, the reference of hybridkit's public names, from the code (issue 29 item 7).

Usage: python scripts/api_docs.py [--check]

For each module of MODULES, each name of its ``__all__`` (``hybridkit``'s lazy exports
included): its kind, signature (a dataclass: its fields, with types and defaults) and the first
paragraph of its docstring (a class: all of it, since it says what the fields or parameters
are, e.g. StepMPC's ``fallback``); for a class, its own public methods, properties and
documented attributes (an enum: its members). A name already documented
under an earlier module links there. ``--check`` writes nothing and exits 1 when docs/api.md
is not what this script would write (tests/test_api_docs.py runs it).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import enum
import importlib
import inspect
import re
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUTPUT = ROOT / "docs" / "api.md"
COMMAND = "python scripts/api_docs.py"
MODULES = ("hybridkit", "hybridkit.gait.job", "hybridkit.gait.file", "hybridkit.gait.verify",
           "hybridkit.map.poincare", "hybridkit.controllers", "hybridkit.events.base",
           "hybridkit.events.registry", "hybridkit.laws")
"""The modules a user reaches for, in the page's order."""
SIMPLE = (str, int, float, bool, type(None))
"""Constants of these types (and tuples of them) are shown with their value."""

HEADER = f"""\
# API reference

<!-- Generated from the code by {COMMAND}; do not edit.
     tests/test_api_docs.py fails when this page is stale. -->

The public names of `hybridkit` and of the modules a script reaches for, each with its
signature and the first paragraph of its docstring; a class with all of its docstring (a
controller's parameters, a dataclass's fields with their types and defaults) and its own public
methods and properties. What the objects mean is in the guides:
[modelling.md](modelling.md) (layout, coordinates, the mode-graph schema, control phases and
what a mode does past its last torque interval, failure statuses), [events.md](events.md)
(guard and reset kinds, adding one), [gaits.md](gaits.md) (solving and checking gaits),
[controllers.md](controllers.md) (controller specs, StepMPC and its `fallback`, user
controllers), [cli.md](cli.md) (the command line) and [tutorial.md](tutorial.md). The gait file
a warm start reads is described [at the end](#warm-start-gait-file).

Names are imported on first use (`hybridkit/lazy.py`): `from hybridkit import Robot` loads
only what `Robot` needs.
"""

WARM_START = """\
## Warm-start gait file

`hybridkit.load_gait` (so every command that takes a `GAIT.json`, `gait solve --warm-start`
among them) reads a JSON object (DESIGN.md section 3) with these keys, each checked; an error
names the file and the key.

- `format` (required): exactly `"hybridkit.gait/1"`.
- `graph` (required): the mode graph's path (a string), relative to the gait file's folder,
  loaded with `load_graph`.
- `slope_deg` (required): a finite number, the terrain slope in signed degrees (> 0 uphill);
  it replaces the graph's `terrain.slope_deg`.
- `control` (required): an object of `<mode>_intervals` (a positive integer) and `<mode>_dt`
  (seconds > 0, or `null`: one interval for the whole phase) for the graph's control phases;
  a key left out keeps the graph's value, an unknown key is refused, several intervals need a
  `dt`. It replaces the graph's `controls.phases`.
- `period` (default 1): a positive integer, the number of steps of the map whose fixed point
  this is.
- `x` (required): the section state, `2 * len(section.coordinates)` finite numbers: the
  graph's `section.coordinates` in their order, then their rates (for a period > 1, the first
  step's).
- `u` (required): `period * n_controls` finite numbers: per step, per control phase in
  `controls.phases` order, per torque interval, one torque per motor in `controls.motors`
  order (N m, or N for a prismatic joint's motor); then, under a law whose parameters are
  declared as controls, one offset per parameter (rad or m) in `HybridSystem.law_parameters`
  order.
- `law_parameters` (optional; written with such controls): the names of those parameters
  (`MODE:MOTOR.bezier[K]`); when present they must be the graph's, else the file is refused
  (the graph's law controls changed since the gait was written).

`metrics`, `provenance` and any other key are not read (they are kept in `Gait.data`;
`gait check --update` rewrites `metrics`). `save_gait` writes every key above plus `metrics`
and `provenance`. A warm start must be a gait of the same robot, section size and motors, with
a control phase for each of the graph's (`hybridkit.gait.warm_start.check_warm_start`); its
torques are resampled onto the graph's intervals (`resample_controls`: the torque active at
each new interval's start, the last interval's holding past its end).

The input keys of `gaits/running_level.json` (values rounded), a gait of `gaits/running.yaml`:
8 section states (`hip_1`, `knee_1`, `hip_2`, `knee_2`, then their rates) and 3 motors times
(1 stance + 1 flight interval) = 6 torques, stance first. A passive graph (no motors, as
`gaits/compass_gait.yaml`) has `"control": {}` and `"u": []`.

```json
{"format": "hybridkit.gait/1", "graph": "running.yaml", "slope_deg": 0.0, "period": 1,
 "control": {"stance_intervals": 1, "stance_dt": null, "flight_intervals": 1, "flight_dt": null},
 "x": [1.0475, -1.4001, -0.8490, -1.2887, -9.3305, -8.5823, 8.9703, 9.2606],
 "u": [0.0, 203.34, -443.10, -110.97, 0.0, -500.0]}
```
"""


class _Text:
    """An annotation or default shown as its text (a string annotation without quotes)."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return self.text


def scrub(text: str) -> str:
    """``text`` without memory addresses or this checkout's path."""
    return re.sub(r" at 0x[0-9a-fA-F]+", "", text).replace(str(ROOT), ".")


def annotation(value) -> str:
    """An annotation as written in the code (a string one without its quotes)."""
    text = scrub(value if isinstance(value, str) else inspect.formatannotation(value))
    return re.sub(r"""^(['"])(.*)\1$""", r"\2", text)


def shown(value) -> str | None:
    """A default or constant as written in the page: its repr, ``Name()`` for a default-built
    dataclass, ``Enum.MEMBER``; None for a long or unusual value (then only its type is shown)."""
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        try:
            if value == type(value)():
                return f"{type(value).__name__}()"
        except Exception:  # noqa: BLE001 - a dataclass without defaults, or one that refuses
            pass
    text = scrub(repr(value))
    simple = isinstance(value, SIMPLE) or (
        isinstance(value, tuple) and all(isinstance(v, SIMPLE) for v in value))
    return text if simple or (len(text) <= 60 and "<" not in text) else None


def default(value) -> str:
    """A default value as shown, else ``<type>``."""
    return shown(value) or f"<{type(value).__name__}>"


def assigned(name: str, value) -> str:
    """``name = value``, or ``name`` (its type) when the value is not shown."""
    text = shown(value)
    return f"`{name} = {text}`" if text is not None else f"`{name}` (`{type(value).__name__}`)"


def markdown(doc: str) -> str:
    """A docstring's reST as Markdown: roles and ``literals`` as code, paragraphs' lines joined."""
    def role(m):
        target = "".join(m[2].split())
        return f"`{target.split('.')[-1] if m[1] else target}`"

    doc = re.sub(r":\w+:`(~?)([^`]*)`", role, doc).replace("``", "`")
    doc = "`".join(part if i % 2 else re.sub(r"([*<])", r"\\\1", part)   # prose: no emphasis
                   for i, part in enumerate(doc.split("`")))                 # nor HTML tags
    paragraphs = re.split(r"\n\s*\n", doc.strip())
    return "\n\n".join(re.sub(r"::$", ":", " ".join(p.split())) for p in paragraphs)


def paragraphs(doc: str | None, whole: bool = False) -> str:
    """A docstring's first paragraph (all of it if ``whole``), in Markdown."""
    if not doc:
        return "*No docstring.*"
    doc = inspect.cleandoc(doc)
    return markdown(doc if whole else re.split(r"\n\s*\n", doc)[0])


def docstring(obj, whole: bool = False) -> str:
    """:func:`paragraphs` of an object's own docstring (not one a class inherits)."""
    return paragraphs(obj.__dict__.get("__doc__") if isinstance(obj, type) else obj.__doc__, whole)


def method_doc(cls, name: str, func) -> str:
    """A method's docstring, or which base's method it overrides when it has none."""
    base = next((b for b in cls.__mro__[1:] if name in b.__dict__), None)
    if func.__doc__ or base is None:
        return docstring(func)
    return f"*No docstring*; overrides `{base.__name__}.{name}`."


def signature(obj, drop_first: bool = False) -> str:
    """``(params) -> return`` of a callable, annotations as written, defaults as shown ('' when
    it has none to show)."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return ""
    text = lambda a: a if a is inspect.Parameter.empty else _Text(annotation(a))
    params = [p.replace(annotation=text(p.annotation), default=p.default if p.default is p.empty
                        else _Text(default(p.default)))
              for p in list(sig.parameters.values())[1 if drop_first else 0:]]
    return str(sig.replace(parameters=params, return_annotation=text(sig.return_annotation)))


def attribute_docs(obj) -> dict[str, str]:
    """{name: docstring} of the assignments in a module's or class's body (its bases' too)
    that a string literal follows: attribute docstrings, which Python does not keep."""
    found = {}
    for owner in reversed(obj.__mro__) if isinstance(obj, type) else (obj,):
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(owner)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if isinstance(owner, type) else tree.body
        for node, after in zip(body, body[1:]):
            target = (node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1
                      else node.target if isinstance(node, ast.AnnAssign) else None)
            if (isinstance(target, ast.Name) and isinstance(after, ast.Expr)
                    and isinstance(getattr(after.value, "value", None), str)):
                found[target.id] = after.value.value
    return found


def kind(obj) -> str:
    """exception, dataclass, enum, class, function or constant."""
    if isinstance(obj, type):
        return ("exception" if issubclass(obj, BaseException) else
                "dataclass" if dataclasses.is_dataclass(obj) else
                "enum" if issubclass(obj, enum.Enum) else "class")
    return "function" if callable(obj) else "constant"


def cell(text: str) -> str:
    """``text`` as code in a Markdown table cell."""
    return "`" + text.replace("|", "\\|") + "`"


def field_rows(cls) -> list[str]:
    """The fields table of a dataclass: name, type, default."""
    if not dataclasses.fields(cls):
        return ["No fields."]
    rows = ["| field | type | default |", "|---|---|---|"]
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            text = "required"
        else:
            value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            text = cell(default(value))
        rows.append(f"| `{f.name}` | {cell(annotation(f.type))} | {text} |")
    return rows


def member_lines(cls) -> list[str]:
    """One bullet per public method, property and documented attribute ``cls`` defines, an
    enum's members."""
    if issubclass(cls, enum.Enum):
        return [f"- `{member.name}` = `{member.value!r}`" for member in cls]
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    attributes = attribute_docs(cls)
    lines = []
    for name, value in cls.__dict__.items():
        if (name.startswith("_") and name != "__call__") or name in fields:
            continue
        if isinstance(value, property):
            returns = value.fget.__annotations__.get("return")
            typed = f"{name} -> {annotation(returns)}" if returns else name
            lines.append(f"- `{typed}` (property): {method_doc(cls, name, value.fget)}")
        elif isinstance(value, (classmethod, staticmethod)) or inspect.isfunction(value):
            func = getattr(value, "__func__", value)
            label = {classmethod: " (class method)", staticmethod: " (static method)"}.get(
                type(value), "")
            sig = signature(func, drop_first=not isinstance(value, staticmethod))
            lines.append(f"- `{name}{sig}`{label}: {method_doc(cls, name, func)}")
        elif name in attributes:
            lines.append(f"- {assigned(name, value)}: {paragraphs(attributes[name])}")
    return lines


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def entry(module, name: str, obj, seen: dict[int, str]) -> list[str]:
    """The Markdown lines of ``module.name``; a link when ``obj`` was documented before."""
    what, qualified = kind(obj), f"{module.__name__}.{name}"
    if what == "constant":
        return [f"### {qualified}", "", f"*constant* {assigned(name, obj)}", "",
                paragraphs(attribute_docs(module).get(name)), ""]
    if id(obj) in seen:
        return [f"- `{name}`: see [`{seen[id(obj)]}`](#{anchor(seen[id(obj)])}).", ""]
    seen[id(obj)] = qualified
    bases = [b.__name__ for b in getattr(obj, "__bases__", ()) if b is not object]
    head = f"*{what}*" + (f" (bases: {', '.join(f'`{b}`' for b in bases)})" if bases else "")
    sig = "" if what in ("dataclass", "enum") else signature(obj)
    lines = [f"### {qualified}", "", f"{head} `{name}{sig}`" if sig else head, "",
             docstring(obj, whole=isinstance(obj, type)), ""]
    if what == "dataclass":
        lines += field_rows(obj) + [""]
    members = member_lines(obj) if isinstance(obj, type) else []
    return lines + members + ([""] if members else [])


def render() -> str:
    """The text of docs/api.md."""
    seen: dict[int, str] = {}
    lines = [HEADER]
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        lines += [f"## {module_name}", "", docstring(module), ""]
        for name in module.__all__:
            lines += entry(module, name, getattr(module, name), seen)
    return "\n".join(lines).rstrip("\n") + "\n\n" + WARM_START


def check() -> str | None:
    """None when docs/api.md is up to date, else what is wrong and the command that fixes it."""
    current = OUTPUT.read_text(encoding="utf-8") if OUTPUT.exists() else None
    if current == render():
        return None
    state = ("is missing" if current is None
             else "is stale (the public API or its docstrings changed since it was written)")
    return f"docs/api.md {state}; regenerate it with: {COMMAND}"


def main(argv=None) -> int:
    """Write docs/api.md, or with ``--check`` compare it (exit 1 when it differs)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 when docs/api.md is not what it would write")
    args = parser.parse_args(argv)
    if args.check:
        problem = check()
        print(problem or "docs/api.md is up to date", file=sys.stderr if problem else sys.stdout)
        return 1 if problem else 0
    OUTPUT.write_text(render(), encoding="utf-8")
    print(f"wrote {OUTPUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
