#!/usr/bin/env bash
# Run the tests that need no browser against the lowest versions pyproject.toml declares
# (constraints/minimum.txt), in a virtual environment of their own (.venv-minimum), so that a
# declared minimum that no longer works fails here rather than on a user's machine.
# CI runs it after the README's test command; extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv-minimum
echo "== installing learch-nav with its test extra at the declared minimum versions"
. scripts/venv_in.sh
venv_in "$VENV" -c constraints/minimum.txt -e ".[test]"

echo "== running the tests that need no browser at the minimum versions"
echo "   (and not those of marker numerics: their learning outcome depends on the newest numerics)"
. scripts/pytest_in.sh
pytest_in "$VENV" -m "not browser and not numerics" "$@"
