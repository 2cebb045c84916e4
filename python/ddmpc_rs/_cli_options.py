"""What the subcommands of ``ddmpc`` share: the parser's error line, the controller-settings
options (one per field of the core's schema) and the spellings ``--grid`` accepts."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from . import _core
from .config import MpcConfig

#: The long option of a field where its name alone would read badly (``--N``); the field
#: also has a one-letter short option.
LONG_NAMES = {"N": "horizon", "T": "sample-time"}


class Parser(argparse.ArgumentParser):
    """An argument error is one line and a pointer to ``--help``, not the usage block; an
    option has its one spelling (no abbreviations such as ``--max-cur``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def long_option(name: str) -> str:
    """The one long option of the field ``name``: ``max_current`` as ``--max-current``."""
    return "--" + LONG_NAMES.get(name, name.replace("_", "-"))


def field_for(spelling: str) -> str:
    """The field a ``--grid`` name means: the field (``N``, ``max_current``) or its option
    without the dashes, with ``-`` or ``_`` (``horizon``, ``max-current``, ``sample_time``).
    Other names are returned unchanged, for the schema to refuse by name."""
    for name, *_ in _core.CONFIG_FIELDS:
        option = long_option(name).removeprefix("--")
        if spelling in (name, option, option.replace("-", "_")):
            return name
    return spelling


def _floats(n: int) -> Callable[[str], tuple[float, ...]]:
    def parse(text: str) -> tuple[float, ...]:
        vals = tuple(float(v) for v in text.split(","))
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers")
        return vals

    parse.__name__ = f"{n} numbers"  # argparse names the type in its error
    return parse


def _optional_float(text: str) -> float | None:
    return None if text.lower() == "none" else float(text)


_optional_float.__name__ = "number or none"


def add_config_options(p: argparse.ArgumentParser) -> None:
    """``--config FILE.toml`` and one option per setting of the core's schema
    (``--max-current`` sets ``max_current``; ``-N``/``--horizon`` and ``-T``/``--sample-time``
    set ``N`` and ``T``; a switch ``--offset-free`` has its ``--no-offset-free``). The field
    is the option's metavar; unset options keep the file's value or the schema's default."""
    g = p.add_argument_group("controller settings (MpcConfig fields)")
    g.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="controller settings (MpcConfig names as keys, top level or under [mpc]); "
        "options given here override the file",
    )
    for name, kind, unit, doc, *_ in _core.CONFIG_FIELDS:
        flags = [long_option(name)]
        if name in LONG_NAMES:
            flags.insert(0, "-" + name)
        default = _core.DEFAULT_CONFIG[name]
        help_text = f"{doc}{f' [{unit}]' if unit else ''} (default: {default})"
        kw: dict[str, Any] = {"dest": f"cfg_{name}", "default": None, "help": help_text}
        if kind == "bool":
            g.add_argument(*flags, action=argparse.BooleanOptionalAction, **kw)
            continue
        kw["metavar"] = name
        if kind == "float":
            kw["type"] = float
        elif kind == "optional_float":
            kw["type"] = _optional_float
        elif kind == "int":
            kw["type"] = int
        elif kind.startswith("floats"):
            kw["type"] = _floats(int(kind.removeprefix("floats")))
        elif kind.startswith("choice:"):
            kw["choices"] = kind.removeprefix("choice:").split("|")
            kw["metavar"] = "{" + ",".join(kw["choices"]) + "}"
        g.add_argument(*flags, **kw)


def config_from_args(args: argparse.Namespace) -> MpcConfig:
    """The settings of ``--config FILE`` with the options given on the command line."""
    base = MpcConfig.from_toml(args.config) if getattr(args, "config", None) else MpcConfig()
    changes = {
        name: getattr(args, f"cfg_{name}")
        for name, *_ in _core.CONFIG_FIELDS
        if getattr(args, f"cfg_{name}") is not None
    }
    return base.replace(**changes)


def quiet_broken_pipe() -> int:
    """After stdout's reader went away (``ddmpc simulate | head``): stdout to /dev/null, so
    the interpreter's last flush is quiet, and the status of a process ended by SIGPIPE."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 128 + 13
