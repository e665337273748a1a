"""The paper's Table 2 recomputed: state at t = 1 s after steps ``P = 50 N``, ``F_ext = 10 N``.

Examples
--------
>>> rows = table2()
>>> r = rows[0]
>>> r.model, round(r.alpha_1s_deg, 2), round(r.stiffness_n_per_m, 1), round(r.x_1s_m, 5)
('ww-uni', 16.92, 275.1, 0.03952)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from pennaview.arguments import choice
from pennaview.errors import ModelParameterError
from pennaview.models.bz import BipennateBZ, BZLaw, UnipennateBZ
from pennaview.models.hill_zajac import HillZajac
from pennaview.models.problems import simulate
from pennaview.models.ww import BipennateWW, FusiformWW, UnipennateWW

__all__ = ["Table2Row", "PAPER_TABLE2", "table2"]

#: Table 2 as printed: (model, case, part) -> (alpha0, alpha_1s, stiffness, x, x0) as strings,
#: keeping the printed digits; ``None`` where the paper prints "[-]".
PAPER_TABLE2 = {
    ("ww-uni", None, None): ("15.00", "16.92", "275.1", "0.03952", "0.03800"),
    ("bz-uni", None, None): ("15.54", "17.1", "278.2", "0.0353", "0.034"),
    ("hill-zajac", None, None): ("15.00", "16.92", "275.1", "0.03952", "0.03800"),
    ("ww-bi", "15/15", "left"): ("15.00", "17.37", "229.5", "0.04752", "0.04565"),
    ("ww-bi", "15/15", "right"): ("15.00", "17.37", "229.5", "0.04752", "0.04565"),
    ("ww-bi", "15/20", "left"): ("15.00", "17.41", "226.7", "0.04812", "0.04622"),
    ("ww-bi", "15/20", "right"): ("20.00", "23.16", "243.0", "0.04812", "0.04476"),
    ("bz-bi", "15/15", "left"): ("15.02", "17.01", "246.7", "0.04460", "0.04200"),
    ("bz-bi", "15/15", "right"): ("15.02", "17.01", "246.7", "0.04460", "0.04200"),
    ("bz-bi", "15/20", "left"): ("15.02", "23.20", "76.9", "0.04000", "0.01030"),
    ("bz-bi", "15/20", "right"): ("19.99", "23.93", "275.0", "0.04000", "0.03800"),
    ("fusiform", None, None): (None, None, "258.6", "0.03867", "0.03867"),
}

#: What the x and x0 columns hold for each model (the paper's labels).
X_NAMES = {
    "ww-uni": ("x", "x0"), "hill-zajac": ("x", "x0"), "ww-bi": ("x", "x0"),
    "fusiform": ("x", "x0"), "bz-uni": ("x1", "x_w"), "bz-bi": ("x_z", "x2|x3"),
}


@dataclass(frozen=True)
class Table2Row:
    """One Table 2 row (one part of one case), ours beside the paper's printed strings.

    Attributes
    ----------
    model : str
        The model kind (``ww-uni``, ...).
    case : str or None
        ``"15/20"`` for a bipennate case, else None.
    part : str or None
        ``"left"`` or ``"right"`` for a bipennate model, else None.
    alpha0_deg, alpha_1s_deg : float
        Initial pennation and pennation at ``t_s``, degrees.
    stiffness_n_per_m, x_1s_m, x0_1s_m : float
        Stiffness and the two displacements at ``t_s``.
    x_name, x0_name : str
        The paper's names of the two displacement columns for this model.
    paper : dict
        The paper's printed values of the same five quantities, as strings (None: "[-]").

    Examples
    --------
    >>> table2()[3].case, table2()[3].part
    ('15/15', 'left')
    """

    model: str
    case: str | None
    part: str | None
    alpha0_deg: float
    alpha_1s_deg: float
    stiffness_n_per_m: float
    x_1s_m: float
    x0_1s_m: float
    x_name: str
    x0_name: str
    paper: dict

    def as_json(self) -> dict:
        """The row as a plain dict (``dataclasses.asdict``), the form ``table2 --json`` prints.

        Returns
        -------
        dict
            The fields above by name.

        Examples
        --------
        >>> row = Table2Row("ww-uni", None, None, 15.0, 16.92, 275.1, 0.03952, 0.038, "x", "x0", {})
        >>> row.as_json()["stiffness_n_per_m"]
        275.1
        """
        return asdict(self)


def _rows_from(kind, case, result, model_alpha0_deg):
    f = result.final
    n = result.n_parts
    parts = [None] if n == 1 else ["left", "right"]
    rows = []
    for i, part in enumerate(parts):
        def pick(v):
            return v[i] if isinstance(v, list) else v

        key = (kind, case, part)
        names = X_NAMES[kind]
        x0_name = names[1] if kind != "bz-bi" else ("x2" if i == 0 else "x3")
        printed = PAPER_TABLE2[key]
        rows.append(Table2Row(
            model=kind, case=case, part=part, alpha0_deg=model_alpha0_deg[i],
            alpha_1s_deg=pick(f["alpha_deg"]), stiffness_n_per_m=pick(f["stiffness_n_per_m"]),
            x_1s_m=f["x_m"], x0_1s_m=pick(f["x0_m"]), x_name=names[0], x0_name=x0_name,
            paper=dict(zip(("alpha0_deg", "alpha_1s_deg", "stiffness_n_per_m", "x_1s_m",
                            "x0_1s_m"), printed))))
    return rows


def table2(*, p_n: float = 50.0, f_ext_n: float = 10.0, t_s: float = 1.0,
           bz_law: BZLaw = BZLaw.LINEAR_PLUS_CUBIC) -> list[Table2Row]:
    """Recompute every Table 2 row (12 rows: one per part of each case), Table 1 parameters.

    Parameters
    ----------
    p_n, f_ext_n : float
        The step loads, N (the paper's 50 and 10).
    t_s : float
        The time the state is read at, s (the paper's 1 s).
    bz_law : BZLaw
        The reading of the BZ nonlinearity (see :mod:`.bz`).

    Returns
    -------
    list of Table2Row
        Ours beside the paper's printed values (``paper``).

    Raises
    ------
    ModelParameterError
        ``t_s`` not a positive number, an unknown ``bz_law``, or a load out of range.

    Examples
    --------
    >>> rows = table2()
    >>> len(rows), rows[0].model, round(rows[0].stiffness_n_per_m, 1), rows[0].paper["stiffness_n_per_m"]
    (12, 'ww-uni', 275.1, '275.1')
    """
    if not (isinstance(t_s, (int, float)) and not isinstance(t_s, bool) and math.isfinite(t_s) and t_s > 0):
        raise ModelParameterError(f"`t_s` must be a positive number of seconds, got {t_s!r}")
    bz_law = choice(BZLaw, bz_law, "bz_law", error=ModelParameterError)
    kw = dict(p_n=p_n, f_ext_n=f_ext_n, t_end_s=t_s, n_samples=11)
    rows: list[Table2Row] = []
    rows += _rows_from("ww-uni", None, simulate(UnipennateWW.table1(), **kw), [15.0])
    rows += _rows_from("bz-uni", None, simulate(UnipennateBZ.table1(law=bz_law), **kw), [15.0])
    rows += _rows_from("hill-zajac", None, simulate(HillZajac.table1(), **kw), [15.0])
    for a, b in ((15.0, 15.0), (15.0, 20.0)):
        case = f"{a:g}/{b:g}"
        rows += _rows_from("ww-bi", case, simulate(
            BipennateWW.table1(alpha_p01_deg=a, alpha_p02_deg=b), **kw), [a, b])
    for a, b in ((15.0, 15.0), (15.0, 20.0)):
        case = f"{a:g}/{b:g}"
        rows += _rows_from("bz-bi", case, simulate(
            BipennateBZ.table1(alpha_deg=a, beta_deg=b, law=bz_law), **kw), [a, b])
    rows += _rows_from("fusiform", None, simulate(FusiformWW.table1(), **kw), [0.0])
    return rows
