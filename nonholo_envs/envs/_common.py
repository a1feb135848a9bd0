"""Helpers shared by the environments: action checking, parameter randomisation, rendering."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from typing import Any

import numpy as np

from nonholo_envs.sim import MAX_SUBSTEPS


def check_substeps(y: np.ndarray, dt: float, rule, omega_max) -> np.ndarray:
    """``y`` if a control interval from it needs at most ``MAX_SUBSTEPS`` substeps of
    ``rule`` (``omega_max(y)``: its fastest rate); else ValueError (a reset into a state the
    bounded step cannot integrate)."""
    w = float(omega_max(y))
    if rule.substeps(dt, w) > MAX_SUBSTEPS:
        w_ok = rule.max_rate(dt, MAX_SUBSTEPS)
        raise ValueError(f"the initial state turns at {w:.3g} rad/s: a step of {dt} s would "
                         f"need more than {MAX_SUBSTEPS} substeps; rates up to {w_ok:.3g} "
                         f"rad/s are allowed (check initial_state and the plant's size)")
    return y


#: ``_needs_reset`` of an env: why ``step()`` is refused (None: it is not)
NEVER_RESET, EPISODE_ENDED = "never reset", "episode ended"


def raise_reset_needed(why: str) -> None:
    """The error of a ``step()`` before the first ``reset()`` or after the episode ended
    (``why``: :data:`NEVER_RESET` or :data:`EPISODE_ENDED`), as Gymnasium's OrderEnforcing
    wrapper raises before the first reset."""
    import gymnasium as gym

    if why == NEVER_RESET:
        raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
    raise gym.error.ResetNeeded("the episode has ended (terminated or truncated): call "
                                "env.reset() before env.step()")


def check_action(action, n: int) -> np.ndarray:
    """Return the action as a new float64 array clipped to [-1, 1]; ValueError on wrong shape
    or NaN/inf."""
    a = np.array(action, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"action must have shape ({n},) with entries in [-1, 1]; got shape "
                         f"{a.shape}")
    # the common case in plain Python: numpy's reductions cost a few us each on 2-3 entries
    if all(-1.0 <= x <= 1.0 for x in a.tolist()):  # False for NaN
        return a
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite; got {a.tolist()}")
    return np.minimum(np.maximum(a, -1.0), 1.0)


def reject_unknown_kwargs(cls, unknown: dict) -> None:
    """ValueError naming unknown keyword arguments and the allowed ones (all of the MRO)."""
    if not unknown:
        return
    import inspect

    allowed = []
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        for name, par in inspect.signature(init).parameters.items():
            if name != "self" and par.kind is par.POSITIONAL_OR_KEYWORD and name not in allowed:
                allowed.append(name)
    raise ValueError(f"unknown argument(s) {', '.join(map(repr, sorted(unknown)))} for "
                     f"{cls.__name__}; allowed: {', '.join(allowed)}")


def check_choice(name: str, value, allowed: tuple[str, ...]) -> str:
    """ValueError naming the allowed values unless ``value`` is one of them."""
    if value not in allowed:
        raise ValueError(f"unknown {name} {value!r}; allowed: {', '.join(map(repr, allowed))}")
    return value


def check_positive(name: str, value: float) -> float:
    """ValueError unless ``value`` is a finite number > 0."""
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool) \
            or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def check_vector(name: str, value, n: int, *, minimum: float | None = 0.0,
                 strict: bool = True) -> np.ndarray:
    """``value`` as a float64 array of ``n`` finite numbers > ``minimum`` (``>=`` if not
    ``strict``; any if None); ValueError naming ``name``, the form and what was given."""
    bound = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    low = -np.inf if minimum is None else minimum
    if (arr is None or arr.shape != (n,) or not np.all(np.isfinite(arr))
            or not np.all(arr > low if strict or minimum is None else arr >= low)):
        raise ValueError(f"{name} must be {n} finite numbers{bound}, got {value!r}")
    return arr


def check_options(options, allowed: tuple[str, ...]) -> dict:
    """``reset(options=...)``: None or a dict whose keys are in ``allowed``."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict or None (keys: "
                         f"{', '.join(map(repr, allowed))}), got {options!r}")
    unknown = [key for key in options if key not in allowed]
    if unknown:
        raise ValueError(f"unknown reset option(s) {', '.join(map(repr, unknown))}; allowed: "
                         f"{', '.join(map(repr, allowed))}")
    return options


def check_randomize(randomize, params_cls, base=None) -> dict[str, float]:
    """Validate ``randomize={field: fraction}``: fields of ``params_cls``, 0 <= fraction < 1,
    and, given the ``base`` parameters, every plant the ranges can draw is valid (see
    :func:`check_randomize_corners`)."""
    if randomize is None:
        return {}
    if not isinstance(randomize, dict):
        raise ValueError("randomize must be a dict {parameter name: relative half-range}")
    names = [f.name for f in dataclasses.fields(params_cls) if f.name != "g"]
    out = {}
    for key, frac in randomize.items():
        if key not in names:
            raise ValueError(f"cannot randomize {key!r}; allowed: {', '.join(names)}")
        if not (isinstance(frac, (int, float)) and not isinstance(frac, bool)
                and 0 <= frac < 1):
            raise ValueError(f"randomize[{key!r}] must be in [0, 1), got {frac!r}")
        out[key] = float(frac)
    if base is not None and out:
        check_randomize_corners(base, tuple(out.items()))
    return out


