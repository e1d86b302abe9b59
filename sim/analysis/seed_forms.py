"""A linear model in a seed document's own form, beside the document's printed values.

``flightsim linearize f86 --form darcy`` gives Darcy & Forbes's coefficients of the
longitudinal equations (Appendix II-C.4: K_vv, K_valpha, ..., K_qdeltae, the document's
operator equations I-9..I-12 in v_p, alpha, theta_w, q) and the aircraft matrix a-bar_ij
(chapter V: gain and monic factors); ``flightsim linearize x15 --form parashar`` gives
Parashar's Table 4.1 (the flight condition, mass, inertia and the lateral coefficients, read
back from the linear model through eqs 2.47-2.48) and the section 4.1 A and B.  Every value
stands beside the printed one (``autopilots/data/seed_printed.toml``, each with its place in
the document) with the difference.

The inverse maps are the document's own equations solved for its coefficients:

* Darcy & Forbes (I-9)..(I-11), ``x = (v_p, alpha, theta_w, q)``:
  ``D v/g = K_vv v + K_valpha alpha - K_vtheta_w theta_w + K_vdeltaT dT``,
  ``D alpha = K_zv v + K_zalpha alpha + K_ztheta_w theta_w + (1 + K_zq) q + K_zdeltaT dT +
  K_zdeltae de`` (the model's lift also has C_L_alphadot, which eq I-10 omits: the alpha row
  is ``(1 - K_zalphadot) D alpha = ...`` and is multiplied back),
  ``D q = K_qv v + K_qalpha alpha + K_qalphadot D alpha + K_qq q + K_qdeltae de``.
  A state space cannot separate K_qalphadot from K_qalpha and K_qq (D alpha is a combination
  of the states), so it is taken from the aircraft's C_m_alphadot
  (``rho V S c^2 C_m_alphadot / (4 Iyy)``, App. II-C.4l) and removed from the q row.
* Parashar (2.47)-(2.48): ``A[beta, beta] = qbar S Cy_beta / (m U1)``, ``A[p, x] = qbar S b
  Cl_x / Ixx``, ``A[r, x] = qbar S b Cn_x / Izz`` with the stability-axis Ixx, Izz.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.plant import PLANTS_DIR

#: the printed values (shipped with the design library's data)
PRINTED_FILE = PLANTS_DIR.parent / "seed_printed.toml"
FORMS = ("darcy", "parashar")


class SeedFormError(ValueError):
    """A linear model that cannot be put in the asked form (names what is missing)."""


@dataclass
class Row:
    """One coefficient: computed, printed (or None), difference."""

    name: str
    value: float
    unit: str = ""
    printed: float | None = None
    where: str = ""

    @property
    def difference(self) -> float | None:
        return None if self.printed is None else self.value - self.printed

    @property
    def relative(self) -> float | None:
        if self.printed is None or self.printed == 0:
            return None
        return self.value / self.printed - 1.0

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "value": self.value, "unit": self.unit, "printed": self.printed,
                "difference": self.difference, "relative_difference": self.relative,
                "where": self.where}

    def line(self) -> str:
        head = f"  {self.name:14s} {self.value:+.6g} {self.unit}".rstrip()
        if self.printed is None:
            return f"{head:44s} [{self.where}]" if self.where else head
        rel = "" if self.relative is None else f" ({100 * self.relative:+.3g} %)"
        return (f"{head:44s} printed {self.printed:+.6g}  diff {self.difference:+.3g}{rel}"
                f"  [{self.where}]")


@dataclass
class SeedForm:
    """The model in a document's form: sections of rows, and extra text lines."""

    form: str
    document: str
    sections: list[tuple[str, list[Row]]] = field(default_factory=list)
    text: list[str] = field(default_factory=list)
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"form": self.form, "document": self.document,
                "sections": {title: [r.to_dict() for r in rows] for title, rows in self.sections},
                **self.data}

    def summary(self) -> str:
        out = [f"{self.form} form: {self.document}"]
        for title, rows in self.sections:
            out.append(title)
            out += [r.line() for r in rows]
        out += self.text
        return "\n".join(out)


def _printed() -> dict:
    return tomllib.loads(PRINTED_FILE.read_text())


