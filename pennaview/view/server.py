"""Serve a :class:`~pennaview.view.session.ViewSession` on the loopback until Ctrl-C.

The socket is bound here, to ``127.0.0.1`` only (there is no option for another address), before
the URL is announced, so the page can be opened at once; uvicorn serves it. Ctrl-C (or SIGTERM)
stops the server, then the session (the background analysis and its workers) in every case.
"""

from __future__ import annotations

import contextlib
import secrets
import signal
import socket
import threading
import webbrowser
from collections.abc import Callable, Iterator

from pennaview.view.session import ViewSession

__all__ = ["HOST", "serve", "bind"]

#: The only address the page is served on (the loopback).
HOST = "127.0.0.1"


def bind(port: int = 0) -> socket.socket:
    """A listening TCP socket on ``127.0.0.1:port`` (0: any free port).

    Parameters
    ----------
    port : int
        The port (``--port``); 0 lets the system choose a free one.

    Returns
    -------
    socket.socket
        Bound to :data:`HOST`, listening (backlog 64), not inherited by child processes; the
        port it got is ``sock.getsockname()[1]``. The caller closes it.

    Raises
    ------
    OSError
        The port is taken or not allowed; the message says to choose another or 0.

    Examples
    --------
    >>> s = bind(0); s.getsockname()[0]; s.close()
    '127.0.0.1'
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind((HOST, port))
        sock.listen(64)
    except OSError as exc:
        sock.close()
        raise OSError(f"--port {port}: cannot listen on {HOST}:{port} ({exc.strerror or exc}); "
                      "choose another port or 0 for any free one") from None
    sock.set_inheritable(False)
    return sock


def serve(session: ViewSession, *, port: int = 0, open_browser: bool = True,
          on_ready: Callable[[str], None] | None = None, token: str | None = None) -> None:
    """Serve ``session`` until interrupted; the session is closed on the way out.

    Parameters
    ----------
    session : ViewSession
        What the page shows; closed (:meth:`ViewSession.close
        <pennaview.view.session.ViewSession.close>`) whatever the way out.
    port : int
        ``--port``; 0 picks a free port.
    open_browser : bool
        Open the page in the default browser.
    on_ready : callable, optional
        Called with the page's URL (token included) once the socket listens.
    token : str, optional
        The secret every request must carry; default: 24 random bytes, URL-safe.

    Raises
    ------
    KeyboardInterrupt
        After a clean stop on Ctrl-C or SIGTERM, whenever it came (even before the
        server was listening).
    OSError
        ``port`` cannot be listened on (:func:`bind`).
    """
    import uvicorn

    from pennaview.view.app import build_app

    token = token or secrets.token_urlsafe(24)
    sock = bind(port)
    try:
        actual = sock.getsockname()[1]
        url = f"http://{HOST}:{actual}/?token={token}"
        config = uvicorn.Config(build_app(session, token, actual), log_level="warning", lifespan="off",
                                access_log=False, timeout_graceful_shutdown=2, server_header=False)
        server = uvicorn.Server(config)
        with _signals_stop(server) as caught:
            if on_ready is not None:
                on_ready(url)
            if open_browser:
                threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()
            server.run(sockets=[sock])
        if caught:
            raise KeyboardInterrupt
    finally:
        sock.close()
        session.close()


@contextlib.contextmanager
def _signals_stop(server) -> Iterator[list[int]]:
    """Ctrl-C or SIGTERM asks ``server`` to stop, at any moment, and is listed in the yielded list.

    uvicorn catches both only once its event loop runs; a signal a moment earlier (just after the
    URL is printed) would raise inside asyncio's set-up and print a traceback. Here it only sets
    ``should_exit``, which uvicorn reads before serving.
    """
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return

    def stop(signum, frame):
        caught.append(signum)
        server.should_exit = True

    old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield caught
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
