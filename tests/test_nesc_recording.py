"""``flightsim nesc --rrd``: one Rerun recording per case, read back with the Rerun SDK."""

from __future__ import annotations

import numpy as np
from conftest import free_port
from flightsim.cli.main import main
from flightsim.nesc.comparison import compare, load_reference, reference_values
from flightsim.nesc.flights import fly_case
from flightsim.nesc.recording import GROUPS, case_summary_markdown, group_of
from flightsim.recording.replay import blueprint_views
from rerun.chunk import RrdReader


def _entities(reader, store) -> dict[str, int]:
    rows: dict[str, int] = {}
    for ch in reader.stream(store=store):
        if not ch.is_static:
            rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
    return rows


def test_cases_go_to_one_file_one_recording_each(tmp_path, capsys):
    out = tmp_path / "nesc.rrd"
    assert main(["nesc", "01", "07", "--rrd", str(out)]) == 1  # case 7 has no reference data: not a pass
    assert f"wrote {out}" in capsys.readouterr().out
    reader = RrdReader(out)
    stores = reader.recordings()
    assert len(stores) == 2
    traj = fly_case("01")
    refs = load_reference("01")
    cmp = compare(traj, refs)
    by_case = {}
    for st in stores:
        rows = _entities(reader, st)
        key = "01" if any(e.startswith("/check/") for e in rows) else "07"
        by_case[key] = rows
    one = by_case["01"]
    # every compared signal has its check, ours and each participant's series, all their rows
    for s in cmp.signals:
        ent = s.name.replace("/", "_")
        n_ok = int((np.isfinite(reference_values(refs, s.name, traj.t)).sum(axis=0) >= 2).sum())
        assert one[f"/check/{ent}"] == n_ok
        assert one[f"/signals/{ent}/flightsim"] == traj.t.size
        for sim, r in refs.items():
            if s.name in r:
                assert one[f"/signals/{ent}/{sim}"] == int(np.isfinite(r[s.name]).sum())
    # case 7 has no participants here: its own signals only, nothing to check
    assert not any(e.startswith("/check/") for e in by_case["07"])
    assert all(e.endswith("/flightsim") for e in by_case["07"])
    kinds = {k for k, _ in blueprint_views(out)}
    assert {"TimeSeries", "3D", "TextDocument"} <= kinds


def test_summary_names_the_verdict_and_the_closest_participant():
    traj = fly_case("01")
    cmp = compare(traj, load_reference("01"))
    md = case_summary_markdown(traj, cmp)
    assert "verdict: **PASS**" in md and f"closest participant: {cmp.closest[0]}" in md
    assert md.count("\n| ") == len(cmp.signals) + 1  # header + a row per signal
    assert "not compared" in case_summary_markdown(fly_case("07"), None)


def test_every_signal_has_a_tab():
    names = list(fly_case("01").columns)
    tabs = {group_of(n) for n in names if n != "time"}
    assert tabs <= {g for g, _ in GROUPS} and len(tabs) >= 4
    assert group_of("eulerAngle_deg_Yaw") == "attitude and rates"
    assert group_of("somethingElse") == GROUPS[-1][0]


def test_recording_to_nothing_is_a_clear_error(capsys):
    assert main(["nesc", "01", "--connect", f"rerun+http://127.0.0.1:{free_port()}/proxy"]) == 2
    assert "no Rerun viewer is listening" in capsys.readouterr().err


def test_an_interrupted_run_keeps_the_cases_it_finished(tmp_path, capsys, monkeypatch):
    """Ctrl-C while case 02 flies: case 01, recorded as it finished, is at --rrd; one line, 130."""
    import tempfile

    import flightsim.cli.nesc as cli_nesc

    fly = cli_nesc.fly_case

    def stop_at_02(cid, **kw):
        if cid == "02":
            raise KeyboardInterrupt
        return fly(cid, **kw)

    monkeypatch.setattr(cli_nesc, "fly_case", stop_at_02)
    out = tmp_path / "nesc.rrd"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    assert main(["nesc", "01", "02", "--rrd", str(out)]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flightsim: interrupted; recording written to {out}"]
    reader = RrdReader(out)
    assert len(reader.recordings()) == 1
    assert not list(tmp.iterdir())  # the run's temporary folder is gone
