"""One server per data folder (docs/design.md §6; issue 18 item 2).

Two servers on one data folder trained into the same models and removed each other's
temporary files. :class:`ServerLock` holds ``<data>/server.lock`` for as long as the app
runs: the file says which process holds it (``{"pid": 1234, "started": "..."}``) and is
locked with ``fcntl.flock``, which the system releases when the process ends, however it
ends. So:

* a second server on the folder is refused in one line naming the process that holds it;
* a lock file left by a process that has gone (killed, crashed, the machine restarted) is
  *stale*: it holds no ``flock``, and the next server takes it over (and says so).

(``learch_app.locking`` is unrelated: the thread locks of one process.) Where ``fcntl`` is missing
(Windows), the pid in the file decides: a live pid refuses, a dead one is taken over.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from learch.core.errors import UserError
from learch.demos.files import now_iso

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Linux or macOS
    fcntl = None

logger = logging.getLogger(__name__)

FILE_NAME = "server.lock"


def pid_alive(pid: int) -> bool:
    """Whether a process of that id runs on this machine."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    except OSError:
        return False
    return True


def holder(path: Path) -> int | None:
    """The pid written in a lock file, or ``None`` (no file, or not one of ours)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    pid = data.get("pid") if isinstance(data, dict) else None
    return pid if isinstance(pid, int) and not isinstance(pid, bool) else None


class ServerLock:
    """``acquire()`` the data folder for this process, ``release()`` it at the end."""

    def __init__(self, data_dir: Path | str):
        self.path = Path(data_dir) / FILE_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _refuse(self, pid: int | None) -> UserError:
        who = f"process {pid}" if pid is not None else "another process"
        return UserError(f"data folder {self.path.parent}: already served by {who} (lock "
                         f"{self.path}); stop that server, or give another --data")

    def acquire(self) -> "ServerLock":
        """Hold the lock; :class:`UserError` (one line, naming the pid) if a live server
        holds it."""
        for _ in range(5):  # the file was removed by a server stopping meanwhile: again
            if self._acquire_once():
                return self
        raise self._refuse(holder(self.path))

    def _acquire_once(self) -> bool:
        if self.held:
            return True
        previous = holder(self.path)
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            raise UserError(f"{self.path}: cannot be created: "
                            f"{error.strerror or error}") from None
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    raise self._refuse(holder(self.path)) from None
                try:
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    return False
            elif previous is not None and previous != os.getpid() and pid_alive(previous):
                raise self._refuse(previous)
            if previous is not None and previous != os.getpid():
                logger.info("%s: taking over the lock of process %d, which has stopped",
                            self.path, previous)
            record = json.dumps({"pid": os.getpid(), "started": now_iso()}) + "\n"
            os.ftruncate(fd, 0)
            os.pwrite(fd, record.encode("utf-8"), 0)
            os.fsync(fd)
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return True

    def release(self) -> None:
        """Let the folder go (the file is removed: the next server starts without a note)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if holder(self.path) == os.getpid():
                self.path.unlink(missing_ok=True)
        except OSError as error:
            logger.warning("%s: could not be removed (%s)", self.path, error.strerror or error)
        finally:
            os.close(fd)  # releases the flock

    def __del__(self):  # an App built and never stopped (a test) lets the folder go
        try:
            self.release()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
