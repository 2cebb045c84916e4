"""Writes docs/config.md from the core's settings schema: ``python docs/make_config.py``."""

from pathlib import Path

from ddmpc_rs._config_doc import markdown

if __name__ == "__main__":
    path = Path(__file__).resolve().parent / "config.md"
    path.write_text(markdown())
    print(f"wrote {path}")
