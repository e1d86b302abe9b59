"""Decoupling by state feedback (Falb-Wolovich, Gilbert): the design.

:func:`design` turns a square plant (y = C x, m inputs, m outputs) and, per output,
the wanted closed-loop roots and gain into the law u = F x + G v that makes
C (sI - A - BF)^-1 B G diagonal, channel i being lambda_i alpha_i(s) / psi_i(s).
The structure it relies on (relative degrees, D*, A*, the canonical decoupled form,
channel zeros alpha_i, fixed modes, the class of all decoupling laws) is computed
by :mod:`flightsim.autopilots.gilbert`; the law it returns is a
:class:`~flightsim.autopilots.falb_wolovich_result.FalbWolovichDesign`, and
:mod:`~flightsim.autopilots.falb_wolovich_command` is its command line.

Gain conventions
----------------
* ``gain[y] = lambda`` sets the numerator constant: channel y is
  lambda alpha_y(s) / psi_y(s) (just lambda / psi_y(s) when the channel has no zeros
  or they are cancelled); the default is lambda = 1.
* ``dc_gain[y] = value`` sets lambda so that the channel's steady-state gain is
  ``value``: lambda = value psi_y(0) / alpha_y(0) (lambda = value psi_y(0) without
  zeros). A channel with a zero or a pole at the origin has no finite non-zero dc
  gain and raises :class:`DecouplingInputError`.

Channels with zeros
-------------------
A channel with r_i > 0 keeps alpha_i(s) in its numerator under every decoupling
law. Give it either p_i = d_i + 1 + r_i roots (the zeros stay visible:
lambda alpha_i / psi_i), or d_i + 1 roots, in which case psi_i = alpha_i(s) times
the polynomial of those roots and the channel reads lambda / (that polynomial); the
latter hides the roots of alpha_i as closed-loop poles and is refused
(:class:`NotStablyDecouplableError`) when any of them is not in the open left
half plane.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from flightsim.autopilots.decouplability import (
    DecouplingInputError,
    DecouplingNumericsError,
    NotDecouplableError,
)
from flightsim.autopilots.falb_wolovich_result import FalbWolovichDesign, fmt_root
from flightsim.autopilots.gilbert import GilbertStructure, gilbert_structure
from flightsim.autopilots.subspaces import DEFAULT_RTOL, is_stable, sort_roots
from scipy.optimize import linear_sum_assignment

#: the design's API: :func:`design`, what it returns and what it raises
__all__ = [
    "DEFAULT_RTOL",
    "DecouplingInputError",
    "DecouplingNumericsError",
    "FalbWolovichDesign",
    "GilbertStructure",
    "NotDecouplableError",
    "NotStablyDecouplableError",
    "design",
    "gilbert_structure",
]


class NotStablyDecouplableError(ValueError):
    """The requested decoupled closed loop cannot be internally stable.

    Attributes
    ----------
    modes : numpy.ndarray
        Fixed modes (roots of alpha_{m+1} alpha_{m+2}) not in the open left half plane.
    zeros : dict
        Output name -> channel zeros not in the open left half plane whose
        cancellation was requested.
    """

    def __init__(self, message: str, modes: Sequence[complex] = (), zeros: Mapping | None = None):
        super().__init__(message)
        self.modes = np.asarray(modes, dtype=complex)
        self.zeros = dict(zeros or {})


def _match_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between two equally long root sets, optimally paired."""
    if a.size == 0:
        return 0.0
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def _by_output(
    value: Mapping[str, Any] | None, outputs: Sequence[str], what: str
) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise DecouplingInputError(f"{what} must be a mapping output name -> value")
    unknown = [k for k in value if k not in outputs]
    if unknown:
        raise DecouplingInputError(
            f"{what}: unknown output(s) {unknown}; the plant's outputs are {list(outputs)}"
        )
    return dict(value)


