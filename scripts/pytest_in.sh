# Sourced by the test scripts: `pytest_in VENV ARGS...` runs pytest in VENV with ARGS and exits
# with its status, failing too when no test ran (pytest's status 5).
pytest_in() {
  local venv="$1"
  shift
  set +e
  "$venv/bin/python" -m pytest "$@"
  local status=$?
  set -e
  if [ "$status" = "5" ]; then
    echo "no test ran: failing" >&2
    exit 1
  fi
  exit "$status"
}
