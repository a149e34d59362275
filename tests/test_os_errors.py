"""Ordinary OS errors are user errors (issue 17, item 6): a path part over 255 bytes in any
CLI option, a read-only or full folder to write into, an upload whose ``source`` would make a
file name too long. Each gives one line naming the option and the file, exit status 2, and
nothing is lost: refused before the work (training, a sweep) and with every file there before
left as it was.

Read-only and full disks are real: a small ``tmpfs`` mounted for the test (root only; the
tests are skipped where ``mount`` is not allowed)."""

from __future__ import annotations

import contextlib
import errno
import os
import subprocess
from pathlib import Path

import pytest

from learch.cli import main
from learch.core.fileio import shown_path, write_atomic, writable_folder
from learch.core.errors import UserError
from learch.core.scenario import load_scenario
from learch.demos.files import load_demonstration, save_demonstration
from learch.expert.demonstrator import Demonstrator

ROOT = Path(__file__).resolve().parent.parent
LONG = "x" * 300
"""A path part over the 255 bytes every common file system allows."""
MODEL = ROOT / "tests" / "shared_cost_model.json"
SPEC = ROOT / "benchmarks" / "sweep_example.yaml"


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("demos")
    scenario = load_scenario("simple-dynamic")
    for seed in range(2):
        save_demonstration(Demonstrator().demonstrate(scenario, seed=seed), folder)
    return folder


def one_line_refusal(capsys, argv: list[str]) -> tuple[str, str]:
    """Run ``learch-nav argv`` in this process; its one stderr line (and stdout), exit 2."""
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("learch-nav: error: "), err
    assert "Traceback" not in err and len(lines[0]) < 400
    return lines[0], out


def cli_cases(tmp: Path, demos: Path) -> dict[str, tuple[list[str], str]]:
    """The nine options of the issue, each given a path with a 300-letter part: argv and the
    option the line must name."""
    long = tmp / LONG
    return {
        "serve --data": (["serve", "--data", str(long / "data"), "--port", "0"], "data folder"),
        "demo --out": (["demo", "--expert", "--scenario", "simple-dynamic", "--count", "1",
                        "--out", str(long)], "--out"),
        "train --out": (["train", "--demos", str(demos), "--n-iter", "1", "--steps", "1",
                         "--out", str(long)], "--out"),
        "train --demos": (["train", "--demos", str(long), "--out", str(tmp / "m")], "--demos"),
        "show --png": (["show", "--scenario", "simple-dynamic", "--png", str(long / "a.png")],
                       "--png"),
        "eval --model": (["eval", "--model", str(long / "m.json"), "--scenario",
                          "simple-dynamic"], "m.json"),
        "eval --demos": (["eval", "--model", str(MODEL), "--scenario", "simple-dynamic",
                          "--episodes", "1", "--demos", str(long)], "--demos"),
        "replay --left": (["replay", "--left", str(long / "m.json"), "--right", str(MODEL),
                           "--scenario", "simple-dynamic", "--out", str(tmp / "r.gif")],
                          "m.json"),
        "sweep --out": (["sweep", "--out", str(long), str(SPEC)], "--out"),
    }


@pytest.mark.parametrize("case", list(cli_cases(Path("/t"), Path("/d"))))
def test_a_name_too_long_in_any_option_is_one_line(case, tmp_path, demos, capsys):
    argv, names = cli_cases(tmp_path, demos)[case]
    line, _ = one_line_refusal(capsys, argv)
    assert "File name too long" in line and names in line
    assert str(tmp_path) in line  # the file is named (its start at least)
    assert not any(p.name.startswith("x" * 255) for p in tmp_path.iterdir())


@contextlib.contextmanager
def tmpfs(where: Path, size: str = "1m"):
    """A fresh ``tmpfs`` of ``size`` mounted at ``where`` (skips the test if not allowed)."""
    where.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                          capture_output=True, text=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()[:80]}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def read_only(where: Path) -> None:
    subprocess.run(["mount", "-o", "remount,ro", str(where)], check=True)


