"""Non-interacting control by the transfer matrix (Boksenbom-Hood, Darcy & Forbes 1958).

The plant file gives the transfer matrix; the options (or the plant file's own sections) give
the servo and transducer diagonals, the channel compensation, cross-feed edits and input order.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flightsim.autopilots.boksenbom_hood import design, lead_lag
from flightsim.autopilots.boksenbom_hood_result import BoksenbomHoodError, BoksenbomHoodResult, CrossFeedEdit
from flightsim.autopilots.controllers import ControllerFileError, load_controller
from flightsim.autopilots.plant import Plant
from flightsim.autopilots.plots import magnitude_matrix_png, step_response_matrix_png
from flightsim.autopilots.zpk import CANCEL_TOL, TransferMatrixError, Zpk


def _coeffs(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise BoksenbomHoodError(
            f"{what}: expected comma-separated numbers (descending powers of p), got {text!r}"
        ) from None
    if not vals:
        raise BoksenbomHoodError(f"{what}: expected at least one coefficient, got {text!r}")
    return vals


def _channel(text: str, n: int, what: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise BoksenbomHoodError(
            f"{what}: channel must be an integer 1..{n}, got {text!r}"
        ) from None
    if not 1 <= k <= n:
        raise BoksenbomHoodError(f"{what}: channel must be in 1..{n}, got {k}")
    return k - 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``flightsim design boksenbom-hood`` to ``parser``.

    Channels and elements are numbered from 1, as in the document (c11, c21, ...).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command parser.
    """
    g = parser.add_argument_group("Boksenbom-Hood (transfer-matrix) design")
    g.add_argument("--controller", default=None, metavar="NAME|FILE",
                   help="controller file (TOML) with c11, c12, ... in the document's form (gain "
                        "and time constants, factors, roots, or exact cross-feeds); a bare name "
                        "is shipped: darcy_printed, darcy_corrected")
    g.add_argument("--cii", nargs=3, action="append", default=[], metavar=("CH", "NUM", "DEN"),
                   help="diagonal controller c_ii of channel CH as coefficient lists in "
                        "descending powers of p, e.g. --cii 1 1,0.5 0.1,1")
    g.add_argument("--cii-leadlag", nargs=4, action="append", default=[],
                   metavar=("CH", "K", "T_LEAD", "T_LAG"),
                   help="c_ii = K (T_LEAD p + 1)/(T_LAG p + 1), e.g. --cii-leadlag 2 -1 1.2 0.02")
    g.add_argument("--servo", nargs=3, action="append", default=[], metavar=("CH", "NUM", "DEN"),
                   help="servo s_jj of plant input CH (default: the plant file's [servo] "
                        "table, else 1)")
    g.add_argument("--transducer", nargs=3, action="append", default=[],
                   metavar=("CH", "NUM", "DEN"),
                   help="transducer t_ii of output CH (default: the plant file's [transducer] "
                        "table, else 1)")
    g.add_argument("--input-order", default=None, metavar="K1,K2,...",
                   help="interchange inputs: design input k is plant input K_k (1-based)")
    g.add_argument("--drop", nargs=4, action="append", default=[],
                   metavar=("I", "J", "KIND", "ROOT"),
                   help="drop the factor at ROOT (KIND zero|pole) from cross-feed c_IJ, "
                        "keeping its DC gain, e.g. --drop 2 1 pole 8.5")
    g.add_argument("--simplify-above", type=float, default=None, metavar="OMEGA",
                   help="drop cross-feed factors faster than OMEGA rad/s")
    g.add_argument("--cancel-tol", type=float, default=CANCEL_TOL,
                   help=f"exact pole-zero cancellation tolerance (default {CANCEL_TOL})")
    g.add_argument("--approx-tol", type=float, default=0.1,
                   help="relative tolerance of the displayed Y_o simplification (default 0.1)")
    g.add_argument("--png", default=None, metavar="DIR",
                   help="write controller magnitudes (cf. Fig. 8), step responses and sigma(S), "
                        "sigma(T) to DIR")
    g.add_argument("--sigma", type=float, default=0.0,
                   help="disk-margin skew (0 balanced, as MATLAB's diskmargin; default 0)")


