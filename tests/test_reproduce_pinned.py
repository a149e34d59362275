"""The committed results come out again: a quick ``learch-nav reproduce`` gives the committed
quick CSVs (``tests/data/reproduce-quick/``) text for text, at the versions of
``constraints/reproduce.txt``.

The scripted demonstrator stands in for the human teacher in every number compared here.
Every seed is fixed, so the only thing that can move a figure is the code or a library's
version (scikit-learn's stumps, numpy's sums). The comparison therefore runs only where every
pinned package that is installed has its pinned version; elsewhere (the README's test command
with the newest versions, say) it is skipped with the differing versions named, never passed.
``scripts/test_pinned.sh`` installs the pins into ``.venv-pinned`` and runs it with
``LEARCH_NAV_PINNED=required``, under which a version that is not the pinned one fails it.

The ``seconds`` column (wall-clock time) is left out of the committed CSVs and of the
comparison; everything else is compared as text. After an intended change of the results,
``python tests/test_reproduce_pinned.py --record`` (in ``.venv-pinned``) rewrites the
committed CSVs.
"""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PINS = ROOT / "constraints" / "reproduce.txt"
COMMITTED = Path(__file__).resolve().parent / "data" / "reproduce-quick"
PYTHON = (3, 11)
"""The Python the pins were taken with (its minor version)."""
WALL_CLOCK = "seconds"


def read_pins(path: Path = PINS) -> dict[str, str]:
    """``{name: version}`` of a constraints file's ``name==version`` lines."""
    pins = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        if not sep or not name.strip() or not version.strip():
            raise ValueError(f"{path}:{number}: expected name==version, got {line!r}")
        pins[name.strip()] = version.strip()
    return pins


def version_differences(pins: dict[str, str], installed=metadata.version,
                        python: tuple[int, int] = tuple(sys.version_info[:2])) -> list[str]:
    """The installed packages whose version is not the pinned one (and the Python, if it is
    not the pins'), as ``"name installed (pinned version)"``; packages not installed are not
    differences (they cannot change a figure)."""
    found = []
    if python != PYTHON:
        found.append(f"Python {python[0]}.{python[1]} (pinned {PYTHON[0]}.{PYTHON[1]})")
    for name, version in pins.items():
        try:
            have = installed(name)
        except metadata.PackageNotFoundError:
            continue
        if have != version:
            found.append(f"{name} {have} (pinned {version})")
    return found


