"""The package installs and finds its bundled scenarios; the library never imports viser."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_library_never_imports_viser():
    code = (
        "import importlib, pkgutil, sys, learch, learch.commands\n"
        "for m in pkgutil.walk_packages(learch.__path__, 'learch.'):\n"
        "    if not m.name.endswith('__main__'): importlib.import_module(m.name)\n"
        "import learch.cli; learch.cli.build_parser()\n"
        "assert 'viser' not in sys.modules, 'learch imported viser'\n"
        "print('ok')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


@pytest.mark.slow
def test_plain_install_finds_bundled_scenarios(tmp_path):
    """A regular (non-editable) install carries static_scenarios/ as package data."""
    target = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(ROOT)],
        capture_output=True, text=True,
    )
    assert install.returncode == 0, install.stderr[-2000:]
    assert (target / "static_scenarios" / "complex.yaml").is_file()
    code = (
        "import learch.core.scenario as s, sys\n"
        "names = s.bundled_names()\n"
        "assert str(s.bundled_dir()).startswith(sys.argv[1]), s.bundled_dir()\n"
        "print(' '.join(names))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    result = subprocess.run(
        [sys.executable, "-c", code, str(target)], capture_output=True, text=True, env=env,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    names = result.stdout.split()
    for name in ("simple-dynamic", "simple-static", "gateway-yield", "gateway-cut-in",
                 "complex", "smooth-turn", "trap"):
        assert name in names