def _index(names: list[str], want: str, what: str) -> int:
    if want not in names:
        raise SeedFormError(f"the {what} form needs '{want}' among {names}")
    return names.index(want)


# ------------------------------------------------------------------------ Darcy & Forbes
def _factors(roots: np.ndarray) -> list[str]:
    """Monic factors in p: (p - r) for real roots, (p^2 + 2 zeta w p + w^2) for pairs."""
    out = []
    for r in sorted(roots, key=lambda z: (abs(z), z.imag)):
        if r.imag < -1e-12:
            continue
        if abs(r.imag) <= 1e-12:
            out.append(f"(p {'-' if r.real > 0 else '+'} {abs(r.real):.5g})")
        else:
            out.append(f"(p^2 {'-' if r.real > 0 else '+'} {abs(2 * r.real):.5g}p + {abs(r) ** 2:.5g})")
    return out


def _printed_roots(factors: list[list[float]]) -> np.ndarray:
    return np.concatenate([np.roots(f) for f in factors]) if factors else np.zeros(0)


def _root_rows(name: str, got: np.ndarray, want: np.ndarray, where: str) -> list[Row]:
    """Each printed root beside the nearest computed one (upper half plane for pairs)."""
    rows, pool = [], list(np.asarray(got, complex))
    for w in sorted(np.asarray(want, complex), key=lambda z: abs(z)):
        if w.imag < -1e-12 or not pool:
            continue
        k = int(np.argmin([abs(p - w) for p in pool]))
        g = pool.pop(k)
        if abs(w.imag) > 1e-12:
            rows.append(Row(f"{name} wn", abs(g), "rad/s", abs(w), where))
            rows.append(Row(f"{name} zeta", -g.real / abs(g), "", -w.real / abs(w), where))
            pool = [p for p in pool if abs(p - np.conj(g)) > 1e-9 * max(1.0, abs(g))]
        else:
            rows.append(Row(f"{name} root", g.real, "1/s", w.real, where))
    return rows


