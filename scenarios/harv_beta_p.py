"""Scenario ``harv-beta-p``: Hess's five-effector sideslip / roll-rate design flies the nonlinear HARV.

Run it: ``flightsim fly harv-beta-p`` or ``python scenarios/harv_beta_p.py``.

What is flown
-------------
Hess's HARV notes (seed 001) make the five lateral effectors of the F/A-18
HARV (differential tail, aileron, rudder, roll and yaw thrust vectoring) a
square plant through the pseudo-control matrix K (u = K v; the first of the
two printed K, ERRATA) and close two loops on the Dutch-roll approximation
(beta, p, r) at Mach 0.5 / 20,000 ft: beta with v1 first, 223.9 (s + 1.5)
(s + 2) / (s (s + 50)), then p with v2, 0.254 (s + 1) / s (ERRATA: the
labels of the two compensators are swapped in the notes). The aircraft
(aircraft/harv.toml, lateral derivatives identified from Hess's A and B) is
trimmed at the reference and linearized in body axes as Hess's model is
written; the loops are closed on that linearization. The controller flies
the nonlinear aircraft, with its actuators' lags and limits, against the
linear prediction of the plant with the actuators and the bank angle.

The Dutch-roll approximation has no bank angle, hence no spiral mode; the
flown aircraft has both. Closed by Hess's loops, the full lateral model
keeps a slowly divergent spiral (reported: its root and doubling time); over
the 20 s flight it is invisible, and a pilot's bank loop is what holds it in
practice. The sideslip loop's high gain (223.9 with a lead: about 220 deg of
pseudo-control per deg of sideslip error at high frequency) drives the
rudder and yaw vectoring into their rate limits for sideslip commands, so
the command here is the roll-rate doublet of Hess's figure.
"""

from __future__ import annotations

import sys

import control as ct
import numpy as np
from flightsim.autopilots.pseudo_controls import PseudoControl
from flightsim.scenarios._common import angle
from flightsim.scenarios._sequential import SequentialScenario, roll_rate

#: the pseudo-control distribution (rows: differential tail, aileron, rudder, roll TV, yaw TV)
K = PseudoControl(K=np.array([[0.0, 0.6], [0.0, 1.0], [1.0, 0.0], [0.0, 0.6], [0.6, 0.0]]),
                  names=["v1", "v2"])
#: ERRATA: the first closes the beta loop, the second the p loop
G_BETA = ct.tf(223.9 * np.polymul([1, 1.5], [1, 2]), [1, 50, 0])
G_P = ct.tf([0.254, 0.254], [1, 0])


class HarvBetaP(SequentialScenario):
    """Roll-rate doublet of the nonlinear HARV under Hess's pseudo-control design."""

    name = "harv-beta-p"
    title = "HARV sideslip / roll rate: five effectors, Hess's pseudo-controls, beta loop first"
    aircraft = ("F/A-18 HARV (aircraft/harv.toml) at Mach 0.5 / 20,000 ft, level, alpha 5.2 deg; "
                "lateral derivatives of five effectors identified from Hess's A and B; actuators per "
                "the file")
    verifies = (
        "That Hess's HARV design (pseudo-control matrix K, then sequential loop closure on the "
        "Dutch-roll approximation without actuators) flies the nonlinear aircraft as its linear "
        "prediction says. Loops on the body-axis linearization (beta, p, r): beta <- v1 with "
        "223.9(s+1.5)(s+2)/(s(s+50)), then p <- v2 with 0.254(s+1)/s; controller at 200 Hz (Tustin). "
        "A 1 deg/s roll-rate doublet and a 10 deg/s one.\n"
        "Pass: the design's closed loop stable; the 1 deg/s flight completed, p within 2 % RMS of the "
        "linear prediction (actuators and bank angle in) and the off-axis beta peak within 10 % of "
        "the prediction's. Reported: the slowly divergent spiral the full lateral model keeps.")
    aircraft_file = "harv"
    design_states = ("beta", "p", "r")
    axes = "body"
    effectors = ("differential_tail", "aileron", "rudder", "roll_tv", "yaw_tv")
    outputs = ("beta", "p")
    loops = (("beta", "v1", G_BETA), ("p", "v2", G_P))
    pseudo_control = K
    channel_units = {"beta": "rad", "p": "rad/s"}
    display = (angle("beta", "β"), roll_rate())
    extra_states = ("phi",)
    #: the spiral is divergent, not neutral: the sampled check is reported, not judged
    judge_sampled_loop = False


SCENARIO = HarvBetaP()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
