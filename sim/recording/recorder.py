"""Rerun recordings of flights: the entity layout and a chunked, columnar recorder.

Every flight can go to a Rerun recording: a ``.rrd`` file, a viewer spawned for
it, a viewer already running (gRPC), or several of these at once. Data are sent
in columns (``send_columns`` over many rows at a time, the numpy buffers wrapped
as Arrow without copies): a per-sample ``rr.log`` costs tens of microseconds, a
column costs about that per *chunk*. How it looks (the blueprint, the aircraft
model) is :mod:`flightsim.recording.view`; reading back and replay are
:mod:`flightsim.recording.replay`.

Entity layout (every time history on the ``time`` timeline, a duration in integer ns)
--------------------------------------------------------------------------------------
``/summary``
    The flight (scenario, design) summary, a markdown document.
``/channels/<name>/command``, ``…/nonlinear``, ``…/linear``
    Per controlled channel of a closed-loop flight: the command, the nonlinear
    response and the linear prediction (deg for angles, deg/s for rates).
``/controls/<control>``
    Two series, the effector position and its command (deg for surfaces, 0..1
    for throttles); ``/controls/<control>/limits`` the position limits.
``/state/airspeed`` V (ft/s), ``/state/aero_angles`` α, β, ``/state/attitude``
    φ, θ, ψ, γ, ``/state/rates`` p, q, r (deg, deg/s), ``/state/altitude`` h (ft),
    ``/state/load_factor`` n_z (g).
``/world``
    Local NED axes (x north, y east, z down; declared ``FRD`` so the viewer
    shows down as down), origin at the flight's start point.
    ``/world/aircraft`` its pose (``Transform3D``: translation in ft, rotation
    body to NED, float32), ``/world/aircraft/model`` a simple aircraft mesh in
    body axes (x forward, y right, z down) drawn larger than life so that it
    shows beside a path miles long, ``/world/aircraft/axes`` the body axes;
    ``/world/path`` the flight path, one strip per second of flight (the 3-D
    view shows every strip up to the time cursor).
``/attitude``
    The same rotation on a true-size model at the origin of NED axes.
``/log/states``, ``/log/inputs`` (and ``/log/outputs`` if asked for)
    The flight log itself in internal units (ft, s, rad, ...), every step, one
    series per column in the order of :class:`flightsim.core.params.Params` (names in
    the ``flightsim`` properties ``state_names``, ``input_names``,
    ``output_names``). States and inputs determine every output, so the
    outputs' ~55 columns, which more than double a recording's size and
    writing time, are left out unless ``Recorder(outputs=True)``.
``/recorded/...``
    Time histories read from another source (a CSV or JSBSim log) overlaid on
    a re-flown flight, under the same names as ``/state`` and ``/controls``.
``/integrity``
    Static: a CRC-32 of every column sent and of every property, verified when the file is
    read (:mod:`flightsim.recording.integrity`); the property ``checksums`` counts its records.

Everything but ``/log`` shows at most :data:`DISPLAY_MAX_HZ` samples per second
of flight (one per bin of time from the start, and the last row), which is
plenty for the eye and a fraction of the cost; the rows shown, the path strips
and the limits are pure functions of time, so a flight streamed live in small
chunks and its re-flight into one file chunk hold the same rows.

Recording properties (``rr.send_property("flightsim", ...)``) say what flew
and how to fly it again: ``kind``, ``command``, ``args`` (JSON), ``aircraft``,
``aircraft_file``, ``aircraft_sha256``, ``versions`` (JSON), ``seed``,
``replay_entry`` (``"flightsim.<module>:<function>"`` that re-flies it, see
:func:`flightsim.recording.replay.replay`), ``x0``, ``u0``, ``dt``, and at the end
``status`` and ``rows``.

Using it from a flight runner
-----------------------------
>>> with Recorder("runs/x.rrd", connect=None) as rec:            # doctest: +SKIP
...     rec.begin(params, channels={"phi": "rad", "beta": "rad"},
...               properties={"kind": "fly", ...}, summary=markdown)
...     for t, X, Y, U in runner_chunks():   # every ~0.5 s of simulated time
...         rec.append(t, X, Y, U)           # rows of the flight log
...         rec.log_channel("phi", t, command=cmd, nonlinear=X_phi)
...     rec.log_channel("phi", t_all, linear=phi_linear)
...     rec.log_summary_markdown(markdown_with_metrics)

Leaving the ``with`` block, normally or by an exception (Ctrl-C included),
sends what is buffered, records the status and closes the file, so an
interrupted flight leaves a valid recording of everything up to that moment.
:meth:`Recorder.log_flight_log` records a whole :class:`~flightsim.core.simulate.FlightLog`,
:meth:`Recorder.log_closed_loop` / :func:`record_closed_loop` a whole
:class:`flightsim.closedloop.flight.Flight`.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from flightsim.output_checks import check_output, output_file
from flightsim.recording import RecordingError
from flightsim.recording.integrity import ENTITY, column_checksum, property_checksum
from flightsim.recording.layout import FlightLayout, FlightRows, file_sha256, layout_of
from flightsim.recording.view import (
    STATE_GROUPS,
    TIMELINE,
    aircraft_mesh,
    default_blueprint,
    flight_summary_markdown,
    matrix_markdown,
    model_length,
    model_scale,
)

if TYPE_CHECKING:
    from flightsim.core.params import Params
    from flightsim.core.simulate import FlightLog

__all__ = [
    "DEFAULT_GRPC_URL", "DISPLAY_MAX_HZ", "FILE_CHUNK_S", "LIVE_CHUNK_S", "MAX_CHUNK_ROWS", "PATH_STRIP_S",
    "STATE_GROUPS", "TIMELINE", "Recorder", "RecordingError", "add_recording_arguments", "aircraft_mesh",
    "append_to_recording",
    "closed_loop_channels", "default_blueprint", "default_recording_path", "file_sha256",
    "flight_summary_markdown", "matrix_markdown", "package_versions", "record_closed_loop",
    "record_flight_log", "recording_target", "viewer_listening", "write_flight_log", "write_rrd",
]

#: series colours (RGB)
COLORS = {
    "response": (66, 146, 230), "command": (230, 230, 230), "linear": (255, 150, 40),
    "limit": (120, 120, 120), "recorded": (230, 70, 70),
    "multi": ((31, 119, 180), (255, 127, 14), (44, 160, 44), (148, 103, 189)),
}
#: sim-time span of one chunk when a viewer watches live, and when only a file is written
LIVE_CHUNK_S = 0.5
FILE_CHUNK_S = 60.0
#: the most samples per second of flight the plots and 3-D views show (``/log`` has them all)
DISPLAY_MAX_HZ = 50.0
#: and the most rows in one chunk
MAX_CHUNK_ROWS = 20_000
#: the flight path goes in strips of this much flight (the 3-D view grows it strip by strip)
PATH_STRIP_S = 1.0
DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"
#: how long closing waits for the sinks (a viewer that stopped listening), s
FLUSH_TIMEOUT_S = 30.0


def add_recording_arguments(parser) -> None:
    """Add ``--rrd PATH``, ``--no-rrd``, ``--spawn`` and ``--connect [ADDR]`` to a flight command."""
    g = parser.add_argument_group("recording (Rerun)")
    g.add_argument("--rrd", metavar="PATH", type=output_file,
                   help="write the recording here (default: runs/<name>-<UTC time>.rrd)")
    g.add_argument("--no-rrd", action="store_true", help="write no recording file")
    g.add_argument("--spawn", action="store_true", help="open a Rerun viewer and stream the flight to it")
    g.add_argument("--connect", nargs="?", const="default", metavar="ADDR",
                   help=f"stream to a running Rerun viewer (default address {DEFAULT_GRPC_URL})")


def viewer_listening(url: str, timeout_s: float = 1.0) -> bool:
    """Whether something accepts connections at a Rerun gRPC address (``rerun+http://host:port/proxy``)."""
    import socket
    from urllib.parse import urlparse

    u = urlparse(url.replace("rerun+", "", 1).replace("rerun://", "http://", 1))
    try:
        with socket.create_connection((u.hostname or "127.0.0.1", u.port or 9876), timeout=timeout_s):
            return True
    except OSError:
        return False


def default_recording_path(name: str, now: datetime | None = None) -> Path:
    """``runs/<name>-<UTC time>.rrd`` (relative to the working directory)."""
    now = now or datetime.now(UTC)
    slug = "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in name).strip("-") or "flight"
    return Path("runs") / f"{slug}-{now.strftime('%Y%m%dT%H%M%S')}Z.rrd"


def recording_target(args, name: str) -> tuple[Path | None, bool, str | None]:
    """(file, spawn, connect) asked for by :func:`add_recording_arguments` options.

    Raises
    ------
    RecordingError
        ``--rrd`` and ``--no-rrd`` together.
    """
    if getattr(args, "rrd", None) and getattr(args, "no_rrd", False):
        raise RecordingError("--rrd and --no-rrd: give one of them")
    path = None if getattr(args, "no_rrd", False) else (
        Path(args.rrd) if getattr(args, "rrd", None) else default_recording_path(name))
    if path is not None:  # before anything flies (the default folder, runs/, is made here)
        check_output(path, "--rrd", error=RecordingError) if getattr(args, "rrd", None) else check_output(
            path.parent, "the recording folder", folder=True, error=RecordingError)
    return path, bool(getattr(args, "spawn", False)), getattr(args, "connect", None)


def _ns(t: np.ndarray) -> np.ndarray:
    """Times in s to int64 nanoseconds (rounded; Rerun itself truncates floats)."""
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


@functools.cache
def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a flight's numbers depend on."""
    out = {"python": sys.version.split()[0]}
    for mod, dist in (("flightsim", "flightsim"), ("numpy", "numpy"), ("scipy", "scipy"), ("numba", "numba"),
                      ("control", "control"), ("slycot", "slycot"), ("rerun", "rerun-sdk")):
        v = getattr(sys.modules.get(mod), "__version__", None)  # imported already: no metadata scan
        if v is None:
            try:
                v = metadata.version(dist)
            except metadata.PackageNotFoundError:
                v = "not installed"
        out[dist] = str(v)
    return dict(out)


class _Arrow:
    """A ready Arrow array as a component batch (Rerun's ``ComponentBatchLike`` protocol)."""

    def __init__(self, array):
        self._array = array

    def as_arrow_array(self):
        return self._array


@functools.cache
def _arrow_types() -> dict:
    """Rerun's own Arrow types of a 3-vector, a quaternion and a line strip (read off its converters)."""
    import rerun as rr

    c = rr.components
    return {3: c.Translation3DBatch([[0.0, 0.0, 0.0]]).as_arrow_array().type,
            4: c.RotationQuatBatch([[0.0, 0.0, 0.0, 1.0]]).as_arrow_array().type,
            "strip": c.LineStrip3DBatch([[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]]).as_arrow_array().type}


def _scalar_column(values: np.ndarray):
    """A ``Scalars`` column, one row per row of ``values``, straight from the numpy buffer, with
    its row lengths and flat values (for its checksum, :mod:`flightsim.recording.integrity`).

    ``rr.Scalars.columns`` copies and re-partitions its input in Python (~2 ms per
    24,000 x 17 array); this wraps the contiguous buffer as Arrow without a copy.
    """
    import pyarrow as pa
    import rerun as rr

    v = np.ascontiguousarray(values, dtype=np.float64)
    n = v.shape[0]
    k = v.size // n if n else 1
    flat = v.reshape(-1)
    return (rr.ComponentColumn(rr.Scalars.descriptor_scalars(), _Arrow(pa.array(flat)),
                               offsets=np.arange(0, n * k + 1, k, dtype=np.int32)),
            np.full(n, k, dtype=np.int64), flat)


def _vector_column(descriptor, values: np.ndarray):
    """A column of fixed-size float32 vectors (translations, quaternions), one per row (with its
    row lengths and flat values, as :func:`_scalar_column`)."""
    import pyarrow as pa
    import rerun as rr

    v = np.ascontiguousarray(values, dtype=np.float32)
    flat = v.reshape(-1)
    arr = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=_arrow_types()[v.shape[1]])
    return rr.ComponentColumn(descriptor, _Arrow(arr)), np.full(v.shape[0], v.shape[1], dtype=np.int64), flat


