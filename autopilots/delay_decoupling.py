"""Decoupling that knows the loop delay: Falb-Wolovich on the plant with a delay model per input.

A decoupling law cancels cross-coupling by timing: the aileron answers the rudder's rolling
moment as the rudder moves. A loop delay (the zero-order hold's half frame, a computation
delay, a sensor delay) shifts that answer and the cancellation leaves an off-axis response
that grows about linearly with the delay. :func:`design` puts the delay in the design model:
each plant input ``u_j`` reaches the plant through a first-order model of the delay,
``tau d_j' = u_j - d_j`` (the first-order Pade-type lag e^{-s tau} ~ 1 / (1 + s tau): minimum
phase, so the decoupling needs no zero cancellation), and the law is designed by
:func:`flightsim.autopilots.falb_wolovich.design` on that augmented plant. Each channel gains
one relative degree and one root; the default root is the delay model's own, ``-1/tau``, which
the law then leaves alone.

The delay states are not measured: the law runs them itself (they are a function of its own
past outputs), so the result is a dynamic controller (:meth:`DelayDecoupling.controller`, a
continuous state space with inputs ``<y>_cmd`` then the plant states; a
:class:`flightsim.autopilots.linear_autopilot.LinearAutopilot` samples it). On the nominal linear model
with the modelled delay the closed loop is exactly diagonal; how much of that survives a
delay other than the modelled one, sampled at the control rate, is what
:func:`sampled_step_peaks` measures (an exact zero-order-hold simulation of the linear loop
with a computation delay in fractions of a frame).

:func:`design_integral` adds integral action: the plant (with its delay model) is augmented
with the integrals of the decoupled outputs, ``xi_i' = y_i``, and decoupled on ``xi`` with one
more root per channel. With ``lambda_i`` equal to the constant term of the channel's
polynomial, the law's terms on ``xi`` and on the integrated command combine into
``G * integral(y_cmd - y)``: the nominal closed loop is still exactly diagonal, ``y_i =
a_i0 / p_i(s) y_cmd_i``, and a constant moment error (any constant disturbance that keeps the
loop stable) leaves no steady off-axis offset, since the integrators run until both outputs
meet their commands.

Why not a discrete design with the delay as a state: at the control rate the sampled plant
has sampling zeros outside the unit circle (about -3.6 for a channel of continuous relative
degree 3, Astrom, Hagander & Sternby 1984), which every discrete decoupling law keeps as
fixed modes: no discrete law decouples it stably. The continuous design above keeps the
decoupling exact on the continuous model and pays only the sampling error.

Nothing here imports the simulator.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg
from flightsim.autopilots import falb_wolovich as fw
from flightsim.autopilots import margins as mg
from flightsim.autopilots.threads import one_blas_thread

__all__ = ["Candidate", "DelayDecoupling", "INTEGRAL_GRID", "IntegralDecoupling", "LoopMargins",
           "augment_with_delay",
           "augment_with_integrators", "design", "design_integral", "loop_at_plant_input",
           "choose", "sampled_step_peaks", "sampled_step_response", "search"]


def _plant(plant) -> ct.StateSpace:
    if isinstance(plant, ct.StateSpace):
        return plant
    raise fw.DecouplingInputError(f"plant: expected a named control.StateSpace, got "
                                  f"{type(plant).__name__}")


def augment_with_delay(plant: ct.StateSpace, tau_s: float) -> ct.StateSpace:
    """The plant with ``tau d' = u - d`` in front of every input (states ``delay_<input>`` last).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous, named, D = 0.
    tau_s : float
        The modelled delay, s (> 0).
    """
    plant = _plant(plant)
    if not (math.isfinite(tau_s) and tau_s > 0):
        raise fw.DecouplingInputError(f"tau_s: expected a positive delay in s, got {tau_s!r}")
    A, B, C = (np.asarray(M, float) for M in (plant.A, plant.B, plant.C))
    n, m = B.shape
    Aa = np.zeros((n + m, n + m))
    Aa[:n, :n] = A
    Aa[:n, n:] = B
    Aa[n:, n:] = -np.eye(m) / tau_s
    Ba = np.vstack([np.zeros((n, m)), np.eye(m) / tau_s])
    Ca = np.hstack([C, np.zeros((C.shape[0], m))])
    return ct.ss(Aa, Ba, Ca, np.zeros((C.shape[0], m)),
                 states=list(plant.state_labels) + [f"delay_{u}" for u in plant.input_labels],
                 inputs=list(plant.input_labels), outputs=list(plant.output_labels))


@dataclass
class DelayDecoupling:
    """A decoupling law designed with a delay model, and the controller that runs it.

    Attributes
    ----------
    plant : control.StateSpace
        The design plant without the delay model.
    tau_s : float
        The modelled delay.
    design : FalbWolovichDesign
        The law on the augmented plant: ``u = F [x; d] + G v``.
    """

    plant: ct.StateSpace
    tau_s: float
    design: fw.FalbWolovichDesign

    @property
    def n(self) -> int:
        """Plant states."""
        return self.plant.nstates

    @property
    def Fx(self) -> np.ndarray:
        """Gain on the plant states."""
        return self.design.F[:, :self.n]

    @property
    def Fd(self) -> np.ndarray:
        """Gain on the (modelled) delay states."""
        return self.design.F[:, self.n:]

    @property
    def G(self) -> np.ndarray:
        """Command gain."""
        return self.design.G

    @property
    def outputs(self) -> list[str]:
        """Decoupled outputs (channel order)."""
        return self.design.outputs

    def controller(self) -> ct.StateSpace:
        """The law with its delay model: states ``delay_<input>``, inputs ``<y>_cmd`` then the plant
        states, outputs the plant inputs.

        ``u = Fd d + Fx x + G v`` and ``tau d' = u - d``.
        """
        m = self.G.shape[0]
        K = np.hstack([self.G, self.Fx])
        return ct.ss((self.Fd - np.eye(m)) / self.tau_s, K / self.tau_s, self.Fd, K,
                     states=[f"delay_{u}" for u in self.plant.input_labels],
                     inputs=[f"{y}_cmd" for y in self.outputs] + list(self.plant.state_labels),
                     outputs=list(self.plant.input_labels), name="delay_decoupling")

    def closed_loop(self, delay: bool = True) -> ct.StateSpace:
        """Commands to outputs: with the modelled delay in the plant (``delay=True``: exactly
        diagonal, the design's transfer matrix) or without it (the controller on the bare plant)."""
        if delay:
            return self.design.closed_loop()
        return _close(self.plant, self.controller(), self.G.shape[0], self.outputs)

    def robustness(self, sigma: float = 0.0) -> mg.Robustness:
        """Disk and delay margins at the plant input (the bare plant: the delay model belongs to
        the controller), :func:`loop_at_plant_input`."""
        return mg.robustness([mg.LoopBreak("plant input", loop_at_plant_input(self.plant,
                                                                              self.controller()),
                                           list(self.plant.input_labels))], sigma)

    def to_dict(self) -> dict:
        """Plain data: the modelled delay, gains and the design's poles."""
        return _law_dict(self)


def design(plant: ct.StateSpace, poles: Mapping[str, Sequence[complex]], tau_s: float,
           dc_gain: Mapping[str, float] | None = None, delay_root: float | None = None
           ) -> DelayDecoupling:
    """A Falb-Wolovich law on ``plant`` with a first-order delay model of ``tau_s`` per input.

    Parameters
    ----------
    plant : control.StateSpace
        Square, continuous, named (the states are what the law measures).
    poles : mapping output -> roots
        The roots each channel has on the plant without the delay model (d_i + 1 of them); the
        delay model adds one more per channel, ``delay_root`` (default ``-1/tau_s``).
    tau_s : float
        The modelled loop delay, s.
    dc_gain : mapping output -> float, optional
        As in :func:`flightsim.autopilots.falb_wolovich.design`.
    delay_root : float, optional
        The added root, rad/s (negative).
    """
    aug = augment_with_delay(plant, tau_s)
    r = -1.0 / tau_s if delay_root is None else float(delay_root)
    full = {y: [*p, r] for y, p in poles.items()}
    return DelayDecoupling(_plant(plant), float(tau_s), fw.design(aug, poles=full, dc_gain=dc_gain))


def augment_with_integrators(plant: ct.StateSpace) -> ct.StateSpace:
    """The plant with the integral of every output as a state (``xi_<y>' = y``, last) and as its
    outputs instead of ``y`` (named ``xi_<y>``)."""
    plant = _plant(plant)
    A, B, C = (np.asarray(M, float) for M in (plant.A, plant.B, plant.C))
    n, m = B.shape
    p = C.shape[0]
    Aa = np.zeros((n + p, n + p))
    Aa[:n, :n] = A
    Aa[n:, :n] = C
    Ba = np.vstack([B, np.zeros((p, m))])
    Ca = np.hstack([np.zeros((p, n)), np.eye(p)])
    outs = [f"xi_{y}" for y in plant.output_labels]
    return ct.ss(Aa, Ba, Ca, np.zeros((p, m)), states=list(plant.state_labels) + outs,
                 inputs=list(plant.input_labels), outputs=outs)


#: frequencies (rad/s) of the margins of a loop with integrators: two decades below the X-15's
#: slowest lateral mode (spiral, 0.0035 1/s) to far above the delay model's root
INTEGRAL_GRID = np.logspace(-4, 5, 1600)


@dataclass
class LoopMargins:
    """Disk and delay margins at one loop break (the part of
    :class:`flightsim.autopilots.margins.Robustness` the designs here report)."""

    disk: mg.DiskMargins
    per_loop_delay: list
    delay: mg.DelayMargin

    def disk_margins(self) -> mg.DiskMargins:
        """Disk margins, loop at a time and all loops at once."""
        return self.disk

    def delay_margins(self) -> tuple[list, mg.DelayMargin]:
        """Delay margins per loop, and of one common delay in all loops."""
        return self.per_loop_delay, self.delay


@dataclass
class IntegralDecoupling:
    """A decoupling law with a delay model and integral action (:func:`design_integral`).

    Attributes
    ----------
    plant : control.StateSpace
        The design plant without the delay model and the integrators.
    tau_s : float
        The modelled delay.
    design : FalbWolovichDesign
        The law on the plant with delay model and integrators: ``u = F [x; d; xi] + G v``,
        decoupling ``xi`` (its outputs are named ``xi_<y>``).
    """

    plant: ct.StateSpace
    tau_s: float
    design: fw.FalbWolovichDesign
    command_filter_s: tuple[float, ...] = ()

    @property
    def n(self) -> int:
        """Plant states."""
        return self.plant.nstates

    @property
    def m(self) -> int:
        """Plant inputs (= decoupled outputs)."""
        return self.plant.ninputs

    @property
    def Fx(self) -> np.ndarray:
        """Gain on the plant states."""
        return self.design.F[:, :self.n]

    @property
    def Fd(self) -> np.ndarray:
        """Gain on the (modelled) delay states."""
        return self.design.F[:, self.n:self.n + self.m]

    @property
    def G(self) -> np.ndarray:
        """Gain on the integrated command error ``integral(y_cmd - y)`` (= the design's ``G`` =
        minus its gain on ``xi``)."""
        return self.design.G

    @property
    def outputs(self) -> list[str]:
        """Decoupled outputs (channel order)."""
        return list(self.plant.output_labels)

    def controller(self) -> ct.StateSpace:
        """The law with its delay model and integrators: states ``delay_<input>`` then
        ``int_<y>`` (``integral(y_cmd - y)``), inputs ``<y>_cmd`` then the plant states, outputs
        the plant inputs.

        ``u = Fx x + Fd d + G e``, ``tau d' = u - d``, ``e' = r - C x``: no direct path
        from a command to the surfaces. ``r`` is the command itself, or with
        ``command_filter_s`` the command through a critically damped second-order filter of
        those time constants ``T_i`` (``r_i = y_cmd_i / (1 + s T_i)^2``; states ``filter_<y>``
        and ``filter2_<y>`` after the integrators): the commanded response is slowed, the
        feedback roots (what rejects a moment error) are not, and it stays diagonal.
        """
        m, n = self.m, self.n
        C = np.asarray(self.plant.C, float)
        T = self.command_filter_s
        nf = 2 * m if T else 0
        Ac = np.zeros((2 * m + nf, 2 * m + nf))
        Bc = np.zeros((2 * m + nf, m + n))
        Ac[:m, :m] = (self.Fd - np.eye(m)) / self.tau_s
        Ac[:m, m:2 * m] = self.G / self.tau_s
        Bc[:m, m:] = self.Fx / self.tau_s
        Bc[m:2 * m, m:] = -C
        if T:
            for i, ti in enumerate(T):
                f1, f2 = 2 * m + i, 3 * m + i
                Ac[f1, f1] = Ac[f2, f2] = -1.0 / ti
                Ac[f2, f1] = 1.0 / ti
                Bc[f1, i] = 1.0 / ti
                Ac[m + i, f2] = 1.0
        else:
            Bc[m:2 * m, :m] = np.eye(m)
        Cc = np.hstack([self.Fd, self.G, np.zeros((m, nf))])
        Dc = np.hstack([np.zeros((m, m)), self.Fx])
        filt = ([f"filter_{y}" for y in self.outputs] + [f"filter2_{y}" for y in self.outputs]
                if T else [])
        return ct.ss(Ac, Bc, Cc, Dc,
                     states=[f"delay_{u}" for u in self.plant.input_labels]
                     + [f"int_{y}" for y in self.outputs] + filt,
                     inputs=[f"{y}_cmd" for y in self.outputs] + list(self.plant.state_labels),
                     outputs=list(self.plant.input_labels), name="integral_decoupling")

    def closed_loop(self, delay: bool = True) -> ct.StateSpace:
        """Commands to outputs, the controller on the plant with the modelled delay in front of
        it (``delay=True``: exactly diagonal, ``a_i0 / p_i(s)``) or on the bare plant."""
        P = augment_with_delay(self.plant, self.tau_s) if delay else self.plant
        return _close(P, self.controller(), self.m, self.outputs)

    def feedback_controller(self) -> ct.StateSpace:
        """:meth:`controller` without the command filters (they are outside every feedback loop:
        the loop at the plant input is the same; its minimal form has no filter states)."""
        return dataclasses.replace(self, command_filter_s=()).controller()

    def robustness(self, sigma: float = 0.0) -> LoopMargins:
        """Disk and delay margins at the plant input (the bare plant), :func:`loop_at_plant_input`
        of :meth:`feedback_controller`, on :data:`INTEGRAL_GRID` (the loop's poles at the origin
        would otherwise take the default grid decades below any dynamics, where ``I + L`` is
        numerically singular)."""
        L = loop_at_plant_input(self.plant, self.feedback_controller())
        ch = list(self.plant.input_labels)
        per, alls = mg.delay_margins(L, ch, omega=INTEGRAL_GRID)
        return LoopMargins(mg.disk_margins(L, sigma, ch, omega=INTEGRAL_GRID), per, alls)

    def to_dict(self) -> dict:
        """Plain data: the modelled delay, gains and the design's poles."""
        return _law_dict(self)


def design_integral(plant: ct.StateSpace, poles: Mapping[str, Sequence[complex]], tau_s: float,
                    command_filter_s: Mapping[str, float] | None = None) -> IntegralDecoupling:
    """A Falb-Wolovich law with a first-order delay model of ``tau_s`` per input and integral
    action on every output (see the module docstring).

    Parameters
    ----------
    plant : control.StateSpace
        Square, continuous, named (the states are what the law measures, the outputs what it
        decouples).
    poles : mapping output -> roots
        Every root of the channel: d_i + 3 of them for a channel of Falb-Wolovich index d_i on
        ``plant`` (one more for the delay model, one more for the integrator).
    tau_s : float
        The modelled loop delay, s.
    command_filter_s : mapping output -> float, optional
        Time constant (s, > 0) of a critically damped second-order command filter per output
        (every output or none; :meth:`IntegralDecoupling.controller`).

    Returns
    -------
    IntegralDecoupling
        Unit steady-state gain in every channel.
    """
    P = _plant(plant)
    aug = augment_with_integrators(augment_with_delay(P, tau_s))
    outs = list(P.output_labels)
    d = fw.design(aug, poles={f"xi_{y}": list(poles[y]) for y in outs},
                  dc_gain={f"xi_{y}": 1.0 for y in outs})
    n, m = P.nstates, P.ninputs
    Fxi = d.F[:, n + m:]
    if not np.allclose(Fxi, -d.G, rtol=1e-6, atol=1e-9 * max(1.0, float(np.abs(d.G).max()))):
        # the structure makes them equal (xi enters only through the constant terms); a mismatch
        # means a channel zero was cancelled into the constant term, and the law is not this form
        raise fw.DecouplingInputError("design_integral: the law's gain on the output integrals is "
                                      "not minus its command gain (a channel zero at the origin?)")
    filt: tuple[float, ...] = ()
    if command_filter_s:
        missing = [y for y in outs if y not in command_filter_s]
        if missing or set(command_filter_s) - set(outs):
            raise fw.DecouplingInputError(f"command_filter_s: expected a time constant for each of "
                                          f"{outs}, got {sorted(command_filter_s)}")
        filt = tuple(float(command_filter_s[y]) for y in outs)
        if not all(math.isfinite(t) and t > 0 for t in filt):
            raise fw.DecouplingInputError(f"command_filter_s: expected positive time constants in "
                                          f"s, got {dict(command_filter_s)}")
    return IntegralDecoupling(P, float(tau_s), d, filt)


def _law_dict(law) -> dict:
    """Plain data of a :class:`DelayDecoupling` or :class:`IntegralDecoupling`."""
    return {"tau_s": law.tau_s, "states": list(law.plant.state_labels),
            "Fx": law.Fx.tolist(), "Fd": law.Fd.tolist(), "G": law.G.tolist(),
            "closed_loop_poles": [[float(z.real), float(z.imag)]
                                  for z in law.design.closed_loop_poles]}


def _close(P: ct.StateSpace, K: ct.StateSpace, m: int, outputs: list[str]) -> ct.StateSpace:
    """Commands to outputs of a controller (inputs commands then every state of ``P``) on ``P``."""
    A, B, C = (np.asarray(M, float) for M in (P.A, P.B, P.C))
    n = A.shape[0]
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    nk = Bc.shape[1] - m
    if nk > n:
        raise ValueError("controller reads more states than the plant has")
    # the controller reads the first nk states of P (the bare plant's; a delay model comes after)
    S = np.zeros((nk, n))
    S[:, :nk] = np.eye(nk)
    Bv, Bx, Dv, Dx = Bc[:, :m], Bc[:, m:] @ S, Dc[:, :m], Dc[:, m:] @ S
    Acl = np.block([[A + B @ Dx, B @ Cc], [Bx, Ac]])
    Bcl = np.vstack([B @ Dv, Bv])
    Ccl = np.hstack([C, np.zeros((C.shape[0], Ac.shape[0]))])
    return ct.ss(Acl, Bcl, Ccl, np.zeros((C.shape[0], m)),
                 inputs=[f"{y}_cmd" for y in outputs], outputs=outputs)


def loop_at_plant_input(plant: ct.StateSpace, controller: ct.StateSpace) -> ct.StateSpace:
    """``L`` of a controller (inputs ``<y>_cmd`` then every plant state, outputs the plant inputs)
    broken at the plant input: the plant's inputs in, minus the controller's outputs out
    (commands at zero), so that ``u = -L u`` closes it."""
    P, K = plant, controller
    A, B = np.asarray(P.A, float), np.asarray(P.B, float)
    n, m = B.shape
    nc = K.nstates
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    Bx, Dx = Bc[:, -n:], Dc[:, -n:]
    AL = np.block([[A, np.zeros((n, nc))], [Bx, Ac]]) if nc else A
    BL = np.vstack([B, np.zeros((nc, m))]) if nc else B
    CL = -np.hstack([Dx, Cc]) if nc else -Dx
    names = list(P.input_labels)
    return ct.ss(AL, BL, CL, np.zeros((m, m)), inputs=names, outputs=names)


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * h, B * h
    with one_blas_thread():  # bits independent of BLAS's threads (autopilots/threads.py)
        E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n:]


