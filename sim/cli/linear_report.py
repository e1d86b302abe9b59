"""The text form of a linear model on the terminal: its matrices and its modes (``trim``'s and
``linearize``'s, for our aircraft and for JSBSim's)."""

from __future__ import annotations

import numpy as np


def print_linear_model(lm, title: str) -> None:
    """Print ``lm``'s named signals and A, B, C, D under ``title``."""
    with np.printoptions(precision=6, suppress=False, linewidth=160):
        print(title)
        print(f"  states  {lm.states}")
        print(f"  inputs  {lm.inputs}")
        print(f"  outputs {lm.outputs}")
        for name in ("A", "B", "C", "D"):
            print(f"{name} =\n{getattr(lm, name)}")


def print_modes(lm) -> None:
    """Print ``lm``'s modes: eigenvalue, natural frequency, damping and period or time constant."""
    print("modes:")
    for m in lm.modes():
        extra = (f"period {m.period_s:.4g} s (2pi/wn {m.natural_period_s:.4g} s)" if m.oscillatory
                 else (f"time constant {m.time_constant_s:.4g} s" if m.time_constant_s else ""))
        print(f"  {m.name:22s} {m.eigenvalue.real:+.5g} {m.eigenvalue.imag:+.5g}j  wn {m.wn:.4g} "
              f"rad/s  zeta {m.zeta:.4g}  {extra}")
