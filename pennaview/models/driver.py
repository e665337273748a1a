"""One driver for every model: the model protocol, the integrator, events, failure handling.

A model declares, per problem, a :class:`Setup`: its state names, initial state, right-hand side
``rhs(t, y)`` in ``solve_ivp``'s contract (optionally its Jacobian, and a fast variant that may
reuse its output buffer), terminal :class:`Event` s, and ``outputs(t, y)``, which turns the
integrated states into the fields of a :class:`~pennaview.models.base.SimulationResult`.
:func:`integrate` owns everything else: the integrator (LSODA through ``odeint`` on the output
grid when the model offers a fast path, or the model's compiled integration of it where numba
is installed; ``solve_ivp`` with the events otherwise), the finish
(the terminal event's time appended), and the failures, written once here:

- an event that stops the run is a result, with its :class:`RunStatus` and a message;
- a state that stops being finite inside the right-hand side, when the model gives a
  ``runaway`` description, is the model's physical blow-up: :class:`GeometricLimitError`;
- an integrator that fails, or hands back non-finite values, is :class:`IntegratorError`.

Examples
--------
>>> import numpy as np
>>> def wall(t, y):
...     return 1.0 - y[0]
>>> s = Setup(state_names=("x_m",), y0=np.zeros(1), rhs=lambda t, y: np.ones(1),
...           outputs=dict, events=(Event(wall, RunStatus.GEOMETRIC_LIMIT, "the wall"),))
>>> run = integrate(s, np.array([0.0, 0.5, 1.5]))
>>> np.round(run.t, 9).tolist(), run.status.value, run.message
([0.0, 0.5, 1.0], 'geometric_limit', 'stopped at t = 1 s: the wall')
"""

from __future__ import annotations

import enum
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.integrate import odeint, solve_ivp

from pennaview.errors import GeometricLimitError, IntegratorError

__all__ = ["RunStatus", "Event", "FastPath", "Setup", "Integration", "Loads", "MuscleModel",
           "integrate"]


class RunStatus(str, enum.Enum):
    """How a run ended (a ``str`` enum: ``RunStatus.OK == "ok"``).

    Attributes
    ----------
    OK : str
        ``"ok"``: the run reached the last output time.
    GEOMETRIC_LIMIT : str
        ``"geometric_limit"``: a terminal event stopped it at a geometric limit (pennation
        reaching 90 deg, or the model's practical stand-in for it).
    DIVERGED : str
        ``"diverged"``: a terminal event found the solution running away (BZ models).

    Examples
    --------
    >>> RunStatus.OK == "ok", RunStatus("geometric_limit") is RunStatus.GEOMETRIC_LIMIT
    (True, True)
    """

    OK = "ok"
    GEOMETRIC_LIMIT = "geometric_limit"
    DIVERGED = "diverged"


@dataclass(frozen=True)
class Event:
    """A terminal event: the run stops where ``fn(t, y)`` crosses zero.

    Attributes
    ----------
    fn : callable
        ``fn(t, y) -> float``, ``t`` in s and ``y`` the state; the run stops at its zero.
    status : RunStatus
        The status of a run this event stops.
    message : str
        Why it stopped, for :attr:`Integration.message`.
    direction : float
        As in ``solve_ivp``: 0 any crossing, > 0 only upward, < 0 only downward.
    """

    fn: Callable[[float, np.ndarray], float]
    status: RunStatus
    message: str
    direction: float = 0.0


@dataclass(frozen=True)
class FastPath:
    """A faster variant of a :class:`Setup`'s right-hand side, for ``odeint`` on the output grid.

    Attributes
    ----------
    rhs : callable
        ``rhs(t, y) -> dy/dt``, the same function as ``Setup.rhs``; it may return a list or
        reuse its output buffer (``odeint`` copies what it returns at once).
    jac : callable or None
        Its Jacobian ``jac(t, y)``, which may reuse its matrix likewise; None: none given.
    inside : callable
        ``inside(y) -> bool`` on the ``(n_state, n_t)`` output: whether it stays clear of
        every event (if not, the run is redone with ``solve_ivp`` and the events).
    compiled : callable or None
        ``compiled(y0, t_eval, rtol, atol) -> (y, nfev)``: the same problem integrated by
        compiled code (:mod:`~pennaview.models.compiled`, when numba is installed), ``y`` of
        shape ``(n_state, n_t)``; it raises :class:`~pennaview.errors.IntegratorError` when
        it fails (``odeint`` then runs instead). The default method uses it in place of
        ``odeint``. None: none given.
    """

    rhs: Callable
    jac: Callable | None
    inside: Callable[[np.ndarray], bool]
    compiled: Callable | None = None


