"""Closed-loop flight metrics: step responses, interaction, linear-vs-nonlinear, control usage.

Everything here works on plain arrays (time in s, signals as perturbations
about trim, in internal units), with thin helpers that read a
:class:`flightsim.closedloop.records.Flight`:

* :func:`step_metrics`: rise time, settling time, overshoot and steady-state
  error of one channel's response to a step of known amplitude.
* :func:`interaction_matrix`: for a set of step flights, one per commanded
  channel, the peak of every off-axis response over the commanded amplitude
  (optionally in scaled units, so that channels of different units compare).
* :func:`rms_difference`: the RMS of the nonlinear response minus the linear
  prediction, over a scale (the command amplitude).
* :func:`control_usage`: per effector, the peak and RMS excursion from trim,
  the fraction of the travel used, and the time spent at a position limit or
  at the actuator's rate limit.

>>> import numpy as np
>>> t = np.linspace(0.0, 20.0, 2001)
>>> y = 2.0 * (1.0 - np.exp(-t))
>>> m = step_metrics(t, y, amplitude=2.0)
>>> round(m.rise_time_s, 2), round(m.overshoot, 3), abs(m.steady_state_error) < 1e-8
(2.2, 0.0, True)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np

#: relative tolerance of "at the rate limit" (RK4 meets the limit to round-off)
RATE_TOL = 1e-6


class MetricsError(ValueError):
    """Metrics asked of data that cannot give them (mismatched lengths, zero amplitude, ...)."""


def _arrays(t, y, what: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    y = np.asarray(y, dtype=np.float64).reshape(-1)
    if t.size != y.size:
        raise MetricsError(f"{what}: {t.size} times and {y.size} values; expected one value per time")
    if t.size < 2:
        raise MetricsError(f"{what}: expected at least two samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        raise MetricsError(f"{what}: times must increase strictly")
    return t, y


def _amplitude(amplitude, what: str) -> float:
    a = float(amplitude)
    if not math.isfinite(a) or a == 0.0:
        raise MetricsError(f"{what}: expected a finite non-zero command amplitude, got {amplitude!r}")
    return a


# ------------------------------------------------------------------------------ one channel
@dataclass(frozen=True)
class StepMetrics:
    """How one channel followed a step command.

    All quantities are measured on the response normalized by the command
    (``y / amplitude``), from the step time on; times are from the step.

    Attributes
    ----------
    amplitude : float
        The command step (internal units).
    rise_time_s : float
        From 10 % to 90 % of the final value, s.
    settling_time_s : float
        Last time the response is outside a band of ``settling_band`` times the
        final value around it, s.
    overshoot : float
        ``(peak - final) / final`` (fraction, 0 when there is none).
    steady_state_error : float
        ``(final - amplitude) / amplitude``: the final value's relative error.
    final : float
        The response at the end of the flight, in units of the command
        (``1`` is on the command).
    peak : float
        Largest ``|y / amplitude|``.
    peak_time_s : float
        When it occurs, from the step, s.
    settling_band : float
    """

    amplitude: float
    rise_time_s: float
    settling_time_s: float
    overshoot: float
    steady_state_error: float
    final: float
    peak: float
    peak_time_s: float
    settling_band: float = 0.02

    def to_dict(self) -> dict:
        """Plain data (times in s, ratios as fractions)."""
        return {k: float(getattr(self, k)) for k in (
            "amplitude", "rise_time_s", "settling_time_s", "overshoot", "steady_state_error",
            "final", "peak", "peak_time_s", "settling_band")}


def step_metrics(t, y, amplitude: float, t_step: float = 0.0, settling_band: float = 0.02,
                 rise_limits: tuple[float, float] = (0.1, 0.9)) -> StepMetrics:
    """Rise time, settling time, overshoot and steady-state error of a step response.

    Parameters
    ----------
    t : array_like
        Times, s (increasing).
    y : array_like
        The channel's response (perturbation about trim), one value per time.
    amplitude : float
        The commanded step (same unit as ``y``, non-zero; its sign is taken
        into account).
    t_step : float
        When the step was applied, s; samples before it are ignored.
    settling_band : float
        Half-width of the settling band as a fraction of the final value.
    rise_limits : (float, float)
        Fractions of the final value between which the rise time is measured.

    Returns
    -------
    StepMetrics
        NaN times and overshoot when the response ends at zero (nothing to
        measure them against).

    Raises
    ------
    MetricsError
        Mismatched arrays, a zero amplitude, or no sample after the step.

    Notes
    -----
    Rise time, settling time and overshoot come from
    :func:`control.step_info` on the normalized response, measured against
    its own final value; the steady-state error is measured against the
    command.
    """
    t, y = _arrays(t, y, "step_metrics")
    a = _amplitude(amplitude, "step_metrics")
    keep = t >= t_step - 1e-12
    if np.count_nonzero(keep) < 2:
        raise MetricsError(f"step_metrics: no samples after the step time {t_step} s "
                           f"(the data end at {t[-1]} s)")
    tt, yy = t[keep] - t_step, y[keep] / a
    final = float(yy[-1])
    k = int(np.argmax(np.abs(yy)))
    peak, peak_time = float(abs(yy[k])), float(tt[k])
    sse = final - 1.0
    if not np.all(np.isfinite(yy)) or abs(final) < 1e-12:
        nan = float("nan")
        return StepMetrics(a, nan, nan, nan, sse, final, peak, peak_time, settling_band)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        info = ct.step_info(yy, T=tt, SettlingTimeThreshold=settling_band,
                            RiseTimeLimits=tuple(rise_limits))
    return StepMetrics(amplitude=a, rise_time_s=float(info["RiseTime"]),
                       settling_time_s=float(info["SettlingTime"]),
                       overshoot=float(info["Overshoot"]) / 100.0, steady_state_error=sse,
                       final=final, peak=peak, peak_time_s=peak_time, settling_band=settling_band)


def peak_abs(t, y, t_from: float = 0.0) -> float:
    """Largest ``|y|`` from ``t_from`` on."""
    t, y = _arrays(t, y, "peak_abs")
    keep = t >= t_from - 1e-12
    return float(np.max(np.abs(y[keep]))) if np.any(keep) else float("nan")


def rms_difference(a, b, scale: float = 1.0) -> float:
    """``sqrt(mean((a - b)^2)) / |scale|``: e.g. nonlinear minus linear over the command.

    Raises
    ------
    MetricsError
        Different lengths or a zero scale.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    if a.size != b.size or a.size == 0:
        raise MetricsError(f"rms_difference: expected two equally long non-empty series, got "
                           f"{a.size} and {b.size}")
    s = _amplitude(scale, "rms_difference")
    return float(np.sqrt(np.mean((a - b) ** 2)) / abs(s))


