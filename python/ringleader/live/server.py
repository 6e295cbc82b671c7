"""The page's server: the static page (shipped in the package: ``live/static/``) over HTTP and
one WebSocket (``/ws``) per open page, on one port, with the ``websockets`` package only, in a
thread of its own (its own asyncio loop) beside the orchestrator (docs/live.md).

The orchestrator hands it a frame now and then (:meth:`LiveServer.publish`: a reference handed
over, the JSON encoded here); every page gets the newest frame when it is ready for one (a slow
page skips frames, it never holds anything up). What a page asks for (an action) is queued for the
orchestrator's loop (:meth:`LiveServer.take_requests`), which answers each; a replay
(``ringleader view``) answers in this thread instead (``handler``).
"""

from __future__ import annotations

import asyncio
import json
import math
import queue
import threading
from pathlib import Path
from typing import Any, Callable, Optional

__all__ = ["ListenError", "LiveServer", "parse_listen", "STATIC", "MAX_MESSAGE"]


class ListenError(OSError):
    """A page's or Foxglove's port that cannot be had (in use, an address not of this host):
    the environment refused, so the commands say it in one line naming the flag and exit 1, as
    for any error of the operating system (bad input exits 2)."""

STATIC = Path(__file__).resolve().parent / "static"
MAX_MESSAGE = 64 * 1024  # bytes of one message from a page (an action is ~100)
MAX_PENDING = 64  # actions waiting for the orchestrator; more are refused
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}


def parse_listen(text: str, flag: str = "--live") -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); host defaults to 127.0.0.1. ValueError names the flag."""
    host, sep, port = str(text).rpartition(":")
    if not sep:
        host = "127.0.0.1"
    host = host.strip("[]") or "127.0.0.1"
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"{flag}: not [HOST:]PORT: {text!r}") from None
    if not 0 <= p <= 65535:
        raise ValueError(f"{flag}: port must be 0..65535, got {p}")
    return host, p


def _clean(o: Any) -> Any:
    """A copy strict JSON can hold (a value that is not finite becomes null)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number")


def dumps(o: Any) -> str:
    try:
        return json.dumps(o, separators=(",", ":"), allow_nan=False)
    except ValueError:
        return json.dumps(_clean(o), separators=(",", ":"), allow_nan=False)


