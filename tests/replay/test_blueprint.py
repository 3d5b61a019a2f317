"""The default blueprint: the map, the kernel's timelines beside it, the log and graph in tabs."""

from __future__ import annotations

from pathlib import Path

from tests.replay.helpers import kernel_events, read_blueprint, replay_to


def test_the_file_carries_the_default_blueprint(tmp_path: Path) -> None:
    path = tmp_path / "bp.rrd"
    replay_to(path, kernel_events(until_us=5_000))
    bp = read_blueprint(path)
    views = {
        c["ViewBlueprint:display_name"][0]: (
            c["ViewBlueprint:class_identifier"][0],
            c["ViewBlueprint:space_origin"][0],
        )
        for c in bp.values()
        if "ViewBlueprint:class_identifier" in c
    }
    assert views == {
        "Map": ("2D", "/"),
        "Processes": ("StateTimeline", "/rcs"),
        "Occupancy": ("TimeSeries", "/rcs"),
        "Buffers [bytes]": ("TimeSeries", "/rcs"),
        "RCS log": ("TextLog", "/rcs/log"),
        "Process graph": ("Graph", "/rcs/graph"),
        "Violations": ("TextLog", "/verify/violations"),
        "Verdict": ("TextDocument", "/verify/summary"),
        "Properties": ("StateTimeline", "/props"),
        "Properties verdict": ("TextDocument", "/verify/properties"),
        "Motion": ("TextLog", "/world/motion"),
    }
    queries = [c["ViewContents:query"] for c in bp.values() if "ViewContents:query" in c]
    assert ["+ /rcs/brain/occupancy", "+ /rcs/sonar/occupancy"] in queries
    assert ["+ /world/**", "+ /verify/violations"] in queries


def test_the_trail_and_the_markers_show_the_run_up_to_the_cursor(tmp_path: Path) -> None:
    path = tmp_path / "bp.rrd"
    replay_to(path, kernel_events(until_us=5_000))
    bp = read_blueprint(path)
    for entity in ("world/trail", "verify/violations"):
        (ranges,) = [
            c["VisibleTimeRanges:ranges"]
            for e, c in bp.items()
            if e.endswith(f"/ViewContents/overrides/{entity}/visualizers")
        ]
        assert {r["timeline"] for r in ranges} == {"sim_time", "seq"}
        for r in ranges:
            assert r["range"]["start"] is None  # infinite: from the start of the run
            assert r["range"]["end"] == 0  # up to the time cursor
