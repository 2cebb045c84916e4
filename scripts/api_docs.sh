#!/usr/bin/env bash
# The Python API reference from the docstrings: pdoc writes it into target/api-docs. Runs in
# the Python on PATH (check.sh calls it inside its venv) and installs pdoc there when it is
# missing (the test extra has it). Any warning fails the script: pdoc's own on stderr, and
# Python's, made errors.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=python
if ! "$PY" -c 'import pdoc' 2>/dev/null; then
    "$PY" -m pip install --quiet pdoc
fi
rm -rf target/api-docs
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! "$PY" -W error -m pdoc ddmpc_rs -o target/api-docs 2>"$log"; then
    cat "$log" >&2
    echo "api_docs.sh: pdoc failed" >&2
    exit 1
fi
if [ -s "$log" ]; then
    cat "$log" >&2
    echo "api_docs.sh: pdoc warned (above)" >&2
    exit 1
fi
echo "api_docs.sh: target/api-docs/index.html"
