"""Excitation signals: set points, disturbances and noise (DESIGN section 7).

Each of the eight channels ``r1 r2 d_in1 d_in2 d_out1 d_out2 n1 n2`` is

    A_step 1(t >= t_step) + A_sine sin(w (t - t_sine)) 1(t >= t_sine)

evaluated at the communication point. ``n1`` and ``n2`` add zero-mean
Gaussian noise of standard deviation ``std``, held over ``noise_period``
seconds: the value on ``[m P, (m+1) P)`` is a pure function of
``(seed, m)`` (SplitMix64 hashing and Box-Muller), so every engine, every
communication step and every restored FMU state sees the same noise.
Standard library only.
"""

from __future__ import annotations

import math

from .interface import Block, Interface, Parameter, Port
from .state import entries, finite
from .timing import TIME_TOLERANCE, reached

__all__ = ["CHANNELS", "NOISE_CHANNELS", "gaussian",
           "Excitation", "INTERFACE"]

CHANNELS = ("r1", "r2", "d_in1", "d_in2", "d_out1", "d_out2", "n1", "n2")
NOISE_CHANNELS = ("n1", "n2")

_CHANNEL_TEXT = {
    "r1": "set point of y1", "r2": "set point of y2",
    "d_in1": "input disturbance on u1", "d_in2": "input disturbance on u2",
    "d_out1": "output disturbance on y1", "d_out2": "output disturbance on y2",
    "n1": "measurement noise on y1", "n2": "measurement noise on y2",
}

_MASK = (1 << 64) - 1