# ------------------------------------------------------------------------------ interaction
@dataclass(frozen=True)
class InteractionMatrix:
    """Peak off-axis response over the commanded step, one column per commanded channel.

    ``values[i, j]`` is ``max |y_i| / |step_j|`` over the flight that stepped
    channel j (in scaled units: ``(max |y_i| / scale_i) / (|step_j| / scale_j)``).
    The diagonal holds the commanded channel's own peak over its step.

    Attributes
    ----------
    outputs : tuple of str
        Rows.
    commands : tuple of str
        Columns.
    values : numpy.ndarray
    scales : tuple of float
        Per output (all 1: raw units).
    """

    outputs: tuple[str, ...]
    commands: tuple[str, ...]
    values: np.ndarray
    scales: tuple[float, ...]

    def __getitem__(self, key: tuple[str, str]) -> float:
        """``m["beta", "phi"]``: peak beta over the phi step."""
        out, cmd = key
        return float(self.values[self.outputs.index(out), self.commands.index(cmd)])

    def off_axis(self) -> dict[tuple[str, str], float]:
        """``{(output, command): value}`` for every output other than the one commanded."""
        return {(o, c): float(self.values[i, j]) for i, o in enumerate(self.outputs)
                for j, c in enumerate(self.commands) if o != c}

    @property
    def max_off_axis(self) -> float:
        """The largest off-axis entry (0 with one channel)."""
        v = self.off_axis().values()
        return max(v) if v else 0.0

    def to_dict(self) -> dict:
        """Plain data: ``{"outputs", "commands", "scales", "values": [[...]]}``."""
        return {"outputs": list(self.outputs), "commands": list(self.commands),
                "scales": list(self.scales), "values": self.values.tolist()}


