"""Every Python snippet of the README and of docs/python.md runs on its own, in a fresh
interpreter, with only the packages the README's first command installs (the test needs are
hidden from it)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = (ROOT / "README.md", ROOT / "docs" / "python.md")
SNIPPET = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
SNIPPETS = [s for page in PAGES for s in SNIPPET.findall(page.read_text(encoding="utf-8"))]
# Installed by the test extra, not by `pip install .`: importing them must fail in a snippet.
HIDDEN = ("pytest", "hypothesis")
PRELUDE = (
    "import sys\n"
    f"for _name in {HIDDEN!r}:\n"
    "    sys.modules[_name] = None  # import raises ImportError\n"
    "import matplotlib\n"
    "matplotlib.use('Agg')\n"
)


def test_the_readme_has_snippets() -> None:
    assert len(SNIPPETS) >= 3
    assert all("import ddmpc_rs as dd" in s for s in SNIPPETS)


@pytest.mark.parametrize("n", range(len(SNIPPETS)))
def test_snippet_runs_on_its_own(n: int, tmp_path: Path) -> None:
    code = PRELUDE + SNIPPETS[n]
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, f"snippet {n}:\n{SNIPPETS[n]}\n{p.stderr}"
    if "save_figures" in SNIPPETS[n]:  # the quick start writes what it says
        assert (tmp_path / "run.csv").stat().st_size > 1000
        assert (tmp_path / "figs" / "fig6_trajectory.svg").exists()
        assert (tmp_path / "figs" / "tracking_error.png").exists()
        assert (tmp_path / "s_curve.gif").read_bytes()[:6] == b"GIF89a"


def test_test_packages_are_hidden_from_the_snippets(tmp_path: Path) -> None:
    code = PRELUDE + "import pytest\n"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode != 0 and "import of pytest halted" in p.stderr