@dataclass(frozen=True)
class Setup:
    """One problem of one model, ready for :func:`integrate`.

    Attributes
    ----------
    state_names : names of the integrated states, in the order of ``y``.
    y0 : initial state.
    rhs : ``rhs(t, y) -> dy/dt`` (``solve_ivp`` contract: a fresh array each call).
    outputs : ``outputs(t, y) -> dict`` of :class:`~pennaview.models.base.SimulationResult`
        fields (``t_s``, ``x_m``, ``x0_m``, ``alpha_rad``, ``stiffness_n_per_m``, ``p_n``,
        ``f_ext_n``, ``extra``, optionally ``warnings``).
    jac : optional Jacobian ``jac(t, y)`` of ``rhs``.
    events : terminal events.
    fast : optional :class:`FastPath`.
    runaway : optional ``runaway(y) -> str`` describing a state for the message of the
        :class:`GeometricLimitError` raised when the state stops being finite inside ``rhs``
        (a model whose solution can blow up physically); without it that is an
        :class:`IntegratorError`.
    runaway_text : the rest of that message (why, and what to do).

    Examples
    --------
    A toy problem, ``dx/dt = -x`` from ``x = 1``:

    >>> s = Setup(("x_m",), np.array([1.0]), lambda t, y: -y, outputs=lambda t, y: {"t_s": t, "x_m": y[0]})
    >>> run = integrate(s, np.linspace(0.0, 1.0, 11))
    >>> run.status, round(float(run.y[0, -1]), 5)  # exp(-1)
    (<RunStatus.OK: 'ok'>, 0.36788)
    """

    state_names: tuple[str, ...]
    y0: np.ndarray
    rhs: Callable
    outputs: Callable[[np.ndarray, np.ndarray], dict]
    jac: Callable | None = None
    events: tuple[Event, ...] = ()
    fast: FastPath | None = None
    runaway: Callable[[np.ndarray], str] | None = None
    runaway_text: str = ""


@dataclass(frozen=True)
class Integration:
    """What :func:`integrate` returns: output times and states (the terminal event's time
    appended when it lies past the last output time), status, message, and the number of
    right-hand-side evaluations.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Output times, s.
    y : ndarray, shape (n_state, m)
        States at those times, in the order of ``Setup.state_names``.
    status : RunStatus
    message : str
        Why the run stopped early (``""`` when it did not).
    nfev : int
        Right-hand-side evaluations.

    Examples
    --------
    A run stopped by a terminal event: its time is appended to the output times.

    >>> stop = Event(lambda t, y: y[0] - 0.5, RunStatus.GEOMETRIC_LIMIT, "x fell to 0.5")
    >>> s = Setup(("x_m",), np.array([1.0]), lambda t, y: -y, outputs=lambda t, y: {}, events=(stop,))
    >>> run = integrate(s, np.linspace(0.0, 1.0, 11))
    >>> run.status == "geometric_limit", run.t.size, run.y.shape, round(float(run.t[-1]), 4)  # ln 2
    (True, 8, (1, 8), 0.6931)
    >>> run.message
    'stopped at t = 0.693147 s: x fell to 0.5'
    """

    t: np.ndarray
    y: np.ndarray
    status: RunStatus
    message: str
    nfev: int