def interaction_matrix(t, responses: Mapping[str, Mapping[str, np.ndarray]],
                       amplitudes: Mapping[str, float], scales: Mapping[str, float] | None = None,
                       t_from: float | Mapping[str, float] = 0.0) -> InteractionMatrix:
    """The interaction matrix of a set of step flights.

    Parameters
    ----------
    t : array_like or mapping of str to array_like
        Times, s: one array for all flights, or one per commanded channel.
    responses : mapping
        ``{commanded channel: {output: response}}``, responses as perturbations
        about trim, one value per time; every flight must give every output.
    amplitudes : mapping of str to float
        The step on each commanded channel.
    scales : mapping of str to float, optional
        A unit amplitude per channel (e.g. the steps used), to compare channels
        of different units; default 1 (raw units: output per unit command).
    t_from : float or mapping of str to float
        Ignore samples before this time (the step time), s.

    Returns
    -------
    InteractionMatrix

    Raises
    ------
    MetricsError
        A flight without an amplitude, outputs that differ between flights, ...
    """
    commands = tuple(responses)
    if not commands:
        raise MetricsError("interaction_matrix: expected at least one step flight")
    outputs = tuple(responses[commands[0]])
    for c in commands:
        if c not in amplitudes:
            raise MetricsError(f"interaction_matrix: no amplitude for the step on {c!r}")
        if tuple(responses[c]) != outputs:
            raise MetricsError(f"interaction_matrix: the {c!r} flight gives outputs "
                               f"{tuple(responses[c])}, the {commands[0]!r} flight {outputs}")
    sc = {o: 1.0 for o in set(outputs) | set(commands)}
    for k, v in (scales or {}).items():
        sc[k] = _amplitude(v, f"interaction_matrix: scale of {k!r}")
    vals = np.empty((len(outputs), len(commands)))
    for j, c in enumerate(commands):
        tj = t[c] if isinstance(t, Mapping) else t
        t0 = t_from[c] if isinstance(t_from, Mapping) else t_from
        a = abs(_amplitude(amplitudes[c], f"interaction_matrix: amplitude of {c!r}")) / sc[c]
        for i, o in enumerate(outputs):
            vals[i, j] = peak_abs(tj, responses[c][o], t0) / sc[o] / a
    return InteractionMatrix(outputs=outputs, commands=commands, values=vals,
                             scales=tuple(sc[o] for o in outputs))


# ------------------------------------------------------------------------------ effectors
@dataclass(frozen=True)
class ControlUsage:
    """How much of one effector a flight used.

    Attributes
    ----------
    name : str
    unit : str
        ``"rad"`` for surfaces, ``"1"`` for throttles.
    trim : float
        Position at the start.
    peak : float
        Largest ``|position - trim|``.
    rms : float
        RMS of ``position - trim``.
    travel_used : float
        The largest excursion as a fraction of the travel available from trim in
        its direction (1: it reached a limit).
    time_position_limited_s : float
        Time its command lay outside the travel, s: the limit clipped it (the
        kernel limits the command, so the effector is driven towards the limit
        and approaches it through its actuator; a rate limit can keep it well
        inside meanwhile).
    time_rate_limited_s : float
        Time its actuator moved at its rate limit, s (0 without a rate limit).
    time_saturated_s : float
        Time at either limit (the union of the two), s.
    duration_s : float
        Length of the flight, s.
    """

    name: str
    unit: str
    trim: float
    peak: float
    rms: float
    travel_used: float
    time_position_limited_s: float
    time_rate_limited_s: float
    time_saturated_s: float
    duration_s: float

    @property
    def saturated_fraction(self) -> float:
        """:attr:`time_saturated_s` over the flight's duration."""
        return self.time_saturated_s / self.duration_s if self.duration_s > 0 else 0.0

    def to_dict(self) -> dict:
        """Plain data."""
        d = {k: getattr(self, k) for k in ("name", "unit", "trim", "peak", "rms", "travel_used",
                                          "time_position_limited_s", "time_rate_limited_s",
                                          "time_saturated_s", "duration_s")}
        d["saturated_fraction"] = self.saturated_fraction
        return d


