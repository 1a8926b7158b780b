"""Exploration schedules: small callables of the step, with a ``repr`` to print and plot.

Each schedule maps the training step ``t`` (an int, a float or a numpy array of them) to
a value, like CleanRL's ``linear_schedule`` and SB3's ``LinearSchedule``:

- :class:`ConstantSchedule` ``value``,
- :class:`LinearSchedule` from ``start`` to ``end`` over ``duration`` steps, then flat,
- :class:`ExponentialSchedule` ``end + (start - end) * decay**t``,
- :class:`PaperEpsilon`, the paper's dynamic epsilon, eq. (7).

A scalar step gives a Python ``float``, an array of steps an array of the same shape.
The learners call a schedule with the *global env step*: environment steps taken so far,
summed over all parallel envs.

Introduced in chapter 6, *The dynamic ε*.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import lambertw

__all__ = ["ConstantSchedule", "LinearSchedule", "ExponentialSchedule", "PaperEpsilon", "dynamic_epsilon",
           "EPSILONS", "epsilon_schedule", "epsilon_checks"]

#: The ε schedules a learner's config can name (its ``epsilon`` field).
EPSILONS = ("linear", "exponential", "paper")


def _steps(t):
    """The step(s) as a float or a float array, checked to be >= 0."""
    if isinstance(t, (int, float, np.integer, np.floating)):  # fast path: once per env step
        t = float(t)
        if t < 0:
            raise ValueError(f"a schedule's step must be >= 0, got {t}")
        return t
    t = np.asarray(t, dtype=np.float64)
    if np.any(t < 0):
        raise ValueError("a schedule's step must be >= 0")
    return t


def _out(value, t):
    """A float for a scalar step, an array for an array of steps."""
    return float(value) if isinstance(t, float) else np.asarray(value, dtype=np.float64)


class ConstantSchedule:
    """The same ``value`` at every step."""

    def __init__(self, value: float):
        self.value = float(value)

    def __call__(self, t):
        t = _steps(t)
        return self.value if isinstance(t, float) else np.full(t.shape, self.value)

    def __repr__(self) -> str:
        return f"ConstantSchedule(value={self.value:g})"


class LinearSchedule:
    """``start`` at step 0, falling (or rising) linearly to ``end`` at ``duration``, then flat.

    ``value(t) = start + (end - start) * min(t / duration, 1)``; ``duration = 0`` is ``end``
    throughout.
    """

    def __init__(self, start: float, end: float, duration: float):
        if duration < 0:
            raise ValueError(f"duration must be >= 0, got {duration}")
        self.start, self.end, self.duration = float(start), float(end), float(duration)

    def __call__(self, t):
        t = _steps(t)
        frac = np.minimum(t / self.duration, 1.0) if self.duration else np.ones_like(t)
        return _out(self.start * (1.0 - frac) + self.end * frac, t)  # exact at both ends

    def __repr__(self) -> str:
        return f"LinearSchedule(start={self.start:g}, end={self.end:g}, duration={self.duration:g})"


class ExponentialSchedule:
    """``end + (start - end) * decay**t``: ``start`` at step 0, approaching ``end`` geometrically.

    ``decay`` in [0, 1]; the distance to ``end`` halves every ``ln 2 / -ln(decay)`` steps
    (``decay = 0`` is ``start`` at step 0 and ``end`` after it).
    """

    def __init__(self, start: float, end: float, decay: float):
        if not 0.0 <= decay <= 1.0:
            raise ValueError(f"decay must be in [0, 1], got {decay}")
        self.start, self.end, self.decay = float(start), float(end), float(decay)

    def __call__(self, t):
        t = _steps(t)
        return _out(self.end + (self.start - self.end) * self.decay**t, t)

    def __repr__(self) -> str:
        return f"ExponentialSchedule(start={self.start:g}, end={self.end:g}, decay={self.decay:g})"


def dynamic_epsilon(t, delta: float, v: float):
    """Eq. (7), the paper's dynamic ε: ``(t + δ)^3 / v * exp(-sqrt(t + δ))`` (unclipped; it may exceed 1).

    ``t`` is the training time (a number or an array of them, ``t + δ >= 0``), ``δ`` the
    design offset and ``v`` the environment's scale. :class:`PaperEpsilon` calls it with
    ``t = scale * step`` and clips the result to a probability.
    """
    x = t + delta
    return x**3 / v * np.exp(-np.sqrt(x))  # eq. (7)


class PaperEpsilon:
    """The paper's dynamic epsilon, eq. (7), clipped to ``[eps_min, eps_max]``.

    The paper writes ``eps = (t + delta)**3 / v * exp(-sqrt(t + delta))`` with ``t`` "the
    number of training sessions", ``delta`` a design offset and ``v`` "a variable that
    varies with the environment", and gives no values for either. Here the schedule is
    called with the learner's step (the global env step) and

        t = scale * step,   raw(step) = (t + delta)**3 / v * exp(-sqrt(t + delta)),
        eps(step) = clip(raw(step), eps_min, eps_max).

    With ``scale = 1`` (the default) ``t`` is the step itself and :meth:`raw` is eq. (7)
    verbatim (:func:`dynamic_epsilon`). Two facts about the formula decide how to use it. Write ``x = t + delta``:

    - ``x**3 exp(-sqrt x)`` peaks at ``x = 36`` (:attr:`peak`): its log derivative is
      ``3/x - 1/(2 sqrt x)``, zero at ``sqrt x = 6``. So eps *rises* during training
      until ``t = 36 - delta`` unless ``delta >= 36``, contrary to the paper's "the eps
      value decreases with training time".
    - The peak value is ``36**3 exp(-6) / v`` (about ``115.6 / v``), so eq. (7) exceeds 1,
      which no probability may, unless ``v >= 36**3 exp(-6)`` (:attr:`PEAK_HEIGHT`).

    :meth:`fitted` picks ``delta``, ``v`` and ``scale`` that respect both.
    """

    #: ``x = t + delta`` at which ``x**3 exp(-sqrt x)`` is largest.
    PEAK = 36.0
    #: ``36**3 exp(-6)``, the largest value of ``x**3 exp(-sqrt x)`` (about 115.6).
    PEAK_HEIGHT = 36.0**3 * math.exp(-6.0)

    def __init__(self, delta: float, v: float, eps_min: float = 0.01, eps_max: float = 1.0,
                 scale: float = 1.0):
        if v <= 0 or scale <= 0:
            raise ValueError(f"v and scale must be positive, got v={v}, scale={scale}")
        if delta < 0:
            raise ValueError(f"delta must be >= 0 (t + delta goes under a square root), got {delta}")
        if not 0.0 <= eps_min <= eps_max:
            raise ValueError(f"need 0 <= eps_min <= eps_max, got {eps_min}, {eps_max}")
        self.delta, self.v = float(delta), float(v)
        self.eps_min, self.eps_max, self.scale = float(eps_min), float(eps_max), float(scale)

    @property
    def peak(self) -> float:
        """``x = t + delta = 36``, where eq. (7) is largest."""
        return self.PEAK

    @property
    def peak_step(self) -> float:
        """The step at which eq. (7) peaks: ``(36 - delta) / scale``; <= 0 means it only falls."""
        return (self.PEAK - self.delta) / self.scale

    def raw(self, step):
        """Eq. (7) at ``t = scale * step`` (:func:`dynamic_epsilon`), unclipped (it may exceed 1)."""
        t = _steps(step)
        return _out(dynamic_epsilon(self.scale * t, self.delta, self.v), t)

    def __call__(self, step):
        """``clip(raw(step), eps_min, eps_max)``: the exploration rate at ``step``."""
        t = _steps(step)
        return _out(np.minimum(np.maximum(self.raw(t), self.eps_min), self.eps_max), t)

    @classmethod
    def fitted(cls, duration: float, eps_min: float = 0.01, eps_max: float = 1.0,
               eps_start: float = 1.0) -> "PaperEpsilon":
        """Eq. (7) fitted to fall from ``eps_start`` (default 1) to ``eps_min`` over ``duration`` steps.

        - ``delta = 36``: training starts at the peak, so eps only falls;
        - ``v = 36**3 exp(-6) / eps_start``: so ``raw(0) = eps_start`` exactly;
        - ``scale``: so that ``raw(duration) = eps_min``. The fall ends at the ``x > 36``
          solving ``x**3 exp(-sqrt x) = eps_min * v``; with ``y = sqrt x`` that is
          ``y**6 exp(-y) = c``, whose root beyond the peak is
          ``y = -6 W_{-1}(-c**(1/6) / 6)`` (Lambert's W, lower branch). Then
          ``scale = (y**2 - 36) / duration``.

        After ``duration`` the schedule stays at ``eps_min`` (the clip).
        """
        if duration <= 0:
            raise ValueError(f"duration must be positive, got {duration}")
        if not 0.0 < eps_start <= 1.0:
            raise ValueError(f"eps_start must be in (0, 1], got {eps_start}")
        if not 0.0 < eps_min < eps_start:
            raise ValueError(f"eps_min must be in (0, eps_start) = (0, {eps_start:g}), got {eps_min}")
        v = cls.PEAK_HEIGHT / eps_start
        c = eps_min * cls.PEAK_HEIGHT / eps_start  # = eps_min * v
        y = float(-6.0 * lambertw(-(c ** (1.0 / 6.0)) / 6.0, -1).real)
        return cls(delta=cls.PEAK, v=v, eps_min=eps_min, eps_max=eps_max,
                   scale=(y * y - cls.PEAK) / duration)

    def __repr__(self) -> str:
        return (
            f"PaperEpsilon(delta={self.delta:g}, v={self.v:.6g}, eps_min={self.eps_min:g}, "
            f"eps_max={self.eps_max:g}, scale={self.scale:.6g})"
        )


def epsilon_schedule(kind: str, start: float, end: float, fraction: float, total_steps: int):
    """The ε schedule both learners' configs describe: one convention for tabular Q-learning and DQN.

    ``kind`` is one of :data:`EPSILONS`; ε starts at ``start`` and falls over the first
    ``fraction`` of ``total_steps``:

    - ``"linear"`` to ``end``, then flat (a constant ε where ``start == end``);
    - ``"exponential"`` geometrically, passing ``end`` at the end of the fall and
      decaying on towards 0 (chapter 6);
    - ``"paper"``: eq. (7) fitted to fall from ``start`` to ``end`` (:meth:`PaperEpsilon.fitted`).
    """
    duration = max(1, int(fraction * total_steps))
    if kind == "linear":
        return ConstantSchedule(start) if start == end else LinearSchedule(start, end, duration)
    if kind == "exponential":
        decay = (end / start) ** (1.0 / duration) if end > 0 else 0.0
        return ExponentialSchedule(start, 0.0, decay)
    if kind == "paper":
        return PaperEpsilon.fitted(duration, eps_min=end, eps_start=start)
    raise ValueError(f"epsilon must be one of {', '.join(map(repr, EPSILONS))}, got {kind!r}")


def epsilon_checks(kind, start, end, fraction) -> list:
    """``(holds, message)`` for each rule the ε fields of a config must keep (its ``__post_init__`` raises the first broken one)."""
    return [
        (kind in EPSILONS, f"epsilon must be one of {', '.join(map(repr, EPSILONS))}, got {kind!r}"
                           + ("; ε is named, not passed as a schedule: give epsilon_start, epsilon_end and "
                              "epsilon_fraction (a constant ε: epsilon_start = epsilon_end)" if callable(kind) else "")),
        (0.0 < start <= 1.0, f"epsilon_start must be in (0, 1], got {start}"),
        (0.0 <= end <= start, f"epsilon_end must be in [0, epsilon_start] = [0, {start}], got {end}"),
        (0.0 < fraction <= 1.0, f"epsilon_fraction must be in (0, 1], got {fraction}"),
        (kind == "linear" or 0 < end < start,
         f"the {kind} schedule never reaches 0 and must fall: give 0 < epsilon_end < epsilon_start, got "
         f"{end} and {start}"),
    ]