def comparable(path: Path) -> str:
    """A CSV's text without its wall-clock column, rows as written, lines ending in ``\\n``."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    drop = rows[0].index(WALL_CLOCK) if rows and WALL_CLOCK in rows[0] else None
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    for row in rows:
        writer.writerow(row if drop is None else row[:drop] + row[drop + 1:])
    return out.getvalue()


def first_difference(name: str, expected: str, got: str) -> str:
    """One line naming the CSV, the first differing line and both texts of it."""
    old, new = expected.splitlines(), got.splitlines()
    for number, (a, b) in enumerate(zip(old, new), 1):
        if a != b:
            return f"{name}: line {number} is {b!r}, committed {a!r}"
    return f"{name}: {len(new)} lines, committed {len(old)}"


def quick_reproduce(out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "learch", "reproduce", "--quick",
                           "--no-progress", "--out", str(out)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def pinned_versions():
    """Skip (or, with ``LEARCH_NAV_PINNED=required``, fail) unless the pins are installed."""
    differences = version_differences(read_pins())
    if differences:
        message = (f"not the versions of constraints/reproduce.txt: {', '.join(differences[:4])}"
                   f"{' and more' if len(differences) > 4 else ''}; scripts/test_pinned.sh "
                   "runs this test at those versions")
        if os.environ.get("LEARCH_NAV_PINNED") == "required":
            pytest.fail(message)
        pytest.skip(message)


@pytest.mark.pinned
@pytest.mark.slow
def test_quick_reproduce_gives_the_committed_csvs(pinned_versions, tmp_path):
    result = quick_reproduce(tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    committed = sorted(p.name for p in COMMITTED.glob("*.csv"))
    written = sorted(p.name for p in tmp_path.glob("*.csv"))
    assert written == committed
    wrong = [first_difference(name, (COMMITTED / name).read_text(), comparable(tmp_path / name))
             for name in committed if comparable(tmp_path / name) != (COMMITTED / name).read_text()]
    assert not wrong, f"{len(wrong)} of {len(committed)} CSVs differ: " + "; ".join(wrong)


# --------------------------------------------------------------------------------------------
# The parts of the check, on every run (no reproduce needed)


def test_committed_quick_csvs_are_every_figure_without_the_wall_clock():
    from learch.repro.settings import FIGURES

    names = sorted(p.name for p in COMMITTED.glob("*.csv"))
    assert names == sorted([f"{name}.csv" for name in FIGURES] + ["test_behaviour.csv"])
    for name in names:
        text = (COMMITTED / name).read_text()
        header = text.splitlines()[0].split(",")
        assert WALL_CLOCK not in header, name
        assert len(text.splitlines()) > 1, f"{name}: no data rows"
        assert comparable(COMMITTED / name) == text, f"{name}: not in the compared form"


def test_comparable_drops_only_the_wall_clock_column(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("run,iteration,seconds,eta\r\nA,0,1.25,0.5\r\nA,1,\"2,5\",0.25\r\n")
    assert comparable(path) == "run,iteration,eta\nA,0,0.5\nA,1,0.25\n"
    path.write_text("policy,x\nP,1\n")
    assert comparable(path) == "policy,x\nP,1\n"


def test_first_difference_names_the_line():
    assert first_difference("f.csv", "a\nb\nc\n", "a\nB\nc\n") == (
        "f.csv: line 2 is 'B', committed 'b'")
    assert first_difference("f.csv", "a\nb\n", "a\n") == "f.csv: 1 lines, committed 2"


def test_the_pins_are_read_and_a_different_version_is_named(tmp_path):
    pins = read_pins()
    assert {"numpy", "scikit-learn", "matplotlib", "viser"} <= set(pins)
    assert all(version[0].isdigit() for version in pins.values())
    installed = {"numpy": "9.9.9", "scikit-learn": pins["scikit-learn"]}.__getitem__

    def version(name):
        try:
            return installed(name)
        except KeyError:
            raise metadata.PackageNotFoundError(name) from None

    assert version_differences(pins, version, PYTHON) == [
        f"numpy 9.9.9 (pinned {pins['numpy']})"]
    assert version_differences({"numpy": "9.9.9"}, version, (3, 12)) == [
        "Python 3.12 (pinned 3.11)"]
    bad = tmp_path / "pins.txt"
    bad.write_text("# a comment\nnumpy>=2\n")
    with pytest.raises(ValueError, match=r"pins.txt:2: expected name==version, got 'numpy>=2'"):
        read_pins(bad)


def record() -> None:
    """Run the quick reproduce and write its CSVs, in the compared form, into COMMITTED."""
    from learch.core.fileio import write_atomic

    differences = version_differences(read_pins())
    if differences:
        sys.exit(f"not the pinned versions: {', '.join(differences)}")
    with tempfile.TemporaryDirectory() as folder:
        result = quick_reproduce(Path(folder))
        if result.returncode:
            sys.exit(result.stderr)
        COMMITTED.mkdir(parents=True, exist_ok=True)
        for old in COMMITTED.glob("*.csv"):
            old.unlink()
        for path in sorted(Path(folder).glob("*.csv")):
            write_atomic(COMMITTED / path.name, comparable(path))
            print(f"wrote {COMMITTED / path.name}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--record"]:
        record()
    else:
        sys.exit("usage: python tests/test_reproduce_pinned.py --record")
