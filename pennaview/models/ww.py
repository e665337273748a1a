"""The WW rheological models: unipennate (eq. 3-4), bipennate (eq. 9-10) and fusiform.

Each part (Fig. 2) is three serial fragments: upper passive ``(x0 - x1)``, active ``(x1 - x2)``
with the contractile force ``P``, lower passive ``x2``; masses ``m1``, ``m2`` sit between them and
the insertion mass ``m0`` (``m`` for the bipennate model) moves along the muscle axis by ``x``.
Displacements are positive in the shortening direction; ``F_ext`` opposes it. The fibre
shortening ``x0`` follows from ``x`` by the closed-form geometry of :mod:`.geometry`, and the
upper fragment's force acts on the insertion through ``cos(alpha_p)`` (eq. 3, first line).

State (problem 3) for ``n`` parts, shape ``(2 + 4 n,)``:
``[x, x1_1..x1_n, x2_1..x2_n, xdot, x1dot_1..x1dot_n, x2dot_1..x2dot_n]`` (m, m/s).

Examples
--------
>>> from pennaview.models import UnipennateWW, simulate
>>> r = simulate(UnipennateWW.table1())
>>> round(r.final["alpha_deg"], 2), round(r.final["stiffness_n_per_m"], 1)
(16.92, 275.1)
"""

from __future__ import annotations

import importlib.util
import math
import struct
from dataclasses import dataclass
from functools import cache, cached_property

import numpy as np
from pennaview.errors import GeometricLimitError, IntegratorError, ModelParameterError
from pennaview.models import geometry
from pennaview.models.base import DEG, ModelKind, Problem, check_pennation, check_positive, stiffness
from pennaview.models.driver import Event, FastPath, Loads, RunStatus, Setup
from pennaview.models.loads import Signal, Step, as_signal, per_part_signals

__all__ = ["WWPart", "UnipennateWW", "BipennateWW", "FusiformWW", "TABLE1_WW", "fragment_forces"]

#: The unipennate problem-3 derivative (six floats) for the fast path's single-call write.
_STATE6 = struct.Struct("6d")

#: Table 1 (Triceps brachii long head; refs [22, 25] of the paper): masses kg, K N/m, L N s/m.
TABLE1_WW = {
    "l0_m": 0.3429,  # musculotendon length; docs/design.md: the l0 that reproduces Table 2
    "m_kg": (0.021, 0.307, 0.021),
    "K_n_per_m": (5000.0, 937.5, 5000.0),
    "L_ns_per_m": (500.0, 93.75, 500.0),
}


@dataclass(frozen=True, kw_only=True)
class WWPart:
    """One unipennate part: geometry plus the fragments below the insertion mass.

    Parameters
    ----------
    alpha_p0_rad : float
        Initial pennation, rad, in (0, 90) deg (0 only in a fusiform model).
    l0_m : float
        Initial fibre (part) length, m.
    m1_kg, m2_kg : float
        Masses between the fragments, kg.
    K0_n_per_m, K1_n_per_m, K2_n_per_m : float
        Stiffness of the upper passive, active and lower passive fragments, N/m.
    L0_ns_per_m, L1_ns_per_m, L2_ns_per_m : float
        Their damping, N s/m.

    A part is checked by the model that holds it (:meth:`validate`), not on construction.

    Examples
    --------
    >>> p = WWPart.table1(alpha_p0_deg=15.0)
    >>> round(math.degrees(p.alpha_p0_rad), 3), p.l0_m, round(p.tt_m, 6)  # tt = l0 sin(alpha_p0)
    (15.0, 0.3429, 0.088749)
    """

    alpha_p0_rad: float
    l0_m: float
    m1_kg: float
    m2_kg: float
    K0_n_per_m: float
    K1_n_per_m: float
    K2_n_per_m: float
    L0_ns_per_m: float
    L1_ns_per_m: float
    L2_ns_per_m: float

    def validate(self, prefix: str = "", *, allow_zero: bool = False) -> None:
        """Check the part's parameters.

        Parameters
        ----------
        prefix : str
            Put before each parameter's name in a message (``"left."``, ``"right."``).
        allow_zero : bool
            Accept zero pennation (a fusiform model).

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length, mass, stiffness or damping that is
            not positive and finite.
        """
        check_pennation(prefix + "alpha_p0", self.alpha_p0_rad, allow_zero=allow_zero)
        for name in ("l0_m", "m1_kg", "m2_kg", "K0_n_per_m", "K1_n_per_m", "K2_n_per_m",
                     "L0_ns_per_m", "L1_ns_per_m", "L2_ns_per_m"):
            check_positive(prefix + name, getattr(self, name))

    @property
    def tt_m(self) -> float:
        """Constant thickness ``l0 sin(alpha_p0)``."""
        return float(geometry.thickness_m(self.l0_m, self.alpha_p0_rad))

    @classmethod
    def table1(cls, *, alpha_p0_deg: float = 15.0, l0_m: float = TABLE1_WW["l0_m"]) -> "WWPart":
        """Table 1's WW part (Triceps brachii long head) at the given pennation and length.

        Parameters
        ----------
        alpha_p0_deg : float
            Initial pennation, degrees.
        l0_m : float
            Initial fibre length, m (default 0.3429).

        Returns
        -------
        WWPart
            ``m1, m2 = 0.307, 0.021 kg``, ``K = 5000, 937.5, 5000 N/m``,
            ``L = 500, 93.75, 500 N s/m``.
        """
        m, k, c = TABLE1_WW["m_kg"], TABLE1_WW["K_n_per_m"], TABLE1_WW["L_ns_per_m"]
        return cls(alpha_p0_rad=alpha_p0_deg * DEG, l0_m=l0_m, m1_kg=m[1], m2_kg=m[2],
                   K0_n_per_m=k[0], K1_n_per_m=k[1], K2_n_per_m=k[2],
                   L0_ns_per_m=c[0], L1_ns_per_m=c[1], L2_ns_per_m=c[2])


