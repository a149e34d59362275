#!/usr/bin/env bash
# Set up everything the test suite needs on a fresh machine, then run every test.
#   - Debian's chromium for the browser tests (installed with apt-get when running as root);
#   - a virtual environment in .venv with the package and its test extra.
# Fails when a test fails, and when no test ran.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing Debian's chromium for the browser tests"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "== chromium not found and not root: browser tests will be skipped (they never skip in CI)"
  fi
fi

PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "== creating .venv"
  "$PYTHON" -m venv .venv
fi
echo "== installing learch-nav with its test extra"
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"

echo "== running the tests"
. scripts/pytest_in.sh
pytest_in .venv "$@"
