"""Scenario ``jsbsim-737-bank-sideslip``: bank and sideslip decoupling of JSBSim's stock 737 at cruise.

Run it: ``flightsim fly jsbsim-737-bank-sideslip`` or ``python scenarios/jsbsim_737_bank_sideslip.py``
(``--quick``, ``--samples N``, ``--png DIR``, ``--rrd PATH``).

JSBSim's stock 737 as shipped (``jsbsim:737``; its network input and output directives
dropped) at its own cruise condition (``737/cruise_init.xml``: 750 ft/s at 30,000 ft,
Mach 0.75), trimmed level with both engines running. The pair is the bank angle and
the sideslip through aileron and rudder, with the stock yaw damper in the loop; the
elevator and throttles stay at trim. Gilbert's law is designed from the 737's own
linearization (see :mod:`flightsim.scenarios._jsbsim_lateral`). Roots: phi -0.8, -1.6 rad/s;
beta -0.8 +- 1.2j rad/s (open loop: Dutch roll -0.69 +- 1.94j, roll -1.17, spiral -0.06 1/s).
"""

from __future__ import annotations

import sys

from flightsim.scenarios._jsbsim_lateral import JSBSimLateralDecoupling


class JSBSim737BankSideslip(JSBSimLateralDecoupling):
    """phi / beta decoupling of JSBSim's stock 737 at cruise."""

    name = "jsbsim-737-bank-sideslip"
    title = "JSBSim 737 bank / sideslip decoupling: Gilbert's law from the stock 737's own linearization"
    aircraft = ("JSBSim's stock 737 (jsbsim:737, as shipped) at 750 ft/s, 30,000 ft, level, both engines "
                "running, stock yaw damper on")
    stock = "737"
    condition = {"speed_ft_s": 750.0, "altitude_ft": 30000.0}
    roots = {"phi": (-0.8, -1.6), "beta": (-0.8 + 1.2j, -0.8 - 1.2j)}
    interaction_limit = 0.02
    verifies = (
        "That a decoupling law designed from a JSBSim model's own linearization decouples that model.\n"
        "The stock 737 is trimmed by FGTrim and polished to 1e-10, linearized by central differences "
        "through JSBSim's property tree (checked against FGLinearization to 1e-4), and given "
        "Gilbert/Falb-Wolovich state feedback on (beta, phi, p, r) in stability axes; roots phi -0.8, "
        "-1.6, beta -0.8 +- 1.2j, unit steady-state gains; flown at 200 Hz on JSBSim (commands one "
        "1/400 s frame late).\n"
        "Pass, for 1 deg bank and sideslip steps flown 40 s: trim residual <= 1e-10, linearization "
        "within 1e-4 of FGLinearization, sampled closed loop stable, both flights complete, peak "
        "off-axis response <= 2 % of the step, commanded channel within 2 % RMS (of the step) of the "
        "linear prediction, settled within 2 %. Reported: the pass probability of a dispersed JSBSim "
        "campaign (delay up to 10 ms, initial offsets, constant wind, fuel +- 3,000 lb sd).")


SCENARIO = JSBSim737BankSideslip()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