class _Corner:
    """Stands in for ``np_random`` in :func:`randomized_params`: each ``random()`` gives 0
    or 1 as the next bit says, so that each :func:`uniform` draw is its range's low or high
    end (a corner of the randomisation box)."""

    def __init__(self, bits) -> None:
        self._bits = iter(bits)

    def random(self) -> float:
        return 1.0 if next(self._bits) else 0.0


def uniform(rng, low: float, high: float) -> float:
    """``float(rng.uniform(low, high))`` bit for bit (NumPy's Generator draws ``low + (high -
    low) * random()``), at a third of its cost: one scalar draw, no argument broadcasting.
    ``rng``: a NumPy Generator (or anything with its ``random()``)."""
    return low + (high - low) * rng.random()


@functools.lru_cache(maxsize=64)
def check_randomize_corners(base, spread: tuple[tuple[str, float], ...]) -> None:
    """ValueError unless every corner of the box ``base`` x U(1 - r, 1 + r) is a valid plant.

    The plants' relational checks are linear in the parameters (the crane's L < l, a < l),
    so a box whose corners are valid has no invalid point; checked once per (base, spread).
    """
    ranges = dict(spread)
    for bits in itertools.product((0, 1), repeat=len(ranges)):
        try:
            randomized_params(base, ranges, _Corner(bits))
        except ValueError as err:
            corner = ", ".join(f"{k} x{1 + r if b else 1 - r:g}"
                               for (k, r), b in zip(ranges.items(), bits))
            raise ValueError(f"randomize={ranges} can draw an invalid plant (at {corner}): "
                             f"{err}; narrow the ranges") from None


def randomized_params(base, spread: dict[str, float], rng: np.random.Generator):
    """``base`` with each field in ``spread`` scaled by U(1 - r, 1 + r), seeded by ``rng``.

    Inertias derived from randomised masses and lengths are derived anew.
    """
    if not spread:
        return base
    values = dict(_draw_template(base, tuple(spread)))
    for name, r in spread.items():
        values[name] = values[name] * uniform(rng, 1.0 - r, 1.0 + r)
    return type(base)(**values)


@functools.lru_cache(maxsize=256)
def _draw_template(base, drawn: tuple[str, ...]) -> dict[str, Any]:
    """``base``'s field values for :func:`randomized_params`, the inertias the user did not
    override and that are not ``drawn`` set to None (so that they follow the drawn sizes)."""
    values = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    for name in _sized_by_default(base):
        if name not in drawn:
            values[name] = None
    return values


@functools.lru_cache(maxsize=256)
def _sized_by_default(base) -> tuple[str, ...]:
    """The derived fields of ``base`` (those whose default is None: inertias) that hold the
    value their defaults derive from ``base``'s other fields."""
    derived = _derived_fields(type(base))
    plain = type(base)(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)
                          if f.name not in derived})
    return tuple(name for name in derived if getattr(base, name) == getattr(plain, name))


def _derived_fields(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls) if f.default is None)


class Figure:
    """A reusable matplotlib figure rendered to an RGB array (Agg) or shown ("human")."""

    def __init__(self, n_axes: int, size=(8.0, 4.0), dpi: int = 80, human: bool = False):
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.plt = plt
        self.human = human
        if human:
            plt.ion()
            self.fig, self.axes = plt.subplots(1, n_axes, figsize=size, dpi=dpi)
        else:
            from matplotlib.figure import Figure as MplFigure

            self.fig = MplFigure(figsize=size, dpi=dpi)
            FigureCanvasAgg(self.fig)
            self.axes = self.fig.subplots(1, n_axes)

    def rgb(self) -> np.ndarray:
        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return np.ascontiguousarray(buf[:, :, :3])

    def show(self) -> None:
        self.fig.canvas.draw()
        self.plt.pause(0.001)

    def close(self) -> None:
        if self.human:
            self.plt.close(self.fig)


class RenderedEnvMixin:
    """Render plumbing shared by the environments: ``render()`` draws the two panels of
    :meth:`_draw` on a reusable :class:`Figure` and returns an RGB array ("rgb_array") or shows
    it ("human"); ``close()`` frees the figure; pickling leaves the figure out."""

    _fig: Figure | None = None

    def _draw(self, left, right) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def render(self):
        if self.render_mode is None:
            import gymnasium as gym

            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gym.make")
            return None
        if self._fig is None:
            self._fig = Figure(2, human=self.render_mode == "human")
        left, right = self._fig.axes
        left.clear()
        right.clear()
        self._draw(left, right)
        if self.render_mode == "human":
            self._fig.show()
            return None
        return self._fig.rgb()

    def close(self):
        if self._fig is not None:
            self._fig.close()
            self._fig = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_fig"] = None
        return state
