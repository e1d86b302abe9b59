"""Scenario ``jsbsim-x15-lateral-decoupling``: Gilbert's law, designed from JSBSim's stock X15, flown on it.

Run it: ``flightsim fly jsbsim-x15-lateral-decoupling`` or
``python scenarios/jsbsim_x15_lateral_decoupling.py`` (``--quick``, ``--samples N``,
``--png DIR``, ``--rrd PATH``).

JSBSim's stock X15 (with the trimmed-stabilizer and thrust edits of
:func:`flightsim.jsbsim.stock_x15.write_stock_x15`, without which it cannot trim there) at
Parashar's speed and dynamic pressure: 6,000 ft/s, 200 psf, level, Mach 5.84, where it
trims at its own alpha of 15.5 deg (ours trims at 20). The law flightsim's X-15
scenario designs at its own condition rolls this aircraft 122 deg in 30 s on a 1 deg
beta step; this one is designed from the stock aircraft's own linearization (see
:mod:`flightsim.scenarios._jsbsim_lateral` for the steps). Roots: phi -1, -2 rad/s;
beta -1 +- 2j rad/s (the open-loop Dutch roll is -0.82 +- 2.2j, the spiral +0.009 1/s).
The stock FCS keeps its roll, yaw and pitch dampers; the elevator and throttle stay at trim.
"""

from __future__ import annotations

import sys

from flightsim.scenarios._jsbsim_lateral import JSBSimLateralDecoupling


class JSBSimX15LateralDecoupling(JSBSimLateralDecoupling):
    """phi / beta decoupling of JSBSim's stock X15 near Mach 6."""

    name = "jsbsim-x15-lateral-decoupling"
    title = "JSBSim X15 lateral decoupling: Gilbert's law from the stock X15's own linearization, on JSBSim"
    aircraft = ("JSBSim's stock X15 (jsbsim:X15; trimmed-stabilizer and thrust edits) at 6,000 ft/s, "
                "qbar 200 psf, level, its own trim alpha (15.5 deg)")
    stock = "X15"
    condition = {"speed_ft_s": 6000.0, "qbar_psf": 200.0, "alpha_guess_deg": 15.0}
    roots = {"phi": (-1.0, -2.0), "beta": (-1.0 + 2.0j, -1.0 - 2.0j)}
    interaction_limit = 0.02
    verifies = (
        "That a decoupling law designed from a JSBSim model's own linearization decouples that model.\n"
        "The stock X15 is trimmed by FGTrim and polished to 1e-10, linearized by central differences "
        "through JSBSim's property tree (checked against FGLinearization to 1e-4), and given "
        "Gilbert/Falb-Wolovich state feedback on (beta, phi, p, r) in stability axes with the controls' "
        "side force left out of the design model; roots phi -1, -2, beta -1 +- 2j, unit steady-state "
        "gains; flown at 200 Hz on JSBSim (commands one 1/400 s frame late).\n"
        "Pass, for 1 deg phi and beta steps flown 40 s: trim residual <= 1e-10, linearization within "
        "1e-4 of FGLinearization, sampled closed loop stable, both flights complete, peak off-axis "
        "response <= 2 % of the step, commanded channel within 2 % RMS (of the step) of the linear "
        "prediction, settled within 2 %. Reported: the pass probability of a dispersed JSBSim campaign "
        "(delay up to 10 ms, initial offsets, constant wind; no mass: the model carries 6 lb of fuel).")


SCENARIO = JSBSimX15LateralDecoupling()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