class LiveServer:
    """``hello``: the page's fixed facts (sent first on every connection); ``handler``: None for
    a live run (actions are queued for :meth:`take_requests`), or a function of one request
    (a dict) returning the reply (a dict) for a replay."""

    def __init__(self, host: str, port: int, hello: dict,
                 handler: Optional[Callable[[dict], dict]] = None) -> None:
        self.host, self.port = host, int(port)
        self._hello = dumps(hello)
        self._handler = handler
        self._requests: queue.Queue = queue.Queue(maxsize=MAX_PENDING)
        self._latest: Optional[str] = None
        self._version = 0
        # a frame's "links" (live.links: measured per-link figures, a few times a second) is
        # kept apart: a page that skips frames still gets the newest one
        self._links: Optional[str] = None
        self._links_version = 0
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._changed: Optional[asyncio.Condition] = None
        self._stop: Optional[asyncio.Event] = None
        self._thread: Optional[threading.Thread] = None
        self._ready = threading.Event()
        self._error: Optional[BaseException] = None
        self.clients = 0
        self.frames_sent = 0
        self._files = {"/" + p.name: p for p in STATIC.iterdir() if p.is_file()}
        self._files["/"] = STATIC / "index.html"

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    # -- the server's thread --------------------------------------------------------------------
    def start(self) -> str:
        """Listen (OSError if the port cannot be had) and serve from a thread; returns the URL."""
        self._thread = threading.Thread(target=self._run, name="ringleader-live", daemon=True)
        self._thread.start()
        self._ready.wait(30.0)
        if self._error is not None:
            raise self._error
        return self.url

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as e:  # (a bind failure before ready: reported by start())
            if not self._ready.is_set():
                self._error = e
                self._ready.set()

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._changed = asyncio.Condition()
        self._stop = asyncio.Event()
        async with serve(self._connection, self.host, self.port, max_size=MAX_MESSAGE,
                         process_request=self._http, ping_interval=20, ping_timeout=20,
                         max_queue=16) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop.wait()

    def _http(self, connection, request):
        """A plain HTTP request: one of the static files (or 404); ``/ws``: the WebSocket."""
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        path = request.path.split("?", 1)[0]
        if path == "/ws":
            return None
        f = self._files.get(path)
        if f is None:
            return connection.respond(404, "not found\n")
        body = f.read_bytes()
        return Response(200, "OK", Headers([
            ("Content-Type", _TYPES.get(f.suffix, "application/octet-stream")),
            ("Content-Length", str(len(body))), ("Cache-Control", "no-store"),
            ("Connection", "close")]), body)

    async def _connection(self, ws) -> None:
        self.clients += 1
        sender = asyncio.ensure_future(self._sender(ws))
        try:
            await ws.send(self._hello)
            async for raw in ws:
                await self._on_message(ws, raw)
        except Exception:  # a page that goes away, or sends what is not JSON: its own loss
            pass
        finally:
            sender.cancel()
            self.clients -= 1

    async def _sender(self, ws) -> None:
        seen = seen_links = -1
        try:
            while True:
                async with self._changed:
                    await self._changed.wait_for(lambda: self._version != seen)
                    seen, text = self._version, self._latest
                    links, lv = self._links, self._links_version
                if links is not None and lv != seen_links:
                    seen_links = lv
                    await ws.send(links)
                if text is not None:
                    await ws.send(text)
                    self.frames_sent += 1
        except Exception:
            pass

    async def _on_message(self, ws, raw) -> None:
        try:
            req = json.loads(raw, parse_constant=_no_constant)  # (NaN, Infinity: dropped)
        except (ValueError, TypeError, RecursionError):
            return
        if not isinstance(req, dict):
            return
        if self._handler is not None:
            try:
                reply = self._handler(req)
            except Exception as e:  # a replay's own bug must not end the page's connection
                reply = {"type": "reply", "ok": False, "message": f"error: {e}"[:300]}
            if reply is not None:
                reply.setdefault("req", req.get("req"))
                await ws.send(dumps(reply))
            return
        if req.get("type") != "action":
            return
        loop = asyncio.get_running_loop()

        def answer(ok: bool, message: str = "") -> None:  # from the orchestrator's thread
            text = dumps({"type": "reply", "req": req.get("req"), "ok": bool(ok),
                          "action": req.get("action"), "robot": req.get("robot"),
                          "message": str(message)})
            loop.call_soon_threadsafe(lambda: asyncio.ensure_future(self._send(ws, text)))

        try:
            self._requests.put_nowait((req, answer))
        except queue.Full:
            answer(False, "too many actions waiting; try again")

    @staticmethod
    async def _send(ws, text: str) -> None:
        try:
            await ws.send(text)
        except Exception:
            pass

    async def _set(self, text: str, links: Optional[str] = None) -> None:
        async with self._changed:
            if links is not None:
                self._links = links
                self._links_version += 1
            self._latest = text
            self._version += 1
            self._changed.notify_all()

    # -- from the orchestrator's thread ---------------------------------------------------------
    def publish(self, frame: dict) -> None:
        """Hand over the newest frame (encoded in the server's thread; nothing waits)."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return

        def go() -> None:
            links = frame.get("links") if isinstance(frame, dict) else None
            if links is not None:
                rest = {k: v for k, v in frame.items() if k != "links"}
                asyncio.ensure_future(self._set(dumps(rest), dumps(links)))
            else:
                asyncio.ensure_future(self._set(dumps(frame)))

        try:
            loop.call_soon_threadsafe(go)
        except RuntimeError:  # the loop closed meanwhile
            pass

    def take_requests(self) -> list:
        """The actions the pages asked for since the last call: [(request, answer(ok, msg))]."""
        out = []
        while True:
            try:
                out.append(self._requests.get_nowait())
            except queue.Empty:
                return out

    def stop(self) -> None:
        loop = self._loop
        if loop is not None and not loop.is_closed() and self._stop is not None:
            try:
                loop.call_soon_threadsafe(self._stop.set)
            except RuntimeError:
                pass
        if self._thread is not None:
            self._thread.join(5.0)
