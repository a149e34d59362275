"""The install's package names (docs/architecture.md): the app's folder ``app/`` is installed as
``learch_app``, so a project of its own named ``app`` cannot clash with it, and every package
folder of the tree is in ``pyproject.toml``'s list."""
import os
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[1]


def _imports(tmp_path: Path, module: str) -> subprocess.CompletedProcess:
    """Import ``module`` in a fresh interpreter started outside the repository (nothing of the
    tree on the path: only what the install put in site-packages)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-c", f"import {module}"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


def test_the_app_is_installed_as_learch_app_and_app_is_not_importable(tmp_path):
    assert _imports(tmp_path, "learch_app.server").returncode == 0
    missing = _imports(tmp_path, "app")
    assert missing.returncode != 0 and "No module named 'app'" in missing.stderr


def test_every_package_folder_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping = {folder: name for name, folder in config["package-dir"].items()}
    found = set()
    for init in ROOT.glob("*/**/__init__.py"):
        parts = init.parent.relative_to(ROOT).parts
        if parts[0] in {"learch", "app", "static_scenarios"}:
            found.add(".".join((mapping.get(parts[0], parts[0]),) + parts[1:]))
    assert found == set(config["packages"])