def _file_diag(plant: Plant, key: str) -> list[Zpk] | None:
    """The plant file's ``[servo]`` (per input) or ``[transducer]`` (per output) table, if any.

    Each entry is ``NAME = { num = [...], den = [...] }``; signals not listed get 1.
    """
    table = (getattr(plant, "extra", None) or {}).get(key)
    if table is None:
        return None
    names = plant.inputs if key == "servo" else plant.outputs
    if not isinstance(table, dict):
        raise BoksenbomHoodError(f"{plant.source}: key '{key}': expected a table of "
                                 f"{{num, den}} by signal name")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise BoksenbomHoodError(f"{plant.source}: key '{key}': {unknown} not among {names}")
    out = []
    for name in names:
        e = table.get(name, {"num": [1.0], "den": [1.0]})
        if not isinstance(e, dict) or "num" not in e or "den" not in e:
            raise BoksenbomHoodError(f"{plant.source}: key '{key}.{name}': expected "
                                     f"{{num = [...], den = [...]}}")
        try:
            out.append(Zpk.from_coeffs([float(x) for x in e["num"]], [float(x) for x in e["den"]]))
        except (TypeError, ValueError, TransferMatrixError) as exc:
            raise BoksenbomHoodError(f"{plant.source}: key '{key}.{name}': {exc}") from None
    return out


def run(plant: Plant, args: argparse.Namespace) -> BoksenbomHoodResult:
    """Run the design from parsed CLI options.

    Parameters
    ----------
    plant : Plant
        The plant file's contents.
    args : argparse.Namespace
        Options from :func:`add_arguments`.

    Returns
    -------
    BoksenbomHoodResult

    Raises
    ------
    BoksenbomHoodError
        On a missing or malformed option.
    """
    n = len(plant.outputs)
    if len(plant.inputs) != n:
        raise BoksenbomHoodError(
            f"{plant.source}: the plant has {len(plant.inputs)} inputs and {n} outputs; "
            "the transfer-matrix method needs a square plant"
        )
    spec = getattr(args, "controller", None)
    if spec:
        return _run_controller_file(plant, args, spec)
    cd: list[Zpk | None] = [None] * n
    for ch, num, den in getattr(args, "cii", []) or []:
        k = _channel(ch, n, "--cii")
        cd[k] = Zpk.from_coeffs(_coeffs(num, "--cii NUM"), _coeffs(den, "--cii DEN"))
    for ch, kk, t1, t2 in getattr(args, "cii_leadlag", []) or []:
        k = _channel(ch, n, "--cii-leadlag")
        vals = _coeffs(f"{kk},{t1},{t2}", "--cii-leadlag K T_LEAD T_LAG")
        cd[k] = lead_lag(*vals)
    missing = [k + 1 for k, c in enumerate(cd) if c is None]
    if missing:
        raise BoksenbomHoodError(
            f"no diagonal controller for channel(s) {missing}: give --cii CH NUM DEN or "
            "--cii-leadlag CH K T_LEAD T_LAG for each"
        )

    def diag(opt: str, items: list) -> list[Zpk] | None:
        out = _file_diag(plant, opt.removeprefix("--"))
        if not items:
            return out
        out = out or [Zpk.const(1.0)] * n
        for ch, num, den in items:
            k = _channel(ch, n, opt)
            out[k] = Zpk.from_coeffs(_coeffs(num, f"{opt} NUM"), _coeffs(den, f"{opt} DEN"))
        return out

    order = None
    if getattr(args, "input_order", None):
        order = [_channel(t, n, "--input-order") for t in str(args.input_order).split(",")]
    edits: dict[tuple[int, int], dict[str, list[complex]]] = {}
    for i, j, kind, root in getattr(args, "drop", []) or []:
        key = (_channel(i, n, "--drop I"), _channel(j, n, "--drop J"))
        if kind not in ("zero", "pole"):
            raise BoksenbomHoodError(f"--drop KIND: expected 'zero' or 'pole', got {kind!r}")
        try:
            r = complex(root.replace("i", "j"))
        except ValueError:
            raise BoksenbomHoodError(f"--drop ROOT: expected a number, got {root!r}") from None
        edits.setdefault(key, {"zero": [], "pole": []})[kind].append(r)
    result = design(
        plant, cd, servo=diag("--servo", getattr(args, "servo", []) or []),
        transducer=diag("--transducer", getattr(args, "transducer", []) or []),
        input_order=order,
        edits={k: CrossFeedEdit(tuple(v["zero"]), tuple(v["pole"])) for k, v in edits.items()},
        simplify_above=getattr(args, "simplify_above", None),
        tol=getattr(args, "cancel_tol", CANCEL_TOL), approx_tol=getattr(args, "approx_tol", 0.1),
    )
    result.margin_sigma = float(getattr(args, "sigma", 0.0) or 0.0)
    if getattr(args, "png", None):
        result.png_files = write_pngs(result, args.png)
    return result