@dataclass(frozen=True)
class Loads:
    """The inputs of a run, as :func:`~pennaview.models.simulate` received them, and the
    output times.

    Attributes
    ----------
    p_n : object
        Internal force, N (a number, callable, ``(t_s, values)`` pair or Signal; for a
        bipennate model also a pair of those), or None.
    f_ext_n : object
        External force, N, same forms, or None.
    x_m : object
        Prescribed insertion displacement, m (problems 1 and 2), same forms, or None.
    excitation : object
        Neural excitation in [0, 1] (``thelen`` only), same forms, or None.
    t_eval : ndarray, shape (n,)
        Output times, s.
    """

    p_n: object
    f_ext_n: object
    x_m: object
    excitation: object
    t_eval: np.ndarray


@runtime_checkable
class MuscleModel(Protocol):
    """What :func:`~pennaview.models.simulate` needs of a model.

    Attributes
    ----------
    kind : ModelKind
        The model's :class:`~pennaview.models.base.ModelKind`.

    Methods
    -------
    state_names
        Property: the names of the problem-3 states.
    setup(problem, loads)
        The :class:`Setup` of one problem under the given loads.

    Examples
    --------
    Every model of :mod:`pennaview.models` satisfies it (checked at run time):

    >>> from pennaview.models import UnipennateWW, Thelen2003
    >>> isinstance(UnipennateWW.table1(), MuscleModel), Thelen2003.table1().state_names[:2]
    (True, ('activation', 'fibre_length_m'))
    >>> isinstance(object(), MuscleModel)
    False
    """

    kind: object

    @property
    def state_names(self) -> tuple[str, ...]:
        """States of problem 3."""

    def setup(self, problem, loads: Loads) -> Setup:
        """The :class:`Setup` of ``problem`` under ``loads``.

        Parameters
        ----------
        problem : Problem
            1, 2 or 3 (:class:`~pennaview.models.base.Problem`).
        loads : Loads
            The run's inputs and output times.

        Returns
        -------
        Setup

        Raises
        ------
        ModelParameterError
            The model does not have ``problem``, or a load it needs is missing or invalid.
        """


class _Runaway(Exception):
    """Raised inside a guarded right-hand side when the state stops being finite (or the calls
    run past their budget): the last finite ``(t, y)`` and whether the state was finite."""


_MAX_CALLS = 200_000
_NON_FINITE = ("the integration produced non-finite values (the model left the range its equations "
               "hold in: a load too large, or for thelen too small to keep the tendon taut); change "
               "the loads, shorten the run or tighten the tolerances")


def _guarded(rhs, max_calls: int = _MAX_CALLS):
    # A failing implicit step can drive a trial state to inf and LSODA then retries forever
    # (seen with loads of 1e200 N): a non-finite state or too many calls end the run instead.
    calls = [0]
    last = [0.0, None]

    def f(t, y):
        calls[0] += 1
        finite = bool(np.all(np.isfinite(y)))
        if not (finite and calls[0] < max_calls):
            raise _Runaway(*last, finite)
        last[0], last[1] = t, np.array(y)
        return rhs(t, y)

    return f


def _on_grid(fast: FastPath, y0, t_eval, rtol, atol, *, compiled: bool):
    # the whole run on the output grid: compiled if asked and offered, else (or where that
    # fails) through odeint; None where both fail or the run meets an event, and the caller
    # redoes it with solve_ivp and the events
    t_eval = np.asarray(t_eval, dtype=float)
    if compiled and fast.compiled is not None:
        try:
            y, nfev = fast.compiled(y0, t_eval, rtol, atol)
        except IntegratorError:
            pass
        else:
            if np.isfinite(y).all():
                return Integration(t_eval, y, RunStatus.OK, "", nfev) if fast.inside(y) else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            y, info = odeint(fast.rhs, y0, t_eval, Dfun=fast.jac, tfirst=True, rtol=rtol,
                             atol=atol, full_output=True, mxstep=50000)
    except ArithmeticError:  # a trial state where the Python floats divide by zero or overflow
        return None
    if info["message"] != "Integration successful.":
        return None
    y = np.ascontiguousarray(y.T)
    if not (np.isfinite(y).all() and fast.inside(y)):
        return None
    return Integration(t_eval, y, RunStatus.OK, "", int(info["nfe"][-1]))


