"""The documentation says only what the repository holds.

The conventions it checks (docs/architecture.md, "Documentation"):

- A markdown table with a measured number in its body (a decimal, or a number with a unit of
  time, size, ratio or share) has a fenced code block with the command behind it in the same
  section, between the heading above the table and the next heading. In benches/README.md the
  section also says ``Measured at commit `HASH`.`` with a commit of the repository. A table of
  settings or definitions is marked ``<!-- not measured -->`` on the line above it.
- A path in backticks or a link that starts with a top-level entry of the repository names a
  file or a directory that exists; ``--example NAME`` and ``examples/NAME.rs`` name an example.
- ``MpcConfig(name=...)`` and ``RobotParams(name=...)`` name fields of those classes.
- No document, bench name or comment refers to a project issue by number or tells history
  ("previously", "used to", "before/after"): history belongs in CHANGELOG.md.
"""

import ast
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def doc_files() -> list[Path]:
    return [ROOT / "README.md", ROOT / "benches" / "README.md", *sorted(ROOT.glob("docs/*.md"))]


# --- sections, tables and commands ---------------------------------------------------------

HEADING = re.compile(r"^#{1,6} ")
FENCE = re.compile(r"^\s*(```|~~~)")
TABLE_ROW = re.compile(r"^\s*\|.*\|\s*$")
SEPARATOR = re.compile(r"^\s*\|[\s:|-]+\|\s*$")
NOT_MEASURED = "<!-- not measured -->"
# A measured number: a decimal, or a number followed by a unit of time, size, ratio or share.
MEASURED = re.compile(r"\d\.\d|\d\s?(?:µs|ms|ns|s\b|%|\u00d7|KiB|MiB|kB|MB|mm\b|runs/s)")
COMMIT_LINE = re.compile(r"^Measured at commit `([0-9a-f]{7,40})`")


def sections(text: str) -> Iterator[tuple[int, list[str]]]:
    """The lines of each section (a heading and what follows it up to the next heading),
    with the 1-based number of its first line; headings inside code blocks do not count."""
    start, lines, fenced = 1, [], False
    for n, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            fenced = not fenced
        if not fenced and HEADING.match(line) and lines:
            yield start, lines
            start, lines = n, []
        lines.append(line)
    if lines:
        yield start, lines


def measured_tables(lines: list[str]) -> list[int]:
    """Indices of the first row of each table with a measured number in its body."""
    found, i, fenced = [], 0, False
    while i < len(lines):
        if FENCE.match(lines[i]):
            fenced = not fenced
        if fenced or not TABLE_ROW.match(lines[i]):
            i += 1
            continue
        first = i
        while i < len(lines) and TABLE_ROW.match(lines[i]):
            i += 1
        body = [r for r in lines[first + 1 : i] if not SEPARATOR.match(r)]
        marked = first > 0 and lines[first - 1].strip() == NOT_MEASURED
        if not marked and any(MEASURED.search(r) for r in body):
            found.append(first)
    return found


def has_command(lines: list[str]) -> bool:
    """Whether the section holds a fenced code block with something in it."""
    block, fenced = [], False
    for line in lines:
        if FENCE.match(line):
            if fenced and any(s.strip() for s in block):
                return True
            fenced, block = not fenced, []
        elif fenced:
            block.append(line)
    return False


def table_problems(name: str, text: str, need_commit: bool) -> list[str]:
    problems = []
    for start, lines in sections(text):
        tables = measured_tables(lines)
        if not tables:
            continue
        where = f"{name}:{start + tables[0]}"
        if not has_command(lines):
            problems.append(f"{where}: a measured table without a command in its section")
        if need_commit and not any(COMMIT_LINE.match(s) for s in lines):
            problems.append(f"{where}: a measured table without 'Measured at commit `…`'")
    return problems


# --- paths and examples --------------------------------------------------------------------


def top_level() -> set[str]:
    return {p.name for p in ROOT.iterdir()} - {".git", "target"}


