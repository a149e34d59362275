#!/usr/bin/env bash
# Run the tests of the Minari datasets (learch-nav export/import --format minari), which need the
# optional extra `minari` (minari[hdf5], h5py): a virtual environment of their own, kept out of
# the core install and of .venv.
#   MINARI_VENV  where that environment lives (default .venv-minari in the repository)
#   PYTHON       the interpreter that creates it (default python3; minari needs Python >= 3.11)
# Extra arguments go to pytest. With LEARCH_NAV_MINARI=required a missing minari fails these
# tests instead of skipping them. Fails when a test fails, and when no test ran.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
VENV="${MINARI_VENV:-.venv-minari}"
if [ ! -x "$VENV/bin/python" ]; then
  echo "== creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
echo "== installing learch-nav with its test and minari extras into $VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q -e ".[test,minari]"

echo "== running the minari tests"
. scripts/pytest_in.sh
LEARCH_NAV_MINARI=required pytest_in "$VENV" -m minari -p no:cacheprovider "$@"
