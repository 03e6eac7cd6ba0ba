"""The web server on a free localhost port: the page, the WebSocket's first messages,
latest-only pushes, and commands checked before they are handed on."""

import asyncio
import json
import threading
import urllib.request

import pytest
import tornado.websocket
from ubot5_console import commands as cmd
from ubot5_console.channels import ChannelBoard
from ubot5_console.rolling_history import RollingHistory
from ubot5_console.web_server import ConsoleServer, WebServerError


@pytest.fixture
def server(tmp_path):
    (tmp_path / "index.html").write_text("<html>console</html>")
    (tmp_path / "app.js").write_text("// js")
    board = ChannelBoard()
    history = RollingHistory(30.0)
    received = []
    got_command = threading.Event()

    def on_command(key, request_id, command):
        received.append((key, request_id, command))
        got_command.set()

    srv = ConsoleServer("127.0.0.1", 0, tmp_path, board, history,
                        lambda: json.dumps({"type": "hello"}), on_command, lambda _t: None)
    board.set("grid", json.dumps({"type": "grid", "width": 3}))
    board.set("state", json.dumps({"type": "state", "seq": 1}))
    history.append(100.0, {"f": [1.0, None]})
    srv.start()
    yield srv, board, history, received, got_command
    srv.stop()


async def _read(conn, timeout_s=5.0):
    text = await asyncio.wait_for(conn.read_message(), timeout_s)
    assert text is not None, "connection closed"
    return json.loads(text)


def test_serves_the_page(server):
    srv = server[0]
    with urllib.request.urlopen(f"http://127.0.0.1:{srv.port}/") as response:
        assert response.read() == b"<html>console</html>"
        assert response.headers["Cache-Control"] == "no-cache"
    with urllib.request.urlopen(f"http://127.0.0.1:{srv.port}/app.js") as response:
        assert "javascript" in response.headers["Content-Type"]
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(f"http://127.0.0.1:{srv.port}/missing.js")
    assert err.value.code == 404


def test_websocket_session(server):
    srv, board, history, received, got_command = server

    async def session():
        conn = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{srv.port}/ws")
        first = [await _read(conn) for _ in range(4)]
        assert [m["type"] for m in first] == ["hello", "grid", "state", "samples"]
        assert first[3]["rows"] == [[100.0, {"f": [1.0, None]}]]
        # Only what changed is pushed: a new state and the new history row, not the grid.
        for seq in range(2, 6):
            board.set("state", json.dumps({"type": "state", "seq": seq}))
        history.append(100.05, {"f": [2.0, 3.0]})
        srv.publish()
        nxt = [await _read(conn) for _ in range(2)]
        assert nxt[0] == {"type": "state", "seq": 5}
        assert nxt[1]["rows"] == [[100.05, {"f": [2.0, 3.0]}]]
        # A malformed command is answered at once and never handed on.
        await conn.write_message(json.dumps({"id": "a", "cmd": "add_goal", "x_m": 1}))
        reply = await _read(conn)
        assert reply["type"] == "reply" and reply["id"] == "a" and not reply["ok"]
        assert "y_m" in reply["message"]
        await conn.write_message("not json")
        assert not (await _read(conn))["ok"]
        await conn.write_message(json.dumps({"id": "b", "cmd": "tare", "arm": "right"}))
        assert await asyncio.to_thread(got_command.wait, 5.0)
        key, request_id, command = received[0]
        assert request_id == "b" and command == cmd.Tare("right")
        srv.reply(key, {"id": "b", "ok": True, "message": "tared"})
        assert await _read(conn) == {"type": "reply", "id": "b", "ok": True, "message": "tared"}
        assert srv.client_count() == 1
        conn.close()

    asyncio.run(session())
    assert len(received) == 1


def test_port_in_use_and_missing_page(server, tmp_path):
    srv = server[0]
    busy = ConsoleServer("127.0.0.1", srv.port, tmp_path, ChannelBoard(), RollingHistory(1.0),
                         lambda: "{}", lambda *a: None, lambda _t: None)
    with pytest.raises(WebServerError, match="cannot listen"):
        busy.start()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(WebServerError, match="no index.html"):
        ConsoleServer("127.0.0.1", 0, empty, ChannelBoard(), RollingHistory(1.0),
                      lambda: "{}", lambda *a: None, lambda _t: None).start()


def test_acknowledgements_bound_what_is_in_transit(server):
    srv, board, history, received, _ = server

    async def session():
        conn = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{srv.port}/ws")
        for _ in range(4):
            await _read(conn)  # hello, grid, state seq 1, samples
        await conn.write_message(json.dumps({"ack": 1}))  # flow control on, nothing unacked
        await asyncio.sleep(0.2)
        for seq in range(2, 12):
            board.set("state", json.dumps({"type": "state", "seq": seq}))
            srv.publish()
            await asyncio.sleep(0.02)
        got = []
        while True:
            try:
                got.append(await _read(conn, 0.5))
            except TimeoutError:
                break
        assert [m["seq"] for m in got if m["type"] == "state"] == [2, 3]
        await conn.write_message(json.dumps({"ack": 2}))
        newest = await _read(conn)
        assert newest == {"type": "state", "seq": 11}
        conn.close()

    asyncio.run(session())
    assert received == []  # acknowledgements are not commands