def darcy_form(lm, aircraft) -> SeedForm:
    """Darcy & Forbes's K coefficients and a-bar_ij from a ``darcy`` linearization.

    Parameters
    ----------
    lm : flightsim.analysis.linearize.LinearModel
        States (v_p, alpha, theta_w, q), inputs including throttle and elevator.
    aircraft : flightsim.core.aircraft.Aircraft
        For C_m_alphadot, S, cbar, Iyy (K_qalphadot).
    """
    pr = _printed()["darcy"]
    st, ins = list(lm.states), list(lm.inputs)
    iv, ia, ith, iq = (_index(st, s, "darcy") for s in ("v_p", "alpha", "theta_w", "q"))
    jt, je = _index(ins, "throttle", "darcy"), _index(ins, "elevator", "darcy")
    A, B = np.asarray(lm.A, float), np.asarray(lm.B, float)
    tp = lm.trim
    g = float(tp.params.env.g_ft_s2)
    V, qbar = float(tp.flight["V"]), float(tp.output("qbar"))
    cma = float(aircraft.terms.get("Cm", {}).get("alphadot_hat", 0.0))
    iyy = float(np.asarray(aircraft.inertia)[1, 1])
    kqad = qbar * aircraft.S * aircraft.cbar * cma * aircraft.cbar / (2 * V) / iyy
    # the model's lift has C_L_alphadot, which eq I-10 leaves out: its alpha row solves
    # D alpha (1 - K_zalphadot) = (the document's right-hand side), so the row times
    # (1 - K_zalphadot) holds the document's K_z (K_zalphadot = -rho S c C_L_alphadot / (4 m))
    cla = float(aircraft.terms.get("CL", {}).get("alphadot_hat", 0.0))
    kzad = -qbar * aircraft.S * aircraft.cbar * cla / (2 * aircraft.mass * V * V)
    za, zb = A[ia] * (1 - kzad), B[ia] * (1 - kzad)
    K = {
        "K_vv": A[iv, iv] / g, "K_valpha": A[iv, ia] / g, "K_vtheta_w": -A[iv, ith] / g,
        "K_vdeltaT": B[iv, jt] / g,
        "K_zv": za[iv], "K_zalpha": za[ia], "K_ztheta_w": za[ith], "K_zq": za[iq] - 1.0,
        "K_zdeltaT": zb[jt], "K_zdeltae": zb[je],
        "K_qv": A[iq, iv] - kqad * A[ia, iv], "K_qalphadot": kqad,
        "K_qalpha": A[iq, ia] - kqad * A[ia, ia], "K_qq": A[iq, iq] - kqad * A[ia, iq],
        "K_qdeltae": B[iq, je] - kqad * B[ia, je],
    }
    rows = [Row(k, float(v), pr["K"][k]["unit"], pr["K"][k]["printed"], pr["K"][k]["where"])
            for k, v in K.items()]
    rows.insert(0, Row("g", g, "ft/s^2", pr["g"]["printed"], pr["g"]["where"]))
    rows.append(Row("K_zalphadot", kzad, "1", None,
                    "not in eq I-10 (the model's C_L_alphadot; removed from the K_z above)"))
    form = SeedForm("darcy", pr["document"], [("coefficients of eqs I-9..I-12 (App. II-C.4):", rows)])
    form.data["K"] = {k: float(v) for k, v in K.items()}
    # b_ij(D) and f_ij as the document writes them (App. II-D)
    form.text.append("equations I-9..I-12 in D = d/dt (App. II-D form):")
    form.text.append(f"  b11 = {1 / g:.4g} D {-K['K_vv']:+.4g}   b12 = {-K['K_valpha']:.4g}   "
                     f"b13 = {K['K_vtheta_w']:.4g}   f11 = {K['K_vdeltaT']:.4g}")
    form.text.append(f"  b21 = {-K['K_zv']:.4g}   b22 = D {-K['K_zalpha']:+.4g}   "
                     f"b23 = {-K['K_ztheta_w']:.4g}   b24 = {-(1 + K['K_zq']):.4g}   "
                     f"f21 = {K['K_zdeltaT']:.4g}   f22 = {K['K_zdeltae']:.4g}")
    form.text.append(f"  b31 = {-K['K_qv']:.4g}   b32 = {-K['K_qalphadot']:.4g} D "
                     f"{-K['K_qalpha']:+.4g}   b34 = D {-K['K_qq']:+.4g}   f32 = {K['K_qdeltae']:.4g}")
    form.text.append("  b42 = D   b43 = D   b44 = -1")
    # a-bar_ij: outputs v_p, theta_w; inputs throttle, elevator
    plant_printed = tomllib.loads((PLANTS_DIR / "f86_darcy.toml").read_text())["printed"]
    C = np.zeros((2, A.shape[0]))
    C[0, iv], C[1, ith] = 1.0, 1.0
    sys = ct.ss(A, B[:, [jt, je]], C, 0)
    den = np.real(np.poly(A))
    poles = np.roots(den)
    a_rows: list[Row] = []
    a_data = {}
    want_den = _printed_roots(plant_printed["den_common"])
    form.text.append("aircraft matrix a-bar_ij = gain * factors / den (chapter V):")
    form.text.append(f"  den = {' '.join(_factors(poles))}   printed "
                     + " ".join(_factors(want_den)))
    a_rows += _root_rows("den", poles, want_den, "ch. V, a-bar_ij denominator")
    for i, out in enumerate(("v_p", "theta_w")):
        for j, inp in enumerate(("throttle", "elevator")):
            key = f"a{i + 1}{j + 1}"
            sub = ct.ss(sys.A, sys.B[:, [j]], sys.C[[i], :], 0)
            num = np.real(np.poly(A - np.outer(B[:, [jt, je][j]], C[i]))) - den
            num = np.trim_zeros(np.where(np.abs(num) < 1e-12 * np.max(np.abs(num)), 0.0, num), "f")
            zeros = np.asarray(ct.zeros(sub), complex)
            gain = float(num[0])
            p = plant_printed[key]
            want = _printed_roots(p["num"])
            form.text.append(f"  {key} ({out}/{inp}) = {gain:.5g} {' '.join(_factors(zeros))} / den"
                             f"   printed {p['gain']:.5g} {' '.join(_factors(want))}")
            a_rows.append(Row(f"{key} gain", gain, "", p["gain"], "ch. V"))
            a_rows += _root_rows(f"{key} zero", zeros, want, "ch. V")
            a_data[key] = {"num": num.tolist(), "den": den.tolist(), "gain": gain,
                           "zeros": [[float(z.real), float(z.imag)] for z in zeros]}
    form.sections.append(("a-bar_ij against chapter V:", a_rows))
    form.data["a_bar"] = a_data
    return form


