"""Smooth ground references for the disk's contact point (chapter 3).

A reference maps time t to an array (4, 2): rows are position, velocity, acceleration and jerk,
columns x and y.  The tracking law (3.10)-(3.11) needs all four.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

REFERENCE_NAMES = ("circle", "line", "figure8", "random", "random_turns", "moderate_turns")


class Circle:
    """x = R cos(w t), y = R sin(w t): (3.12) with R = 8 m, w = pi/5 rad/s by default."""

    def __init__(self, radius: float = 8.0, omega: float = math.pi / 5.0,
                 center: tuple[float, float] = (0.0, 0.0)) -> None:
        if not (radius > 0 and math.isfinite(radius)) or not math.isfinite(omega) or omega == 0:
            raise ValueError("Circle needs a finite radius > 0 and a finite non-zero omega")
        self.radius, self.omega, self.center = float(radius), float(omega), tuple(center)

    def __call__(self, t: float) -> np.ndarray:
        R, w = self.radius, self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        return np.array([
            [self.center[0] + R * c, self.center[1] + R * s],
            [-R * w * s, R * w * c],
            [-R * w**2 * c, -R * w**2 * s],
            [R * w**3 * s, -R * w**3 * c],
        ])

    def batch(self, ts: np.ndarray) -> np.ndarray:
        """The reference at each of the times ``ts`` (N,): shape (N, 4, 2)."""
        R, w = self.radius, self.omega
        c, s = np.cos(w * ts), np.sin(w * ts)
        out = np.empty((ts.shape[0], 4, 2))
        out[:, 0, 0], out[:, 0, 1] = self.center[0] + R * c, self.center[1] + R * s
        out[:, 1, 0], out[:, 1, 1] = -R * w * s, R * w * c
        out[:, 2, 0], out[:, 2, 1] = -R * w**2 * c, -R * w**2 * s
        out[:, 3, 0], out[:, 3, 1] = R * w**3 * s, -R * w**3 * c
        return out

    def same_as(self, other) -> bool:
        return type(other) is Circle and (self.radius, self.omega, self.center) == (
            other.radius, other.omega, other.center)


class Line:
    """Straight line at constant speed from ``start`` along ``heading`` (rad from +x)."""

    def __init__(self, speed: float = 2.0, heading: float = 0.0,
                 start: tuple[float, float] = (0.0, 0.0)) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError("Line needs a finite speed > 0")
        self.speed, self.heading, self.start = float(speed), float(heading), tuple(start)

    def __call__(self, t: float) -> np.ndarray:
        return self.batch(np.array([t], dtype=np.float64))[0]

    def batch(self, ts: np.ndarray) -> np.ndarray:
        """The reference at each of the times ``ts`` (N,): shape (N, 4, 2)."""
        d = np.array([math.cos(self.heading), math.sin(self.heading)])
        out = np.zeros((ts.shape[0], 4, 2))
        out[:, 0] = np.asarray(self.start) + self.speed * ts[:, None] * d
        out[:, 1] = self.speed * d
        return out

    def same_as(self, other) -> bool:
        return type(other) is Line and (self.speed, self.heading, self.start) == (
            other.speed, other.heading, other.start)


class Figure8:
    """Lemniscate of Gerono: x = A sin(w t), y = (A/2) sin(2 w t)."""

    def __init__(self, size: float = 8.0, omega: float = math.pi / 10.0) -> None:
        if not (size > 0 and math.isfinite(size)) or not (omega > 0 and math.isfinite(omega)):
            raise ValueError("Figure8 needs finite size > 0 and omega > 0")
        self.size, self.omega = float(size), float(omega)

    def __call__(self, t: float) -> np.ndarray:
        A, w = self.size, self.omega
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        B, w2 = A / 2, 2 * w
        return np.array([
            [A * s1, B * s2],
            [A * w * c1, B * w2 * c2],
            [-A * w**2 * s1, -B * w2**2 * s2],
            [-A * w**3 * c1, -B * w2**3 * c2],
        ])

    def batch(self, ts: np.ndarray) -> np.ndarray:
        """The reference at each of the times ``ts`` (N,): shape (N, 4, 2)."""
        A, w = self.size, self.omega
        s1, c1 = np.sin(w * ts), np.cos(w * ts)
        s2, c2 = np.sin(2 * w * ts), np.cos(2 * w * ts)
        B, w2 = A / 2, 2 * w
        out = np.empty((ts.shape[0], 4, 2))
        out[:, 0, 0], out[:, 0, 1] = A * s1, B * s2
        out[:, 1, 0], out[:, 1, 1] = A * w * c1, B * w2 * c2
        out[:, 2, 0], out[:, 2, 1] = -A * w**2 * s1, -B * w2**2 * s2
        out[:, 3, 0], out[:, 3, 1] = -A * w**3 * c1, -B * w2**3 * c2
        return out

    def same_as(self, other) -> bool:
        return type(other) is Figure8 and (self.size, self.omega) == (other.size, other.omega)


class RandomSmooth:
    """A seeded smooth curve: straight motion at ``speed`` plus a few random sinusoids.

    The amplitudes are small enough that the speed stays within about +-50% of ``speed``.
    """

    def __init__(self, rng: np.random.Generator, speed: float = 3.0, n_modes: int = 3) -> None:
        self.speed = float(speed)
        self.heading = float(rng.uniform(-math.pi, math.pi))
        self.omega = rng.uniform(0.1, 0.5, size=(n_modes, 2))
        self.phase = rng.uniform(-math.pi, math.pi, size=(n_modes, 2))
        # amplitude * omega (velocity amplitude) bounded by speed / (2 n_modes)
        self.amp = rng.uniform(0.3, 1.0, size=(n_modes, 2)) * self.speed / (2 * n_modes)
        self.amp /= self.omega
        self._offset = -self.amp * np.sin(self.phase)  # start at the origin

    def __call__(self, t: float) -> np.ndarray:
        return random_smooth_batch([self], np.array([t], dtype=np.float64))[0]


def random_smooth_batch(refs: list[RandomSmooth], ts: np.ndarray) -> np.ndarray:
    """Each RandomSmooth ``refs[i]`` at its time ``ts[i]``: shape (N, 4, 2)."""
    speed = np.array([r.speed for r in refs])[:, None]
    heading = np.array([r.heading for r in refs])
    d = np.stack([np.cos(heading), np.sin(heading)], -1)
    w = np.stack([r.omega for r in refs])
    A = np.stack([r.amp for r in refs])
    offset = np.stack([r._offset for r in refs])
    arg = w * ts[:, None, None] + np.stack([r.phase for r in refs])
    s, c = np.sin(arg), np.cos(arg)
    out = np.empty((ts.shape[0], 4, 2))
    out[:, 0] = speed * ts[:, None] * d + np.sum(A * s + offset, axis=1)
    out[:, 1] = speed * d + np.sum(A * w * c, axis=1)
    out[:, 2] = np.sum(-A * w**2 * s, axis=1)
    out[:, 3] = np.sum(-A * w**3 * c, axis=1)
    return out


class RandomTurns:
    """A seeded turning curve: a sum of circular motions (epicycles) and a drift,
    ``r(t) = sum_k R_k exp(i (w_k t + phi_k)) + v_0 t`` (in the complex plane), shifted to
    start at the origin; the circle (3.12) is the case of one term.

    The main term turns at ``speed`` (U(``speed_range``)) with lateral acceleration
    U(0.3, 1) ``main_lateral`` (radius speed^2 / that, either sense); a second term of speed
    U(0, 0.15) ``speed`` at U(0.2, 0.8) rad/s (either sense) varies the curvature; a drift of
    U(0, 0.1) ``speed`` in a random direction keeps the loops from closing.  So the speed
    stays within 0.75-1.25 ``speed`` and the acceleration below ``main_lateral`` + 0.12
    ``speed_range[1]`` (2.8 m/s^2 by default; the default circle's is 3.16).  This is
    ``reference="random_turns"``, DiskTrack-v1's default; measured over 20 s on 2,000
    seeds: speeds 1.6-6.0 m/s, peak curvature 0.14 1/m (median) to 0.81 1/m (radius 1.2
    m), peak acceleration up to 2.55 m/s^2.  The ranges were meant to be where the
    lean-scheduled controller ``lean`` tracks (39 of 40 episodes, seeds 7000-7039); on 300
    tuning seeds (9000-9299) it tracks 92%, and its misses run a rotor to the 400 rad/s bound
    at a main-term speed above 3.5 m/s (24 of 25) and lateral acceleration above 1.4 m/s^2
    (23 of 25).  ``reference="moderate_turns"`` (:data:`MODERATE_TURNS`, DiskTrack-v2's
    default) keeps the ranges where it tracks.
    """

    def __init__(self, rng: np.random.Generator, speed_range: tuple[float, float] = (2.0, 5.0),
                 main_lateral: float = 2.2) -> None:
        speed = rng.uniform(*speed_range)
        sense = rng.choice((-1.0, 1.0), size=2)
        lateral = rng.uniform(0.3, 1.0) * main_lateral
        w2 = sense[1] * rng.uniform(0.2, 0.8)
        speed2 = rng.uniform(0.0, 0.15) * speed
        self.speed = float(speed)
        self.radius = np.array([speed**2 / lateral, speed2 / abs(w2)])
        self.omega = np.array([sense[0] * lateral / speed, w2])
        self.phase = rng.uniform(-math.pi, math.pi, size=2)
        self.drift = rng.uniform(0.0, 0.1) * speed * np.exp(1j * rng.uniform(-math.pi, math.pi))
        self._offset = -np.sum(self.radius * np.exp(1j * self.phase))
        self._row = self.params()[None, :]  # what __call__ evaluates: the curve never changes

    def params(self) -> np.ndarray:
        """The curve as one row for :func:`_turns_at`: radii (2), rates (2), phases (2), drift
        velocity (x, y) and the offset that starts it at the origin (x, y)."""
        return np.array([*self.radius, *self.omega, *self.phase, self.drift.real,
                         self.drift.imag, self._offset.real, self._offset.imag])

    def __call__(self, t: float) -> np.ndarray:
        out = np.empty((1, 4, 2))
        _turns_batch(self._row, np.array([t], dtype=np.float64), out)
        return out[0]


@njit(cache=True, inline="always")
def _turns_at(p, t, out):
    """Position, velocity, acceleration and jerk (rows of ``out``, (4, 2)) at time ``t`` of
    the curve with parameters ``p`` (:meth:`RandomTurns.params`): z_k = R_k exp(i (w_k t +
    phi_k)) and its derivatives i w z, -w^2 z, -i w^3 z, plus the drift."""
    px, py = p[8] + p[6] * t, p[9] + p[7] * t
    vx, vy, ax, ay, jx, jy = p[6], p[7], 0.0, 0.0, 0.0, 0.0
    for k in range(2):
        w = p[2 + k]
        angle = w * t + p[4 + k]
        zx, zy = p[k] * math.cos(angle), p[k] * math.sin(angle)
        px += zx
        py += zy
        vx -= w * zy
        vy += w * zx
        ax -= w * w * zx
        ay -= w * w * zy
        jx += w * w * w * zy
        jy -= w * w * w * zx
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = px, py, vx, vy
    out[2, 0], out[2, 1], out[3, 0], out[3, 1] = ax, ay, jx, jy


@njit(cache=True)
def _turns_batch(P, ts, out):
    """:func:`_turns_at` of curve ``P[i]`` at ``ts[i]`` into ``out[i]`` for every i (one
    compiled routine for the single env's reference and the batched env's)."""
    for i in range(P.shape[0]):
        _turns_at(P[i], ts[i], out[i])


def random_turns_batch(refs: list[RandomTurns], ts: np.ndarray) -> np.ndarray:
    """Each RandomTurns ``refs[i]`` at its time ``ts[i]``: shape (N, 4, 2)."""
    out = np.empty((len(refs), 4, 2))
    _turns_batch(np.stack([r.params() for r in refs]), np.asarray(ts, dtype=np.float64), out)
    return out


def reference_batch(refs: list) -> tuple[Callable[[np.ndarray], np.ndarray], object | None]:
    """(``ts -> array (N, 4, 2)`` of ``refs[i](ts[i])`` for every i, vectorised where the kinds
    allow; the reference all of ``refs`` are the same as, or None), with the choice of path
    made once (the batched envs keep it while their references stay the same)."""
    refs = list(refs)
    first = refs[0]
    if hasattr(first, "same_as") and all(first.same_as(r) for r in refs):
        return first.batch, first
    if all(type(r) is RandomSmooth for r in refs):
        return (lambda ts: random_smooth_batch(refs, ts)), None
    if all(type(r) is RandomTurns for r in refs):
        return _TurnsBatch(refs), None
    return (lambda ts: np.stack([r(float(t)) for r, t in zip(refs, ts)])), None


class _TurnsBatch:
    """:class:`RandomTurns` references evaluated in one compiled call (their parameter rows
    stacked once); :meth:`replace` puts a reset env's new curve in its row."""

    def __init__(self, refs: list[RandomTurns]) -> None:
        self.params = np.concatenate([r._row for r in refs])

    def __call__(self, ts: np.ndarray) -> np.ndarray:
        out = np.empty((self.params.shape[0], 4, 2))
        _turns_batch(self.params, np.asarray(ts, dtype=np.float64), out)
        return out

    def replace(self, i: int, ref) -> bool:
        """Env ``i`` now follows ``ref``: True if this batch evaluates it from now on (a
        RandomTurns), False if the batch must be rebuilt."""
        if type(ref) is not RandomTurns:
            return False
        self.params[i] = ref._row[0]
        return True


class _Checked:
    """Wraps a user callable and checks that it returns a finite (4, 2) array."""

    def __init__(self, fn: Callable[[float], np.ndarray]) -> None:
        self.fn = fn

    def __call__(self, t: float) -> np.ndarray:
        out = np.asarray(self.fn(t), dtype=np.float64)
        if out.shape != (4, 2) or not np.all(np.isfinite(out)):
            raise ValueError(
                "a reference callable must return a finite array of shape (4, 2) "
                f"(position, velocity, acceleration, jerk) x (x, y); got shape {out.shape}"
            )
        return out


#: ``reference="moderate_turns"``: :class:`RandomTurns` with the main term's speed in 2-4 m/s
#: and its lateral acceleration at most 1.8 m/s^2, the corner of ``"random_turns"`` where
#: ``lean`` runs its rotors to their bound cut off: ``lean`` tracks 152 of the 153 tuning
#: references of ``"random_turns"`` (seeds 9000-9299) inside these ranges and 199 of 200
#: ``"moderate_turns"`` references (seeds 9300-9499).
MODERATE_TURNS = {"speed_range": (2.0, 4.0), "main_lateral": 1.8}


def make_reference(spec, rng: np.random.Generator):
    """Build a reference from a name in :data:`REFERENCE_NAMES` or a callable ``t -> (4, 2)``."""
    if callable(spec):
        return _Checked(spec)
    if spec == "circle":
        return Circle()
    if spec == "line":
        return Line()
    if spec == "figure8":
        return Figure8()
    if spec == "random":
        return RandomSmooth(rng)
    if spec == "random_turns":
        return RandomTurns(rng)
    if spec == "moderate_turns":
        return RandomTurns(rng, **MODERATE_TURNS)
    raise ValueError(
        f"unknown reference {spec!r}; allowed: {', '.join(map(repr, REFERENCE_NAMES))} "
        "or a callable t -> array (4, 2)"
    )
