"""Shared fixtures: small aircraft built from plain data for physics tests."""

from __future__ import annotations

import copy
import signal

import pytest

# The interruption tests send SIGINT as a terminal's Ctrl-C does. A process started in the
# background by a non-interactive shell (as a CI runner may start the suite) inherits SIGINT
# *ignored*, and an ignored signal stays ignored across exec, so the flightsim processes the tests
# start would never see it. A terminal's foreground process never has it ignored: give this
# process Python's own handler, which its children inherit as the default action.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

try:  # every hypothesis test is derandomized: the same examples on every run (a failure reproduces)
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("ci", derandomize=True, database=None)
    _hypothesis_settings.load_profile("ci")
except ImportError:  # pragma: no cover - hypothesis is a test dependency
    pass


@pytest.fixture(scope="module")
def case(request):
    """The campaign case of the test module's scenario (its ``NAME``), designed once per module."""
    from flightsim.scenario.discovery import get  # lazy: only the campaign tests design a scenario

    return get(request.module.NAME).campaign_case()


@pytest.fixture(scope="module")
def prep(case):
    """``case`` resolved for flying (:func:`flightsim.campaign.sample.prepare`)."""
    from flightsim.campaign import sample  # lazy: as ``case``

    return sample.prepare(case)


def Q(value, unit="1", source="test fixture"):
    """A quantity table as an aircraft file writes it."""
    return {"value": value, "unit": unit, "source": source}


BASE = {
    "format": "flightsim-aircraft-1",
    "name": "testbody",
    "description": "a generic rigid body for physics tests",
    "mass": {
        "mass": Q(100.0, "slug"),
        "Ixx": Q(1000.0, "slug*ft^2"),
        "Iyy": Q(3000.0, "slug*ft^2"),
        "Izz": Q(3500.0, "slug*ft^2"),
        "Ixz": Q(150.0, "slug*ft^2"),
        "cg": Q([0.0, 0.0, 0.0], "ft"),
    },
    "geometry": {"S": Q(200.0, "ft^2"), "b": Q(30.0, "ft"), "cbar": Q(8.0, "ft")},
    "controls": {
        "elevator": {"kind": "surface", "min": Q(-25.0, "deg"), "max": Q(25.0, "deg")},
    },
    "aero": {"axes": "stability"},
}


def body_dict(**over):
    """A deep copy of the generic body with top-level tables replaced by ``over``."""
    d = copy.deepcopy(BASE)
    d.update(over)
    return d


@pytest.fixture
def testbody():
    from flightsim.core.model import aircraft_from_dict

    return aircraft_from_dict(body_dict(), path="testbody.toml")


def free_port() -> int:
    """A TCP port nothing listens on (now)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def rerun_server(tmp_path):
    """A Rerun server (the viewer's, headless) that saves what it receives: ``(url, saved_path)``."""
    import signal
    import subprocess
    import time

    from flightsim.recording.targets import viewer_listening
    from flightsim.scenario.join import rerun_command

    cmd = rerun_command()
    assert cmd, "the rerun executable ships with rerun-sdk"
    port = free_port()
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    saved = tmp_path / "received.rrd"
    srv = subprocess.Popen([*cmd, "--port", str(port), "--save", str(saved)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 20.0
        while not viewer_listening(url, 0.2):
            assert time.monotonic() < deadline and srv.poll() is None, "the Rerun server did not start"
            time.sleep(0.1)
        yield url, saved
    finally:
        srv.send_signal(signal.SIGINT)
        try:
            srv.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            srv.kill()