# ------------------------------------------------------------------------------ Parashar
def parashar_form(lm, aircraft) -> SeedForm:
    """Parashar's Table 4.1 and section 4.1 A, B from a ``parashar`` linearization."""
    pr = _printed()["parashar"]
    st, ins = list(lm.states), list(lm.inputs)
    ib, ip, ir = (_index(st, s, "parashar") for s in ("beta", "p", "r"))
    ja, jr = _index(ins, "aileron", "parashar"), _index(ins, "rudder", "parashar")
    A, B = np.asarray(lm.A, float), np.asarray(lm.B, float)
    tp = lm.trim
    a1 = float(tp.flight["alpha"])
    c, s = math.cos(a1), math.sin(a1)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    Js = R @ np.asarray(aircraft.inertia, float) @ R.T
    ixx, izz = float(Js[0, 0]), float(Js[2, 2])
    U1, qbar, m = float(tp.flight["V"]), float(tp.output("qbar")), float(aircraft.mass)
    S, b = float(aircraft.S), float(aircraft.b)
    qsb = qbar * S * b
    g_used = A[ib, _index(st, "phi", "parashar")] * U1
    vals = {
        "b": b, "g": g_used, "Ixx": ixx, "Izz": izz, "m": m, "qbar": qbar, "S": S, "U1": U1,
        "altitude": float(tp.flight["altitude"]), "Mach": float(tp.output("mach")),
        "alpha1": math.degrees(a1),
        "Cl_beta": A[ip, ib] * ixx / qsb, "Cn_beta": A[ir, ib] * izz / qsb,
        "Cy_beta": A[ib, ib] * m * U1 / (qbar * S),
        "Cl_deltaA": B[ip, ja] * ixx / qsb, "Cl_deltaR": B[ip, jr] * ixx / qsb,
        "Cn_deltaA": B[ir, ja] * izz / qsb, "Cn_deltaR": B[ir, jr] * izz / qsb,
    }
    t41 = pr["table_4_1"]
    rows = [Row(k, float(v), t41[k]["unit"], t41[k]["printed"], t41[k]["where"])
            for k, v in vals.items()]
    form = SeedForm("parashar", pr["document"],
                    [("Table 4.1 (coefficients read back through eqs 2.47-2.48):", rows)])
    mats = pr["matrices"]
    order = [_index(st, x, "parashar") for x in ("beta", "phi", "p", "r")]
    for name, M, cols in (("A", A[np.ix_(order, order)], ("beta", "phi", "p", "r")),
                          ("B", B[np.ix_(order, [ja, jr])], ("delta_A", "delta_R"))):
        P = np.asarray(mats[name], float)
        mrows = [Row(f"{name}[{i},{j}]", float(M[i, j]), "", float(P[i, j]), mats["where"])
                 for i in range(M.shape[0]) for j in range(M.shape[1]) if M[i, j] or P[i, j]]
        form.sections.append((f"{name} (rows beta, phi, p, r; columns {', '.join(cols)}) against "
                              f"{mats['where']}:", mrows))
    form.data["table_4_1"] = {k: float(v) for k, v in vals.items()}
    return form


#: the aircraft file each form's printed values describe
FORM_AIRCRAFT = {"darcy": "f86", "parashar": "x15"}


def seed_form(form: str, lm, aircraft, name: str | None = None) -> SeedForm:
    """Dispatch on the form's name (``darcy`` or ``parashar``).

    ``name``: the aircraft file's name; the printed values are those of the document's own
    aircraft (``f86`` for darcy, ``x15`` for parashar), so another aircraft is refused.
    """
    if form in FORM_AIRCRAFT and name is not None and name != FORM_AIRCRAFT[form]:
        raise SeedFormError(f"--form {form}: its printed values are the {FORM_AIRCRAFT[form]}'s "
                            f"(the document's aircraft), not {name}'s")
    if form == "darcy":
        return darcy_form(lm, aircraft)
    if form == "parashar":
        return parashar_form(lm, aircraft)
    raise SeedFormError(f"--form {form!r}: expected one of {', '.join(FORMS)}")
