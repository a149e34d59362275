"""Starting the app: the viser server, the shared state, the trainer, one view per tab.

:class:`App` is what ``learch-nav serve`` runs and what the browser tests start in-process
(``port=0``, a temporary data folder, small training settings). On a data folder without
demonstrations of the opening scenario it first saves a few expert demonstrations (the
scripted demonstrator takes well under a second each), so the trainer has N=1 and N=5 models
to show in Compare within a minute.

At start the data folder is checked (:mod:`learch_app.datadir`: usable, or one line and exit status
2; temporary files of interrupted writes removed). Every request passes the app's gate
(:mod:`learch_app.access`, :mod:`learch_app.origins`, applied to viser by :mod:`learch_app.viser_shims`): a
``Host`` naming this machine, the launch's token when one is asked (``serve`` asks for one
beyond loopback), the page's own ``Origin`` for the websocket, uploads refused as soon as
their announced size is over :data:`learch_app.store.MAX_UPLOAD_BYTES`.

The app reports through :mod:`logging` (loggers under ``learch_app``); :func:`serve` sends those
records to the console as ``learch-nav: ...`` lines.
"""

from __future__ import annotations

import dataclasses
import logging
import secrets
import sys
import threading
import time
from pathlib import Path

import viser

from learch_app import datadir, drafts, viser_shims
from learch_app.access import Access
from learch_app.gui import ClientView
from learch_app.origins import OriginPolicy, WILDCARD_HOSTS, host_name, is_loopback, machine_names
from learch_app.serverlock import ServerLock
from learch_app.session import Session
from learch_app.slots import LEARNERS
from learch_app.store import DEFAULT_SCENARIO, MAX_UPLOAD_BYTES, AppState
from learch_app.trainer import TrainSettings, Trainer
from learch.core.errors import UserError
from learch.core.scenario import bundled_names

logger = logging.getLogger(__name__)

LOCALHOST = "127.0.0.1"
TICK_SECONDS = 0.04
"""The replay ticker's period; replays are paced by each episode's speed on top of it, so at
most 25 ticks/s (the page says the rate reached). At 0.02 s a Compare at 30 ticks/s of two
worlds at 1920x1080 left a click on Pause unanswered for 10 s on a 2-core machine."""


def default_data_dir() -> Path:
    import platformdirs

    return Path(platformdirs.user_data_dir("learch-nav"))


@dataclasses.dataclass(frozen=True)
class AppSettings:
    data_dir: Path
    host: str = LOCALHOST
    port: int = 8080
    scenario: str = DEFAULT_SCENARIO
    train: TrainSettings = TrainSettings()
    expert_demos: int = 4
    """Expert demonstrations saved on a data folder that has none of ``scenario``."""
    expert_style: str = "smooth"
    port_given: bool = False
    """``--port`` was given: a port in use is refused instead of viser moving to the next."""
    learner: str = "paper"
    """Which models the app trains (:data:`learch_app.slots.LEARNERS`); ``safe`` keeps its models in
    ``models-safe`` so the two never mix."""
    token: str | None = None
    """The launch's token every request must carry (:mod:`learch_app.access`); ``None``: none."""
    allow_hosts: tuple[str, ...] = ()
    """Names the server answers to besides the machine's own (``--allow-host``)."""

    def access(self) -> Access:
        """The app's gate for these settings."""
        names = machine_names() | {host_name(n) for n in self.allow_hosts}
        return Access(OriginPolicy(self.host, frozenset(names)), token=self.token)


