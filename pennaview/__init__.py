"""pennaview: pennate muscle architecture from ultrasound, and the 2D muscle models it starts.

The public API is importable from here; each name is loaded on first use, so ``import
pennaview`` (and the command line's start-up) stays cheap.

Examples
--------
>>> import pennaview
>>> from pennaview.phantom import make_phantom
>>> m = pennaview.measure(pennaview.Image(make_phantom(fascicle_angle_deg=20.0, seed=1).pixels, mm_per_px=0.1))
>>> round(m.to_dict()["fascicle_angle_deg"]), m.fascicles_rise.value, m.thickness_mm is not None
(20, 'right', True)
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pennaview")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

# name -> the module that defines it
_PUBLIC = {
    "Roi": "pennaview.types",
    "Image": "pennaview.types",
    "load_image": "pennaview.io",
    "open_frames": "pennaview.io",
    "measure": "pennaview.measurement",
    "MeasureParams": "pennaview.measurement",
    "Measurement": "pennaview.measurement",
    "Rise": "pennaview.measurement",
    "simulate": "pennaview.coupling.api",
    "compare": "pennaview.coupling.api",
    "build_model": "pennaview.models",
    "table2": "pennaview.models",
    "from_image": "pennaview.coupling",
    "measure_series": "pennaview.coupling",
    "MeasuredSeries": "pennaview.coupling",
    "estimate_force": "pennaview.coupling",
    "fit": "pennaview.coupling",
    "run_batch": "pennaview.batch",
    "write_table": "pennaview.io.tables",
    "UnipennateWW": "pennaview.models",
    "UnipennateBZ": "pennaview.models",
    "BipennateWW": "pennaview.models",
    "BipennateBZ": "pennaview.models",
    "FusiformWW": "pennaview.models",
    "HillZajac": "pennaview.models",
    "Thelen2003": "pennaview.models",
    "analyse_cine": "pennaview.cine.stream",
    "write_cine_csv": "pennaview.cine.run",
    "array_frames": "pennaview.io.frames",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value  # loaded once
        return value
    raise AttributeError(f"module 'pennaview' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
