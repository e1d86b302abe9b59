"""The names of JSBSim's stock aircraft: ``jsbsim:NAME`` on the command line, the models the
installed jsbsim package ships, and the one a name means.
"""

from __future__ import annotations

from pathlib import Path

from flightsim.jsbsim.plant import JSBSimPlantError

#: the prefix of a stock JSBSim aircraft's name on the command line
PREFIX = "jsbsim:"


def parse_name(text: str) -> str | None:
    """``NAME`` of ``jsbsim:NAME``, or None when ``text`` is not such a name."""
    if not isinstance(text, str) or not text.lower().startswith(PREFIX):
        return None
    return text[len(PREFIX):]


def stock_root() -> Path:
    """The installed jsbsim package's data folder (holds ``aircraft/`` and ``engine/``)."""
    import jsbsim

    return Path(jsbsim.get_default_root_dir())


def stock_names() -> list[str]:
    """The stock models installed (folders of ``aircraft/`` holding ``NAME/NAME.xml``)."""
    adir = stock_root() / "aircraft"
    return sorted(p.name for p in adir.iterdir() if (p / f"{p.name}.xml").is_file())


def resolve(name: str) -> str:
    """The stock model's folder name for ``name`` (exact, else the one case-insensitive match).

    Raises
    ------
    JSBSimPlantError
        One line naming the folder looked in and the models there.
    """
    adir = stock_root() / "aircraft"
    if name and "/" not in name and "\\" not in name and (adir / name / f"{name}.xml").is_file():
        return name
    names = stock_names()
    match = [n for n in names if n.lower() == str(name).lower()]
    if len(match) == 1:
        return match[0]
    raise JSBSimPlantError(f"{PREFIX}{name}: no such JSBSim aircraft (looked for {adir}/{name}/{name}.xml; "
                           f"installed: {', '.join(names)})")