BACKTICKED = re.compile(r"`([A-Za-z0-9_.\-/]+)`")
CODE_SPAN = re.compile(r"`[^`]*`")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
EXAMPLE_FLAG = re.compile(r"--example[ =]([A-Za-z0-9_]+)")
EXAMPLE_FILE = re.compile(r"(?<![\w/])examples/([A-Za-z0-9_]+)\.rs\b")
# Written by a generator from the settings schema, not kept in the repository.
GENERATED = {ROOT / "docs" / "config.md"}


EXAMPLE_DECLARED = re.compile(r'^\[\[example\]\]\s*\nname\s*=\s*"([A-Za-z0-9_]+)"', re.MULTILINE)


def examples() -> set[str]:
    """The examples cargo finds: the files of `examples/` and the `[[example]]` tables."""
    found = {p.stem for p in ROOT.glob("crates/*/examples/*.rs")}
    for manifest in ROOT.glob("crates/*/Cargo.toml"):
        found.update(EXAMPLE_DECLARED.findall(manifest.read_text()))
    return found


def exists(path: Path) -> bool:
    return path.exists() or path.resolve() in GENERATED


def path_problems(name: str, text: str, doc_dir: Path, tops: set[str]) -> list[str]:
    problems = []
    for n, line in enumerate(text.splitlines(), 1):
        for m in BACKTICKED.finditer(line):
            path = m.group(1).rstrip("/")
            if path.startswith("examples/") and path.endswith(".rs"):
                continue  # an example, checked below
            if "/" in path and path.split("/")[0] in tops and not exists(ROOT / path):
                problems.append(f"{name}:{n}: no such path `{path}`")
        # an indented line is code (`x(k+1)` reads as a link there)
        links = [] if line.startswith("    ") else LINK.finditer(CODE_SPAN.sub("", line))
        for m in links:
            target = m.group(1)
            if "://" in target or target.startswith("mailto:"):
                continue
            if not exists(doc_dir / target):
                problems.append(f"{name}:{n}: broken link ({target})")
        for m in (*EXAMPLE_FLAG.finditer(line), *EXAMPLE_FILE.finditer(line)):
            if m.group(1) not in examples():
                problems.append(f"{name}:{n}: no example {m.group(1)}")
    return problems


# --- settings ------------------------------------------------------------------------------

SETTINGS_CALL = re.compile(r"\b(MpcConfig|RobotParams)\(([^()]*)\)")
KEYWORD = re.compile(r"(?:^|,)\s*([A-Za-z_]\w*)\s*=(?!=)")


def class_fields(cls: str) -> set[str]:
    """The fields of `ddmpc_rs.MpcConfig` or `ddmpc_rs.RobotParams`: from the installed
    package, else from the annotated names of the class in its source."""
    try:
        import dataclasses

        import ddmpc_rs

        return {f.name for f in dataclasses.fields(getattr(ddmpc_rs, cls))}
    except ImportError:
        source = {"MpcConfig": "config.py", "RobotParams": "params.py"}[cls]
        tree = ast.parse((ROOT / "python" / "ddmpc_rs" / source).read_text(encoding="utf-8"))
        node = next(c for c in ast.walk(tree) if isinstance(c, ast.ClassDef) and c.name == cls)
        return {
            s.target.id
            for s in node.body
            if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)
        }


def setting_problems(name: str, text: str, fields: dict[str, set[str]]) -> list[str]:
    problems = []
    for n, line in enumerate(text.splitlines(), 1):
        for m in SETTINGS_CALL.finditer(line):
            for k in KEYWORD.finditer(m.group(2)):
                if k.group(1) not in fields[m.group(1)]:
                    problems.append(f"{name}:{n}: {m.group(1)} has no field {k.group(1)}")
    return problems


# --- issue numbers and history -------------------------------------------------------------

