"""Where a recording goes: the command line's recording options, the default file name, and
whether a Rerun viewer listens at a gRPC address.
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

from flightsim.output_checks import check_output, output_file
from flightsim.recording import RecordingError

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
