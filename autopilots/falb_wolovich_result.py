"""A Falb-Wolovich decoupling law and what it achieves: systems, margins, plots, report.

:class:`FalbWolovichDesign` is what :func:`flightsim.autopilots.falb_wolovich.design`
returns. :meth:`FalbWolovichDesign.to_dict` writes complex numbers as ``[re, im]`` pairs
and polynomials as coefficient lists in descending powers of s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.decouplability import DecouplingInputError
from flightsim.autopilots.gilbert import GilbertStructure
from flightsim.autopilots.subspaces import is_stable, sort_roots


def _cpair(z: complex) -> list[float]:
    return [float(np.real(z)), float(np.imag(z))]


def fmt_root(z: complex) -> str:
    """A root to 7 significant digits, ``re`` or ``re+imj``."""
    z = complex(z)
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.7g}"
    return f"{z.real:.7g}{z.imag:+.7g}j"


def _poly_str(c: np.ndarray) -> str:
    c = np.asarray(c, dtype=float)
    deg = c.size - 1
    terms = []
    for k, a in enumerate(c):
        e = deg - k
        if a == 0 and c.size > 1:
            continue
        mon = "" if e == 0 else ("s" if e == 1 else f"s^{e}")
        coef = f"{abs(a):.7g}"
        if mon and abs(a) == 1:
            coef = ""
        body = f"{coef} {mon}".strip() if coef and mon else (coef or mon)
        terms.append(("- " if a < 0 else "+ ") + body)
    if not terms:
        return "0"
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else "-" + text[2:]


def _clean(c: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Coefficients with round-off below ``tol`` times the largest set to 0 (for display)."""
    c = np.array(c, float)
    c[np.abs(c) <= tol * (np.max(np.abs(c)) if c.size else 0.0)] = 0.0
    return c


def _mat(M: np.ndarray) -> str:
    return np.array2string(np.asarray(M), precision=7, suppress_small=False, max_line_width=100)



