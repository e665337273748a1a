"""``pennaview view``: a local web page to look at, correct and export a measurement.

- :class:`ViewSession` (:mod:`pennaview.view.session`): the input, the region and direction
  chosen, the measurements (a loop's in the background, :mod:`pennaview.view.loop`), the exports;
- :func:`build_app` (:mod:`pennaview.view.app`): the Starlette application, token-guarded;
- :func:`serve` (:mod:`pennaview.view.server`): on 127.0.0.1 until Ctrl-C.

The web server packages are an extra: ``pip install 'pennaview[view]'``. Names load on first use.
"""

from importlib import import_module

_PUBLIC = {
    "ViewOptions": "pennaview.view.session",
    "ViewSession": "pennaview.view.session",
    "LoopAnalysis": "pennaview.view.loop",
    "FrameReader": "pennaview.view.frames",
    "overlay_geometry": "pennaview.view.geometry",
    "build_app": "pennaview.view.app",
    "serve": "pennaview.view.server",
}

__all__ = list(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pennaview.view' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
