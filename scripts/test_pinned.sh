#!/usr/bin/env bash
# Check that the committed reproduction results still come out: install the exact versions of
# constraints/reproduce.txt into a virtual environment of their own (.venv-pinned), run a quick
# `learch-nav reproduce` and compare its CSVs with the committed ones in tests/data/reproduce-quick/,
# text for text (tests/test_reproduce_pinned.py, marker `pinned`). With LEARCH_NAV_PINNED=required
# an installed version that is not the pinned one fails the test instead of skipping it.
# CI runs it after the minimum-versions job; extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv-pinned
echo "== installing learch-nav with its test extra at the versions of constraints/reproduce.txt"
. scripts/venv_in.sh
venv_in "$VENV" -c constraints/reproduce.txt -e ".[test]"

echo "== comparing a quick reproduce run with the committed quick CSVs"
. scripts/pytest_in.sh
LEARCH_NAV_PINNED=required pytest_in "$VENV" -m pinned -p no:cacheprovider "$@"