def integrate(setup: Setup, t_eval: np.ndarray, *, rtol: float = 1e-7, atol: float = 1e-10,
              method: str | None = None) -> Integration:
    """Integrate ``setup`` from ``t_eval[0]`` to ``t_eval[-1]`` with output at ``t_eval``.

    Parameters
    ----------
    setup : Setup
    t_eval : array_like, shape (n,)
        Output times, s, increasing.
    rtol, atol : float
        Relative and absolute tolerances of the integrator.
    method : str or None
        A :func:`scipy.integrate.solve_ivp` method; with ``"LSODA"`` a :class:`FastPath` is
        tried first (``odeint``). None (the default): the :class:`FastPath`'s compiled
        integration if it has one (``odeint`` where it fails), else as ``"LSODA"``.

    Returns
    -------
    Integration
        ``y`` has shape ``(len(setup.state_names), m)``; ``m`` is ``n``, or fewer plus one
        when a terminal event stopped the run.

    Raises
    ------
    IntegratorError
        The integrator failed or produced non-finite values.
    GeometricLimitError
        The state stopped being finite inside a right-hand side that declares a ``runaway``.

    Examples
    --------
    >>> s = Setup(("x_m",), np.array([1.0]), lambda t, y: -y, outputs=lambda t, y: {})
    >>> run = integrate(s, np.linspace(0.0, 2.0, 5))
    >>> run.t.tolist(), [round(float(v), 4) for v in run.y[0]]
    ([0.0, 0.5, 1.0, 1.5, 2.0], [1.0, 0.6065, 0.3679, 0.2231, 0.1353])
    """
    t_eval = np.asarray(t_eval, dtype=float)
    y0 = np.asarray(setup.y0, dtype=float)
    if y0.size == 0:  # an algebraic problem (nothing to integrate): outputs on the grid
        return Integration(t_eval, np.zeros((0, t_eval.size)), RunStatus.OK, "", 0)
    if setup.fast is not None and method in (None, "LSODA") and not setup.runaway:
        run = _on_grid(setup.fast, y0, t_eval, rtol, atol, compiled=method is None)
        if run is not None:
            return run
    method = method or "LSODA"
    evs = []
    for ev in setup.events:
        def fn(t, y, _f=ev.fn):
            return _f(t, y)

        fn.terminal = True
        fn.direction = ev.direction
        evs.append(fn)
    rhs = _guarded(setup.rhs)
    kw = {"jac": setup.jac} if setup.jac is not None and method in ("LSODA", "BDF", "Radau") else {}
    try:
        with np.errstate(all="ignore"):
            sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), y0, method=method, t_eval=t_eval,
                            events=evs or None, rtol=rtol, atol=atol, **kw)
    except _Runaway as exc:
        t, y, finite = exc.args
        if not setup.runaway:  # no physical blow-up declared: loads far beyond the model's range
            raise IntegratorError(_NON_FINITE if not finite else (
                f"the integrator took over {_MAX_CALLS:,} evaluations by t = {float(t):.6g} s (the "
                "loads are far beyond the model's range); lower the loads or shorten the run")) from None
        where = "" if y is None else f", {setup.runaway(y)}"
        raise GeometricLimitError(
            f"the solution ran away near t = {float(t):.6g} s{where}: {setup.runaway_text}"
        ) from None
    if sol.status == -1:
        raise IntegratorError(f"the integrator failed: {sol.message}; tighten the tolerances, "
                              "shorten the run or lower the loads")
    t, y = sol.t, sol.y
    status, message = RunStatus.OK, ""
    if sol.status == 1:
        hits = [(k, te[0]) for k, te in enumerate(sol.t_events or []) if len(te)]
        if hits:
            k, te = hits[0]
            if t.size == 0 or te > t[-1]:
                t = np.append(t, te)
                y = np.hstack([y, sol.y_events[k][0][:, None]])
        else:  # a terminal stop without a recorded event: report where the run ended
            k, te = 0, t[-1]
        status = setup.events[k].status
        message = f"stopped at t = {float(te):.6g} s: {setup.events[k].message}"
    if not np.all(np.isfinite(y)):
        raise IntegratorError(_NON_FINITE)
    return Integration(t, y, status, message, int(sol.nfev))