def _strips_column(strips: list[np.ndarray]):
    """A ``LineStrips3D`` column with one strip per row (with its row lengths and flat values,
    as :func:`_scalar_column`)."""
    import pyarrow as pa
    import rerun as rr

    pts = np.ascontiguousarray(np.vstack(strips), dtype=np.float32)
    flat = pts.reshape(-1)
    t = _arrow_types()["strip"]
    inner = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=t.value_type)
    sizes = np.array([len(s) for s in strips], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int32)
    arr = pa.ListArray.from_arrays(pa.array(off), inner, type=t)
    return rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(), _Arrow(arr)), 3 * sizes, flat


@functools.lru_cache(maxsize=512)
def _series_lines(names, colors, widths):
    """A ``SeriesLines`` style, built once per process (its Arrow conversion costs ~0.2 ms)."""
    import rerun as rr

    kw = {k: list(v) for k, v in (("names", names), ("colors", colors), ("widths", widths)) if v is not None}
    return rr.SeriesLines(**kw)


class Recorder:
    """Stream a flight to a Rerun recording in column chunks.

    Parameters
    ----------
    path : str or Path, optional
        The ``.rrd`` file to write (its folder is created).
    spawn : bool
        Start a Rerun viewer and stream to it.
    connect : str, optional
        Stream to a running viewer at this gRPC address (``""`` or ``"default"``
        for the viewer's default, :data:`DEFAULT_GRPC_URL`).
    application_id : str
        Rerun application id.
    name : str, optional
        Recording name shown by the viewer.
    chunk_seconds : float, optional
        Simulated time per chunk; default :data:`LIVE_CHUNK_S` when a viewer
        watches, :data:`FILE_CHUNK_S` otherwise.
    outputs : bool
        Also record every output column under ``/log/outputs``.
    display_hz : float or None
        The most samples per second of flight shown in the plots and 3-D views
        (the ``/state``, ``/controls``, ``/channels`` series, the pose and the path);
        ``/log`` keeps every step. None: every step everywhere.

    Notes
    -----
    Call :meth:`begin` once before the first data, then :meth:`append` rows
    of the flight as they are flown, and :meth:`close` (or use the recorder
    as a context manager). At least one sink (path, spawn or connect) is needed.
    """

    def __init__(self, path: str | Path | None = None, *, spawn: bool = False, connect: str | None = None,
                 application_id: str = "flightsim", name: str | None = None,
                 chunk_seconds: float | None = None, outputs: bool = False,
                 display_hz: float | None = DISPLAY_MAX_HZ):
        if path is None and not spawn and connect is None:
            raise RecordingError("recorder: expected a file path, spawn=True or a connect address")
        self.path = None if path is None else Path(path)
        self.spawn = spawn
        self.connect = None if connect is None else (connect if connect not in ("", "default")
                                                     else DEFAULT_GRPC_URL)
        live = spawn or connect is not None
        self.chunk_seconds = float(chunk_seconds if chunk_seconds is not None else
                                   (LIVE_CHUNK_S if live else FILE_CHUNK_S))
        self.application_id = application_id
        self.name = name
        self.outputs = outputs
        if display_hz is not None and not (display_hz > 0 and math.isfinite(display_hz)):
            raise RecordingError(f"display_hz: expected a positive rate in Hz or None, got {display_hz}")
        self.display_hz = display_hz
        self.rows = 0
        self.status: str | None = None
        self._rec = None
        self.recording_id: str | None = None
        self._layout: FlightLayout | None = None
        self._params: Params | None = None
        self._buf: list[tuple[np.ndarray, ...]] = []
        self._buf_t0: float | None = None
        self._origin: np.ndarray | None = None
        self._last_point: np.ndarray | None = None
        self._pending: tuple[np.ndarray, np.ndarray] | None = None
        self._last: tuple | None = None
        self._dt_ns: int | None = None
        self._t0_ns = 0
        self._limits_started = False
        self._closed = False
        self._sums: list[list] = []  # checksums of the columns sent and not yet logged
        self._batches = 0

    # --- set up ---------------------------------------------------------------------
    def begin(self, params: Params | FlightLayout, *, channels: Mapping[str, str] | Sequence[str] = (),
              properties: Mapping[str, Any] | None = None, summary: str | None = None,
              overlay: bool = False, path_ned: np.ndarray | None = None, blueprint=None) -> None:
        """Open the sinks and log what does not change: layout, styles, model, properties.

        Parameters
        ----------
        params : Params or FlightLayout
            The flown model (names, controls and their limits, geometry), or its layout
            (:func:`flightsim.recording.layout.layout_of`).
        channels : mapping or sequence of str
            Controlled channels of a closed-loop flight, ``{name: unit}`` with the
            unit of the values :meth:`log_channel` will get (``"rad"``, ``"rad/s"`` are
            shown in degrees); empty for an open-loop flight.
        properties : mapping, optional
            Facts that make the flight reproducible (see the module docstring).
        summary : str, optional
            Markdown summary (more can be sent later with :meth:`log_summary_markdown`).
        overlay : bool
            Whether ``/recorded`` series will be overlaid (the blueprint shows them).
        path_ned : numpy.ndarray, optional
            The whole path when known in advance (see :func:`default_blueprint`).
        blueprint : rerun blueprint, optional
            Instead of :func:`default_blueprint`.
        """
        import rerun as rr

        if self._rec is not None:
            raise RecordingError("recorder: begin() called twice")
        lay = self._layout = layout_of(params)
        self._params = None if params is lay else params
        self._channels = dict(channels) if isinstance(channels, Mapping) else {c: "rad" for c in channels}
        bp = blueprint if blueprint is not None else default_blueprint(
            lay, self._channels, overlay=overlay, path_ned=path_ned)
        rec = rr.RecordingStream(self.application_id)
        sinks = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(self.path)))
        if self.connect is not None:
            if not viewer_listening(self.connect):
                raise RecordingError(f"--connect {self.connect}: no Rerun viewer is listening there "
                                     "(start one with `rerun`, or drop --connect)")
            sinks.append(rr.GrpcSink(self.connect))
        if self.spawn:
            rec.spawn(connect=False)
            if viewer_listening(DEFAULT_GRPC_URL):
                sinks.append(rr.GrpcSink(DEFAULT_GRPC_URL))
            else:
                print("flightsim: warning: the Rerun viewer did not start (no display?); "
                      + ("recording to the file only" if sinks else "nothing is recorded"), file=sys.stderr)
        if not sinks:
            raise RecordingError("recorder: no file and no viewer to record to")
        rec.set_sinks(*sinks, default_blueprint=bp)
        self._rec = rec
        self.recording_id = rec.get_recording_id()
        if self.name:
            rec.send_recording_name(self.name)
        props = {"format": "flightsim-recording-1", "aircraft": lay.aircraft,
                 "aircraft_file": lay.aircraft_file, "aircraft_sha256": lay.aircraft_sha256,
                 "versions": json.dumps(package_versions()),
                 "state_names": list(lay.state_names), "output_names": list(lay.output_names),
                 "input_names": list(lay.input_names), "status": "flying"}
        props.update(properties or {})
        self.set_properties(props)
        self._log_static(rr, lay)
        if summary is not None:
            self.log_summary_markdown(summary)
        rec.flush(timeout_sec=0.0)  # start writing what says what this is now (a killed flight keeps it)

    def _log_static(self, rr, lay: FlightLayout) -> None:
        rec = self._rec
        rec.log("world", rr.ViewCoordinates.FRD, static=True)
        rec.log("attitude", rr.ViewCoordinates.FRD, static=True)
        for entity, _names, _deg, labels, _unit in STATE_GROUPS:
            self._style(entity, labels, COLORS["multi"][: len(labels)])
        for c in lay.input_names:
            self._style(f"controls/{c}", ("position", "command"), (COLORS["response"], COLORS["command"]),
                        (2.0, 1.0))
            self._style(f"controls/{c}/limits", ("min", "max"), (COLORS["limit"],) * 2, (1.0, 1.0))
        for ch in self._channels:  # the nonlinear response wide, the linear prediction thin (on top)
            for kind, col, width in (("command", "command", 1.0), ("nonlinear", "response", 3.0),
                                     ("linear", "linear", 1.5)):
                self._style(f"channels/{ch}/{kind}", (kind,), (COLORS[col],), (width,))
        self._style("log/states", list(lay.state_names), None)
        if self.outputs:
            self._style("log/outputs", list(lay.output_names), None)
        self._style("log/inputs", list(lay.input_names), None)

    def style_series(self, entity: str, names: Sequence[str] | None = None,
                     colors: Sequence[tuple[int, int, int]] | None = None,
                     widths: Sequence[float] | None = None) -> None:
        """Name, colour and width the series of an entity (static ``SeriesLines``)."""
        self._need_open()
        self._style(entity, names, colors, widths)

    def _style(self, entity: str, names, colors, widths=None) -> None:
        self._rec.log(entity, _series_lines(None if names is None else tuple(names),
                                            None if colors is None else tuple(colors),
                                            None if widths is None else tuple(widths)), static=True)

    def _log_model(self, rr) -> None:
        """The aircraft mesh and body axes: true size in ``/attitude``, enlarged in ``/world``."""
        lay = self._layout
        length, scale = model_length(lay), model_scale(lay)
        verts, tri, col = aircraft_mesh(lay.span_ft, length)
        mesh = rr.Mesh3D(vertex_positions=verts, triangle_indices=tri, vertex_colors=col)
        axes_col = [(230, 40, 40), (40, 200, 40), (40, 80, 230)]
        rec = self._rec
        for root, k in (("world", scale), ("attitude", 1.0)):
            rec.log(f"{root}/aircraft/model", rr.Transform3D(scale=k), static=True)
            rec.log(f"{root}/aircraft/model", mesh, static=True)
            ax = 0.8 * length * k
            rec.log(f"{root}/aircraft/axes", rr.Arrows3D(
                vectors=np.eye(3) * ax, colors=axes_col, radii=0.008 * ax), static=True)
        g = 1.3 * length
        rec.log("attitude/ned", rr.Arrows3D(vectors=np.eye(3) * g, colors=[(120, 120, 120)] * 3,
                                            labels=["N", "E", "D"], radii=0.003 * g), static=True)
        rec.log("world/path", rr.LineStrips3D.from_fields(colors=[(250, 200, 40)],
                                                          radii=rr.Radius.ui_points(1.5)), static=True)

    # --- properties and documents ------------------------------------------------------
    def set_properties(self, props: Mapping[str, Any]) -> None:
        """Send recording properties under ``flightsim`` (str, numbers, lists; dicts as JSON)."""
        self._need_open()
        _send_properties(self._rec, props)

    def log_summary_markdown(self, text: str) -> None:
        """Set the ``/summary`` markdown document (replaces an earlier one)."""
        import rerun as rr

        self._need_open()
        self._rec.log("summary", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)

    # --- time histories ------------------------------------------------------------------
    def append(self, t: np.ndarray, X: np.ndarray, Y: np.ndarray, U: np.ndarray) -> None:
        """Add rows of the flight log (times in s, states, outputs, inputs; one row per time).

        Rows are buffered and sent a chunk (``chunk_seconds`` of simulated time)
        at a time.
        """
        self._need_open()
        t = np.asarray(t, dtype=np.float64)
        p = self._layout
        X, Y, U = (np.asarray(a, dtype=np.float64).reshape(t.size, n) for a, n in
                   ((X, p.nx), (Y, p.ny), (U, p.nu)))  # views, no copies, for float64 input
        if t.size == 0:
            return
        self._buf.append((t, X, Y, U))
        if self._buf_t0 is None:
            self._buf_t0 = float(t[0])
        if t[-1] - self._buf_t0 >= self.chunk_seconds or sum(b[0].size for b in self._buf) >= MAX_CHUNK_ROWS:
            self.flush_buffer()

    def log_flight_log(self, log: FlightLog | FlightRows) -> None:
        """Record a whole flight log (or its rows as :class:`~flightsim.recording.layout.FlightRows`),
        in chunks of ``chunk_seconds`` (and at most :data:`MAX_CHUNK_ROWS`)."""
        self._need_open()
        same = (log.layout == self._layout if isinstance(log, FlightRows) else
                log.params is self._params if self._params is not None else
                tuple(log.params.state_names) == self._layout.state_names
                and tuple(log.params.input_names) == self._layout.input_names)
        if not same:
            raise RecordingError("recorder: the log was flown with other params than begin() got")
        self.flush_buffer()
        n = len(log)
        dt = float(log.t[1] - log.t[0]) if n > 1 else 1.0
        step = max(1, min(int(round(self.chunk_seconds / dt)), MAX_CHUNK_ROWS))
        for k in range(0, n, step):
            sl = slice(k, k + step)
            self._send(log.t[sl], log.X[sl], log.Y[sl], log.U[sl])

    def flush_buffer(self) -> None:
        """Send the buffered rows now."""
        if not self._buf:
            return
        t, X, Y, U = self._buf[0] if len(self._buf) == 1 else (
            np.concatenate(parts) for parts in zip(*self._buf, strict=True))
        self._buf, self._buf_t0 = [], None
        self._send(t, X, Y, U)

    def _send(self, t, X, Y, U) -> None:
        import rerun as rr

        t_ns = _ns(t)
        if self._origin is None:
            self._origin = self._layout.ned(X[:1])[0].copy()
            self._t0_ns = int(t_ns[0])
            self._log_model(rr)
        if self._dt_ns is None and t.size > 1:
            self._dt_ns = int(t_ns[1] - t_ns[0])
        self._columns(rr, "log/states", t_ns, _scalar_column(X))
        if self.outputs:
            self._columns(rr, "log/outputs", t_ns, _scalar_column(Y))
        self._columns(rr, "log/inputs", t_ns, _scalar_column(U))
        keep = self._display_mask(t_ns)
        self._last = (t[-1:], X[-1:], Y[-1:], U[-1:], bool(keep[-1]))
        if keep.all():
            self._send_display(rr, t, t_ns, X, Y, U)
        elif keep.any():
            self._send_display(rr, t[keep], t_ns[keep], X[keep], Y[keep], U[keep])
        self.rows += t.size
        self._send_checksums()

    def _columns(self, rr, entity: str, t_ns: np.ndarray, *parts) -> None:
        """Send columns (each ``(column, row lengths, flat values)``) of an entity at times
        ``t_ns``, and keep each one's checksum for :meth:`_send_checksums`."""
        tc = [rr.TimeColumn(TIMELINE, duration=t_ns.astype("timedelta64[ns]"))]
        self._rec.send_columns(entity, indexes=tc, columns=[c for c, _, _ in parts])
        if t_ns.size:
            ent = "/" + entity
            self._sums.extend([ent, str(c.descriptor), int(t_ns[0]), int(t_ns[-1]), int(t_ns.size),
                               column_checksum(t_ns, lengths, flat)] for c, lengths, flat in parts)

    def _send_checksums(self) -> None:
        """Log the checksums of the columns sent since the last time (one static component)."""
        if not self._sums:
            return
        import rerun as rr

        key = f"b{self._batches:06d}"
        self._batches += 1
        self._rec.log(ENTITY[1:], rr.AnyValues(**{key: json.dumps(self._sums)}), static=True)
        self._sums = []

    def _display_mask(self, t_ns: np.ndarray) -> np.ndarray:
        """Rows shown in the plots and 3-D views: one per 1/``display_hz`` bin of time from the start.

        A pure function of each row's time (given the step), so that the shown rows
        are the same however the flight was cut into chunks.
        """
        if self.display_hz is None or self._dt_ns is None:
            return np.ones(t_ns.size, dtype=bool)
        bin_ns = int(round(1e9 / self.display_hz))
        if self._dt_ns >= bin_ns:
            return np.ones(t_ns.size, dtype=bool)
        return (t_ns - self._t0_ns) % bin_ns < self._dt_ns

    def _send_display(self, rr, t, t_ns, X, Y, U) -> None:
        p = self._layout

        def send(entity, values):
            self._columns(rr, entity, t_ns, _scalar_column(values))

        yi = p.yidx
        for entity, names, deg, _labels, _unit in STATE_GROUPS:
            v = Y[:, [yi[n] for n in names]]
            send(entity, np.degrees(v) if deg else v)
        for i, c in enumerate(p.input_names):
            both = np.column_stack([Y[:, yi[c]], U[:, i]])
            send(f"controls/{c}", np.degrees(both) if p.controls[c].kind == "surface" else both)
        si = p.sidx
        pos = p.ned(X) - self._origin
        quat = X[:, [si["q1"], si["q2"], si["q3"], si["q0"]]]  # xyzw: NED->body quaternion
        rot = _vector_column(rr.Transform3D.descriptor_quaternion(), quat)
        trans = _vector_column(rr.Transform3D.descriptor_translation(), pos)
        self._columns(rr, "world/aircraft", t_ns, trans, rot)
        self._columns(rr, "attitude/aircraft", t_ns, rot)
        self._send_path(rr, t, pos)

    def _send_path(self, rr, t, pos, final: bool = False) -> None:
        """The path in strips of :data:`PATH_STRIP_S` of flight, each stamped at its last sample.

        Strips (and the control limits, sent at the same times) are cut at fixed
        times from the start, whatever the chunks, so that a flight recorded
        live and its re-flight to a file hold the same rows; a strip's rows wait
        until the strip is complete (or the recording closes).
        """
        if self._pending is not None:
            t, pos = np.concatenate([self._pending[0], t]), np.vstack([self._pending[1], pos])
            self._pending = None
        if t.size == 0:
            return
        seg = (_ns(t) - self._t0_ns) // int(round(PATH_STRIP_S * 1e9))
        ends = np.flatnonzero(np.diff(seg))
        if final:
            ends = np.append(ends, t.size - 1)
        if ends.size < t.size and (ends.size == 0 or ends[-1] < t.size - 1):
            k = 0 if ends.size == 0 else ends[-1] + 1
            self._pending = (t[k:], pos[k:])
        if ends.size == 0:
            return
        prev, start, strips = self._last_point, 0, []
        for e in ends:
            strips.append(pos[start:e + 1] if prev is None else np.vstack([prev[None, :], pos[start:e + 1]]))
            prev, start = pos[e], e + 1
        self._last_point = prev.copy()
        times = t[ends]
        self._columns(rr, "world/path", _ns(times), _strips_column(strips))
        self._send_limits(rr, times)

    def _send_limits(self, rr, times) -> None:
        """Position limits at the start and at every path strip's end, so they draw as lines."""
        p = self._layout
        if not self._limits_started:
            times = np.concatenate([[self._t0_ns / 1e9], times])
            self._limits_started = True
        t_ns = _ns(times)
        for c in p.input_names:
            ctl = p.controls[c]
            lim = np.array([ctl.min, ctl.max])
            lim = np.degrees(lim) if ctl.kind == "surface" else lim
            self._columns(rr, f"controls/{c}/limits", t_ns, _scalar_column(np.tile(lim, (len(times), 1))))

    def log_series(self, entity: str, t: np.ndarray, values: np.ndarray) -> None:
        """Any time history: ``values`` one row per time (one or more series), sent as one column."""
        import rerun as rr

        self._need_open()
        t = np.asarray(t, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        if v.shape[0] != t.size:
            raise RecordingError(f"log_series {entity}: {v.shape[0]} rows of values for {t.size} times")
        self._columns(rr, entity, _ns(t), _scalar_column(v.reshape(t.size, -1)))
        self._send_checksums()

    def log_channel(self, name: str, t: np.ndarray, *, command=None, nonlinear=None, linear=None,
                    final: bool | None = None) -> None:
        """A controlled channel's command, nonlinear response and/or linear prediction.

        Values are in the unit given to :meth:`begin` for this channel; radians
        are shown in degrees. At the flight log's step the rows shown are those
        of the flight state, plus the flight's last row: ``final`` says whether
        ``t`` ends the flight (None: when its last time is the last row sent).
        """
        if name not in getattr(self, "_channels", {}):
            raise RecordingError(f"log_channel {name!r}: not a channel given to begin() "
                                 f"({', '.join(self._channels) or 'none'})")
        f = np.degrees if self._channels[name].startswith("rad") else np.asarray
        t = np.asarray(t, dtype=np.float64)
        keep = slice(None)
        t_ns = _ns(t)
        if self._dt_ns is not None and t.size > 1 and int(t_ns[1] - t_ns[0]) == self._dt_ns:
            keep = self._display_mask(t_ns)  # at the flight log's step: shown like the flight state
            if final is None:
                final = self._last is not None and t.size > 0 and t_ns[-1] == _ns(self._last[0])[0]
            if t.size and not keep[-1] and final:
                keep[-1] = True  # ... including the flight's last row
        for kind, v in (("command", command), ("nonlinear", nonlinear), ("linear", linear)):
            if v is not None:
                self.log_series(f"channels/{name}/{kind}", t[keep], f(np.asarray(v, dtype=np.float64))[keep])

    def log_closed_loop(self, flight) -> None:
        """Record a whole closed-loop flight (a :class:`flightsim.closedloop.flight.Flight`).

        The flight log goes in chunks; per commanded channel, the command, the
        nonlinear response and (when the flight has one) the linear prediction,
        all absolute (trim plus perturbation). ``begin`` must have been given
        the channels (see :func:`closed_loop_channels`).
        """
        self.log_flight_log(flight.log)
        for name in flight.commands:
            trim = flight.trim[name]
            try:
                lin = trim + flight.linear_response(name)
            except KeyError:
                lin = None
            self.log_channel(name, flight.t, command=flight.command(name),
                             nonlinear=trim + flight.response(name), linear=lin)

    # --- closing ---------------------------------------------------------------------------
    def close(self, status: str | None = None) -> None:
        """Send what is buffered, the final status and row count, flush and close the sinks."""
        if self._closed or self._rec is None:
            self._closed = True
            return
        try:
            import rerun as rr

            self.flush_buffer()
            if self._last is not None and not self._last[-1]:  # the plots end where the flight did
                t, X, Y, U, _ = self._last
                self._send_display(rr, t, _ns(t), X, Y, U)
            if self._pending is not None:
                self._send_path(rr, np.empty(0), np.empty((0, 3)), final=True)
        finally:
            self.status = status or self.status or "completed"
            self._send_checksums()
            self.set_properties({"status": self.status, "rows": self.rows, "checksums": self._batches})
            self._closed = True
            try:
                self._rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
            except RuntimeError as exc:  # a viewer that went away; the file sink has its data
                print(f"flightsim: warning: the recording could not all reach the viewer ({exc})",
                      file=sys.stderr)
            self._rec.disconnect()

    def _need_open(self) -> None:
        if self._rec is None:
            raise RecordingError("recorder: call begin() first")
        if self._closed:
            raise RecordingError("recorder: already closed")

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(exit_status(exc_type, exc))


def _send_properties(rec, props: Mapping[str, Any]) -> None:
    """Recording properties under ``flightsim``: str, numbers, lists; dicts as JSON, booleans as
    ``"true"``/``"false"``, None as ``""``; and their checksums (:mod:`flightsim.recording.integrity`)."""
    import rerun as rr

    values = {}
    for k, v in props.items():
        if isinstance(v, dict):
            v = json.dumps(v, default=float)
        elif isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, bool):
            v = str(v).lower()
        elif v is None:
            v = ""
        values[k] = v
    rec.send_property("flightsim", rr.AnyValues(**values))
    # each one's checksum beside it (the later ones win, as the properties do)
    rec.log(ENTITY[1:], rr.AnyValues(**{f"p_{k}": str(property_checksum(v)) for k, v in values.items()}),
            static=True)


