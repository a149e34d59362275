"""One server per data folder, and a port given that is in use (learch_app.serverlock, learch_app.server;
issue 18 item 2)."""

from __future__ import annotations

import json
import logging
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from learch_app.server import App, AppSettings
from learch_app.serverlock import FILE_NAME, ServerLock, holder
from learch.cli import main
from learch.core.errors import UserError

ROOT = Path(__file__).resolve().parents[1]


def dead_pid() -> int:
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait(30)
    return process.pid


def test_a_second_lock_on_the_folder_is_refused_naming_the_pid(tmp_path):
    first = ServerLock(tmp_path).acquire()
    try:
        assert holder(tmp_path / FILE_NAME) == os.getpid()
        with pytest.raises(UserError) as refused:
            ServerLock(tmp_path).acquire()
        message = str(refused.value)
        assert f"process {os.getpid()}" in message and "\n" not in message
        assert str(tmp_path) in message
    finally:
        first.release()
    assert not (tmp_path / FILE_NAME).exists()
    ServerLock(tmp_path).acquire().release()  # free again


def test_a_stale_lock_is_taken_over(tmp_path, caplog):
    pid = dead_pid()
    (tmp_path / FILE_NAME).write_text(json.dumps({"pid": pid}))
    with caplog.at_level(logging.INFO, logger="learch_app.serverlock"):
        lock = ServerLock(tmp_path).acquire()
    try:
        assert holder(tmp_path / FILE_NAME) == os.getpid()
        assert f"taking over the lock of process {pid}" in caplog.text
    finally:
        lock.release()


def test_a_second_app_on_the_folder_is_refused(tmp_path):
    first = App(AppSettings(data_dir=tmp_path, port=0, expert_demos=0))
    try:
        with pytest.raises(UserError, match=f"already served by process {os.getpid()}"):
            App(AppSettings(data_dir=tmp_path, port=0, expert_demos=0))
    finally:
        first.stop()
    App(AppSettings(data_dir=tmp_path, port=0, expert_demos=0)).stop()


@pytest.mark.slow
def test_serve_on_a_folder_served_by_another_process_is_one_line_and_status_2(tmp_path,
                                                                             capsys):
    holder_code = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(ROOT)!r})
        from learch_app.serverlock import ServerLock
        lock = ServerLock({str(tmp_path)!r}).acquire()
        print("ready", flush=True)
        sys.stdin.read()
    """)
    other = subprocess.Popen([sys.executable, "-c", holder_code], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "ready"
        assert main(["serve", "--port", "0", "--data", str(tmp_path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"already served by process {other.pid}" in err[0]
    finally:
        other.stdin.close()
        other.wait(30)
    assert not (tmp_path / FILE_NAME).exists()  # the other process let it go at exit


def busy_port():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(1)
    return sock, sock.getsockname()[1]


def test_a_port_given_that_is_in_use_is_refused_in_one_line(tmp_path):
    sock, port = busy_port()
    try:
        app = App(AppSettings(data_dir=tmp_path, port=port, port_given=True, expert_demos=0))
        with pytest.raises(UserError) as refused:
            app.start()
        assert str(refused.value).startswith(f"--port {port}: in use")
        assert "\n" not in str(refused.value)
        assert not (tmp_path / FILE_NAME).exists()  # the folder is let go
    finally:
        sock.close()


def test_without_port_given_the_port_chosen_is_said(tmp_path, caplog):
    sock, port = busy_port()
    try:
        with caplog.at_level(logging.INFO, logger="learch_app.server"):
            app = App(AppSettings(data_dir=tmp_path, port=port, expert_demos=0)).start()
        try:
            assert app.port != port
            assert f"port {port} is in use: serving on port {app.port}" in caplog.text
        finally:
            app.stop()
    finally:
        sock.close()