def _roots(values: Sequence[complex], y: str) -> np.ndarray:
    try:
        z = np.asarray([complex(v) for v in values], dtype=complex)
    except (TypeError, ValueError):
        raise DecouplingInputError(f"poles of {y!r} must be numbers, got {values!r}") from None
    if z.size == 0 or not np.all(np.isfinite(z)):
        raise DecouplingInputError(f"poles of {y!r} must be a non-empty list of finite numbers")
    scale = max(1.0, float(np.max(np.abs(z))))
    up = sort_roots(z)
    down = sort_roots(np.conj(z))
    if np.max(np.abs(up - down)) > 1e-12 * scale:
        raise DecouplingInputError(
            f"poles of {y!r} must come in complex-conjugate pairs, got "
            f"{[fmt_root(v) for v in z]}"
        )
    return z


def _poly(values: Sequence[float], y: str) -> np.ndarray:
    try:
        c = np.asarray([float(v) for v in values], dtype=float)
    except (TypeError, ValueError):
        raise DecouplingInputError(f"psi of {y!r} must be real coefficients, got {values!r}") from None
    if c.size < 2 or c[0] == 0 or not np.all(np.isfinite(c)):
        raise DecouplingInputError(
            f"psi of {y!r} must be finite coefficients in descending powers of s, degree >= 1 "
            f"and a non-zero leading coefficient, got {list(values)!r}"
        )
    return c / c[0]


