"""``learch-nav serve``: the command line of the app."""

from __future__ import annotations

import subprocess
import sys
import time
import urllib.request

import pytest

from learch.cli import main


def test_unknown_scenario_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["serve", "--port", "0", "--data", str(tmp_path), "--scenario", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]


@pytest.mark.slow
def test_serve_prints_the_url_seeds_demonstrations_and_answers(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-m", "learch", "serve", "--port", "0", "--data", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.monotonic() + 60
        lines = []
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if line.startswith("learch-nav: open "):
                url = line.split()[2]
        assert url is not None, "".join(lines) + process.stderr.read()
        assert url.startswith("http://localhost:")
        assert any(str(tmp_path) in line for line in lines)  # the data folder is printed
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        assert len(list((tmp_path / "demonstrations").glob("complex-expert-*.yaml"))) >= 3
    finally:
        process.terminate()
        process.wait(10)