class App:
    """The running app: call :meth:`start`, then :meth:`stop`."""

    def __init__(self, settings: AppSettings):
        """Checks the data folder (:class:`UserError` if unusable) and cleans it."""
        self.settings = settings
        if settings.learner not in LEARNERS:
            raise UserError(f"--learner: unknown learner {settings.learner!r} (choose from "
                            f"{', '.join(LEARNERS)})")
        datadir.prepare(settings.data_dir)
        self.lock = ServerLock(settings.data_dir).acquire()
        """One server per data folder (:mod:`learch_app.serverlock`), held until :meth:`stop`."""
        datadir.clean_temporaries(settings.data_dir)
        models = Path(settings.data_dir) / models_folder(settings.learner)
        train = dataclasses.replace(settings.train, learner_options={
            **LEARNERS[settings.learner], **settings.train.learner_options})
        self.trainer = Trainer(models, train)
        self.state = AppState(settings.data_dir, trainer=self.trainer, models_dir=models,
                              learner=settings.learner)
        self.views: dict[int, ClientView] = {}
        """One view per connected browser tab, by viser client id."""
        self._views_lock = threading.Lock()
        self._stop = threading.Event()
        self.server: viser.ViserServer | None = None
        self._ticker: threading.Thread | None = None

    # ------------------------------------------------------------------ life cycle

    def start(self) -> "App":
        scenario = self.settings.scenario
        if scenario not in bundled_names():
            raise UserError(f"--scenario: unknown scenario {scenario!r} "
                            f"(bundled: {', '.join(bundled_names())})")
        self.state.resume()
        legacy = drafts.legacy_draft(self.settings.data_dir)
        if legacy is not None:
            logger.warning("%s: a draft of an earlier version (one per data folder); drafts "
                           "are now kept per browser tab, so it is not offered", legacy)
        seeded = self.seed_demonstrations()
        if seeded:
            logger.info("saved %d expert demonstrations of %r in %s", seeded, scenario,
                        self.state.demos_dir)
        self.server = viser_shims.guarded_server(
            self.settings.host, self.settings.port, self.settings.access(),
            upload_limit=MAX_UPLOAD_BYTES, on_upload_refused=self._upload_refused)
        asked, bound = self.settings.port, self.server.get_port()
        if asked != 0 and bound != asked:
            if self.settings.port_given:
                self.server.stop()
                self.lock.release()
                raise UserError(f"--port {asked}: in use by another program; give a free "
                                f"port, or leave --port out to take the next free one")
            logger.info("port %d is in use: serving on port %d", asked, bound)
        self.trainer.start()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._ticker = threading.Thread(target=self._tick_loop, name="learch-ticker",
                                        daemon=True)
        self._ticker.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self.trainer.stop()
        self.state.figures.stop()
        if self.server is not None:
            self.server.stop()
        if self._ticker is not None:
            self._ticker.join(2)
        with self._views_lock:
            views, self.views = list(self.views.values()), {}
        for view in views:
            view.close()
            view.session.close()
        self.lock.release()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The address to open on this machine (with the token, if one is asked)."""
        host = self.settings.host
        if host in (LOCALHOST, "localhost") or host.strip("[]") in WILDCARD_HOSTS:
            host = "localhost"
        return self.url_for(host)

    def url_for(self, host: str) -> str:
        """The app's address by the name ``host`` (with the token, if one is asked)."""
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        token = self.settings.token
        return f"http://{host}:{self.port}" + (f"/?token={token}" if token else "")

    def seed_demonstrations(self) -> int:
        """Expert demonstrations of the opening scenario if the data folder has none of it."""
        name = self.settings.scenario
        if self.state.entries(name) or self.settings.expert_demos <= 0:
            return 0
        from learch.expert.demonstrator import Demonstrator

        scenario = self.state.scenario(name)
        demonstrator = Demonstrator(style=self.settings.expert_style)
        starts = list(scenario.starts)
        count = 0
        for i in range(self.settings.expert_demos):
            start = starts[i % len(starts)]
            try:
                demo = demonstrator.demonstrate(scenario, start=start, seed=i)
            except UserError as error:
                logger.warning("no expert demonstration from %s: %s", start, error)
                continue
            self.state.save(demo)
            count += 1
        return count

    # ------------------------------------------------------------------ clients

    def _connect(self, client: viser.ClientHandle) -> None:
        viser_shims.wake_client_on_loop(client)
        tab = viser_shims.tab_id(self.server, client)
        with self._views_lock:
            if tab is not None and any(v.session.tab == tab for v in self.views.values()):
                tab = None  # a duplicated browser tab: its drafts are the first view's
        session = Session(self.state, scenario=self.settings.scenario, seed=client.client_id,
                          tab=tab)
        view = ClientView(client, session)
        with self._views_lock:
            self.views[client.client_id] = view

    def _upload_refused(self, client: viser.ClientHandle, name: str, reason: str) -> None:
        """An upload the gate refused at its announcement (too large): tell its page."""
        with self._views_lock:
            view = self.views.get(client.client_id)
        if view is not None:
            view.page.notify("Upload refused", f"{name}: {reason}", color="red")

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._views_lock:
            view = self.views.pop(client.client_id, None)
        if view is not None:
            view.close()
            view.session.close()

    def _tick_loop(self) -> None:
        while not self._stop.wait(TICK_SECONDS):
            with self._views_lock:
                views = list(self.views.values())
            now = time.monotonic()
            for view in views:
                try:
                    view.tick(now)
                except Exception:  # one broken tab must not stop the others' replays
                    if not self._stop.is_set():
                        logger.exception("client %s: the replay tick failed",
                                         view.client.client_id)