@dataclass
class FalbWolovichDesign:
    """A decoupling state-feedback law u = F x + G v and what it achieves.

    Attributes
    ----------
    structure : GilbertStructure
        The plant's decoupling structure (d, D*, A*, CD form, class of laws).
    F : numpy.ndarray
        m x n state-feedback gain.
    G : numpy.ndarray
        m x m command gain.
    law : str
        ``"integrator-decoupled"`` (F0 = -D*^-1 A*) or ``"pole-placement"``.
    lam : tuple of float
        lambda_i per output.
    sigma : tuple of numpy.ndarray
        sigma_i1..sigma_ip per output: psi_i(s) = s^p - sigma_i1 s^(p-1) - ... .
    psi : tuple of numpy.ndarray
        psi_i(s) (degree p_i), the channel's closed-loop characteristic polynomial.
    numerators, denominators : tuple of numpy.ndarray
        The channel transfer functions as shown (cancelled factors removed).
    zeros_cancelled : tuple of bool
        Whether alpha_i was cancelled by poles (always True for the integrator law).
    closed_loop_poles : numpy.ndarray
        Roots of alpha_{m+1} alpha_{m+2} prod psi_i (the theory's closed-loop poles).
    eig_mismatch : float
        Largest distance between those and the computed eigenvalues of A + B F.
    png_files : list of str
        Plots written by :meth:`write_pngs`.
    """

    structure: GilbertStructure
    F: np.ndarray
    G: np.ndarray
    law: str
    lam: tuple[float, ...]
    sigma: tuple[np.ndarray, ...]
    psi: tuple[np.ndarray, ...]
    numerators: tuple[np.ndarray, ...]
    denominators: tuple[np.ndarray, ...]
    zeros_cancelled: tuple[bool, ...]
    closed_loop_poles: np.ndarray
    eig_mismatch: float
    png_files: list[str] = field(default_factory=list)
    margin_sigma: float = 0.0
    _robustness: Any = field(default=None, repr=False, compare=False)

    # -- plant-level views ------------------------------------------------------
    @property
    def outputs(self) -> list[str]:
        """Output names (channel order)."""
        return list(self.structure.outputs)

    @property
    def inputs(self) -> list[str]:
        """Plant input names."""
        return list(self.structure.inputs)

    @property
    def states(self) -> list[str]:
        """Plant state names."""
        return list(self.structure.states)

    @property
    def commands(self) -> list[str]:
        """Command names ``<output>_cmd``, the inputs v of the closed loop."""
        return [f"{y}_cmd" for y in self.outputs]

    @property
    def d(self) -> tuple[int, ...]:
        """Relative degrees."""
        return self.structure.d

    @property
    def Dstar(self) -> np.ndarray:
        """D*, rows C_i A^{d_i} B."""
        return self.structure.Dstar

    @property
    def Astar(self) -> np.ndarray:
        """A*, rows C_i A^{d_i + 1}."""
        return self.structure.Astar

    @property
    def fixed_modes(self) -> dict[str, np.ndarray]:
        """``{"coupled": roots of alpha_{m+1}, "uncontrollable": roots of alpha_{m+2}}``."""
        return {
            "coupled": self.structure.coupled_modes,
            "uncontrollable": self.structure.uncontrollable_modes,
        }

    @property
    def channel_zeros(self) -> dict[str, np.ndarray]:
        """Output -> roots of alpha_i (zeros the channel keeps under every decoupling law)."""
        return {c.output: c.zeros for c in self.structure.channels}

    @property
    def stably_decouplable(self) -> bool:
        """Whether any decoupling law can be internally stable (fixed modes all stable)."""
        return self.structure.stably_decouplable

    @property
    def closed_loop_stable(self) -> bool:
        """Whether this law's closed loop is internally stable."""
        return all(is_stable(z, self.structure.rtol) for z in self.closed_loop_poles)

    @property
    def channel_tfs(self) -> dict[str, ct.TransferFunction]:
        """Output -> y_i / (y_i)_cmd of the closed loop."""
        return {
            y: ct.tf(num, den, inputs=[f"{y}_cmd"], outputs=[y], name=f"{y}_channel")
            for y, num, den in zip(self.outputs, self.numerators, self.denominators, strict=True)
        }

    # -- systems ----------------------------------------------------------------
    def controller(self) -> ct.StateSpace:
        """The law as a static system: u = [G F] [v; x].

        Returns
        -------
        control.StateSpace
            No states; inputs ``<output>_cmd`` then the plant states; outputs the
            plant inputs.
        """
        names = self.commands + self.states
        if len(set(names)) != len(names):
            raise DecouplingInputError(
                f"command names {self.commands} clash with state names {self.states}"
            )
        m, n = self.F.shape
        return ct.ss(
            np.zeros((0, 0)), np.zeros((0, m + n)), np.zeros((m, 0)), np.hstack([self.G, self.F]),
            inputs=names, outputs=self.inputs, name="falb_wolovich",
        )

    def closed_loop(self) -> ct.StateSpace:
        """The closed loop {A + B F, B G, C}: commands in, plant outputs out."""
        s = self.structure
        return ct.ss(
            s.A + s.B @ self.F, s.B @ self.G, s.C, np.zeros((len(self.outputs),) * 2),
            states=self.states, inputs=self.commands, outputs=self.outputs,
            name="falb_wolovich_closed_loop",
        )

    def target(self) -> ct.TransferFunction:
        """The diagonal transfer matrix the law is designed to produce."""
        m = len(self.outputs)
        num = [[list(self.numerators[i]) if i == j else [0.0] for j in range(m)] for i in range(m)]
        den = [[list(self.denominators[i]) if i == j else [1.0] for j in range(m)]
               for i in range(m)]
        return ct.tf(num, den, inputs=self.commands, outputs=self.outputs, name="target")

    def transmission_zeros(self) -> np.ndarray:
        """The plant's transmission (invariant) zeros, :func:`control.zeros` (slycot AB08ND).

        Every decoupling law keeps them, as fixed modes or as channel zeros.
        """
        s = self.structure
        m, p = s.B.shape[1], s.C.shape[0]
        z = np.asarray(ct.zeros(ct.ss(s.A, s.B, s.C, np.zeros((p, m)))), dtype=complex)
        return sort_roots(z) if z.size else z

    def open_loop(self) -> tuple[np.ndarray, np.ndarray]:
        """The plant's ``H(s) = C (sI - A)^-1 B`` as ``N(s) / Delta(s)`` (Parashar eq 3.2, sec 4.3).

        ``Delta(s) = det(sI - A)`` and ``N_ij(s) = C_i adj(sI - A) B_j``, by the determinant
        lemma ``N_ij = det(sI - A + B_j C_i) - det(sI - A)`` (exact in the coefficients).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Delta's coefficients (descending powers of s, monic), and N as an array
            ``[i, j, k]`` of coefficients of degree ``n - 1`` (leading first).
        """
        s = self.structure
        A, B, C = (np.asarray(x, float) for x in (s.A, s.B, s.C))
        delta = np.real(np.poly(A))
        n = A.shape[0]
        N = np.zeros((C.shape[0], B.shape[1], n))
        for i in range(C.shape[0]):
            for j in range(B.shape[1]):
                N[i, j] = (np.real(np.poly(A - np.outer(B[:, j], C[i]))) - delta)[1:]
        return delta, N

    def A_closed(self) -> np.ndarray:
        """The closed-loop state matrix A + B F."""
        return self.structure.A + self.structure.B @ self.F

    def _transfer_matrix_dict(self) -> dict[str, Any]:
        from flightsim.autopilots.transfer_matrix import TransferMatrix

        tm = TransferMatrix.from_lti(self.closed_loop())
        return {"inputs": list(tm.inputs), "outputs": list(tm.outputs), "elements": tm.to_dict()}

    def robustness(self, sigma: float | None = None):
        """Margins of the law, broken at the plant input.

        The loop is ``L = -F (sI - A)^-1 B`` (m x m, the return of the state feedback at the
        actuators). At the plant output there is no loop to break: the law feeds back the
        states, so a disturbance added to an output is not fed back (S = I, T = 0 there).
        (:func:`flightsim.autopilots.margins.state_feedback_loop_at_states` breaks it at the
        measured states instead, n x n.)

        Returns
        -------
        flightsim.autopilots.margins.Robustness
        """
        from flightsim.autopilots import margins as mg

        sigma = self.margin_sigma if sigma is None else sigma
        if self._robustness is None or self._robustness.sigma != sigma:
            s = self.structure
            self._robustness = mg.robustness([
                mg.LoopBreak("plant input", mg.state_feedback_loop(s.A, s.B, self.F, self.inputs),
                             self.inputs),
            ], sigma)
        return self._robustness

    def write_pngs(self, directory: str | Path) -> list[str]:
        """Write the closed-loop step-response and magnitude matrices as PNGs.

        Parameters
        ----------
        directory : str or Path
            Created if missing.

        Returns
        -------
        list of str
            The written files (also appended to :attr:`png_files`).
        """
        from flightsim.autopilots.plots import magnitude_matrix_png, step_response_matrix_png

        out = Path(directory)
        cl = self.closed_loop()
        slow = min((abs(z.real) for z in self.closed_loop_poles if z.real < 0), default=0.0)
        t_final = float(min(6.0 / slow, 600.0)) if slow > 0 else 20.0
        files = [
            step_response_matrix_png(
                cl, out / "falb_wolovich_step.png", title="Falb-Wolovich decoupled step responses",
                t_final=t_final, overlay=self.target(), overlay_label="target",
            ),
            magnitude_matrix_png(
                cl, out / "falb_wolovich_magnitude.png", title="Falb-Wolovich closed loop |y/v|"
            ),
        ]
        files += self.robustness().write_pngs(out, "falb_wolovich", "Falb-Wolovich")
        self.png_files.extend(str(f) for f in files)
        return [str(f) for f in files]

    # -- plain data -------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-ready); complex numbers are ``[re, im]`` pairs."""
        s = self.structure

        def roots(z: Any) -> list[list[float]]:
            return [_cpair(v) for v in z]

        chans = {}
        for c, num, den, lam, sig, psi, canc in zip(
            s.channels, self.numerators, self.denominators, self.lam, self.sigma, self.psi,
            self.zeros_cancelled, strict=True,
        ):
            chans[c.output] = {
                "num": np.asarray(num, float).tolist(),
                "den": np.asarray(den, float).tolist(),
                "zeros": roots(np.roots(num) if len(num) > 1 else []),
                "poles": roots(sort_roots(np.roots(den)) if len(den) > 1 else []),
                "lambda": float(lam),
                "sigma": np.asarray(sig, float).tolist(),
                "psi": np.asarray(psi, float).tolist(),
                "zeros_cancelled": bool(canc),
            }
        return {
            "method": "falb-wolovich",
            "law": self.law,
            "outputs": self.outputs,
            "inputs": self.inputs,
            "states": self.states,
            "commands": self.commands,
            "d": list(self.d),
            "Dstar": self.Dstar.tolist(),
            "Astar": self.Astar.tolist(),
            "F": self.F.tolist(),
            "G": self.G.tolist(),
            "closed_loop_poles": roots(self.closed_loop_poles),
            "closed_loop_stable": self.closed_loop_stable,
            "transmission_zeros": roots(self.transmission_zeros()),
            "Delta_s": self.open_loop()[0].tolist(),
            "H_s_numerators": self.open_loop()[1].tolist(),
            "A_plus_BF": self.A_closed().tolist(),
            "eig_A_plus_BF": roots(sort_roots(np.linalg.eigvals(self.A_closed()))),
            "closed_loop_transfer_matrix": self._transfer_matrix_dict(),
            "channel_tfs": chans,
            "p": list(s.p),
            "r": list(s.r),
            "channel_zeros": {y: roots(z) for y, z in self.channel_zeros.items()},
            "fixed_modes": {k: roots(v) for k, v in self.fixed_modes.items()},
            "alpha": {
                **{c.output: c.alpha.tolist() for c in s.channels},
                "coupled": s.alpha_coupled.tolist(),
                "uncontrollable": s.alpha_uncontrollable.tolist(),
            },
            "stably_decouplable": self.stably_decouplable,
            "minimum_phase_decouplable": s.minimum_phase_decouplable,
            "stability_explanation": s.stability_explanation(),
            "integrator_decoupling": {
                "F0": s.F0.tolist(), "G0": s.G0.tolist(), "A": s.A_id.tolist(),
                "B": s.B_id.tolist(), "n_controllable": s.n_c,
            },
            "canonical_form": {
                "T": s.T.tolist(), "A": s.A_cd.tolist(), "B": s.B_cd.tolist(),
                "C": s.C_cd.tolist(),
            },
            "class_of_laws": {
                "G_basis": {c.output: c.G.tolist() for c in s.channels},
                "J": {c.output: [J.tolist() for J in c.J] for c in s.channels},
                "pi": {c.output: c.pi.tolist() for c in s.channels},
                "Fu_basis": [M.tolist() for M in s.Fu_basis],
            },
            "checks": {"cd_residual": s.cd_residual, "eig_mismatch": self.eig_mismatch},
            "rtol": s.rtol,
            "subspace_rtol": s.subspace_rtol,
            "png_files": list(self.png_files),
            **self.robustness().to_dict(),
            "plant_output_loop": "none: the law feeds back the states, not the outputs, so an "
                                 "output disturbance is not fed back (S = I, T = 0 at the output)",
        }

    def summary(self) -> str:
        """A readable account of the structure, the law and the closed loop."""
        s = self.structure
        out = [
            f"Decoupling by state feedback (Falb-Wolovich / Gilbert), law: {self.law}",
            f"outputs {self.outputs}, inputs {self.inputs}, states {self.states}",
            f"relative degrees d = {list(self.d)}",
            "D* (rows C_i A^d_i B) =",
            _mat(self.Dstar),
            "A* (rows C_i A^(d_i+1)) =",
            _mat(self.Astar),
            f"Gilbert indices: p = {list(s.p[:-2])}, p_(m+1) = {s.p_coupled}, "
            f"p_(m+2) = {s.p_uncontrollable}; r = {list(s.r[:-2])}",
        ]
        for c in s.channels:
            z = ", ".join(map(fmt_root, c.zeros)) or "none"
            out.append(f"  channel {c.output!r}: zeros kept (roots of alpha_i): {z}")
        delta, N = self.open_loop()
        out.append("open loop H(s) = C(sI - A)^-1 B = N(s) / Delta(s), "
                   f"Delta(s) = {_poly_str(_clean(delta))}")
        for i, y in enumerate(self.outputs):
            for j, u in enumerate(self.inputs):
                out.append(f"  N[{y}, {u}] = {_poly_str(_clean(N[i, j]))}")
        tz = ", ".join(map(fmt_root, self.transmission_zeros())) or "none"
        out.append(f"plant transmission zeros: {tz}")
        fm = ", ".join(map(fmt_root, s.fixed_modes)) or "none"
        out.append(f"fixed modes (roots of alpha_(m+1) alpha_(m+2)): {fm}")
        out.append(s.stability_explanation())
        out += ["F =", _mat(self.F), "G =", _mat(self.G), "closed-loop channels:"]
        for y, num, den in zip(self.outputs, self.numerators, self.denominators, strict=True):
            poles = ", ".join(map(fmt_root, sort_roots(np.roots(den)))) if len(den) > 1 else "none"
            out.append(
                f"  {y}/{y}_cmd = ({_poly_str(num)}) / ({_poly_str(den)});  poles {poles}"
            )
        out.append("closed-loop poles: " + ", ".join(map(fmt_root, self.closed_loop_poles)))
        out.append(
            f"closed loop {'stable' if self.closed_loop_stable else 'NOT stable'}; "
            f"|eig(A+BF) - design poles| <= {self.eig_mismatch:.2e}; "
            f"CD-form residual {s.cd_residual:.2e}"
        )
        out += ["A + B F =", _mat(self.A_closed()),
                "eig(A + B F): " + ", ".join(map(fmt_root, sort_roots(np.linalg.eigvals(
                    self.A_closed()))))]
        out.append(self.robustness().summary())
        if s.subspace_rtol != s.rtol:
            out.append(
                f"note: subspace rank tolerance raised from {s.rtol:g} to {s.subspace_rtol:g} "
                "(the structure at the requested tolerance was inconsistent)"
            )
        return "\n".join(out)