def fill(where: Path) -> None:
    """Fill the file system at ``where`` until it refuses another byte."""
    with open(where / "filler", "wb", buffering=0) as handle:
        with contextlib.suppress(OSError):
            while True:
                handle.write(bytes(4096))
    with pytest.raises(OSError) as error, open(where / "probe", "wb", buffering=0) as handle:
        handle.write(bytes(4096))
    assert error.value.errno == errno.ENOSPC


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("disk", ["read-only", "full"])
@pytest.mark.parametrize("command", ["train", "sweep"])
def test_train_and_sweep_refuse_an_unwritable_out_before_the_work(command, disk, tmp_path,
                                                                  demos, capsys):
    with tmpfs(tmp_path / "disk", "256k") as mount:
        out = mount / "models"
        out.mkdir()
        (out / "learch-N1.json").write_text("a model trained earlier\n")
        before = snapshot(mount)
        read_only(mount) if disk == "read-only" else fill(mount)
        before = snapshot(mount) if disk == "full" else before
        argv = (["train", "--demos", str(demos), "--steps", "1", "--out", str(out)]
                if command == "train" else ["sweep", "--out", str(out), str(SPEC)])
        line, stdout = one_line_refusal(capsys, argv)
        problem = "Read-only file system" if disk == "read-only" else "No space left on device"
        assert line == f"learch-nav: error: {out}: --out: cannot write there: {problem}"
        assert "N=1:" not in stdout and "cell" not in stdout.split("\n", 1)[-1]  # no work done
        assert snapshot(mount) == before  # nothing lost, nothing half-written left


def test_a_full_disk_keeps_the_file_there_before(tmp_path):
    with tmpfs(tmp_path / "disk", "256k") as mount:
        target = mount / "model.json"
        target.write_text("the old model\n")
        fill(mount)
        with pytest.raises(OSError):
            write_atomic(target, "x" * 100_000)
        assert target.read_text() == "the old model\n"
        assert sorted(p.name for p in mount.iterdir()) == ["filler", "model.json", "probe"]


def test_a_target_name_of_255_bytes_is_written_atomically(tmp_path):
    # the temporary file's name (".<name>.<8>.tmp") once passed 255 bytes where the name did not
    target = tmp_path / ("m" * 250 + ".json")
    write_atomic(target, "{}\n")
    assert target.read_text() == "{}\n" and [p.name for p in tmp_path.iterdir()] == [target.name]


def test_writable_folder_names_option_and_folder(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match=r"file: --out: exists and is not a folder$"):
        writable_folder(tmp_path / "file", "--out")
    assert writable_folder(tmp_path / "a" / "b", "--out").is_dir()
    assert list((tmp_path / "a" / "b").iterdir()) == []  # the probe is gone


def test_a_long_path_is_shown_short():
    text = shown_path("/tmp/" + "y" * 5000 + "/end.json")
    assert len(text) <= 200 and text.startswith("/tmp/yyy") and text.endswith("/end.json")
    assert shown_path("/tmp/a\nb") == "/tmp/a\\nb"


# -- uploads -------------------------------------------------------------------------------

@pytest.fixture
def state(tmp_path):
    from learch_app.store import AppState

    return AppState(tmp_path / "data")


def demonstration_text(state, source: str) -> bytes:
    from learch.demos.files import dumps
    import dataclasses

    demo = Demonstrator().demonstrate(state.scenario("simple-dynamic"), seed=0)
    return dumps(dataclasses.replace(demo, source=source))


def test_an_upload_with_a_300_letter_source_is_saved_under_a_short_name(state):
    # the file name is made from the source: 300 letters once made it over 255 bytes
    source = "expert:" + "s" * 300  # any style name is a valid source
    entry = state.upload("long.yaml", demonstration_text(state, source))
    (path,) = list(state.demos_dir.iterdir())
    assert len(path.name.encode()) <= 160 and path.name.startswith("simple-dynamic-expert-sss")
    assert load_demonstration(path).source == source and entry is not None


@pytest.mark.parametrize("disk", ["read-only", "full"])
def test_an_upload_to_an_unwritable_data_folder_is_one_line(state, disk):
    from learch_app.errors import UploadError

    data = demonstration_text(state, "human")
    with tmpfs(state.demos_dir, "256k") as mount:
        read_only(mount) if disk == "read-only" else fill(mount)
        before = snapshot(mount)
        with pytest.raises(UploadError) as refused:
            state.upload("demo.yaml", data)
        message = str(refused.value)
        problem = "Read-only file system" if disk == "read-only" else "No space left on device"
        assert "\n" not in message and message.endswith(f"cannot write file: {problem}")
        assert str(state.demos_dir) in message  # the file it could not write
        assert snapshot(mount) == before
    assert state.entries() == []