def design(
    plant: Any,
    poles: Mapping[str, Sequence[complex]] | None = None,
    gain: Mapping[str, float] | None = None,
    dc_gain: Mapping[str, float] | None = None,
    *,
    psi: Mapping[str, Sequence[float]] | None = None,
    rtol: float = DEFAULT_RTOL,
    allow_unstable: bool = False,
) -> FalbWolovichDesign:
    """Design a decoupling state-feedback law u = F x + G v.

    Parameters
    ----------
    plant : Plant, control.StateSpace or (A, B, C)
        Square, continuous time, D = 0.
    poles : mapping output -> sequence of complex, optional
        Roots of the channel denominator per output: p_i roots (channel zeros kept)
        or d_i + 1 roots (channel zeros cancelled; see the module docstring).
    gain : mapping output -> float, optional
        lambda_i, the numerator constant (default 1).
    dc_gain : mapping output -> float, optional
        Steady-state gain wanted instead of lambda_i (an output may not be in both).
    psi : mapping output -> sequence of float, optional
        The denominator as polynomial coefficients (descending powers of s; scaled to
        monic), of degree p_i or d_i + 1 as for ``poles``; an output may be given by
        ``poles`` or by ``psi``, not both. With neither ``poles`` nor ``psi``: the
        integrator-decoupling law F0 = -D*^-1 A* (y_i = lambda_i v_i / s^(d_i+1)).
    rtol : float
        Relative tolerance of the rank decisions (see :mod:`flightsim.autopilots.subspaces`).
    allow_unstable : bool
        Return the law even when its closed loop cannot be stable: a fixed mode not in
        the open left half plane, or a requested cancellation of such a channel zero.

    Returns
    -------
    FalbWolovichDesign

    Raises
    ------
    DecouplingInputError
        Malformed plant or request (names, counts, conjugate pairs, zero gains).
    NotDecouplableError
        det D* = 0; the message names the dependent outputs.
    NotStablyDecouplableError
        Unless ``allow_unstable``: poles were given but a fixed mode is not in the open
        left half plane, or the cancellation of such a channel zero was asked.
    """
    st = gilbert_structure(plant, rtol)
    outs = list(st.outputs)
    poles_ = _by_output(poles, outs, "poles")
    psi_ = _by_output(psi, outs, "psi")
    gain_ = _by_output(gain, outs, "gain")
    dc_ = _by_output(dc_gain, outs, "dc_gain")
    for a, b, what in ((gain_, dc_, "a gain and a dc gain"), (poles_, psi_, "poles and psi")):
        both = sorted(set(a) & set(b))
        if both:
            raise DecouplingInputError(f"output(s) {both} have both {what}")
    placing = bool(poles_ or psi_) or poles is not None or psi is not None
    if placing:
        missing = [y for y in outs if y not in poles_ and y not in psi_]
        if missing:
            raise DecouplingInputError(
                f"poles missing for output(s) {missing}; give roots (or psi) for every output "
                f"{outs}, or none for the integrator-decoupling law"
            )
        if not st.stably_decouplable and not allow_unstable:
            raise NotStablyDecouplableError(
                st.stability_explanation(), modes=st.unstable_fixed_modes
            )

    sigma, psis, nums, dens, lams, canc, roots_all = [], [], [], [], [], [], []
    for c in st.channels:
        y = c.output
        if not placing:
            full = np.concatenate([c.alpha, np.zeros(c.d + 1)])
            base_num, den, cancelled = np.array([1.0]), np.eye(1, c.d + 2)[0], True
            roots_all.append(np.concatenate([np.zeros(c.d + 1), c.zeros]))
        else:
            if y in poles_:
                z = _roots(poles_[y], y)
                given = np.real(np.poly(z))
            else:
                given = _poly(psi_[y], y)
                z = np.roots(given)
            if z.size == c.p:
                full = given
                base_num, den, cancelled = c.alpha, given, False
                roots_all.append(z)
            elif z.size == c.d + 1 and c.r > 0:
                bad = [v for v in c.zeros if not is_stable(v, st.rtol)]
                if bad and not allow_unstable:
                    raise NotStablyDecouplableError(
                        f"channel {y!r}: cancelling its zeros ({', '.join(map(fmt_root, c.zeros))}) "
                        f"would leave unstable closed-loop pole(s) ({', '.join(map(fmt_root, bad))});"
                        f" give p_i = {c.p} roots to keep the zeros in the channel instead",
                        zeros={y: np.array(bad)},
                    )
                full = np.polymul(given, c.alpha)
                base_num, den, cancelled = np.array([1.0]), given, True
                roots_all.append(np.concatenate([z, c.zeros]))
            else:
                alt = f" (or d_i + 1 = {c.d + 1} to cancel its zeros)" if c.r > 0 else ""
                raise DecouplingInputError(
                    f"channel {y!r} needs p_i = {c.p} poles{alt}, got {z.size}"
                )
        if y in dc_:
            a0, d0 = float(base_num[-1]), float(den[-1])
            if a0 == 0:
                raise DecouplingInputError(
                    f"channel {y!r} has a zero at the origin: no dc gain can be set"
                )
            if d0 == 0:
                raise DecouplingInputError(
                    f"channel {y!r} has a pole at the origin: its dc gain is infinite"
                )
            lam = float(dc_[y]) * d0 / a0
        else:
            lam = float(gain_.get(y, 1.0))
        if lam == 0 or not np.isfinite(lam):
            raise DecouplingInputError(f"channel {y!r}: lambda must be finite and non-zero")
        sigma.append(-full[1:])
        psis.append(full)
        nums.append(lam * np.asarray(base_num, float))
        dens.append(np.asarray(den, float))
        lams.append(lam)
        canc.append(cancelled)
    F, G = st.law(sigma, lams)
    cl_poles = sort_roots(np.concatenate([*roots_all, st.fixed_modes]))
    eig = np.linalg.eigvals(st.A + st.B @ F)
    return FalbWolovichDesign(
        structure=st, F=F, G=G,
        law="pole-placement" if placing else "integrator-decoupled",
        lam=tuple(lams), sigma=tuple(sigma), psi=tuple(psis), numerators=tuple(nums),
        denominators=tuple(dens), zeros_cancelled=tuple(canc), closed_loop_poles=cl_poles,
        eig_mismatch=_match_error(cl_poles, eig),
    )