ISSUE = re.compile(
    r"\bissues?\s+#?\d+\b|\b(?:PR|pull request)\s+#?\d+\b|(?<![\w&/#])#\d{1,4}(?![\w-])", re.I
)
HISTORY = re.compile(
    r"\bbefore/after\b|\bpreviously\b|\bused to (?:be|have|take|give|run|read|cost)\b"
    r"|\bformerly\b|\(was\b|\btree before\b",
    re.I,
)


def comment_lines(path: Path) -> Iterator[tuple[int, str]]:
    """The comment text of a Rust, Python or shell file, line by line (a Python docstring's
    lines are taken whole, which is good enough for a word search)."""
    text = path.read_text(encoding="utf-8")
    marker = "//" if path.suffix == ".rs" else "#"
    in_doc = False
    for n, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if path.suffix == ".py" and (in_doc or stripped.startswith(('"""', "r'''", 'r"""'))):
            yield n, line
            quotes = stripped.count('"""') + stripped.count("'''")
            if (in_doc and quotes) or (not in_doc and quotes == 1):
                in_doc = not in_doc
            continue
        i = line.find(marker)
        if i >= 0:
            yield n, line[i:]


def wording_problems(name: str, lines: Iterator[tuple[int, str]], history: bool) -> list[str]:
    problems = []
    for n, line in lines:
        if ISSUE.search(line):
            problems.append(f"{name}:{n}: an issue number: {line.strip()[:90]}")
        if history and HISTORY.search(line):
            problems.append(f"{name}:{n}: history outside CHANGELOG.md: {line.strip()[:90]}")
    return problems


def source_files() -> list[Path]:
    if shutil.which("git") is not None and (ROOT / ".git").exists():
        out = subprocess.run(
            ["git", "ls-files", "-z", "*.rs", "*.py", "*.sh"],
            cwd=ROOT,
            capture_output=True,
            check=True,
        ).stdout.decode()
        return [ROOT / f for f in out.split("\0") if f and (ROOT / f).is_file()]
    found = (p for ext in ("rs", "py", "sh") for p in ROOT.rglob(f"*.{ext}"))
    return [p for p in found if "target" not in p.parts]


# --- the checks on the repository ----------------------------------------------------------


def test_every_measured_table_has_its_command() -> None:
    problems = []
    for doc in doc_files():
        rel = doc.relative_to(ROOT).as_posix()
        text = doc.read_text(encoding="utf-8")
        problems += table_problems(rel, text, need_commit=rel == "benches/README.md")
    assert not problems, "\n".join(problems)


def test_the_commits_named_by_the_benches_exist() -> None:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    text = (ROOT / "benches" / "README.md").read_text(encoding="utf-8")
    commits = {m.group(1) for line in text.splitlines() if (m := COMMIT_LINE.match(line))}
    assert commits
    for c in sorted(commits):
        p = subprocess.run(
            ["git", "cat-file", "-e", f"{c}^{{commit}}"], cwd=ROOT, capture_output=True
        )
        if p.returncode != 0 and (ROOT / ".git" / "shallow").exists():
            pytest.skip("a shallow clone")
        assert p.returncode == 0, f"benches/README.md names commit {c}, not in the repository"


def test_the_docs_name_paths_and_examples_that_exist() -> None:
    tops = top_level()
    problems = []
    for doc in doc_files():
        text = doc.read_text(encoding="utf-8")
        problems += path_problems(doc.relative_to(ROOT).as_posix(), text, doc.parent, tops)
    assert not problems, "\n".join(problems)


def test_the_docs_name_settings_that_exist() -> None:
    fields = {c: class_fields(c) for c in ("MpcConfig", "RobotParams")}
    assert {"N", "solver", "time_limit"} <= fields["MpcConfig"]
    assert {"m", "com_coupling"} <= fields["RobotParams"]
    problems = []
    for doc in doc_files():
        problems += setting_problems(doc.name, doc.read_text(encoding="utf-8"), fields)
    assert not problems, "\n".join(problems)


