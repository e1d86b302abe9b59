"""Pseudo-controls: a static distribution of the effectors, ``u = K v`` (Hess's K, seed 001).

A design on the pseudo-controls ``v`` sees the plant ``P_E = P K``: :class:`PseudoControl` holds
K and applies it, :func:`parse_pseudo_control` reads it from a file, a table or a short spec.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.coupling import CouplingError, as_statespace

from .. import validation as V


class PseudoControlError(CouplingError):
    """A pseudo-control matrix K that is malformed or does not fit the plant."""


@dataclass
class PseudoControl:
    """A static control distribution ``u = K v`` (Hess's K, ``P_E = P K``).

    Attributes
    ----------
    K : numpy.ndarray
        Effectors x pseudo-controls.
    names : list of str
        Pseudo-control names (the columns of K).
    """

    K: np.ndarray
    names: list[str]

    def __post_init__(self) -> None:
        self.K = np.atleast_2d(np.asarray(self.K, dtype=float))
        if self.K.ndim != 2 or not np.all(np.isfinite(self.K)):
            raise PseudoControlError(f"K must be a finite 2-D matrix, got {self.K!r}")
        if len(self.names) != self.K.shape[1] or len(set(self.names)) != len(self.names):
            raise PseudoControlError(
                f"K has {self.K.shape[1]} columns but {len(self.names)} distinct names were given"
            )

    def apply(self, sys: Any) -> ct.StateSpace:
        """``P_E = P K`` as a state space with the pseudo-controls as inputs."""
        g = as_statespace(sys)
        if self.K.shape[0] != g.ninputs:
            raise PseudoControlError(
                f"K has {self.K.shape[0]} rows, expected one per plant input ({g.ninputs}: "
                f"{list(g.input_labels)})"
            )
        return ct.ss(g.A, np.asarray(g.B) @ self.K, g.C, np.asarray(g.D) @ self.K,
                     states=list(g.state_labels), inputs=self.names,
                     outputs=list(g.output_labels))

    def to_dict(self) -> dict:
        """Plain data."""
        return {"K": self.K.tolist(), "names": list(self.names)}


def parse_pseudo_control(spec: str | Path | dict, n_effectors: int | None = None) -> PseudoControl:
    """Read a pseudo-control matrix.

    Parameters
    ----------
    spec : str, Path or dict
        A TOML/JSON file holding ``K`` (rows) and optional ``names``, either at the
        top level or in a ``[pseudo_control]`` table (so a plant file that carries
        its K can be given); or an inline matrix, rows separated by ``;`` and
        entries by ``,`` or spaces (``"0,0.6; 0,1; 1,0; 0,0.6; 0.6,0"``); or the
        parsed table itself.
    n_effectors : int, optional
        Expected number of rows.

    Returns
    -------
    PseudoControl
        Pseudo-controls named ``v1..vm`` unless the file names them.
    """
    if isinstance(spec, dict):
        data, where = spec, "<dict>"
    elif Path(spec).suffix.lower() in (".toml", ".json") or Path(spec).is_file():
        p = Path(spec)
        if not p.is_file():
            raise PseudoControlError(f"{p}: no such pseudo-control file")
        is_json = p.suffix.lower() == ".json"
        text = V.read_text(p, PseudoControlError, "JSON" if is_json else "TOML")
        data = (V.parse_json if is_json else V.parse_toml)(text, str(p), PseudoControlError)
        if not isinstance(data, dict):
            raise PseudoControlError(f"{p}: expected a table/object at the top level")
        where = str(p)
    else:
        try:
            rows = [[float(x) for x in r.replace(",", " ").split()]
                    for r in str(spec).split(";") if r.strip()]
        except ValueError:
            raise PseudoControlError(
                f"pseudo-control '{spec}' is neither a file nor a matrix like '0,0.6; 0,1'"
            ) from None
        data, where = {"K": rows}, "inline matrix"
    if "K" not in data and isinstance(data.get("pseudo_control"), dict):
        data = data["pseudo_control"]
    if "K" not in data:
        raise PseudoControlError(f"{where}: no key 'K' (nor a [pseudo_control] table with one)")
    K = V.number_array(data["K"], where, "K", PseudoControlError, 2)
    if K.ndim != 2 or K.size == 0:
        raise PseudoControlError(f"{where}: 'K' must be a non-empty matrix, got shape {K.shape}")
    if n_effectors is not None and K.shape[0] != n_effectors:
        raise PseudoControlError(
            f"{where}: K has {K.shape[0]} rows, expected {n_effectors} (one per effector)")
    names = data.get("names") or [f"v{k + 1}" for k in range(K.shape[1])]
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        raise PseudoControlError(f"{where}: 'names' must be a list of strings")
    return PseudoControl(K, list(names))
