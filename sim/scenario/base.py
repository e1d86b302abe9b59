"""Scenarios: a flight that verifies something, with its metrics, limits and verdict.

A scenario is aircraft + condition + design + commands + pass criteria, in one module of the
:mod:`flightsim.scenarios` package (``flightsim fly <name-with-dashes>`` runs it). This module
holds the base class and its contract, the run options of a flight (and their command line),
and progress on a terminal; results, discovery and reports have their own modules.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from flightsim.output_checks import check_output, check_outputs, output_folder
from flightsim.recording.recorder import add_recording_arguments, default_recording_path
from flightsim.scenario.plant import add_plant_option, select_plant
from flightsim.scenario.results import ScenarioError, ScenarioResult

#: the most samples per second a scenario's recording keeps of a flight (the log itself is
#: not changed; a 200 s flight at 200 Hz would be ~30 MB a recording)
RECORDING_MAX_HZ = 50.0


# ------------------------------------------------------------------------------ options, progress
class Progress:
    """Progress of long work on a terminal; silent when not a TTY or when ``CI`` is set true.

    Parameters
    ----------
    enabled : bool, optional
        Default: the stream is a TTY and the environment variable ``CI`` is not
        ``true``/``1``.
    stream : file, optional
        Default ``sys.stderr``.
    """

    def __init__(self, enabled: bool | None = None, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            ci = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")
            enabled = bool(getattr(self.stream, "isatty", lambda: False)()) and not ci
        self.enabled = enabled
        self.total = 0
        self.count = 0
        self._t0 = time.monotonic()
        self._width = 0

    def start(self, total: int, what: str = "") -> None:
        """Begin a count of ``total`` items."""
        self.total, self.count, self._t0 = int(total), 0, time.monotonic()
        self._show(what)

    def step(self, what: str = "") -> None:
        """One item done (``what`` says which comes next or which finished)."""
        self.count += 1
        self._show(what)

    def done(self) -> None:
        """Clear the line."""
        if self.enabled and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    def _show(self, what: str) -> None:
        if not self.enabled:
            return
        el = time.monotonic() - self._t0
        tot = f"/{self.total}" if self.total else ""
        text = f"[{self.count}{tot}] {what} ({el:.0f} s)"
        pad = max(0, self._width - len(text))
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._width = len(text)


@dataclass
class RunOptions:
    """How to run a scenario.

    Attributes
    ----------
    quick : bool
        The short form (for tests and CI): fewer or shorter flights, same criteria
        where they still apply (the scenario says which it drops).
    png_dir : Path or None
        Where to write PNGs (None: none).
    rrd : Path or None
        The recording file (None: none).
    spawn : bool
        Stream the recording to a new Rerun viewer.
    connect : str or None
        Stream it to a running viewer at this address.
    progress : Progress
    extra : dict
        Scenario-specific options (from :meth:`Scenario.add_arguments`).
    plant : str
        What the flights fly: ``"nonlinear"`` (our equations of motion) or ``"jsbsim"``
        (the aircraft exported to JSBSim; :mod:`flightsim.scenario.plant`).
    speed : float or None
        With a viewer (``spawn`` / ``connect``): fly at this multiple of real time
        (``--realtime [SPEED]``); None: as fast as the computer flies.
    autopilot : str or None
        Fly every flight with this plugin instead of the scenario's own design
        (``--autopilot PLUGIN``, see :func:`load_autopilot`).
    """

    quick: bool = False
    png_dir: Path | None = None
    rrd: Path | None = None
    spawn: bool = False
    connect: str | None = None
    progress: Progress = field(default_factory=lambda: Progress(enabled=False))
    extra: dict = field(default_factory=dict)
    plant: str = "nonlinear"
    speed: float | None = None
    autopilot: str | None = None

    @property
    def live(self) -> bool:
        """Whether a viewer watches (the flights stream to it while they fly)."""
        return self.spawn or self.connect is not None

    @property
    def records(self) -> bool:
        """Whether a recording was asked for."""
        return self.rrd is not None or self.spawn or self.connect is not None


# ------------------------------------------------------------------------------ the base class
class Scenario:
    """Base class of scenarios.

    To write a scenario:

    1. Create ``scenarios/<name_with_underscores>.py`` with a subclass of
       :class:`Scenario` and a module attribute ``SCENARIO`` holding an instance.
       Its :attr:`name` is the module name with dashes (``flightsim fly <name>``).
    2. Set the class attributes that make its header: :attr:`title`,
       :attr:`aircraft`, :attr:`earth`, :attr:`atmosphere` and :attr:`verifies`
       (what the flight shows and what decides pass or fail).
    3. Implement :meth:`run` ``(options) -> ScenarioResult``: trim, linearize,
       design, fly (``flightsim.closedloop.flight.fly``), measure (``flightsim.closedloop.metrics``)
       and add a :class:`Metric` per number, with a limit for those that decide
       the verdict. Honour ``options.quick`` (a short form for tests and CI),
       write PNGs to ``options.png_dir`` when given, show long work through
       ``options.progress``, and put each flight worth watching in the recording
       with ``result.record_flight(label, flight, channels)`` as soon as it is
       flown (it is written while the run goes on; flights only listed in
       ``result.record`` are written when the run ends).
    4. Optional: :meth:`add_arguments` for scenario options (read them from
       ``options.extra``) and :meth:`check` to refuse bad ones before anything flies.
    5. End the module with ``if __name__ == "__main__": sys.exit(SCENARIO.main())``
       so that it runs as a script with the same options as ``flightsim fly``.
    """

    name: str = ""
    title: str = ""
    aircraft: str = ""
    earth: str = "flat, non-rotating Earth, constant gravity"
    atmosphere: str = "US 1976 standard atmosphere, no wind"
    verifies: str = ""

    def header(self) -> str:
        """What the flight verifies, with which aircraft, earth and atmosphere."""
        return (f"{self.verifies.strip()}\n\n"
                f"aircraft: {self.aircraft}\nearth: {self.earth}\natmosphere: {self.atmosphere}")

    def new_result(self) -> ScenarioResult:
        """An empty result with this scenario's name, title and header (and, in a run that
        records, the run's recording: :meth:`ScenarioResult.record_flight`)."""
        return ScenarioResult(name=self.name, title=self.title or self.name, header=self.header(),
                              recorder=self._recording)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Scenario-specific options (none by default)."""

    def check(self, options: RunOptions) -> None:
        """Refuse bad scenario options before anything flies (raise :class:`ScenarioError`)."""

    def run(self, options: RunOptions) -> ScenarioResult:
        """Fly, measure and judge (see the class contract, 3)."""
        raise NotImplementedError(f"{type(self).__name__} must implement run(options)")

    _runner = None
    _recording = None
    _autopilot = None

    def fly(self, *args, **kwargs):
        """Fly one flight on the plant the run's options chose
        (:func:`flightsim.scenario.plant.select_plant`).

        Takes the arguments of :func:`flightsim.closedloop.flight.fly`; outside :meth:`execute` it is
        that function.
        """
        if self._runner is None:
            # lazy: numba and python-control; the recording process imports this module
            from flightsim.closedloop.flight import fly

            return fly(*args, **kwargs)
        return self._runner(*args, **kwargs)

    def execute(self, options: RunOptions) -> ScenarioResult:
        """:meth:`run`, timed, its recording written; an exception becomes the result's error.

        A recording to a file only is written by a second process
        (:class:`flightsim.scenario.recording.RecordingProcess`; the one the command line
        started before importing the scenario, or one started now), which imports Rerun and
        writes each flight the scenario records while this process flies on. A run that stops
        (an error, Ctrl-C) still leaves the recording of the flights it flew.
        """
        self._autopilot = None if options.autopilot is None else load_autopilot(options.autopilot)
        t0 = time.monotonic()
        process = None
        recording = None
        if options.records:
            # lazy: scenario.recording builds on this module's types (it imports it back)
            from flightsim.scenario import recording as sr

            if options.rrd is not None and not options.live:  # else (or None) written here
                process = sr.take_prestarted() or sr.start_process()
            recording = sr.RunRecording(self.name, options, process)
        self._recording = recording
        try:
            result = self._execute(options, t0)
            if recording is not None:
                self._write_recording(result, recording)
        except BaseException as exc:  # Ctrl-C: what was flown is still recorded, then it goes on
            if recording is not None and recording.flights and not recording.finished:
                try:
                    files, _ = _finish_broken(recording, self.title or self.name, "was stopped",
                                              type(exc).__name__, f"stopped by {type(exc).__name__}")
                    if isinstance(exc, KeyboardInterrupt):  # the command line says where it went
                        exc.recording = [str(f) for f in files]
                except Exception:  # noqa: BLE001 (the interruption is what the caller must see)
                    pass
            elif (recording is not None and recording.finished and isinstance(exc, KeyboardInterrupt)
                  and options.rrd is not None):
                # stopped while the finished run's file was being placed: the recording process
                # (it ignores Ctrl-C) completes it, and process.close() below waits for that
                exc.recording = [str(options.rrd)]
            raise
        finally:
            self._recording = None
            if process is not None:
                process.close()
        options.progress.done()
        return result

    def _execute(self, options: RunOptions, t0: float) -> ScenarioResult:
        try:
            self._runner = select_plant(options)
            if self._autopilot is not None:
                self._runner = _flown_by(self._runner, self._autopilot)
            if options.live:  # every flight streams to the viewer, as its own recording, as it flies
                from flightsim.recording.streaming import live_runner  # lazy: a live run only

                self._runner = live_runner(self._runner, connect=options.connect, spawn=options.spawn,
                                           scenario=self.name, speed=options.speed)
            result = self.run(options)
            if options.autopilot is not None:
                result.notes.append(f"autopilot: {options.autopilot} (flown instead of the scenario's own "
                                    "design)")
            if options.plant != "nonlinear":
                result.notes.append(f"plant: {options.plant} (flights flown on it; designs made on "
                                    "our linear model)")
        except Exception as exc:  # a scenario that breaks must still report (validate goes on)
            result = self.new_result()
            result.error = f"{type(exc).__name__}: {exc}"
        result.elapsed_s = time.monotonic() - t0
        return result

    def _write_recording(self, result: ScenarioResult, recording) -> None:
        """Finish the run's recording: the flights of ``result.record`` (or, when the run broke,
        the ones it recorded before), the summary and the verdict."""
        if not result.record and not recording.flights:
            return
        try:  # (flights handed over but then left out of result.record are closed and dropped)
            if result.error is None:
                files, notes = recording.finish(result.record, result.markdown(), {"passed": result.passed})
            else:
                files, notes = _finish_broken(recording, result.title, "failed", result.error,
                                              f"failed: {result.error}")
            result.recording = [str(p) for p in files]
            result.notes.extend(notes)
        except Exception as exc:  # a recording failure must not hide the flight's verdict
            result.recording_error = f"{type(exc).__name__}: {exc}"
            result.notes.append(f"recording not written: {result.recording_error}")

    def main(self, argv: Sequence[str] | None = None) -> int:
        """Run as a script: ``python scenarios/<name>.py [options]``; returns the exit status."""
        ap = argparse.ArgumentParser(prog=f"{self.name}", description=self.title)
        add_run_arguments(ap)
        self.add_arguments(ap)
        args = ap.parse_args(argv)
        if not (getattr(args, "no_rrd", True) or getattr(args, "spawn", False)
                or getattr(args, "connect", None) is not None):
            from flightsim.recording.process import prestart  # lazy: a run that records only

            prestart()  # Rerun's import, in the recording process, overlaps the design
        try:
            return run_and_report(self, args)
        except ScenarioError as exc:
            print(f"{self.name}: error: {exc}", file=sys.stderr)
            return 2


def load_autopilot(spec: str) -> Callable:
    """The factory of an autopilot plugin: an installed or built-in name, or ``path/to/file.py:Class``.

    The factory is called with no arguments for each flight.

    Raises
    ------
    ScenarioError
        The name is unknown, or the file or its class cannot be loaded.
    """
    # lazy: python-control, for --autopilot only
    from flightsim.autopilots.base import AutopilotError, load

    path, sep, cls = spec.rpartition(":")
    if sep and path.endswith(".py"):
        file = Path(path)
        if not file.is_file():
            raise ScenarioError(f"--autopilot {spec}: no such file {path}")
        module_spec = importlib.util.spec_from_file_location(f"_flightsim_autopilot_{file.stem}", file)
        module = importlib.util.module_from_spec(module_spec)
        module_spec.loader.exec_module(module)
        obj = getattr(module, cls, None)
        if not callable(obj):
            raise ScenarioError(f"--autopilot {spec}: {path} has no class {cls}")
        return obj
    try:
        return load(spec)
    except AutopilotError as exc:
        raise ScenarioError(f"--autopilot {spec}: {exc}") from None


def _flown_by(runner: Callable, make: Callable) -> Callable:
    """``runner`` with each flight's autopilot replaced by a new ``make()``."""
    def fly(aircraft, trim_point, autopilot=None, *args, **kwargs):
        kwargs.pop("autopilot", None)
        return runner(aircraft, trim_point, make(), *args, **kwargs)

    return fly