def test_no_issue_numbers_and_no_history_outside_the_changelog() -> None:
    problems = []
    for doc in doc_files():
        lines = enumerate(doc.read_text(encoding="utf-8").splitlines(), 1)
        problems += wording_problems(doc.relative_to(ROOT).as_posix(), lines, history=True)
    changelog = enumerate((ROOT / "CHANGELOG.md").read_text(encoding="utf-8").splitlines(), 1)
    problems += wording_problems("CHANGELOG.md", changelog, history=False)
    for path in source_files():
        if path.resolve() == Path(__file__).resolve():
            continue
        rel = path.relative_to(ROOT).as_posix()
        problems += wording_problems(rel, comment_lines(path), history=True)
    for path in sorted(ROOT.glob("benches/results/*.csv")):
        lines = enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        problems += wording_problems(path.relative_to(ROOT).as_posix(), lines, history=True)
    assert not problems, "\n".join(problems)


# --- the checker catches what it should ------------------------------------------------------


def test_a_table_without_its_command_is_caught() -> None:
    bad = "# Speed\n\n| N | step |\n|---|---|\n| 5 | 2.1 µs |\n\n## Next\n\n```sh\nrun\n```\n"
    assert len(table_problems("x.md", bad, need_commit=False)) == 1
    good = bad.replace("## Next\n\n", "")
    assert table_problems("x.md", good, need_commit=False) == []
    assert len(table_problems("x.md", good, need_commit=True)) == 1
    with_commit = good + "\nMeasured at commit `" + "29a7" + "13b`.\n"
    assert table_problems("x.md", with_commit, need_commit=True) == []
    marked = bad.replace("| N | step |", NOT_MEASURED + "\n| N | step |")
    assert table_problems("x.md", marked, need_commit=False) == []
    words = "# Parts\n\n| part | what |\n|---|---|\n| `a.rs` | the step |\n"
    assert table_problems("x.md", words, need_commit=False) == []


def test_a_missing_path_or_example_is_caught() -> None:
    tops = top_level()
    text = (
        "See `crates/ddmpc/src/nowhere.rs`, [the page](docs/nowhere.md), "
        "`cargo run --example nowhere` and `examples/nowhere.rs`."
    )
    assert len(path_problems("x.md", text, ROOT, tops)) == 4
    text = "See `crates/ddmpc/src/lib.rs`, [model](docs/model.md#1-x), `--example robustness`."
    assert path_problems("x.md", text, ROOT, tops) == []
    assert path_problems("x.md", "writes `figs/fig6.png` and `run.csv`", ROOT, tops) == []
    assert path_problems("x.md", "    u(k) = x[a](k+1)", ROOT, tops) == []


def test_a_setting_that_is_not_a_field_is_caught() -> None:
    fields = {"MpcConfig": {"N", "max_du"}, "RobotParams": {"m"}}
    assert len(setting_problems("x.md", "`MpcConfig(N=5, max_dU=0.1)`", fields)) == 1
    assert len(setting_problems("x.md", "`dd.RobotParams(mass=3)`", fields)) == 1
    assert setting_problems("x.md", "`MpcConfig(N=5, max_du=0.1)`, `RobotParams()`", fields) == []


def test_issue_numbers_and_history_are_caught() -> None:
    bad = [
        "# the fix of issue 12",
        "// see #12",
        "as in Issues 3 and 4",
        "merged in PR 7",
        "the step previously took 4 µs",
        "it used to be 40 µs",
        "the before/after table",
        "N = 60 (was 40)",
    ]
    for line in bad:
        assert wording_problems("x", iter([(1, line)]), history=True), line
    good = [
        "the tracking error before the solve",
        "a colour #1f77b4 and a link [x](model.md#11-beyond)",
        "the factor is used to solve the rows",
        "step k, then step k + 1",
    ]
    for line in good:
        assert not wording_problems("x", iter([(1, line)]), history=True), line
    assert not wording_problems("x", iter([(1, "previously")]), history=False)
