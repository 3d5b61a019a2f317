"""The default layout of a replay: the map large, the kernel's timelines beside it.

::

    ┌──────────────────────────────┬─────────────────────────┐
    │                              │ processes (state lanes) │
    │  map: walls, exit, robot,    ├─────────────────────────┤
    │  trail, sonar, obstacles,    │ occupancy per PU        │
    │  violation markers           ├─────────────────────────┤
    │                              │ buffers per PU          │
    ├──────────────────────────────┴─────────────────────────┤
    │ tabs: RCS log | graph | violations | verdict            │
    └────────────────────────────────────────────────────────┘

The trail and the violation markers show everything from the start of the run
up to the time cursor (a visible time range on those two entities); everything
else on the map shows its latest value. The time panel opens on ``sim_time``.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from yamabico.replay import graph, logtext, violations
from yamabico.replay.columns import SIM_TIME
from yamabico.replay.names import pu_entity


def _up_to_cursor() -> rrb.VisibleTimeRanges:
    """Everything from the start of the run to the time cursor, on both timelines."""
    return rrb.VisibleTimeRanges(
        [
            rrb.VisibleTimeRange(
                SIM_TIME,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            ),
            rrb.VisibleTimeRange(
                "seq",
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            ),
        ]
    )


def default_blueprint(pus: Sequence[str]) -> rrb.Blueprint:
    """The default blueprint for a machine with these PUs."""
    history = _up_to_cursor()
    world_map = rrb.Spatial2DView(
        name="Map",
        origin="/",
        contents=["+ /world/**", f"+ {violations.ENTITY}"],
        overrides={"/world/trail": history, violations.ENTITY: history},
    )
    processes = rrb.StateTimelineView(name="Processes", origin="/rcs")
    occupancy = rrb.TimeSeriesView(
        name="Occupancy",
        origin="/rcs",
        contents=[f"+ {pu_entity(pu)}/occupancy" for pu in pus],
    )
    buffers = rrb.TimeSeriesView(
        name="Buffers [bytes]",
        origin="/rcs",
        contents=[f"+ {pu_entity(pu)}/buffers" for pu in pus],
    )
    bottom = rrb.Tabs(
        rrb.TextLogView(
            name="RCS log",
            origin=logtext.LOG_ENTITY,
            rows=rrb.archetypes.TextLogRows(
                filter_by_log_level=[logtext.INFO, logtext.WARN, logtext.ERROR, "CRITICAL"]
            ),
        ),
        rrb.GraphView(name="Process graph", origin=graph.ENTITY),
        rrb.TextLogView(name="Violations", origin=violations.ENTITY),
        rrb.TextDocumentView(name="Verdict", origin=violations.SUMMARY_ENTITY),
        rrb.StateTimelineView(name="Properties", origin="/props"),
        rrb.TextDocumentView(name="Properties verdict", origin="/verify/properties"),
        rrb.TextLogView(name="Motion", origin="/world/motion"),
    )
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                world_map,
                rrb.Vertical(processes, occupancy, buffers, row_shares=[2, 1, 1]),
                column_shares=[3, 2],
            ),
            bottom,
            row_shares=[3, 1],
        ),
        rrb.TimePanel(timeline=SIM_TIME),
        collapse_panels=False,
    )
