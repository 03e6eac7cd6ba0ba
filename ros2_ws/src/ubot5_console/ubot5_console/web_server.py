"""The console's HTTP and WebSocket server (tornado on its own thread and asyncio loop).

`GET /` serves the page (plain files from `web_root`, no build step); `/ws` is the WebSocket:
the server pushes the channels of a `ChannelBoard` and the rows of a `RollingHistory`
(latest-only, see `channels`), and hands the page's commands, checked by
`commands.parse_command`, to `on_command`. ROS-free.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
from collections.abc import Callable
from pathlib import Path

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import tornado.websocket

from ubot5_console.channels import ChannelBoard, ClientCursor
from ubot5_console.commands import CommandError, parse_command
from ubot5_console.rolling_history import RollingHistory

MAX_COMMAND_BYTES = 64 * 1024


class WebServerError(RuntimeError):
    """The server could not start (port in use, missing page files)."""


class _NoCacheStatic(tornado.web.StaticFileHandler):
    def set_extra_headers(self, path):
        self.set_header("Cache-Control", "no-cache")


class _Socket(tornado.websocket.WebSocketHandler):
    def initialize(self, server: ConsoleServer):
        self._server = server
        self.key = 0
        self.cursor = ClientCursor()
        self.last_row_t: float | None = None

    def open(self):
        self._server._opened(self)

    def on_message(self, message):
        self._server._received(self, message)

    def on_close(self):
        self._server._closed(self)


class ConsoleServer:
    """Serves the page on `host`:`port` (0 = any free port; `port` holds the bound one after
    `start`). `hello()` gives the first message of every connection; `on_command(key,
    request_id, command)` is called on the server thread and must hand off quickly."""

    def __init__(self, host: str, port: int, web_root: Path, board: ChannelBoard,
                 history: RollingHistory, hello: Callable[[], str],
                 on_command: Callable[[int, str, object], None], log: Callable[[str], None]):
        self.host = host
        self.port = port
        self.web_root = Path(web_root)
        self._board = board
        self._history = history
        self._hello = hello
        self._on_command = on_command
        self._log = log
        self._clients: dict[int, _Socket] = {}
        self._clients_lock = threading.Lock()  # read by other threads for statistics
        self._keys = itertools.count(1)
        self._loop: tornado.ioloop.IOLoop | None = None
        self._thread: threading.Thread | None = None
        self._http: tornado.httpserver.HTTPServer | None = None

    # -- from any thread -------------------------------------------------------------------
    def start(self, timeout_s: float = 10.0) -> None:
        if not (self.web_root / "index.html").is_file():
            raise WebServerError(f"no index.html in {self.web_root}")
        try:
            sockets = tornado.netutil.bind_sockets(self.port, self.host)
        except OSError as exc:
            raise WebServerError(f"cannot listen on {self.host}:{self.port}: {exc}") from exc
        self.port = sockets[0].getsockname()[1]
        ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(sockets, ready),
                                        name="console_web", daemon=True)
        self._thread.start()
        if not ready.wait(timeout_s):
            raise WebServerError("the web server thread did not start")

    def publish(self) -> None:
        """Send every client what is new (thread-safe)."""
        if self._loop is not None:
            self._loop.add_callback(self._flush_all)

    def reply(self, key: int, payload: dict) -> None:
        """Send one client a reply to its command (thread-safe)."""
        if self._loop is not None:
            self._loop.add_callback(self._send_reply, key, payload)

    def client_count(self) -> int:
        with self._clients_lock:
            return len(self._clients)

    def client_stats(self) -> dict:
        with self._clients_lock:
            clients = list(self._clients.values())
        return {"clients": len(clients),
                "skipped_publishes": sum(c.cursor.skipped_publishes for c in clients)}

    def quiet(self) -> None:
        """No more log lines (for shutdown)."""
        self._log = lambda _text: None

    def stop(self) -> None:
        loop = self._loop
        if loop is None:
            return
        loop.add_callback(self._shutdown)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._loop = None

    # -- server thread ---------------------------------------------------------------------
    def _run(self, sockets, ready: threading.Event) -> None:
        asyncio.set_event_loop(asyncio.new_event_loop())
        app = tornado.web.Application(
            [(r"/ws", _Socket, {"server": self}),
             (r"/(.*)", _NoCacheStatic, {"path": str(self.web_root),
                                         "default_filename": "index.html"})],
            websocket_max_message_size=MAX_COMMAND_BYTES,
            websocket_ping_interval=10.0, websocket_ping_timeout=10.0)
        self._http = tornado.httpserver.HTTPServer(app)
        self._http.add_sockets(sockets)
        self._loop = tornado.ioloop.IOLoop.current()
        self._loop.add_callback(ready.set)
        self._loop.start()
        self._loop.close(all_fds=True)

    def _shutdown(self) -> None:
        if self._http is not None:
            self._http.stop()
        with self._clients_lock:
            clients = list(self._clients.values())
        for client in clients:
            client.close()
        tornado.ioloop.IOLoop.current().stop()

    def _opened(self, client: _Socket) -> None:
        client.key = next(self._keys)
        with self._clients_lock:
            self._clients[client.key] = client
        client.set_nodelay(True)
        self._log(f"page connected ({client.request.remote_ip}); {len(self._clients)} open")
        self._flush(client, first=self._hello())

    def _closed(self, client: _Socket) -> None:
        with self._clients_lock:
            gone = self._clients.pop(client.key, None) is not None
        if gone:
            self._log(f"page disconnected; {len(self._clients)} open")

    def _received(self, client: _Socket, message) -> None:
        if isinstance(message, bytes):
            message = message.decode("utf-8", errors="replace")
        request_id = ""
        try:
            obj = json.loads(message)
            if isinstance(obj, dict) and "ack" in obj and len(obj) == 1:
                client.cursor.acknowledged()
                if client.cursor.behind and not client.cursor.busy:
                    self._flush(client)
                return
            if isinstance(obj, dict):
                request_id = str(obj.get("id", ""))[:64]
            request_id, command = parse_command(obj)
        except (ValueError, CommandError) as exc:  # json.JSONDecodeError is a ValueError
            self._send_reply(client.key, {"id": request_id, "ok": False,
                                          "message": f"rejected: {exc}"})
            return
        self._on_command(client.key, request_id, command)

    def _send_reply(self, key: int, payload: dict) -> None:
        client = self._clients.get(key)
        if client is not None:
            self._write(client, json.dumps({"type": "reply", **payload}))

    def _flush_all(self) -> None:
        with self._clients_lock:
            clients = list(self._clients.values())
        for client in clients:
            self._flush(client)

    def _flush(self, client: _Socket, first: str | None = None) -> None:
        cursor = client.cursor
        messages = [first] if first is not None else []
        messages += [text for _, text in cursor.take_due(self._board)]
        if cursor.busy and not messages:
            return
        rows = self._history.since(client.last_row_t)
        if rows:
            client.last_row_t = rows[-1][0]
            messages.append(json.dumps({"type": "samples", "rows": rows}))
        for text in messages:
            self._write(client, text)

    def _write(self, client: _Socket, text: str) -> None:
        try:
            future = client.write_message(text)
        except tornado.websocket.WebSocketClosedError:
            self._closed(client)
            return
        client.cursor.in_flight += 1

        def done(f, client=client):
            client.cursor.in_flight -= 1
            if f.cancelled() or f.exception() is not None:
                self._closed(client)
            elif not client.cursor.busy and client.cursor.behind:
                self._flush(client)  # it skipped a publish while busy: send the newest now

        future.add_done_callback(done)