def effector_usage(t, position, command, lower: float, upper: float, rate_limit: float = math.inf,
                   name: str = "effector", unit: str = "rad") -> ControlUsage:
    """:class:`ControlUsage` from an effector's position and command histories.

    Parameters
    ----------
    t : array_like
        Times, s.
    position : array_like
        The effector's position (after its actuator and limits).
    command : array_like
        What was commanded (before the limits), row k in force from t[k] to t[k+1].
    lower, upper : float
        Position limits.
    rate_limit : float
        The actuator's rate limit (position unit per s); ``inf`` for none.
    name, unit : str

    Returns
    -------
    ControlUsage
    """
    t, x = _arrays(t, position, f"effector_usage({name})")
    _, c = _arrays(t, command, f"effector_usage({name})")
    if not upper > lower:
        raise MetricsError(f"effector_usage({name}): expected lower < upper limits, got {lower}, {upper}")
    trim = float(x[0])
    d = x - trim
    dt = np.diff(t)
    # row k holds the command in force over step k (to k + 1)
    clipped = ((c > upper) | (c < lower))[:-1]
    rated = np.zeros(dt.size, dtype=bool)
    if math.isfinite(rate_limit):
        rated = np.abs(np.diff(x)) / dt >= rate_limit * (1.0 - RATE_TOL)
    up, down = upper - trim, trim - lower
    used = 0.0
    if d.size:
        hi, lo = float(np.max(d)), float(np.min(d))
        used = max(hi / up if up > 0 else (math.inf if hi > 0 else 0.0),
                   -lo / down if down > 0 else (math.inf if lo < 0 else 0.0))
    return ControlUsage(name=name, unit=unit, trim=trim, peak=float(np.max(np.abs(d))),
                        rms=float(np.sqrt(np.mean(d ** 2))), travel_used=used,
                        time_position_limited_s=float(np.sum(dt[clipped])),
                        time_rate_limited_s=float(np.sum(dt[rated])),
                        time_saturated_s=float(np.sum(dt[clipped | rated])),
                        duration_s=float(t[-1] - t[0]))


def control_usage(flight, effectors: Sequence[str] | None = None) -> dict[str, ControlUsage]:
    """:class:`ControlUsage` of every effector an autopilot drove in a flight.

    Parameters
    ----------
    flight : flightsim.closedloop.records.Flight
    effectors : sequence of str, optional
        Default: the autopilot's effectors.

    Returns
    -------
    dict of str to ControlUsage
    """
    log = flight.log
    ac = log.params.aircraft
    out = {}
    for e in (flight.effectors if effectors is None else effectors):
        ctl = ac.controls[e]
        rate = ctl.actuator.rate_limit if ctl.actuator is not None else math.inf
        out[e] = effector_usage(log.t, log[e], log[f"{e}_cmd"], ctl.min, ctl.max, rate, name=e,
                                unit="rad" if ctl.kind == "surface" else "1")
    return out


# ------------------------------------------------------------------------------ from flights
def response(flight, channel: str, baseline=None) -> np.ndarray:
    """The nonlinear perturbation of a channel, minus a baseline flight's when given.

    Raises
    ------
    MetricsError
        A baseline of another length (it must be flown for the same time).
    """
    y = flight.response(channel)
    if baseline is None:
        return y
    b = baseline.response(channel)
    if b.size != y.size:
        raise MetricsError(f"response({channel!r}): the baseline flight has {b.size} rows, this one "
                           f"{y.size}; fly both for the same duration")
    return y - b
