# Sourced by the test scripts: `venv_in VENV PIP-INSTALL-ARGS...` creates the virtual environment
# VENV if it is missing (with $PYTHON, default python3), upgrades its pip, installs the arguments
# into it and checks that the installed packages fit together (pip check).
venv_in() {
  local venv="$1"
  shift
  if [ ! -x "$venv/bin/python" ]; then
    echo "== creating $venv"
    "${PYTHON:-python3}" -m venv "$venv"
  fi
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/python" -m pip install -q "$@"
  "$venv/bin/python" -m pip check
}