def append_to_recording(path: str | Path, recording_id: str, *, summary: str | None = None,
                        properties: Mapping[str, Any] | None = None,
                        application_id: str = "flightsim") -> Path:
    """Write more of a closed recording to a file of its own: the summary and the properties a
    run knows only at its end (its verdict), for flights closed as soon as they were written.

    The file holds the same recording (``recording_id``); joined with the flight's own file
    (``rerun rrd filter``/``merge``, see :func:`flightsim.scenario.recording.merge_recordings`)
    it is one recording whose summary and properties are these (the later ones win).
    """
    import rerun as rr

    path = Path(path)
    rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
    rec.set_sinks(rr.FileSink(str(path)))
    if summary is not None:
        rec.log("summary", rr.TextDocument(summary, media_type=rr.MediaType.MARKDOWN), static=True)
    if properties:
        _send_properties(rec, properties)
    rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
    rec.disconnect()
    return path


def exit_status(exc_type, exc) -> str | None:
    """The status a recording closes with when its ``with`` block ends (None: as it is)."""
    if exc_type is None:
        return None
    if issubclass(exc_type, KeyboardInterrupt):
        return "interrupted (Ctrl-C)"
    return f"stopped by {exc_type.__name__}: {exc}"


def closed_loop_channels(flight) -> dict[str, str]:
    """``{command name: unit}`` of a closed-loop flight, for :meth:`Recorder.begin`."""
    units = flight.log.units()
    out = {}
    for name in flight.commands:
        sig = flight.signals.get(name, name)
        out[name] = units.get(sig, "rad/s" if sig in ("p_s", "r_s") else "1")
    return out


