"""The settings' documentation, made from the core's schema: ``help(MpcConfig)`` and
``docs/config.md`` (``python docs/make_config.py`` writes it)."""

from __future__ import annotations

import re
import textwrap
from typing import Any, NamedTuple

from . import _core

# rustdoc's link syntax: [`text`](target) and [`text`]
_LINK = re.compile(r"\[(`[^`]+`)\](\([^)]*\))?")


# the Python type of each scalar kind of the schema
_SCALARS = {"float": "float", "optional_float": "float | None", "int": "int", "bool": "bool"}


class Field(NamedTuple):
    """One setting as the core declares it."""

    name: str
    kind: str
    unit: str
    doc: str
    range: str
    honoured_by: str
    details: str


def fields() -> tuple[Field, ...]:
    """Every setting, in the core's order."""
    return tuple(Field(*row) for row in _core.CONFIG_FIELDS)


def prose(details: str) -> str:
    """A doc comment of the core as plain text: one paragraph, no rustdoc links or escapes."""
    text = " ".join(line.strip() for line in details.splitlines() if line.strip())
    text = _LINK.sub(r"\1", text).replace("`Self::", "`")
    return text.replace("\\[", "[").replace("\\]", "]")


def type_name(kind: str) -> str:
    """The Python type a setting takes."""
    if kind.startswith("floats"):
        return f"sequence of {kind.removeprefix('floats')} floats"
    if kind.startswith("choice:"):
        return " | ".join(f'"{c}"' for c in kind.removeprefix("choice:").split("|"))
    return _SCALARS[kind]


def shown(value: Any) -> str:
    """A default as it is written in Python."""
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(shown(v) for v in value) + ")"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def attributes() -> str:
    """The fields as a numpydoc ``Attributes`` section, for ``MpcConfig.__doc__``."""
    lines = ["Attributes", "----------"]
    for f in fields():
        lines.append(f"{f.name} : {type_name(f.kind)}")
        facts = [f"default {shown(_core.DEFAULT_CONFIG[f.name])}"]
        if f.unit:
            facts.append(f"unit {f.unit}")
        if f.range and not f.kind.startswith("choice:"):
            facts.append(f"accepts {f.range}")
        facts.append(f"read by the {f.honoured_by}")
        text = f"{prose(f.details)} ({'; '.join(facts)}.)"
        lines += textwrap.wrap(text, 88, initial_indent="    ", subsequent_indent="    ")
    return "\n".join(lines) + "\n"


def markdown() -> str:
    """``docs/config.md``: every setting with its type, default, unit, accepted values and the
    part of the controller that reads it."""
    out = [
        "# Settings",
        "",
        "Every field of `MpcConfig` (Python) and `MpcSettings` (Rust), in the order the core",
        "declares them. The same names are the keys of a TOML file (top level or under `[mpc]`)",
        "and the options of the command line (`--max-current` for `max_current`). This page is",
        "made from the core's schema:",
        "",
        "```bash",
        "python docs/make_config.py",
        "```",
        "",
        "| setting | type | default | unit | accepts | read by |",
        "|---|---|---|---|---|---|",
    ]
    for f in fields():
        accepts = f.range.replace("|", "\\|") if f.range else "any"
        kind = type_name(f.kind).replace("|", "\\|")
        default = shown(_core.DEFAULT_CONFIG[f.name]).replace("|", "\\|")
        unit = f.unit or "-"
        out.append(f"| `{f.name}` | {kind} | `{default}` | {unit} | {accepts} | {f.honoured_by} |")
    out.append("")
    for f in fields():
        out += [f"## `{f.name}`", "", prose(f.details), ""]
    return "\n".join(out)
