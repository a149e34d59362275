#!/usr/bin/env bash
# Run the tests that need no browser against the lowest versions pyproject.toml declares
# (constraints/minimum.txt), in a virtual environment of their own (.venv-minimum), so that a
# declared minimum that no longer works fails here rather than on a user's machine.
# CI runs it after the README's test command; extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
VENV=.venv-minimum
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
echo "== installing learch-nav with its test extra at the declared minimum versions"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q -c constraints/minimum.txt -e ".[test]"
"$VENV/bin/python" -m pip check

echo "== running the tests that need no browser at the minimum versions"
. scripts/pytest_in.sh
pytest_in "$VENV" -m "not browser" "$@"
