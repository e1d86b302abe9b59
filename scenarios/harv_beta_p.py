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

The spiral is judged, not only reported: its time to double amplitude,
ln 2 / sigma of the rightmost real root of the closed loop on the flown plant
(actuators and bank angle in), must be at least ``SPIRAL_T2_MIN_S``. MIL-F-8785C
(5 November 1980), 3.3.1.3 "Spiral stability", Table VIII, gives the minimum time to
double amplitude of the spiral for Level 1 as 12 s for Class IV (high-performance
aircraft such as the F/A-18) in Flight Phase Category A, and 20 s in Categories B
and C (and for Classes II and III); the scenario holds the HARV to the stricter 20 s.
A stable or neutral spiral passes (it never doubles).
"""

from __future__ import annotations

import math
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
#: least time to double amplitude of the spiral, s: MIL-F-8785C 3.3.1.3 Table VIII, Level 1
#: (20 s: Class IV Categories B and C, Classes II and III; Class IV Category A allows 12 s)
SPIRAL_T2_MIN_S = 20.0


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
        "the prediction's; the slow spiral the full lateral model keeps (closed loop on the flown "
        "plant) doubles in no less than 20 s (MIL-F-8785C 3.3.1.3 Table VIII, Level 1).")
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
    #: the spiral is divergent, not neutral: the sampled check is reported, not judged; its
    #: time to double is judged instead (run)
    judge_sampled_loop = False

    def run(self, options):
        """The sequential scenario's flights and metrics, and the spiral judged on its time to
        double against MIL-F-8785C's Level 1 (``SPIRAL_T2_MIN_S``)."""
        res = super().run(options)
        sigma = res.metric("flown_plant.rightmost_root").value
        t2 = math.log(2.0) / sigma if sigma > 1e-9 else math.inf
        res.add("spiral.time_to_double", t2, SPIRAL_T2_MIN_S, kind="min", unit="s",
                description=f"ln 2 / {sigma:.3g} 1/s, the rightmost root of the closed loop on the flown "
                            "plant (inf: it does not diverge); MIL-F-8785C 3.3.1.3 Table VIII Level 1")
        return res


SCENARIO = HarvBetaP()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
