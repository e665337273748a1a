"""The page's web application (Starlette): a token on every request, fixed routes, own assets.

Security, as the README states it:

- every request must carry the session's random token (``?token=`` or the
  ``X-Pennaview-Token`` header); any other gets 403 and nothing else;
- the ``Host`` header must name this machine's loopback (``127.0.0.1`` or ``localhost``), so a
  page elsewhere cannot reach the server through a rebinding DNS name;
- the routes are fixed; the assets are read from the package once, at start, into memory, and
  looked up by name: no part of a request reaches the file system; the only file served is the
  input the session was started with (its frames);
- responses forbid caching, sniffing, framing, referrers and any resource from elsewhere
  (``Content-Security-Policy``).
"""

from __future__ import annotations

import hmac
import json
from importlib import resources
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import JSONResponse, PlainTextResponse, Response
from starlette.routing import Route

from pennaview.errors import PennaviewError
from pennaview.view.session import ViewSession

__all__ = ["build_app", "ASSETS", "TOKEN_HEADER"]

#: The request header that may carry the token instead of ``?token=`` (lower case, as ASGI gives it).
TOKEN_HEADER = "x-pennaview-token"
#: The page's own files, by name, with their media types.
ASSETS = {"view.js": "text/javascript", "view.css": "text/css", "plots.js": "text/javascript"}
_SECURITY_HEADERS = [
    (b"content-security-policy", b"default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
                                 b"connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"cache-control", b"no-store"),
    (b"x-frame-options", b"DENY"),
]


def _load_assets() -> dict[str, bytes]:
    root = resources.files("pennaview.view") / "assets"
    out = {name: (root / name).read_bytes() for name in ASSETS}
    out["index.html"] = (root / "index.html").read_bytes()
    return out


class _Guard:
    """ASGI middleware: refuse a request without the token or with a foreign ``Host``."""

    def __init__(self, app, token: str, hosts: set[str]) -> None:
        self.app, self.token, self.hosts = app, token.encode(), {h.encode() for h in hosts}

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            if scope["type"] == "lifespan":
                return await self.app(scope, receive, send)
            return  # no websockets
        headers = dict(scope.get("headers") or [])
        given = headers.get(TOKEN_HEADER.encode())
        if given is None:
            values = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
            given = values[0].encode("latin-1", "replace") if values else b""
        host_ok = headers.get(b"host", b"") in self.hosts
        if not host_ok or not hmac.compare_digest(given, self.token):
            why = "forbidden: this page needs the token from the URL `pennaview view` printed"
            await PlainTextResponse(why if host_ok else "forbidden: unknown host", status_code=403)(scope, receive, send)
            return

        async def send_secure(message):
            if message["type"] == "http.response.start":
                message = dict(message)
                message["headers"] = list(message.get("headers", [])) + _SECURITY_HEADERS
            await send(message)

        await self.app(scope, receive, send_secure)


def _int(request: Request, name: str, default: int = 0) -> int:
    try:
        return int(request.query_params.get(name, default))
    except ValueError:
        raise ValueError(f"`{name}` must be an integer") from None


def build_app(session: ViewSession, token: str, port: int):
    """The ASGI application serving ``session`` on ``127.0.0.1:port`` to holders of ``token``.

    Parameters
    ----------
    session : ViewSession
        What the page shows; its slow calls (measuring, reading, encoding, exporting) run in
        Starlette's thread pool.
    token : str
        The secret every request must carry (``?token=`` or the :data:`TOKEN_HEADER`
        header); it is written into the page, so the page's own requests carry it.
    port : int
        The port the server listens on: the ``Host`` header must be ``127.0.0.1:port`` or
        ``localhost:port``.

    Returns
    -------
    ASGI application
        A callable ``app(scope, receive, send)``. A request without the right token, or with
        another ``Host``, gets a plain-text 403; a websocket is dropped; every other response
        carries the security headers of the module's docstring.

    Notes
    -----
    The routes (``GET`` unless said; bad input gets ``{"error": message}`` with the status
    given):

    ``/``
        The page (``index.html`` with the token filled in).
    ``/assets/{name}``
        One of :data:`ASSETS`, from memory; any other name 404.
    ``/api/info``
        :meth:`ViewSession.info <pennaview.view.session.ViewSession.info>`.
    ``POST /api/measure``
        Body ``{"frame": int, "roi": "x,y,w,h" | [x, y, w, h] | null, "rise": "right" |
        "left" | "auto" | null, "apply": bool}`` (each optional):
        :meth:`ViewSession.measure <pennaview.view.session.ViewSession.measure>`, with
        ``command`` (the reproducing command line) and ``generation`` (the background run's, 0
        for a still) added; 400 for a bad body, region, direction or frame.
    ``/api/frame?k=K``
        Frame ``K`` as PNG (a still) or JPEG (a loop)
        (:meth:`~pennaview.view.session.ViewSession.frame_image`); 404 when there is none (or
        ``K`` is not an integer).
    ``/api/series?since=N``
        The background run's records from the ``N``-th on, with its state
        (:meth:`~pennaview.view.session.ViewSession.series`).
    ``/api/segments?frame=K``
        ``{"frame", "segments", "generation"}``: the fascicle segments of the frame shown
        (:meth:`~pennaview.view.session.ViewSession.segments`); 404 as for ``/api/frame``.
    ``/api/tracked``
        The tracked series so far (:meth:`~pennaview.view.session.ViewSession.tracked`).
    ``/export/{what}``
        A download, named after the input's stem: ``result.json``, ``result.csv``,
        ``result.xlsx`` (``STEM-view.*``), ``overlay.png?frame=K`` (``STEM-overlay-K.png``),
        ``command.txt`` (``STEM-command.txt``); 400 when the export fails, 404 for any other
        ``what``.

    Examples
    --------
    >>> import asyncio, tempfile, pathlib, cv2
    >>> from pennaview.phantom import make_phantom
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.png"
    >>> _ = cv2.imwrite(str(p), (make_phantom(seed=1).pixels * 255).astype("uint8"))
    >>> app = build_app(ViewSession(p), "s3cret", 8000)
    >>> async def status(target, host=b"127.0.0.1:8000"):
    ...     sent = []
    ...     async def receive():
    ...         return {"type": "http.request", "body": b""}
    ...     async def send(message):
    ...         sent.append(message)
    ...     path, _, query = target.partition("?")
    ...     await app({"type": "http", "method": "GET", "path": path, "query_string": query.encode(),
    ...                "headers": [(b"host", host)]}, receive, send)
    ...     return sent[0]["status"]
    >>> [asyncio.run(status(t)) for t in ("/api/info", "/api/info?token=s3cret", "/assets/../app.py?token=s3cret")]
    [403, 200, 404]
    >>> asyncio.run(status("/api/info?token=s3cret", host=b"attacker.example"))
    403
    """
    assets = _load_assets()
    index = assets["index.html"].replace(b"{{token}}", token.encode())

    async def page(request: Request):
        return Response(index, media_type="text/html; charset=utf-8")

    async def asset(request: Request):
        name = request.path_params["name"]
        if name not in ASSETS:  # looked up, never opened
            return PlainTextResponse("not found", status_code=404)
        return Response(assets[name], media_type=ASSETS[name] + "; charset=utf-8")

    def _error(exc: Exception, status: int = 400):
        return JSONResponse({"error": " ".join(str(exc).split()) or type(exc).__name__}, status_code=status)

    async def info(request: Request):
        return JSONResponse(await run_in_threadpool(session.info))

    async def measure(request: Request):
        try:
            body = json.loads(await request.body() or b"{}")
            if not isinstance(body, dict):
                raise ValueError("the request body must be a JSON object {frame, roi, rise, apply}")
            rise = body.get("rise")
            frame = body.get("frame", 0)
            if isinstance(frame, bool) or not isinstance(frame, int):
                raise ValueError(f"`frame` must be a whole number, got {frame!r}")
            out = await run_in_threadpool(session.measure, frame=frame, roi=body.get("roi"),
                                          rise=None if rise in (None, "auto") else rise, apply=bool(body.get("apply")))
            out["command"] = session.command()
            out["generation"] = session.loop.generation if session.loop is not None else 0
        except (PennaviewError, ValueError, IndexError, TypeError) as exc:
            return _error(exc)
        return JSONResponse(out)

    async def frame(request: Request):
        try:
            data, media = await run_in_threadpool(session.frame_image, _int(request, "k"))
        except (PennaviewError, ValueError, IndexError) as exc:
            return _error(exc, 404)
        return Response(data, media_type=media)

    async def segments(request: Request):
        try:
            k = _int(request, "frame")
            return JSONResponse({"frame": k, "segments": await run_in_threadpool(session.segments, k),
                                 "generation": session.loop.generation if session.loop is not None else 0})
        except (PennaviewError, ValueError, IndexError) as exc:
            return _error(exc, 404)

    async def series(request: Request):
        try:
            since = _int(request, "since")
        except ValueError as exc:
            return _error(exc)
        return Response(await run_in_threadpool(session.series, since), media_type="application/json")

    async def tracked(request: Request):
        return JSONResponse(await run_in_threadpool(session.tracked))

    stem = session.path.stem or "pennaview"

    def _download(data: bytes, media: str, name: str) -> Response:
        return Response(data, media_type=media, headers={"content-disposition": f'attachment; filename="{name}"'})

    async def export(request: Request):
        what = request.path_params["what"]
        try:
            if what == "result.json":
                return _download(await run_in_threadpool(session.export_json), "application/json", f"{stem}-view.json")
            if what == "result.csv":
                return _download(await run_in_threadpool(session.export_csv), "text/csv", f"{stem}-view.csv")
            if what == "result.xlsx":
                return _download(await run_in_threadpool(session.export_xlsx),
                                 "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet",
                                 f"{stem}-view.xlsx")
            if what == "overlay.png":
                k = _int(request, "frame")
                return _download(await run_in_threadpool(session.overlay_png, k), "image/png", f"{stem}-overlay-{k}.png")
            if what == "command.txt":
                return _download((session.command() + "\n").encode(), "text/plain", f"{stem}-command.txt")
        except (PennaviewError, ValueError, IndexError) as exc:
            return _error(exc)
        return PlainTextResponse("not found", status_code=404)

    routes = [
        Route("/", page),
        Route("/assets/{name}", asset),
        Route("/api/info", info),
        Route("/api/measure", measure, methods=["POST"]),
        Route("/api/frame", frame),
        Route("/api/series", series),
        Route("/api/segments", segments),
        Route("/api/tracked", tracked),
        Route("/export/{what}", export),
    ]
    app = Starlette(routes=routes)
    hosts = {f"127.0.0.1:{port}", f"localhost:{port}"}
    return _Guard(app, token, hosts)