def sampled_step_response(plant: ct.StateSpace, controller: ct.StateSpace, dt: float, duration: float,
                          command: str, delay_frames: float = 0.0, substeps: int = 4,
                          t_step: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The linear loop's response to a unit step of ``command``, sampled: the controller
    (zero-order-hold discretized at ``dt``) reads the plant states at each frame, its output
    reaches the plant ``delay_frames`` later (a multiple of ``1/substeps``) and is held; the
    plant is integrated exactly.

    Returns
    -------
    (t, y)
        Frame times ``0, dt, ..., duration`` and the plant outputs there, shape (N + 1, outputs).
    """
    P = _plant(plant)
    A, B, C = (np.asarray(M, float) for M in (P.A, P.B, P.C))
    n, m = B.shape
    q = int(round(delay_frames * substeps))
    if abs(q - delay_frames * substeps) > 1e-9 or q < 0:
        raise ValueError(f"delay_frames: expected a non-negative multiple of 1/{substeps}, got "
                         f"{delay_frames}")
    outs = list(P.output_labels)
    if command not in outs:
        raise ValueError(f"command: expected one of {outs}, got {command!r}")
    j = outs.index(command)
    Kd = controller.sample(dt, method="zoh") if controller.nstates else controller
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
    Ph, Gh = _zoh(A, B, dt / substeps)
    N = int(round(duration / dt))
    k0 = int(math.ceil(t_step / dt - 1e-9))
    x = np.zeros(n)
    xc = np.zeros(Ac.shape[0])
    fifo = [np.zeros(m)] * q
    y = np.zeros((N + 1, len(outs)))
    w = np.zeros(m + n)
    for k in range(N):
        w[j] = 1.0 if k >= k0 else 0.0
        w[m:] = x
        u = Dc @ w + (Cc @ xc if xc.size else 0.0)
        if xc.size:
            xc = Ac @ xc + Bc @ w
        for _ in range(substeps):
            fifo.append(u)
            x = Ph @ x + Gh @ fifo.pop(0)
        y[k + 1] = C @ x
    return np.arange(N + 1) * dt, y


def sampled_step_peaks(plant: ct.StateSpace, controller: ct.StateSpace, dt: float, duration: float,
                       delay_frames: float = 0.0, substeps: int = 4, t_step: float = 1.0,
                       commands: Sequence[str] | None = None) -> dict[str, dict[str, float]]:
    """Peak responses of the sampled linear loop (:func:`sampled_step_response`).

    Returns
    -------
    dict
        ``{command: {output: peak |output| over the unit step of command}}`` from ``t_step``
        (every output's command, or those of ``commands``).
    """
    outs = list(_plant(plant).output_labels)
    res = {}
    for cmd in outs:
        if commands is not None and cmd not in commands:
            continue
        t, y = sampled_step_response(plant, controller, dt, duration, cmd, delay_frames, substeps,
                                     t_step)
        pk = np.max(np.abs(y[t >= t_step - 1e-9]), axis=0)
        res[cmd] = {o: float(pk[i]) for i, o in enumerate(outs)}
    return res


@dataclass
class Candidate:
    """One point of :func:`search`: the extra roots, the modelled delay and what they give."""

    extra_roots: dict[str, float]
    tau_s: float
    law: DelayDecoupling
    interaction: dict[float, float]
    disk_alpha: float
    delay_margin_s: float

    @property
    def worst(self) -> float:
        """Largest off-axis peak over the delays tried (per unit step)."""
        return max(self.interaction.values())


def search(plant: ct.StateSpace, base_poles: Mapping[str, Sequence[complex]],
           extra_roots: Mapping[str, Sequence[float]], taus_s: Sequence[float], dt: float,
           duration: float, delays_frames: Sequence[float], dc_gain: Mapping[str, float] | None = None,
           min_disk_alpha: float = 0.0, commands: Sequence[str] | None = None,
           substeps: int = 2) -> list[Candidate]:
    """Every combination of one extra root per channel and one modelled delay, ranked.

    Each candidate is designed (decoupling exact on the model with its delay), flown on the
    sampled linear loop at every delay of ``delays_frames`` (:func:`sampled_step_peaks`), and
    ranked by its worst off-axis peak; candidates whose multiloop disk margin at the plant
    input is below ``min_disk_alpha`` are dropped.

    Returns
    -------
    list of Candidate
        Best first.
    """
    outs = list(plant.output_labels)
    grid = [dict(zip(outs, vals, strict=True))
            for vals in _product([list(extra_roots[y]) for y in outs])]
    found = []
    for roots in grid:
        for tau in taus_s:
            law = design(plant, {y: [*base_poles[y], roots[y]] for y in outs}, tau, dc_gain)
            rb = law.robustness()
            dm = rb.disk_margins()
            if not dm.stable or dm.all_loops.alpha < min_disk_alpha:
                continue
            inter = {}
            for q in delays_frames:
                pk = sampled_step_peaks(plant, law.controller(), dt, duration, q, substeps,
                                        commands=commands)
                inter[float(q)] = max(v for c, row in pk.items() for o, v in row.items() if o != c)
            found.append(Candidate(roots, float(tau), law, inter, dm.all_loops.alpha,
                                   rb.delay_margins()[1].delay_margin_s))
    return sorted(found, key=lambda c: c.worst)


def choose(candidates: Sequence[Candidate], tolerance: float) -> Candidate:
    """The rule that picks a law from :func:`search`: among the candidates whose worst off-axis
    peak is within ``tolerance`` (per unit step) of the best, the largest multiloop disk margin,
    then the largest delay margin, then the slowest extra roots (the smallest feedback gains,
    so the least sensor noise on the surfaces)."""
    if not candidates:
        raise ValueError("candidates: none to choose from")
    best = min(c.worst for c in candidates)
    near = [c for c in candidates if c.worst <= best + tolerance]
    return max(near, key=lambda c: (round(c.disk_alpha, 3), round(c.delay_margin_s, 4),
                                    -sum(abs(r) for r in c.extra_roots.values())))


def _product(lists: list[list]) -> list[tuple]:
    out: list[tuple] = [()]
    for values in lists:
        out = [(*o, v) for o in out for v in values]
    return out