def _finish_broken(recording, title: str, how: str, why: str, run: str):
    """Finish the recording of a run that broke off: the flights it recorded, a summary saying
    so, ``passed = false`` and the ``run`` property; returns (files, notes)."""
    n = len(recording.flights)
    summary = f"# {title}\n\n**The run {how}**: {why}\n\n{n} flight(s) were recorded before it did."
    return recording.finish(recording.flights, summary, {"passed": False, "run": run})


# ------------------------------------------------------------------------------ command line
def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of one scenario flight: ``--quick --png DIR --json`` and the recording's."""
    parser.add_argument("--quick", action="store_true",
                        help="the short form (fewer, shorter flights; for tests and CI)")
    parser.add_argument("--png", metavar="DIR", nargs="?", const=output_folder("runs"), type=output_folder,
                        help="write the PNGs to DIR (default DIR: runs)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")

    add_plant_option(parser)
    parser.add_argument("--autopilot", metavar="PLUGIN",
                        help="fly the flights with this autopilot plugin instead of the scenario's design: "
                             "an installed name (flightsim autopilots list) or path/to/file.py:ClassName")
    add_recording_arguments(parser)
    parser.add_argument_group("live view").add_argument(
        "--realtime", nargs="?", type=_positive_float, const=1.0, metavar="SPEED",
        help="with --spawn or --connect: fly at SPEED times real time (default 1) to watch the "
             "flights as they happen")


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def options_from_args(scenario: Scenario, args: argparse.Namespace, record: bool = True,
                      progress: Progress | None = None) -> RunOptions:
    """:class:`RunOptions` from parsed :func:`add_run_arguments` (and the scenario's own) options."""
    if getattr(args, "rrd", None) and getattr(args, "no_rrd", False):
        raise ScenarioError("--rrd and --no-rrd: give one of them")
    rrd = None
    if record and not getattr(args, "no_rrd", False):
        rrd = Path(args.rrd) if getattr(args, "rrd", None) else default_recording_path(scenario.name)
        if not getattr(args, "rrd", None):  # the default folder (runs/) is made, and must be writable
            check_output(rrd.parent, "the recording folder", folder=True, error=ScenarioError)
    base = set(vars(add_run_arguments_namespace()))
    extra = {k: v for k, v in vars(args).items() if k not in base and k not in
             ("func", "command", "name", "names", "junit", "verbose")}
    return RunOptions(quick=bool(getattr(args, "quick", False)),
                      png_dir=Path(args.png) if getattr(args, "png", None) else None,
                      rrd=rrd, spawn=bool(getattr(args, "spawn", False)),
                      connect=getattr(args, "connect", None),
                      progress=progress or Progress(), extra=extra,
                      plant=getattr(args, "plant", None) or "nonlinear",
                      speed=getattr(args, "realtime", None),
                      autopilot=getattr(args, "autopilot", None))


def add_run_arguments_namespace() -> argparse.Namespace:
    """The default namespace of :func:`add_run_arguments` (to tell its options from a scenario's)."""
    ap = argparse.ArgumentParser(add_help=False)
    add_run_arguments(ap)
    return ap.parse_args([])


def run_and_report(scenario: Scenario, args: argparse.Namespace) -> int:
    """Run a scenario from parsed options, print its report (or JSON); 0 passed, 1 failed."""
    check_outputs(args, ScenarioError)  # before anything flies
    options = options_from_args(scenario, args)
    scenario.check(options)
    result = scenario.execute(options)
    if getattr(args, "json", False):
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.report())
    if result.recording_error is not None:  # asked for and not written: not a success
        print(f"flightsim: error: recording not written: {result.recording_error}", file=sys.stderr)
        return 1
    return 0 if result.passed else 1
