"""PNG plots of multivariable linear systems (step-response and magnitude matrices).

matplotlib is imported lazily with the Agg backend so that nothing here needs a screen.
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np


def pyplot():
    """matplotlib's pyplot on the Agg backend (no screen needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at 110 dpi (creating its folder) and close it; returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    pyplot().close(fig)
    return out


def step_response_matrix_png(
    sys: ct.LTI,
    path: str | Path,
    title: str | None = None,
    t_final: float | None = None,
    overlay: ct.LTI | None = None,
    overlay_label: str = "reference",
) -> Path:
    """Write the matrix of step responses y_i / u_j of ``sys`` as a PNG.

    Parameters
    ----------
    sys : control.LTI
        A system with named inputs and outputs.
    path : str or Path
        The PNG to write.
    title : str, optional
        Figure title.
    t_final : float, optional
        Length of the responses in seconds (python-control's choice if omitted).
    overlay : control.LTI, optional
        A second system with the same signals, drawn dashed.
    overlay_label : str
        Legend label of the overlay.

    Returns
    -------
    Path
        The written file.
    """
    plt = pyplot()
    resp = ct.step_response(sys, T=t_final)
    t = resp.time
    y = np.atleast_3d(resp.outputs) if resp.outputs.ndim == 3 else resp.outputs.reshape(
        sys.noutputs, sys.ninputs, -1
    )
    ref = None
    if overlay is not None:
        r2 = ct.step_response(overlay, T=t)
        ref = r2.outputs.reshape(overlay.noutputs, overlay.ninputs, -1)
    p, m = sys.noutputs, sys.ninputs
    fig, axes = plt.subplots(p, m, figsize=(3.2 * m + 1, 2.4 * p + 1), squeeze=False, sharex=True)
    for i in range(p):
        for j in range(m):
            ax = axes[i][j]
            ax.plot(t, y[i, j], "C0-", label="design")
            if ref is not None:
                ax.plot(t, ref[i, j], "C1--", label=overlay_label)
            ax.set_title(f"{sys.output_labels[i]} / {sys.input_labels[j]}", fontsize=9)
            ax.grid(True, alpha=0.3)
            if i == p - 1:
                ax.set_xlabel("t [s]")
    if ref is not None:
        axes[0][0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


#: off-diagonal terms below this many dB under the diagonal peak are not drawn
OFF_DIAGONAL_FLOOR_DB = -120.0


def magnitude_matrix_png(
    sys: ct.LTI,
    path: str | Path,
    title: str | None = None,
    omega: np.ndarray | None = None,
    floor_db: float | None = OFF_DIAGONAL_FLOOR_DB,
) -> Path:
    """Write the magnitude |y_i / u_j (jw)| in dB of every element of ``sys`` as a PNG.

    Diagonal terms (solid) and off-diagonal terms (dashed) are on separate panels when
    ``sys`` is square. Off-diagonal values more than ``-floor_db`` dB below the diagonal's
    peak are not drawn (a decoupled design's off-diagonal terms are numerical noise there,
    -270 to -400 dB, and would crush the scale); the panel says so, and names a term that
    lies wholly under the floor.

    Parameters
    ----------
    sys : control.LTI
        A system with named inputs and outputs.
    path : str or Path
        The PNG to write.
    title : str, optional
        Figure title.
    omega : numpy.ndarray, optional
        Frequencies in rad/s (default 1e-3 to 1e2, log spaced).
    floor_db : float or None
        Relative floor in dB (default -120); None draws everything on one panel.

    Returns
    -------
    Path
        The written file.
    """
    plt = pyplot()
    if omega is None:
        omega = np.logspace(-3, 2, 400)
    resp = sys.frequency_response(omega)
    mag = np.abs(resp.complex).reshape(sys.noutputs, sys.ninputs, -1)
    with np.errstate(divide="ignore"):
        db = 20 * np.log10(mag)
    square = sys.noutputs == sys.ninputs and sys.noutputs > 1
    name = [[f"{sys.output_labels[i]}/{sys.input_labels[j]}" for j in range(sys.ninputs)]
            for i in range(sys.noutputs)]
    if floor_db is None or not square:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                ax.semilogx(omega, db[i, j], "-" if i == j else "--", label=name[i][j])
        ax.set_xlabel("frequency [rad/s]")
        ax.set_ylabel("magnitude [dB]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        if title:
            ax.set_title(title)
        fig.tight_layout()
        return save_figure(fig, path)
    n = sys.noutputs
    diag = np.array([db[i, i] for i in range(n)])
    finite = diag[np.isfinite(diag)]
    ref = float(finite.max()) if finite.size else 0.0
    floor = ref + floor_db
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for i in range(n):
        ax1.semilogx(omega, db[i, i], "-", label=name[i][i])
    ax1.set_ylabel("magnitude [dB]")
    ax1.set_title("diagonal terms", fontsize=10)
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    hidden = []
    drawn = 0
    lowest = np.inf
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            v = np.where(db[i, j] >= floor, db[i, j], np.nan)
            if np.all(np.isnan(v)):
                peak = np.nanmax(np.where(np.isfinite(db[i, j]), db[i, j], np.nan)) \
                    if np.any(np.isfinite(db[i, j])) else -np.inf
                hidden.append(f"{name[i][j]} (peak {peak:.0f} dB)" if np.isfinite(peak)
                              else f"{name[i][j]} (exactly 0)")
                continue
            ax2.semilogx(omega, v, "--", label=name[i][j])
            drawn += 1
            lowest = min(lowest, float(np.nanmin(v)))
    if drawn == 0 or lowest < floor + 20.0:
        ax2.axhline(floor, color="0.5", lw=0.8, ls=":",
                    label=f"floor {floor_db:g} dB re diagonal peak ({floor:.0f} dB)")
        ax2.set_ylim(bottom=floor - 10.0)
    if drawn == 0:
        ax2.set_ylim(floor - 10.0, ref + 10.0)
    ax2.set_title(f"off-diagonal terms, drawn only above {floor_db:g} dB re the diagonal peak",
                  fontsize=10)
    if hidden:
        ax2.text(0.02, 0.5, "below the floor at every frequency:\n" + "\n".join(hidden),
                 transform=ax2.transAxes, fontsize=8, va="center",
                 bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"})
    ax2.set_xlabel("frequency [rad/s]")
    ax2.set_ylabel("magnitude [dB]")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def sigma_png(sv: dict, path: str | Path, title: str | None = None) -> Path:
    """Write the singular values of S and T over frequency (dB) as a PNG.

    Parameters
    ----------
    sv : dict
        ``omega``, ``S`` and ``T`` (N x n, largest first), as
        :func:`flightsim.autopilots.loop_frequency.sensitivity_sigma` returns.
    path : str or Path
    title : str, optional

    Returns
    -------
    Path
    """
    plt = pyplot()
    w = sv["omega"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    with np.errstate(divide="ignore"):
        for key, color, what in (("S", "C0", "sensitivity S"),
                                 ("T", "C3", "complementary sensitivity T")):
            m = 20 * np.log10(np.maximum(sv[key], 1e-300))
            kpk = int(np.argmax(sv[key][:, 0]))
            for k in range(m.shape[1]):
                ax.semilogx(w, m[:, k], color=color, lw=1.6 if k == 0 else 0.9,
                            ls="-" if k == 0 else "--",
                            label=(f"{what}: max sigma, peak {m[kpk, 0]:.2f} dB at "
                                   f"{w[kpk]:.3g} rad/s") if k == 0 else
                            (f"{what}: other sigma" if k == 1 else None))
            ax.plot(w[kpk], m[kpk, 0], "o", color=color, ms=5)
    lo = min(-60.0, float(np.nanmin(20 * np.log10(np.maximum(sv["S"][:, 0], 1e-300)))) - 5)
    ax.set_ylim(max(lo, -120.0), None)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("singular value [dB]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
