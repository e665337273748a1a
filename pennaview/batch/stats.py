"""Per-input summary of per-frame measurements: counts, mean and spread of each quantity.

Works on the `angle` fields of each frame (a still is one frame): values are numbers, ``None``
or, read back from a cine CSV, strings (``""`` meaning not measured).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

__all__ = ["QUANTITIES", "CORE_QUANTITIES", "STAT_COLUMNS", "FrameSummary", "summarise_frames", "rise_text"]

#: Quantities summarised, as named in the `angle` contract.
QUANTITIES = (
    "fascicle_angle_deg",
    "pennation_angle_deg",
    "thickness_px",
    "thickness_mm",
    "fascicle_length_px",
    "fascicle_length_mm",
    "superficial_aponeurosis_angle_deg",
    "deep_aponeurosis_angle_deg",
    "quality",
)
#: A frame missing any of these counts as unmeasured (mm values need a scale, so they don't).
CORE_QUANTITIES = ("fascicle_angle_deg", "pennation_angle_deg", "thickness_px", "fascicle_length_px")
#: Summary columns: ``<quantity>_mean`` and ``<quantity>_sd`` for each quantity.
STAT_COLUMNS = tuple(f"{q}_{s}" for q in QUANTITIES for s in ("mean", "sd"))

_MAX_WARNINGS = 3
_DIGITS = 4


@dataclass(frozen=True)
class FrameSummary:
    """What an input's frames add up to.

    Attributes
    ----------
    frames : int
        Frames analysed (1 for a still).
    unmeasured_frames : int
        Frames lacking at least one of :data:`CORE_QUANTITIES`.
    stats : dict
        :data:`STAT_COLUMNS` -> float or None. Mean over the frames where the quantity was
        measured; ``sd`` is the sample standard deviation (None below two values).
    warnings : str
        The most frequent distinct warnings, ``"; "``-joined, each with its frame count when
        it occurred on more than one frame.
    fascicles_rise : str
        The fascicles' direction (:func:`rise_text`): ``right``, ``left``, both with counts
        when the frames disagree, or ``""`` when no frame says.

    Examples
    --------
    >>> s = FrameSummary(frames=3, unmeasured_frames=1, warnings="dark (2 frames)", fascicles_rise="right")
    >>> back = FrameSummary.from_dict(s.to_dict())  # stats keys a record lacks come back as None
    >>> back.frames, back.warnings, back.stats == dict.fromkeys(STAT_COLUMNS)
    (3, 'dark (2 frames)', True)
    >>> s.to_dict()["frames"], s.to_dict()["fascicles_rise"]
    (3, 'right')
    """

    frames: int
    unmeasured_frames: int
    stats: dict = field(default_factory=dict)
    warnings: str = ""
    fascicles_rise: str = ""

    def to_dict(self) -> dict:
        """JSON-ready, as recorded in a result's provenance.

        Returns
        -------
        dict
            The attributes by name (``stats`` copied).
        """
        return {
            "frames": self.frames,
            "unmeasured_frames": self.unmeasured_frames,
            "stats": dict(self.stats),
            "warnings": self.warnings,
            "fascicles_rise": self.fascicles_rise,
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "FrameSummary":
        """The inverse of :meth:`to_dict` (keys a record of an older version lacks are empty).

        Parameters
        ----------
        d : mapping
            With ``frames`` and ``unmeasured_frames``; ``stats``, ``warnings`` and
            ``fascicles_rise`` optional.

        Returns
        -------
        FrameSummary
            ``stats`` holds every :data:`STAT_COLUMNS` key (None where ``d`` lacks it).
        """
        stats = {k: d.get("stats", {}).get(k) for k in STAT_COLUMNS}
        return cls(int(d["frames"]), int(d["unmeasured_frames"]), stats, str(d.get("warnings", "")),
                   str(d.get("fascicles_rise", "")))


def summarise_frames(frames: Iterable[Mapping], *, warning_key: str = "warnings",
                     run_warnings: Iterable[str] = ()) -> FrameSummary:
    """Summarise per-frame `angle` fields.

    Parameters
    ----------
    frames : iterable of mapping
        One mapping per frame with the :data:`QUANTITIES` keys (missing keys count as not
        measured) and a warning entry: a list of strings (the `angle` JSON) or one string
        (the cine CSV's ``warning`` column, several joined by ``"; "``).
    warning_key : str
        Name of the warning entry.
    run_warnings : iterable of str
        The whole loop's warnings (``CineCsv.warnings``; the cine CSV appends them to its last
        row): listed first, each in full, and not counted as a frame's.

    Returns
    -------
    FrameSummary

    Examples
    --------
    >>> s = summarise_frames([
    ...     {"fascicle_angle_deg": 20.0, "pennation_angle_deg": 18.0, "thickness_px": 100.0,
    ...      "fascicle_length_px": 300.0, "warnings": []},
    ...     {"fascicle_angle_deg": 22.0, "pennation_angle_deg": None, "warnings": ["no deep"]},
    ... ])
    >>> s.frames, s.unmeasured_frames, s.stats["fascicle_angle_deg_mean"], s.warnings
    (2, 1, 21.0, 'no deep')
    """
    values: dict[str, list[float]] = {q: [] for q in QUANTITIES}
    warnings: Counter[str] = Counter()
    rises: Counter[str] = Counter()
    n = unmeasured = 0
    for row in frames:
        n += 1
        got = {q: _number(row.get(q)) for q in QUANTITIES}
        for q, v in got.items():
            if v is not None:
                values[q].append(v)
        if any(got[q] is None for q in CORE_QUANTITIES):
            unmeasured += 1
        for w in _warning_list(row.get(warning_key)):
            warnings[w] += 1
        if row.get("fascicles_rise") in ("right", "left") and got["fascicle_angle_deg"] is not None:
            rises[row["fascicles_rise"]] += 1
    run = [" ".join(w.split()) for w in run_warnings]
    for w in run:
        for piece in _warning_list(w):  # as the CSV's column splits it
            warnings[piece] -= 1
    stats: dict[str, float | None] = {}
    for q in QUANTITIES:
        mean, sd = _mean_sd(values[q])
        stats[f"{q}_mean"], stats[f"{q}_sd"] = mean, sd
    return FrameSummary(n, unmeasured, stats, _format_warnings(+warnings, run), rise_text(rises))


def rise_text(counts: Mapping[str, int]) -> str:
    """The direction of an input's frames: one word when they agree, counts when not.

    Parameters
    ----------
    counts : mapping of str to int
        Frames per direction (``"right"``, ``"left"``).

    Returns
    -------
    str
        Most frequent first; ``""`` when no frame counts.

    Examples
    --------
    >>> rise_text({"right": 9}), rise_text({"right": 7, "left": 2}), rise_text({})
    ('right', 'right (7 frames), left (2 frames)', '')
    """
    seen = [(k, c) for k, c in sorted(counts.items(), key=lambda kc: -kc[1]) if c > 0]
    if len(seen) <= 1:
        return seen[0][0] if seen else ""
    return ", ".join(f"{k} ({c} frames)" for k, c in seen)


def _number(v: object) -> float | None:
    if v is None or v == "":
        return None
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _warning_list(v: object) -> list[str]:
    if not v:
        return []
    if isinstance(v, str):
        return [w.strip() for w in v.split("; ") if w.strip()]
    return [str(w).strip() for w in v if str(w).strip()]  # type: ignore[union-attr]


def _mean_sd(xs: list[float]) -> tuple[float | None, float | None]:
    if not xs:
        return None, None
    mean = math.fsum(xs) / len(xs)
    if len(xs) < 2:
        return round(mean, _DIGITS), None
    var = math.fsum((x - mean) ** 2 for x in xs) / (len(xs) - 1)
    return round(mean, _DIGITS), round(math.sqrt(var), _DIGITS)


def _format_warnings(counts: Counter[str], run: list[str] | None = None) -> str:
    frames = [w if c == 1 else f"{w} ({c} frames)" for w, c in counts.most_common(_MAX_WARNINGS)]
    rest = len(counts) - len(frames)
    parts = [*(run or ()), *frames]
    if rest > 0:
        parts.append(f"and {rest} other warning{'s' if rest > 1 else ''}")
    return "; ".join(parts)