def write_rrd(log: FlightLog, path: str | Path, application_id: str = "flightsim",
              properties: dict | None = None) -> Path:
    """Write a flight log to a Rerun recording file.

    Parameters
    ----------
    log : FlightLog
    path : str or Path
        The ``.rrd`` file to write (its folder is created).
    application_id : str
        Rerun application id.
    properties : dict, optional
        Extra facts stored as recording properties (see the module docstring).

    Returns
    -------
    Path
    """
    path = Path(path)
    record_flight_log(log, path, application_id=application_id, properties=properties)
    return path


def record_flight_log(log: FlightLog | FlightRows, path: str | Path | None = None, *, spawn: bool = False,
                      connect: str | None = None, application_id: str = "flightsim",
                      properties: Mapping[str, Any] | None = None, summary: str | None = None,
                      name: str | None = None) -> Recorder:
    """Record a finished open-loop flight (file, spawned viewer and/or running viewer).

    The summary defaults to :func:`flight_summary_markdown` (of a ``FlightLog``: rows alone
    do not know the aircraft well enough to write it). Returns the closed recorder.
    """
    props = {"dt": float(log.meta.get("dt", 0.0)), "duration": float(log.meta.get("duration", 0.0)),
             "integrator": str(log.meta.get("integrator", "")), "x0": log.X[0], "u0": log.U[0]}
    props.update(properties or {})
    model = log.layout if isinstance(log, FlightRows) else log.params
    lay = layout_of(model)
    if summary is None:
        if isinstance(log, FlightRows):
            raise RecordingError("record_flight_log: flight rows need their summary given")
        summary = flight_summary_markdown(log)
    rec = Recorder(path, spawn=spawn, connect=connect, application_id=application_id,
                   name=name or f"{lay.aircraft} open-loop")
    with rec:
        ned = lay.ned(log.X)
        rec.begin(model, properties=props, path_ned=ned - ned[0], summary=summary)
        rec.log_flight_log(log)
        rec.status = log.status
    return rec