class _ConsoleFormatter(logging.Formatter):
    """``learch-nav: message``; warnings and errors say so (``learch-nav: warning: ...``)."""

    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        if record.levelno >= logging.WARNING:
            return f"learch-nav: {record.levelname.lower()}: {text}"
        return f"learch-nav: {text}"


def configure_logging(level: int = logging.INFO) -> None:
    """Send the app's log records (loggers under ``learch_app``) to stderr, one line each (with the
    traceback of an unexpected error)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_ConsoleFormatter("%(message)s"))
    root = logging.getLogger("learch_app")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


def models_folder(learner: str) -> str:
    """The data folder's sub-folder of the models of ``learner``."""
    return "models" if learner == "paper" else f"models-{learner}"


DEFAULT_PORT = 8080


def launch_settings(host: str, port: int | None, data_dir: Path, scenario: str | None,
                    learner: str, token: bool | None,
                    allow_hosts: tuple[str, ...]) -> AppSettings:
    """The settings of one ``serve``: a new token (:func:`secrets.token_urlsafe`) when
    ``token`` asks for one, or by default beyond loopback; a warning beyond loopback without
    one. :class:`UserError` for a bad ``--allow-host``. ``port=None``: 8080, or the next free
    port (said on the console); a port given that is in use is refused."""
    port_given = port is not None
    port = DEFAULT_PORT if port is None else port
    allow_hosts = tuple(host_name(name) for name in allow_hosts)
    local = is_loopback(host)
    if token is None:
        token = not local
    if not local and not token:
        logger.warning("binding %s without a token (--no-token): anyone who can reach this "
                       "machine on port %s can use the app and write to %s", host, port,
                       data_dir)
    elif not local:
        logger.info("binding %s: other machines can reach the app; it asks for the token "
                    "in the address below", host)
    return AppSettings(data_dir=data_dir, host=host, port=port, port_given=port_given,
                       scenario=scenario or DEFAULT_SCENARIO, learner=learner,
                       token=secrets.token_urlsafe(32) if token else None,
                       allow_hosts=allow_hosts)


def serve(host: str = LOCALHOST, port: int | None = None, data: str | Path | None = None,
          scenario: str | None = None, learner: str = "paper", token: bool | None = None,
          allow_hosts: tuple[str, ...] = ()) -> int:
    """Run the app until interrupted (``learch-nav serve``). ``token``: ask every request
    for the launch's token (default: beyond loopback only)."""
    configure_logging()
    data_dir = Path(data).expanduser() if data else default_data_dir()
    settings = launch_settings(host, port, data_dir, scenario, learner, token, allow_hosts)
    print(f"learch-nav: data folder {data_dir}")
    app = App(settings).start()
    print(f"learch-nav: open {app.url}  (Ctrl+C to stop)", flush=True)
    if not is_loopback(host):
        name = host if host.strip("[]") not in WILDCARD_HOSTS else max(machine_names(), key=len)
        print(f"learch-nav: from another machine: {app.url_for(name)}", flush=True)
    try:
        while True:
            time.sleep(1)
    finally:
        app.stop()