def _splitmix64(value: int) -> int:
    value = (value + 0x9E3779B97F4A7C15) & _MASK
    value = ((value ^ (value >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    value = ((value ^ (value >> 27)) * 0x94D049BB133111EB) & _MASK
    return value ^ (value >> 31)


def gaussian(seed: int, index: int) -> float:
    """Standard normal sample number ``index`` of the stream ``seed``.

    A counter-based generator: the value depends only on ``(seed, index)``.
    """
    h1 = _splitmix64((int(seed) & _MASK) ^ _splitmix64(int(index) & _MASK))
    h2 = _splitmix64(h1)
    u1 = ((h1 >> 11) + 0.5) * 2.0**-53  # in (0, 1)
    u2 = (h2 >> 11) * 2.0**-53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def _parameters():
    for channel in CHANNELS:
        what = _CHANNEL_TEXT[channel]
        yield Parameter(f"{channel}_step_amplitude", 0.0,
                        f"{what}: step amplitude", tunable=True)
        yield Parameter(f"{channel}_step_time", 0.0,
                        f"{what}: step time in s", tunable=True)
        yield Parameter(f"{channel}_sine_amplitude", 0.0,
                        f"{what}: sine amplitude", tunable=True)
        yield Parameter(f"{channel}_sine_frequency", 0.0,
                        f"{what}: sine angular frequency in rad/s", tunable=True)
        yield Parameter(f"{channel}_sine_time", 0.0,
                        f"{what}: sine start time in s", tunable=True)
        if channel in NOISE_CHANNELS:
            yield Parameter(f"{channel}_noise_std", 0.0,
                            f"{what}: Gaussian noise standard deviation",
                            tunable=True)
            yield Parameter(f"{channel}_noise_seed", 1 + CHANNELS.index(channel),
                            f"{what}: noise seed", minimum=-2**31, maximum=2**31 - 1)
            yield Parameter(f"{channel}_noise_period", 0.1,
                            f"{what}: noise hold period in s (> 0)")


INTERFACE = Interface(
    name="Excitation",
    description="set points, input/output disturbances and measurement noise",
    inputs=(),
    outputs=tuple(Port(channel, _CHANNEL_TEXT[channel], (),
                       tuple(p.name for p in _parameters()
                             if p.name.startswith(channel + "_")))
                  for channel in CHANNELS),
    parameters=tuple(_parameters()),
)


def _channel_tuple(p: dict, channel: str) -> tuple:
    noise = (p[f"{channel}_noise_std"], p[f"{channel}_noise_period"],
             p[f"{channel}_noise_seed"]) if channel in NOISE_CHANNELS else (0.0, 1.0, 0)
    return (p[f"{channel}_step_amplitude"], p[f"{channel}_step_time"],
            p[f"{channel}_sine_amplitude"], p[f"{channel}_sine_frequency"],
            p[f"{channel}_sine_time"]) + noise


def _value(spec: tuple, t: float) -> float:
    # events fire at the first communication point at or after their time,
    # like a sample instant (DESIGN section 2); a zero step or sine costs nothing
    step, t_step, sine, frequency, t_sine, std, period, seed = spec
    value = step if step != 0.0 and reached(t, t_step) else 0.0
    if sine != 0.0 and reached(t, t_sine):
        value += sine * math.sin(frequency * max(0.0, t - t_sine))
    if std != 0.0:
        value += std * gaussian(seed, math.floor(t / period + TIME_TOLERANCE))
    return value


def _checked_value(channel: str, spec: tuple, t: float) -> float:
    try:
        value = _value(spec, t)
    except (ValueError, OverflowError):
        value = math.nan
    if value - value != 0.0:
        raise ValueError(f"Excitation: {channel} is not finite at t = {t} (its step, sine "
                         f"or noise parameters overflow)")
    return value


class Excitation(Block):
    """Source block with the outputs :data:`CHANNELS` and no inputs.

    Parameters
    ----------
    values : mapping, optional
        Parameters of :data:`INTERFACE`; defaults for the rest.
    t_start : float
        Start time (the signals use absolute time).
    """

    interface = INTERFACE

    def __init__(self, values=None, t_start: float = 0.0):
        self.parameters = {}
        self.update(INTERFACE.resolve(values))
        self.t_start = float(t_start)
        self.time = self.t_start

    @classmethod
    def from_parameters(cls, values=None, t_start: float = 0.0, work=None) -> "Excitation":
        """Build from the parameters of :data:`INTERFACE` (no bounded loop: ``work`` unused)."""
        return cls(values, t_start)

    def update(self, values: dict) -> None:
        """Change parameters (checked); ``ValueError`` names a bad one.

        The first call must give every parameter (``INTERFACE.resolve``).
        """
        merged = dict(self.parameters, **values)
        for channel in NOISE_CHANNELS:
            period = merged.get(f"{channel}_noise_period", 1.0)
            if not period > 0.0:
                raise ValueError(f"{channel}_noise_period must be > 0, got {period}")
            if merged.get(f"{channel}_noise_std", 0.0) < 0.0:
                raise ValueError(f"{channel}_noise_std must be >= 0, got "
                                 f"{merged[f'{channel}_noise_std']}")
        specs = [_channel_tuple(merged, c) for c in CHANNELS]   # KeyError if incomplete
        for channel, spec in zip(CHANNELS, specs):
            # |step| + |sine| + 9 std bounds the value (|N(0,1)| <= 8.6 here)
            bound = abs(spec[0]) + abs(spec[2]) + 9.0 * spec[5]
            if bound - bound != 0.0:
                raise ValueError(f"{channel}: step amplitude {spec[0]}, sine amplitude "
                                 f"{spec[2]} and noise std {spec[5]} overflow the signal")
        self.parameters, self._specs = merged, specs

    def retune(self, values: dict) -> None:
        """Change tunable parameters between steps (all but the noise seed and period)."""
        self.update(values)

    def reset(self) -> None:
        self.time = self.t_start

    def evaluate_trusted(self, inputs=()) -> tuple[float, ...]:
        """All channels at the current communication point."""
        t = self.time
        return tuple(_checked_value(channel, spec, t)
                     for channel, spec in zip(CHANNELS, self._specs))

    def do_step_trusted(self, t: float, h: float, inputs=(), evaluated=None) -> None:
        self.time = t + h

    def to_state(self) -> dict:
        return {"time": self.time, "parameters": dict(self.parameters)}

    def from_state(self, state: dict, time: float | None = None) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes).

        ``time`` (the FMU's) is unused: this block queues no delayed switches.
        """
        state = entries(state, ("time", "parameters"), "excitation")
        now = finite(state["time"], "excitation.time")
        parameters = INTERFACE.restore(state["parameters"])
        fresh = Excitation(parameters, self.t_start)
        self.parameters, self._specs, self.time = fresh.parameters, fresh._specs, now