class _WWBase:
    """The n-part WW engine shared by the three WW models."""

    kind: ModelKind
    _allow_zero = False

    # subclasses provide: parts (tuple of WWPart), m_ins_kg
    @property
    def n_parts(self) -> int:
        """Number of parts: 1 or 2."""
        return len(self.parts)

    @cached_property
    def state_names(self) -> tuple[str, ...]:
        """Names of the problem-3 states, in the order of ``y``: positions (m) then velocities
        (m/s), ``x_m, x1_m, x2_m, xdot_m_per_s, ...`` (``_left``/``_right`` when bipennate)."""
        n = self.n_parts
        suf = [""] if n == 1 else ["_left", "_right"]
        pos = ["x_m"] + [f"x1{s}_m" for s in suf] + [f"x2{s}_m" for s in suf]
        return tuple(pos + [p.replace("_m", "dot_m_per_s", 1) for p in pos])

    def validate(self) -> None:
        """Check the insertion mass and every part.

        Raises
        ------
        ModelParameterError
            A parameter out of range (named, ``left.``/``right.`` for a bipennate part).
        """
        check_positive("m0_kg" if self.n_parts == 1 else "m_kg", self.m_ins_kg)
        for i, part in enumerate(self.parts):
            prefix = "" if self.n_parts == 1 else ("left." if i == 0 else "right.")
            part.validate(prefix, allow_zero=self._allow_zero)

    def initial_state(self) -> np.ndarray:
        """The problem-3 initial state: at rest, undeformed.

        Returns
        -------
        ndarray, shape (2 + 4 n,)
            Zeros.
        """
        return np.zeros(2 + 4 * self.n_parts)

    def limit_x_m(self) -> float:
        """Insertion displacement at which the first part reaches 90 deg pennation.

        Returns
        -------
        float
            The least ``l0 cos(alpha_p0)`` over the parts, m.
        """
        return min(l0c for _, l0c, _ in self._geo)

    @cached_property
    def _geo(self) -> tuple[tuple[float, float, float], ...]:
        """Per part ``(l0, l0 cos(alpha_p0), tt)``, the constants of the closed-form geometry:
        computed once per model, since every run's right-hand sides and outputs read them."""
        return tuple((p.l0_m, geometry.limit_x_m(p.l0_m, p.alpha_p0_rad), p.tt_m)
                     for p in self.parts)

    # ---- problem 3 ------------------------------------------------------------------------
    def make_rhs(self, p_n, f_ext_n):
        """Right-hand side ``f(t, y)`` of problem 3 (eq. 3, or 9-10 for two parts).

        Parameters
        ----------
        p_n : float, callable, (t_s, values) pair or Signal
            Internal force ``P``, N (a number is a step at t = 0); for a bipennate model also a
            ``(P1, P2)`` pair of those.
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N, opposing shortening.

        Returns
        -------
        callable
            ``f(t, y) -> dy/dt`` in ``solve_ivp``'s contract: ``t`` in s, ``y`` of shape
            ``(2 + 4 n,)`` ordered as :attr:`state_names`, a fresh array each call.

        Raises
        ------
        ModelParameterError
            A load :func:`~pennaview.models.loads.as_signal` rejects, or a ``p_n`` list of
            the wrong length.
        """
        ps = per_part_signals(p_n, self.n_parts)
        fe = as_signal(f_ext_n, name="f_ext_n")
        n = self.n_parts
        m_ins = self.m_ins_kg
        parts = self.parts
        geo = self._geo
        sqrt = math.sqrt
        pv = [s.value for s in ps]
        fv = fe.value

        def rhs(t, y):
            out = np.empty(2 + 4 * n)
            x = y[0]
            v = y[1 + 2 * n]
            acc_sum = 0.0
            for i in range(n):
                l0, l0c, tt = geo[i]
                x1d, x2d = y[2 + 2 * n + i], y[2 + 3 * n + i]
                d = l0c - x
                ll = sqrt(d * d + tt * tt)
                c = d / ll
                s0, s1, s2 = fragment_forces(parts[i], l0 - ll, v * c, y[1 + i], y[1 + n + i],
                                             x1d, x2d)
                acc_sum += s0 * c
                P = pv[i](t)
                out[1 + i] = x1d
                out[1 + n + i] = x2d
                out[2 + 2 * n + i] = (P + s0 - s1) / parts[i].m1_kg
                out[2 + 3 * n + i] = (-P + s1 - s2) / parts[i].m2_kg
            out[0] = v
            out[1 + 2 * n] = (-fv(t) - acc_sum) / m_ins
            return out

        return rhs

    def _fast_uni_steps(self, P, F):
        """Problem 3 of one part under step loads for ``odeint``: the benchmark's hot path.

        :func:`fragment_forces` and :meth:`make_rhs` inlined on Python floats. The right-hand
        side packs its result into one reused buffer and the Jacobian writes its six
        state-dependent entries into one reused matrix: ``odeint`` copies both at once. Tests
        hold them equal to :meth:`make_rhs` and :meth:`make_jac`.
        """
        (p,) = self.parts
        ((l0, l0c, tt),) = self._geo
        tt2 = tt ** 2
        im0, im1, im2 = 1.0 / self.m_ins_kg, 1.0 / p.m1_kg, 1.0 / p.m2_kg
        k0, k1, k2 = p.K0_n_per_m, p.K1_n_per_m, p.K2_n_per_m
        c0, c1, c2 = p.L0_ns_per_m, p.L1_ns_per_m, p.L2_ns_per_m
        minus_f = -F
        sqrt = math.sqrt
        out = np.empty(6)
        # odeint hands over a new array at every call: y.tolist() reads it as Python floats in
        # one call (unpacking its buffer would make numpy describe a new buffer each time); one
        # pack_into a memoryview of the buffer fills the result
        pack, out_buf = _STATE6.pack_into, memoryview(out)

        def rhs(t, y):
            x, x1, x2, v, v1, v2 = y.tolist()
            d = l0c - x
            ll = sqrt(d * d + tt2)
            c = d / ll
            s0 = c0 * (v * c - v1) + k0 * (l0 - ll - x1)
            s1 = c1 * (v1 - v2) + k1 * (x1 - x2)
            pack(out_buf, 0, v, v1, v2, (minus_f - s0 * c) * im0, (P + s0 - s1) * im1,
                 (s1 - P - c2 * v2 - k2 * x2) * im2)
            return out

        J = self._jac_base.copy()  # the other 30 entries are constant
        Jm = memoryview(J)  # item writes through a memoryview: a quarter of numpy's cost

        def jac(t, y):
            x, x1, _, v, v1, _ = y.tolist()
            d = l0c - x
            ll = sqrt(d * d + tt2)
            c = d / ll
            dc = -tt2 / (ll * ll * ll)  # d cos(alpha) / dx
            s0 = c0 * (v * c - v1) + k0 * (l0 - ll - x1)
            ds0_dx = c0 * v * dc + k0 * c
            Jm[3, 0] = -(dc * s0 + c * ds0_dx) * im0
            Jm[3, 1] = c * k0 * im0
            Jm[3, 3] = -c * c0 * c * im0
            Jm[3, 4] = c * c0 * im0
            Jm[4, 0] = ds0_dx * im1
            Jm[4, 3] = c0 * c * im1
            return J

        return rhs, jac

    @cached_property
    def _jac_base(self) -> np.ndarray:
        """The state-independent part of the problem-3 Jacobian (the fragments' constants),
        read-only: built once per model, copied by each Jacobian that fills in the rest."""
        n = self.n_parts
        N = 2 + 4 * n
        base = np.zeros((N, N))
        iv = 1 + 2 * n
        base[0, iv] = 1.0
        for i, p in enumerate(self.parts):
            i1, i2 = 1 + i, 1 + n + i
            j1, j2 = iv + 1 + i, iv + 1 + n + i
            base[i1, j1] = 1.0
            base[i2, j2] = 1.0
            m1, m2 = p.m1_kg, p.m2_kg
            k0, k1, k2, c0, c1, c2 = (p.K0_n_per_m, p.K1_n_per_m, p.K2_n_per_m,
                                      p.L0_ns_per_m, p.L1_ns_per_m, p.L2_ns_per_m)
            base[j1, i1] = -(k0 + k1) / m1
            base[j1, i2] = k1 / m1
            base[j1, j1] = -(c0 + c1) / m1
            base[j1, j2] = c1 / m1
            base[j2, i1] = k1 / m2
            base[j2, i2] = -(k1 + k2) / m2
            base[j2, j1] = c1 / m2
            base[j2, j2] = -(c1 + c2) / m2
        base.setflags(write=False)
        return base

    def make_jac(self):
        """Analytic Jacobian of :meth:`make_rhs` (loads do not depend on the state).

        Returns
        -------
        callable
            ``jac(t, y) -> ndarray`` of shape ``(2 + 4 n, 2 + 4 n)``, ``d(dy/dt)/dy``, a fresh
            array each call.
        """
        n = self.n_parts
        m_ins = self.m_ins_kg
        iv = 1 + 2 * n
        base = self._jac_base
        geo = [(l0, l0c, tt, p.m1_kg, p.K0_n_per_m, p.L0_ns_per_m)
               for (l0, l0c, tt), p in zip(self._geo, self.parts)]

        def jac(t, y):
            J = base.copy()
            x = y[0]
            v = y[iv]
            ax = 0.0
            av = 0.0
            for i in range(n):
                l0, l0c, tt, m1, k0, c0 = geo[i]
                x1, x1d = y[1 + i], y[iv + 1 + i]
                d = l0c - x
                ll = math.sqrt(d * d + tt * tt)
                c = d / ll
                dc = -tt * tt / ll**3  # d cos(alpha) / dx
                s0 = c0 * (v * c - x1d) + k0 * (l0 - ll - x1)
                ds0_dx = c0 * v * dc + k0 * c
                ax += dc * s0 + c * ds0_dx
                av += c * c0 * c
                J[iv, 1 + i] = c * k0 / m_ins
                J[iv, iv + 1 + i] = c * c0 / m_ins
                J[iv + 1 + i, 0] = ds0_dx / m1
                J[iv + 1 + i, iv] = c0 * c / m1
            J[iv, 0] = -ax / m_ins
            J[iv, iv] = -av / m_ins
            return J

        return jac

    def rhs(self, t, y, p_n=50.0, f_ext_n=10.0):
        """Problem-3 right-hand side at ``(t, y)``: one call of :meth:`make_rhs`'s function.

        Parameters
        ----------
        t : float
            Time, s.
        y : array_like, shape (2 + 4 n,)
            State, ordered as :attr:`state_names` (m, m/s).
        p_n : float, callable, (t_s, values) pair or Signal
            Internal force ``P``, N (a number is a step at t = 0); for a bipennate model also a
            ``(P1, P2)`` pair of those.
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N, opposing shortening.

        Returns
        -------
        ndarray, shape (2 + 4 n,)
            ``dy/dt``.

        Examples
        --------
        At rest under the steps ``P = 50 N``, ``F_ext = 10 N`` only the accelerations are
        nonzero: ``-F_ext / m0``, ``P / m1``, ``-P / m2``:

        >>> from pennaview.models import UnipennateWW
        >>> np.round(UnipennateWW.table1().rhs(0.0, np.zeros(6)), 2).tolist()
        [0.0, 0.0, 0.0, -476.19, 162.87, -2380.95]
        """
        return self.make_rhs(p_n, f_ext_n)(t, np.asarray(y, dtype=float))

    # ---- the driver's protocol ------------------------------------------------------------
    @cached_property
    def _geo_columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:attr:`_geo` as three ``(n_parts, 1)`` columns ``l0``, ``l0 cos(alpha_p0)``, ``tt``."""
        return tuple(np.array(col)[:, None] for col in zip(*self._geo))

    def _geometry_series(self, x):
        """Per part ``(x0, alpha, cos alpha)`` arrays of shape ``(n_parts, n_t)``: the closed
        form of :mod:`.geometry` with its fibre length computed once, for all parts at once."""
        l0, l0c, tt = self._geo_columns
        d = l0c - x
        ll = np.hypot(d, tt)
        # cos(alpha_p) = dx0/dx (4C): exactly 0 at the 90 deg limit, where np.cos of the angle
        # would leave a 6e-17 residue; undefined (nan) where a fusiform fibre has no length left
        with np.errstate(invalid="ignore"):
            return l0 - ll, np.arctan2(tt, d), d / ll

    def _deformations(self, y, offset=1, stride=None):
        """``extra`` entries ``x1*_m``, ``x2*_m`` from the state rows."""
        n = self.n_parts
        suf = [""] if n == 1 else ["_left", "_right"]
        extra = {}
        for i in range(n):
            if stride is None:
                extra[f"x1{suf[i]}_m"] = y[offset + i]
                extra[f"x2{suf[i]}_m"] = y[offset + n + i]
            else:
                extra[f"x1{suf[i]}_m"] = y[stride * i]
                extra[f"x2{suf[i]}_m"] = y[stride * i + 1]
        return extra

    def setup(self, problem, loads: Loads) -> Setup:
        """The driver's :class:`~pennaview.models.driver.Setup` of problem 1, 2 or 3.

        Problem 3 integrates :attr:`state_names` and stops (``"geometric_limit"``) where ``x``
        reaches ``l0 cos(alpha_p0)``; problem 2 integrates the parts' ``x1, x2`` and their
        velocities under the prescribed ``x(t)``; problem 1 (unipennate only) integrates
        ``x1_m, x2_m, q_kg_m_per_s`` (``q = m1 x1dot + m2 x2dot``) and solves eq. 3 for ``P``.

        Parameters
        ----------
        problem : Problem
            1, 2 or 3.
        loads : Loads
            ``p_n`` and ``f_ext_n`` (problem 3), ``p_n`` and ``x_m`` (problem 2), ``f_ext_n``
            and ``x_m`` (problem 1); ``x_m`` needs up to three derivatives (problem 1).

        Returns
        -------
        Setup

        Raises
        ------
        ModelParameterError
            Problem 1 of a bipennate model (underdetermined), a missing ``x_m``, a bad load or
            an unknown problem.
        GeometricLimitError
            The prescribed ``x_m`` reaches ``l0 cos(alpha_p0)`` on the output times.
        """
        if problem == Problem.DISPLACEMENT:
            return self._setup3(loads.p_n, loads.f_ext_n)
        if problem == Problem.EXTERNAL_FORCE:
            return self._setup2(loads.p_n, loads.x_m, loads.t_eval)
        if problem == Problem.INTERNAL_FORCE:
            if self.n_parts != 1:
                raise ModelParameterError(
                    "problem 1 is underdetermined for a bipennate model: one equation of motion "
                    "for the insertion cannot give two internal forces P1, P2; use problem 2 or 3")
            return self._setup1(loads.f_ext_n, loads.x_m, loads.t_eval)
        raise ModelParameterError(f"`problem` must be 1, 2 or 3, got {problem!r}")

    def _setup3(self, p_n, f_ext_n) -> Setup:
        n = self.n_parts
        ps = per_part_signals(p_n, n)
        fe = as_signal(f_ext_n, name="f_ext_n")
        xlim = self.limit_x_m()
        fast = None
        if n == 1 and _is_step0(ps[0]) and _is_step0(fe):
            # compiled Rodas4 (numba) or odeint on the output grid, no Python per step besides
            # odeint's rhs and jac; a run whose output crosses the geometric limit is redone
            # with the terminal event
            P, F = ps[0].amplitude, fe.amplitude
            f_rhs, f_jac = self._fast_uni_steps(P, F)
            fast = FastPath(f_rhs, f_jac, lambda y: bool(y[0].max() < xlim),
                            compiled=_compiled_uni_steps(self, P, F))

        def limit(t, y):
            return xlim - y[0]

        def outputs(t, y):
            x = y[0]
            x0, al, c = self._geometry_series(x)
            f = fe.sample(t)
            return dict(t_s=t, x_m=x, x0_m=x0, alpha_rad=al, stiffness_n_per_m=stiffness(f, x0, c),
                        p_n=np.array([s.sample(t) for s in ps]), f_ext_n=f,
                        extra=self._deformations(y))

        return Setup(state_names=self.state_names, y0=self.initial_state(),
                     rhs=self.make_rhs(list(ps), fe), jac=self.make_jac(),
                     outputs=outputs, fast=fast, events=(Event(
                         limit, RunStatus.GEOMETRIC_LIMIT, self._limit_text, -1.0),))

    #: Why a run stopped at the geometric limit (the terminal event's message).
    _limit_text = ("the insertion displacement reached l0*cos(alpha_p0): pennation 90 deg, fibre "
                   "length = thickness")

    def _check_x_input(self, xs: Signal, t_eval):
        xv = xs.sample(t_eval)
        if not np.all(np.isfinite(xv)):
            raise ModelParameterError("`x_m` has non-finite values on the time grid")
        if np.any(xv >= self.limit_x_m()):
            k = int(np.argmax(xv >= self.limit_x_m()))
            raise GeometricLimitError(
                f"`x_m` reaches the geometric limit l0*cos(alpha_p0) = {self.limit_x_m():.6g} m "
                f"(pennation 90 deg) at t = {t_eval[k]:.6g} s")

    def _setup2(self, p_n, x_m, t_eval) -> Setup:
        if x_m is None:
            raise ModelParameterError("problem 2 needs the displacement `x_m` (a signal)")
        n = self.n_parts
        xs = as_signal(x_m, name="x_m")
        self._check_x_input(xs, t_eval)
        ps = per_part_signals(p_n, n)
        parts = self.parts
        geo = self._geo

        def rhs(t, y):
            x, v = xs.value(t), xs.derivative(t, 1)
            out = np.empty(4 * n)
            for i, p in enumerate(parts):
                l0, l0c, tt = geo[i]
                x1, x2, x1d, x2d = y[4 * i:4 * i + 4]
                d = l0c - x
                ll = math.hypot(d, tt)
                s0, s1, s2 = fragment_forces(p, l0 - ll, v * d / ll, x1, x2, x1d, x2d)
                P = ps[i].value(t)
                out[4 * i:4 * i + 4] = (x1d, x2d, (P + s0 - s1) / p.m1_kg, (-P + s1 - s2) / p.m2_kg)
            return out

        def outputs(t, y):
            x = xs.sample(t)
            v = xs.derivative_array(t, 1)
            x0, al, c = self._geometry_series(x)
            force = self.m_ins_kg * xs.derivative_array(t, 2)
            for i, p in enumerate(parts):
                s0 = fragment_forces(p, x0[i], v * c[i], y[4 * i], y[4 * i + 1], y[4 * i + 2],
                                     y[4 * i + 3])[0]
                force = force + s0 * c[i]
            fe = -force
            return dict(t_s=t, x_m=x, x0_m=x0, alpha_rad=al, stiffness_n_per_m=stiffness(fe, x0, c),
                        p_n=np.array([s.sample(t) for s in ps]), f_ext_n=fe,
                        extra=self._deformations(y, stride=4))

        names = tuple(f"{q}{s}" for s in ([""] if n == 1 else ["_left", "_right"])
                      for q in ("x1", "x2", "x1dot", "x2dot"))
        return Setup(state_names=names, y0=np.zeros(4 * n), rhs=rhs, outputs=outputs)

    def _setup1(self, f_ext_n, x_m, t_eval) -> Setup:
        if x_m is None:
            raise ModelParameterError("problem 1 needs the displacement `x_m` (a signal)")
        xs = as_signal(x_m, name="x_m")
        self._check_x_input(xs, t_eval)
        fe = as_signal(f_ext_n, name="f_ext_n")
        p = self.parts[0]
        m0 = self.m_ins_kg
        m1, m2 = p.m1_kg, p.m2_kg
        k0, c0 = p.K0_n_per_m, p.L0_ns_per_m
        l0, l0c, tt = p.l0_m, geometry.limit_x_m(p.l0_m, p.alpha_p0_rad), p.tt_m

        def kin(x, v, acc, f, ll, x1, q):
            # Eq. 3 line 1, i.e. s0 cos(alpha) = -(F_ext + m0 xddot), solved for x1dot with
            # s0 = fragment_forces' upper force; q = m1 x1dot + m2 x2dot (the part's momentum).
            # Arithmetic only, so one code serves the scalar rhs and the vectorised outputs.
            c = (l0c - x) / ll
            x0, x0d = l0 - ll, v * c
            g = (f + m0 * acc) / (c0 * c)
            x1d = x0d + k0 * (x0 - x1) / c0 + g
            x2d = (q - m1 * x1d) / m2
            return c, x0, x0d, g, x1d, x2d

        def kin_at(t, x1, q):
            x = xs.value(t)
            return kin(x, xs.derivative(t, 1), xs.derivative(t, 2), fe.value(t),
                       math.hypot(l0c - x, tt), x1, q)

        def rhs(t, y):
            x1, x2, q = y
            _, x0, x0d, _, x1d, x2d = kin_at(t, x1, q)
            s0, _, s2 = fragment_forces(p, x0, x0d, x1, x2, x1d, x2d)
            return np.array([x1d, x2d, s0 - s2])  # qdot: lines 2 + 3 of eq. 3

        def outputs(t, y):
            x1, x2, q = y
            x, v, acc = xs.sample(t), xs.derivative_array(t, 1), xs.derivative_array(t, 2)
            ll = geometry.fibre_length_m(x, l0_m=l0, alpha_p0_rad=p.alpha_p0_rad)
            c, x0, x0d, g, x1d, x2d = kin(x, v, acc, fe.sample(t), ll, x1, q)
            # P from eq. 3 line 2 needs x1ddot: the time derivative of kin's x1dot
            s = tt / ll
            alpha_dot = tt * v / ll**2
            x0dd = acc * c - v * s * alpha_dot
            gd = ((fe.derivative_array(t, 1) + m0 * xs.derivative_array(t, 3)) / (c0 * c)
                  + g * s * alpha_dot / c)
            x1dd = x0dd + k0 * (x0d - x1d) / c0 + gd
            s0, s1, _ = fragment_forces(p, x0, x0d, x1, x2, x1d, x2d)
            P = m1 * x1dd - s0 + s1
            x0, al, cs = self._geometry_series(x)
            f = fe.sample(t)
            return dict(t_s=t, x_m=x, x0_m=x0, alpha_rad=al, stiffness_n_per_m=stiffness(f, x0, cs),
                        p_n=P[None, :], f_ext_n=f, extra={"x1_m": x1, "x2_m": x2})

        t0 = float(t_eval[0])
        x1d0 = kin_at(t0, 0.0, 0.0)[4]
        return Setup(state_names=("x1_m", "x2_m", "q_kg_m_per_s"),
                     y0=np.array([0.0, 0.0, m1 * x1d0]), rhs=rhs, outputs=outputs)


def fragment_forces(part: WWPart, x0, x0d, x1, x2, x1d, x2d):
    """Forces of one WW part's three fragments (Fig. 2, eq. 3), scalars or arrays.

    Returns ``(s0, s1, s2)``: upper passive ``L0 (x0dot - x1dot) + K0 (x0 - x1)``, active
    without ``P`` ``L1 (x1dot - x2dot) + K1 (x1 - x2)``, lower passive ``L2 x2dot + K2 x2``.
    The masses obey ``m1 x1ddot = P + s0 - s1``, ``m2 x2ddot = -P + s1 - s2``, and the
    insertion ``m0 xddot = -F_ext - s0 cos(alpha_p)``.

    Parameters
    ----------
    part : WWPart
    x0, x0d : float or ndarray
        Fibre shortening ``x0`` (m) and its rate (m/s).
    x1, x2, x1d, x2d : float or ndarray
        Displacements of ``m1``, ``m2`` (m) and their velocities (m/s).

    Returns
    -------
    tuple of 3 float or ndarray
        ``(s0, s1, s2)``, N.

    Examples
    --------
    >>> fragment_forces(WWPart.table1(), 0.01, 0.0, 0.0, 0.0, 0.0, 0.0)
    (50.0, 0.0, 0.0)
    """
    s0 = part.L0_ns_per_m * (x0d - x1d) + part.K0_n_per_m * (x0 - x1)
    s1 = part.L1_ns_per_m * (x1d - x2d) + part.K1_n_per_m * (x1 - x2)
    s2 = part.L2_ns_per_m * x2d + part.K2_n_per_m * x2
    return s0, s1, s2


@cache
def _numba_installed() -> bool:
    # asked once, without importing numba (a quarter of a second), which only the compiled
    # run itself needs: method="LSODA" never imports it
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # hidden (sys.modules["numba"] = None) or broken
        return False


def _compiled_uni_steps(model, P, F):
    """The compiled Rodas4 run of a one-part model under step loads, or None without numba."""
    if not _numba_installed():
        return None

    def run(y0, t_eval, rtol, atol):
        from pennaview.models import compiled

        if not compiled.AVAILABLE:  # installed, yet it does not import
            raise IntegratorError("numba does not import: Rodas4 is not compiled")
        return compiled.rodas4_unipennate(compiled.unipennate_params(model, P, F), y0, t_eval,
                                          rtol, atol)

    return run


def _is_step0(sig) -> bool:
    return isinstance(sig, Step) and sig.t0_s == 0.0


@dataclass(frozen=True, kw_only=True)
class UnipennateWW(_WWBase):
    """Unipennate muscle model WW (paper eq. 3 with the geometry 4A-4D).

    Parameters
    ----------
    alpha_p0_rad : float
        Initial pennation, rad, in (0, 90) deg.
    l0_m : float
        Initial length of the model, m (Table 2 is reproduced with 0.3429 m).
    m0_kg, m1_kg, m2_kg : float
        Masses, kg: the insertion, and between the fragments.
    K0_n_per_m, K1_n_per_m, K2_n_per_m : float
        Stiffness of the upper passive, active and lower passive fragments, N/m.
    L0_ns_per_m, L1_ns_per_m, L2_ns_per_m : float
        Their damping, N s/m.

    State (problem 3): ``x_m, x1_m, x2_m, xdot_m_per_s, x1dot_m_per_s, x2dot_m_per_s``.

    Raises
    ------
    ModelParameterError
        A pennation outside (0, 90) deg or a parameter that is not positive and finite.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> m = UnipennateWW.table1()                    # Table 1: 15 deg, l0 = 0.3429 m
    >>> round(simulate(m).final["alpha_deg"], 2)     # Table 2, t = 1 s
    16.92
    """

    alpha_p0_rad: float
    l0_m: float
    m0_kg: float
    m1_kg: float
    m2_kg: float
    K0_n_per_m: float
    K1_n_per_m: float
    K2_n_per_m: float
    L0_ns_per_m: float
    L1_ns_per_m: float
    L2_ns_per_m: float

    kind = ModelKind.WW_UNI

    def __post_init__(self):
        self.validate()

    @property
    def m_ins_kg(self) -> float:
        """The insertion mass ``m0``, kg."""
        return self.m0_kg

    @property
    def tt_m(self) -> float:
        """Constant thickness ``l0 sin(alpha_p0)``."""
        return float(geometry.thickness_m(self.l0_m, self.alpha_p0_rad))

    @cached_property
    def parts(self) -> tuple[WWPart, ...]:
        return (WWPart(alpha_p0_rad=self.alpha_p0_rad, l0_m=self.l0_m, m1_kg=self.m1_kg,
                       m2_kg=self.m2_kg, K0_n_per_m=self.K0_n_per_m, K1_n_per_m=self.K1_n_per_m,
                       K2_n_per_m=self.K2_n_per_m, L0_ns_per_m=self.L0_ns_per_m,
                       L1_ns_per_m=self.L1_ns_per_m, L2_ns_per_m=self.L2_ns_per_m),)

    @classmethod
    def table1(cls, *, alpha_p0_deg: float = 15.0, l0_m: float = TABLE1_WW["l0_m"]) -> "UnipennateWW":
        """Table 1 parameters (Triceps brachii long head) at the given pennation and length.

        Parameters
        ----------
        alpha_p0_deg : float
            Initial pennation, degrees.
        l0_m : float
            Initial length, m (default 0.3429).

        Returns
        -------
        UnipennateWW
            ``m = 0.021, 0.307, 0.021 kg``, ``K = 5000, 937.5, 5000 N/m``,
            ``L = 500, 93.75, 500 N s/m``.

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length that is not positive.
        """
        m, k, c = TABLE1_WW["m_kg"], TABLE1_WW["K_n_per_m"], TABLE1_WW["L_ns_per_m"]
        return cls(alpha_p0_rad=alpha_p0_deg * DEG, l0_m=l0_m, m0_kg=m[0], m1_kg=m[1], m2_kg=m[2],
                   K0_n_per_m=k[0], K1_n_per_m=k[1], K2_n_per_m=k[2],
                   L0_ns_per_m=c[0], L1_ns_per_m=c[1], L2_ns_per_m=c[2])


@dataclass(frozen=True, kw_only=True)
class FusiformWW(UnipennateWW):
    """Fusiform muscle model: unipennate WW at zero pennation (Table 2 footnote).

    Parameters
    ----------
    alpha_p0_rad : float
        Must be 0 (the default).
    l0_m, m0_kg, m1_kg, m2_kg : float
        As for :class:`UnipennateWW`.
    K0_n_per_m, K1_n_per_m, K2_n_per_m, L0_ns_per_m, L1_ns_per_m, L2_ns_per_m : float
        As for :class:`UnipennateWW`.

    Raises
    ------
    ModelParameterError
        A nonzero ``alpha_p0_rad`` or a parameter that is not positive and finite.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> round(simulate(FusiformWW.table1()).final["stiffness_n_per_m"], 1)   # Table 2: 258.6
    258.6
    """

    alpha_p0_rad: float = 0.0
    kind = ModelKind.FUSIFORM
    _allow_zero = True

    _limit_text = "the insertion displacement reached l0: the fibre has shortened to no length"

    def __post_init__(self):
        if self.alpha_p0_rad != 0.0:
            raise ModelParameterError(
                f"`alpha_p0` of the fusiform model must be 0, got {math.degrees(self.alpha_p0_rad)!r} deg; "
                "use UnipennateWW for a pennate muscle")
        self.validate()

    @classmethod
    def table1(cls, *, alpha_p0_deg: float = 0.0, l0_m: float = TABLE1_WW["l0_m"]) -> "FusiformWW":
        """Table 1's fusiform row: the unipennate WW parameters at zero pennation.

        Parameters
        ----------
        alpha_p0_deg : float
            Must be 0.
        l0_m : float
            Initial length, m (default 0.3429).

        Returns
        -------
        FusiformWW

        Raises
        ------
        ModelParameterError
            A nonzero ``alpha_p0_deg`` or a length that is not positive.
        """
        base = UnipennateWW.table1(alpha_p0_deg=15.0, l0_m=l0_m)
        kw = {f: getattr(base, f) for f in base.__dataclass_fields__}
        kw["alpha_p0_rad"] = alpha_p0_deg * DEG
        return cls(**kw)


@dataclass(frozen=True, kw_only=True)
class BipennateWW(_WWBase):
    """Bipennate muscle model WW (paper eq. 9-10): two WW parts on one insertion mass ``m``.

    Parameters
    ----------
    m_kg : float
        Insertion mass, kg (the paper's ``m``, shared by ``m01`` and ``m02``).
    left, right : WWPart
        The two parts (pennation ``alpha_p1``, ``alpha_p2``).

    State (problem 3): ``x_m, x1_left_m, x1_right_m, x2_left_m, x2_right_m`` and their
    velocities (see :attr:`state_names`).

    Raises
    ------
    ModelParameterError
        A parameter of either part, or ``m_kg``, out of range.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> r = simulate(BipennateWW.table1(alpha_p01_deg=15.0, alpha_p02_deg=20.0))
    >>> [round(a, 2) for a in r.final["alpha_deg"]]                        # Table 2, 15/20
    [17.41, 23.16]
    """

    m_kg: float
    left: WWPart
    right: WWPart

    kind = ModelKind.WW_BI

    def __post_init__(self):
        self.validate()

    @property
    def m_ins_kg(self) -> float:
        """The insertion mass ``m``, kg."""
        return self.m_kg

    @property
    def parts(self) -> tuple[WWPart, ...]:
        """``(left, right)``."""
        return (self.left, self.right)

    @classmethod
    def table1(cls, *, alpha_p01_deg: float = 15.0, alpha_p02_deg: float = 15.0,
               l0_m: float = TABLE1_WW["l0_m"]) -> "BipennateWW":
        """Table 1: each part is the unipennate WW triceps part; ``l0_m`` applies to both.

        Parameters
        ----------
        alpha_p01_deg, alpha_p02_deg : float
            Initial pennation of the left and right parts, degrees.
        l0_m : float
            Initial length of both parts, m (default 0.3429).

        Returns
        -------
        BipennateWW
            ``m = 0.021 kg`` and two :meth:`WWPart.table1` parts.

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length that is not positive.
        """
        return cls(m_kg=TABLE1_WW["m_kg"][0],
                   left=WWPart.table1(alpha_p0_deg=alpha_p01_deg, l0_m=l0_m),
                   right=WWPart.table1(alpha_p0_deg=alpha_p02_deg, l0_m=l0_m))