def _run_controller_file(plant: Plant, args: argparse.Namespace, spec: str,
                         follow_corrected: bool = True) -> BoksenbomHoodResult:
    """The design with the controller of a controller file (and its ``corrected`` one beside)."""
    n = len(plant.outputs)
    clash = [o for o in ("cii", "cii_leadlag", "drop") if getattr(args, o, None)]
    if clash:
        raise BoksenbomHoodError(f"--controller {spec}: gives every element; drop "
                                 + ", ".join("--" + o.replace("_", "-") for o in clash))
    try:
        cf = load_controller(spec)
    except ControllerFileError as exc:
        raise BoksenbomHoodError(str(exc)) from None
    if cf.n != n:
        raise BoksenbomHoodError(f"{cf.path}: a {cf.n}x{cf.n} controller for a plant with {n} "
                                 "channels")
    edits = {k: CrossFeedEdit(e.drop_zeros, e.drop_poles, e.omega_max)
             for k, e in cf.exact().items() if e.drop_zeros or e.drop_poles or e.omega_max}

    def diag(key: str, items: list) -> list[Zpk] | None:
        out = _file_diag(plant, key)
        for ch, num, den in items or []:
            out = out or [Zpk.const(1.0)] * n
            out[_channel(ch, n, f"--{key}")] = Zpk.from_coeffs(
                _coeffs(num, f"--{key} NUM"), _coeffs(den, f"--{key} DEN"))
        return out

    order = None
    if getattr(args, "input_order", None):
        order = [_channel(t, n, "--input-order") for t in str(args.input_order).split(",")]
    result = design(
        plant, cf.diagonal(), servo=diag("servo", getattr(args, "servo", [])),
        transducer=diag("transducer", getattr(args, "transducer", [])), input_order=order,
        edits=edits, simplify_above=getattr(args, "simplify_above", None),
        tol=getattr(args, "cancel_tol", CANCEL_TOL), approx_tol=getattr(args, "approx_tol", 0.1),
        given=cf.given(),
    )
    result.controller_file = cf.path
    result.controller_source = cf.source
    result.given = tuple(sorted(cf.given()))
    result.margin_sigma = float(getattr(args, "sigma", 0.0) or 0.0)
    if follow_corrected and cf.corrected:
        result.corrected = _run_controller_file(plant, args, cf.corrected, follow_corrected=False)
    if getattr(args, "png", None) and follow_corrected:
        result.png_files = write_pngs(result, args.png)
    return result


def write_pngs(result: BoksenbomHoodResult, directory: str | Path,
               t_final: float = 60.0) -> list[str]:
    """Write the controller magnitude matrix (cf. Fig. 8) and, if stable, the step responses.

    Parameters
    ----------
    result : BoksenbomHoodResult
        A design whose controller is proper.
    directory : str or Path
        Output folder (created).
    t_final : float
        Length of the step responses (s).

    Returns
    -------
    list of str
        The files written.
    """
    out = Path(directory)
    files = [str(magnitude_matrix_png(result.controller(), out / "bh_controller_magnitude.png",
                                      title="controller |c_ij(jw)|"))]
    if result.stable:
        files.append(str(step_response_matrix_png(result.closed_loop(),
                                                  out / "bh_closed_loop_step.png",
                                                  title="closed loop y / x",
                                                  t_final=t_final)))
    rb = result.robustness()
    if rb is not None:
        files += rb.write_pngs(out, "bh", "Boksenbom-Hood")
    return files
