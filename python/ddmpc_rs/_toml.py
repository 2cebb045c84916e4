"""Settings files: one table of a TOML file, with errors that name the file and the key."""

from __future__ import annotations

import os
import tomllib
from typing import Any

from . import _core


def load_table(path: str | os.PathLike[str], table: str) -> dict[str, Any]:
    """The settings of ``path``: its top-level keys, or its ``[table]``.

    A file with a ``[table]`` may hold other tables (``[robot]`` next to ``[mpc]``: one file
    for both), but no top-level keys: settings in both places would leave it unclear which
    count, so the file is refused rather than one of them dropped. A file that cannot be
    read as TOML is an ``InvalidValueError`` naming it; a missing one an ``OSError``.
    """
    with open(path, "rb") as f:
        raw = f.read()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise _core.InvalidValueError(
            f"invalid settings file {os.fspath(path)!r}: not UTF-8 text ({e.reason} at byte "
            f"{e.start})"
        ) from None
    except tomllib.TOMLDecodeError as e:
        raise _core.InvalidValueError(
            f"invalid settings file {os.fspath(path)!r}: TOML syntax error: {e}"
        ) from None
    if table not in data:
        return data
    section = data[table]
    if not isinstance(section, dict):
        raise _core.InvalidValueError(
            f"invalid `{table}` = {section!r} in {os.fspath(path)}: expected a table"
        )
    loose = [k for k, v in data.items() if k != table and not isinstance(v, dict)]
    if loose:
        raise _core.InvalidValueError(
            f"invalid settings file {os.fspath(path)!r}: top-level keys {', '.join(loose)} "
            f"next to a [{table}] table; put every setting in one of the two"
        )
    return section
