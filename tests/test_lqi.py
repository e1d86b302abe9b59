"""The LQI baseline law: integral action gives unit steady-state gain on each tracked output
(a state or a combination) and none across; names and bad weights are checked."""

from __future__ import annotations

from types import SimpleNamespace

import control as ct
import numpy as np
import pytest
from flightsim.autopilots.lqi import lqi_law


def _plant():
    """Two lightly damped, coupled second-order axes (states a, b, c, d; inputs u1, u2)."""
    A = np.array([[0, 1, 0, 0], [-2.0, -0.3, 0.5, 0], [0, 0, 0, 1], [0.4, 0, -3.0, -0.2]])
    B = np.array([[0, 0], [1.0, 0.2], [0, 0], [-0.3, 1.0]])
    return SimpleNamespace(A=A, B=B, states=["a", "b", "c", "d"], inputs=["u1", "u2"])


def _closed_loop(model, law, k):
    plant = ct.ss(model.A, model.B, np.eye(4), 0, inputs=model.inputs, outputs=law.input_labels[k:])
    return ct.interconnect([plant, law], inputs=law.input_labels[:k], outputs=law.input_labels[k:])


def test_each_tracked_state_follows_its_command_alone():
    model = _plant()
    law = lqi_law(model, ["a", "c"], [1, 1, 1, 1], [5, 5])
    assert law.input_labels == ["a_cmd", "c_cmd", "a", "b", "c", "d"]
    assert law.output_labels == ["u1", "u2"] and law.state_labels == ["i_a", "i_c"]
    cl = _closed_loop(model, law, 2)
    assert np.all(np.real(cl.poles()) < 0)
    dc = ct.dcgain(cl)  # rows a, b, c, d; columns a_cmd, c_cmd
    np.testing.assert_allclose(dc[[0, 2], :], np.eye(2), atol=1e-9)


def test_a_combination_is_tracked_and_measurements_can_be_renamed():
    model = _plant()
    law = lqi_law(model, {"s": {"a": 1.0, "c": -1.0}, "c": {"c": 1.0}}, [1, 1, 1, 1], [3, 3], [2, 1],
                  measured=["m_a", "m_b", "m_c", "m_d"], name="combo")
    assert law.input_labels == ["s_cmd", "c_cmd", "m_a", "m_b", "m_c", "m_d"] and law.name == "combo"
    dc = ct.dcgain(_closed_loop(model, law, 2))
    np.testing.assert_allclose(dc[0] - dc[2], [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(dc[2], [0.0, 1.0], atol=1e-9)


def test_bad_weights_and_names_are_refused():
    model = _plant()
    with pytest.raises(ValueError, match="expected 4 state weights, 2 integral weights and 2 input"):
        lqi_law(model, ["a", "c"], [1, 1, 1], [1, 1])
    with pytest.raises(ValueError, match="tracked state 'z' is not one of"):
        lqi_law(model, ["a", "z"], [1, 1, 1, 1], [1, 1])
    with pytest.raises(ValueError, match="measured: expected 4 names"):
        lqi_law(model, ["a"], [1, 1, 1, 1], [1], measured=["x"])