def write_flight_log(log: FlightLog | FlightRows, path: str, properties: dict[str, Any], name: str,
                     summary: str | None = None) -> None:
    """:func:`record_flight_log` to a file, returning nothing: the recording process runs it
    (on rows and a summary made here: it does not import the dynamics), and its reply must pickle."""
    record_flight_log(log, path, properties=properties, name=name, summary=summary)


def record_closed_loop(flight, path: str | Path | None = None, *, spawn: bool = False,
                       connect: str | None = None, application_id: str = "flightsim",
                       properties: Mapping[str, Any] | None = None, summary: str | None = None,
                       name: str | None = None) -> Recorder:
    """Record a finished closed-loop flight (a :class:`flightsim.closedloop.flight.Flight`) in one call.

    ``properties`` should hold what re-flies it (``kind``, ``replay_entry``, its
    arguments, ``seed``; see the module docstring). Returns the closed recorder.
    """
    log = flight.log
    props = {"dt": float(log.meta.get("dt", flight.meta.get("dt", 0.0))), "x0": log.X[0], "u0": log.U[0],
             "seed": str(flight.meta.get("seed", ""))}
    props.update(properties or {})
    ned = layout_of(log.params).ned(log.X)
    rec = Recorder(path, spawn=spawn, connect=connect, application_id=application_id,
                   name=name or f"{log.params.aircraft.name} closed loop")
    with rec:
        rec.begin(log.params, channels=closed_loop_channels(flight), properties=props, path_ned=ned - ned[0],
                  summary=summary if summary is not None else flight_summary_markdown(log))
        rec.log_closed_loop(flight)
        rec.status = flight.reason
    return rec
