"""Input signals for the dynamics problems: steps, callables and sampled series.

Every signal answers ``value(t)`` and ``derivative(t, n)`` (``n`` = 1, 2, 3) for scalar ``t`` in
seconds, and ``sample(t_s)``, ``derivative_array(t_s, n)`` for arrays of times (the runners'
outputs); problem 1 needs up to the third derivative of the prescribed displacement.

Examples
--------
>>> s = as_signal(50.0)
>>> s.value(0.5), s.derivative(0.5, 1)
(50.0, 0.0)
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 101)
>>> q = Sampled.from_arrays(t, 2.0 * t**2)
>>> round(q.value(0.5), 6), round(q.derivative(0.5, 2), 6)
(0.5, 4.0)
>>> np.round(q.derivative_array([0.25, 0.5, 2.0], 1), 6).tolist()
[1.0, 2.0, 0.0]
>>> len(per_part_signals((t, 2.0 * t), 2))
2
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_interp_spline

from pennaview.errors import ModelParameterError

__all__ = ["Signal", "Step", "Function", "Sampled", "as_signal", "per_part_signals"]


class Signal:
    """Base class: a scalar function of time with derivatives (:class:`Step`, :class:`Function`,
    :class:`Sampled`); subclasses give ``value(t)`` and ``derivative(t, n)``, and their fields
    define the signal (``Signal`` itself holds nothing).

    Examples
    --------
    >>> as_signal(lambda t: 2.0 * t).sample([0.0, 1.0]).tolist()
    [0.0, 2.0]
    """

    def value(self, t: float) -> float:  # pragma: no cover - interface
        """The signal's value at one time.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        float
            The value, in the signal's unit (N for a force, m for a displacement).
        """
        raise NotImplementedError

    def derivative(self, t: float, n: int = 1) -> float:  # pragma: no cover - interface
        """The ``n``-th time derivative at one time.

        Parameters
        ----------
        t : float
            Time, s.
        n : int
            Order of the derivative: 1, 2 or 3.

        Returns
        -------
        float
            The derivative, the signal's unit per s**n (0 where the signal is constant: a
            :class:`Step` away from its switch, a :class:`Sampled` outside its span).

        Raises
        ------
        ValueError
            ``n`` is not 1, 2 or 3 (a :class:`Function` without that derivative's callable).
        """
        raise NotImplementedError

    def sample(self, t_s) -> np.ndarray:
        """Values at many times (the runners' output times).

        Parameters
        ----------
        t_s : float or array_like, shape (n,)
            Times, s.

        Returns
        -------
        ndarray, shape (n,)
            :meth:`value` at each time.
        """
        return np.array([self.value(float(t)) for t in np.atleast_1d(t_s)], dtype=float)

    def derivative_array(self, t_s, n: int = 1) -> np.ndarray:
        """``n``-th derivative at many times.

        Parameters
        ----------
        t_s : float or array_like, shape (n_t,)
            Times, s.
        n : int
            Order of the derivative: 1, 2 or 3.

        Returns
        -------
        ndarray, shape (n_t,)
            :meth:`derivative` at each time.
        """
        return np.array([self.derivative(float(t), n) for t in np.atleast_1d(t_s)], dtype=float)


@dataclass(frozen=True)
class Step(Signal):
    """``amplitude * sigma(t - t0_s)``: the paper's step load (derivatives zero for t != t0).

    Attributes
    ----------
    amplitude : float
        The load after the step (N, or m for a displacement).
    t0_s : float
        When it switches on.

    Examples
    --------
    >>> Step(50.0).sample([-1.0, 0.0, 0.5]).tolist()
    [0.0, 50.0, 50.0]
    """

    amplitude: float
    t0_s: float = 0.0

    def __post_init__(self):
        if not math.isfinite(self.amplitude):
            raise ModelParameterError(f"step amplitude must be finite, got {self.amplitude!r}")

    def value(self, t):
        return self.amplitude if t >= self.t0_s else 0.0

    def derivative(self, t, n=1):
        return 0.0

    def sample(self, t_s):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        return np.where(t >= self.t0_s, self.amplitude, 0.0)

    def derivative_array(self, t_s, n=1):
        return np.zeros(np.atleast_1d(np.asarray(t_s, dtype=float)).shape)


@dataclass(frozen=True)
class Function(Signal):
    """A callable ``f(t)``; derivatives from the given callables or central differences.

    Parameters
    ----------
    f : callable
        ``f(t) -> float``, ``t`` in s.
    derivatives : tuple of callable or None
        Callables for the 1st, 2nd, 3rd derivative (missing or None: central differences).
    h_s : float
        Finite-difference step, s.

    Examples
    --------
    >>> f = Function(math.sin)
    >>> round(f.value(0.5), 6), round(f.derivative(0.0), 6)  # the derivative by central differences
    (0.479426, 1.0)
    >>> Function(math.sin, derivatives=(math.cos,)).derivative(0.0)
    1.0
    """

    f: Callable[[float], float]
    derivatives: tuple = ()
    h_s: float = 1e-4

    def value(self, t):
        return float(self.f(t))

    def derivative(self, t, n=1):
        if len(self.derivatives) >= n and self.derivatives[n - 1] is not None:
            return float(self.derivatives[n - 1](t))
        h, f = self.h_s, self.f
        if n == 1:
            return (f(t + h) - f(t - h)) / (2 * h)
        if n == 2:
            return (f(t + h) - 2 * f(t) + f(t - h)) / h**2
        if n == 3:
            return (f(t + 2 * h) - 2 * f(t + h) + 2 * f(t - h) - f(t - 2 * h)) / (2 * h**3)
        raise ValueError(f"`n` must be 1, 2 or 3, got {n}")


@dataclass(frozen=True)
class Sampled(Signal):
    """A sampled series ``(t_s, values)`` as an interpolating spline (quintic when possible).

    Parameters
    ----------
    t_s : array_like, shape (n,)
        Strictly increasing times, s (``n >= 2``).
    values : array_like, shape (n,)
        Finite values at those times.

    Outside the sampled span the end values (and zero derivatives) hold; derivatives above the
    spline's degree (``n - 1`` rounded down to odd, at most 5) are zero.

    Raises
    ------
    ModelParameterError
        Mismatched lengths, fewer than 2 samples, non-finite entries or times not increasing.

    Examples
    --------
    >>> s = Sampled([0.0, 0.5, 1.0], [0.0, 10.0, 10.0])
    >>> s.value(0.5), s.sample(np.array([0.0, 0.25])).tolist(), s.value(2.0), s.derivative(2.0)
    (10.0, [0.0, 5.0], 10.0, 0.0)
    >>> Sampled([0.0, 0.0], [1.0, 2.0])
    Traceback (most recent call last):
    ...
    pennaview.errors.ModelParameterError: sampled series: times must be strictly increasing
    """

    t_s: np.ndarray
    values: np.ndarray
    _spline: object = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self):
        t = np.array(self.t_s, dtype=float).ravel()
        v = np.array(self.values, dtype=float).ravel()
        if t.size != v.size:
            raise ModelParameterError(f"sampled series: {t.size} times but {v.size} values")
        if t.size < 2:
            raise ModelParameterError("sampled series needs at least 2 samples")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ModelParameterError("sampled series contains NaN or infinite values")
        if np.any(np.diff(t) <= 0):
            raise ModelParameterError("sampled series: times must be strictly increasing")
        k = min(5, t.size - 1)
        if k % 2 == 0:  # odd degree keeps the not-a-knot spline well posed
            k -= 1
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "_spline", make_interp_spline(t, v, k=k))

    @classmethod
    def from_arrays(cls, t_s, values) -> "Sampled":
        """Same as ``Sampled(t_s, values)``.

        Parameters
        ----------
        t_s : array_like, shape (n,)
            Strictly increasing times, s (``n >= 2``).
        values : array_like, shape (n,)
            Finite values at those times.

        Returns
        -------
        Sampled

        Raises
        ------
        ModelParameterError
            As for :class:`Sampled`.
        """
        return cls(t_s, values)

    def _inside(self, t):
        return self.t_s[0] <= t <= self.t_s[-1]

    def value(self, t):
        if t < self.t_s[0]:
            return float(self.values[0])
        if t > self.t_s[-1]:
            return float(self.values[-1])
        return float(self._spline(t))

    def derivative(self, t, n=1):
        if not self._inside(t) or n > self._spline.k:
            return 0.0
        return float(self._spline(t, nu=n))

    def sample(self, t_s):
        # One spline call for all times: the runners sample thousands of output times.
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        inside = np.clip(t, self.t_s[0], self.t_s[-1])
        return np.where(t < self.t_s[0], self.values[0],
                        np.where(t > self.t_s[-1], self.values[-1], self._spline(inside)))

    def derivative_array(self, t_s, n=1):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if n > self._spline.k:
            return np.zeros(t.shape)
        inside = (t >= self.t_s[0]) & (t <= self.t_s[-1])
        return np.where(inside, self._spline(np.clip(t, self.t_s[0], self.t_s[-1]), nu=n), 0.0)


def as_signal(obj, *, name: str = "load") -> Signal:
    """Any load the models accept, as a :class:`Signal`.

    Parameters
    ----------
    obj : float, callable, (t_s, values) pair or Signal
        A number becomes a :class:`Step` at t = 0, a callable a :class:`Function`, a
        ``(t_s, values)`` pair a :class:`Sampled`; a :class:`Signal` is returned as is.
    name : str
        The argument's name, for errors.

    Returns
    -------
    Signal

    Raises
    ------
    ModelParameterError
        A non-finite number, a bad ``(t_s, values)`` pair or any other type.

    Examples
    --------
    >>> as_signal(50.0)
    Step(amplitude=50.0, t0_s=0.0)
    """
    if isinstance(obj, Signal):
        return obj
    if isinstance(obj, (int, float, np.floating, np.integer)) and not isinstance(obj, bool):
        if not math.isfinite(float(obj)):
            raise ModelParameterError(f"`{name}` must be finite, got {obj!r}")
        return Step(float(obj))
    if callable(obj):
        return Function(obj)
    if isinstance(obj, tuple) and len(obj) == 2:
        return Sampled.from_arrays(*obj)
    raise ModelParameterError(
        f"`{name}` must be a number (a step at t = 0), a callable f(t), a (t_s, values) pair "
        f"or a Signal, got {type(obj).__name__}"
    )


def per_part_signals(p_n, n: int, *, parts: str = "one per part") -> list[Signal]:
    """The internal force of each of ``n`` parts as signals.

    Parameters
    ----------
    p_n : object
        One load for every part (any form :func:`as_signal` takes, including a
        ``(t_s, values)`` pair of arrays), or a list/tuple of ``n`` such loads, one per part.
    n : int
        Number of parts.
    parts : str
        How the error names the expected forces, e.g. ``"P2, P3"``.

    Returns
    -------
    list of Signal
        ``n`` signals, part by part.

    Raises
    ------
    ModelParameterError
        A list/tuple of the wrong length, or a load :func:`as_signal` rejects.
    """
    # A pair of arrays is one sampled load, not two per-part loads: as_signal cannot take a
    # bare array, so the reading is never ambiguous.
    sampled_pair = (isinstance(p_n, tuple) and len(p_n) == 2
                    and all(isinstance(v, np.ndarray) for v in p_n))
    if isinstance(p_n, (list, tuple)) and not sampled_pair:
        if len(p_n) != n:
            raise ModelParameterError(f"`p_n` needs {n} internal forces ({parts}), got {len(p_n)}")
        return [as_signal(p, name="p_n") for p in p_n]
    return [as_signal(p_n, name="p_n")] * n
