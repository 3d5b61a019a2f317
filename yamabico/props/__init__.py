"""User properties: temporal properties of a run, checked over its trace.

The language has HPL's shape (``scope: pattern``, ``docs/properties.md``); the
package reads the trace only, like the verifier::

    from yamabico.props import check
    report = check("logs/maze-s0.mcap", "scenarios/props/walw.props")
    assert report.ok, report.failed
"""

from __future__ import annotations

from yamabico.props.api import check, load, properties, validate
from yamabico.props.checker import PropsChecker
from yamabico.props.language import Property
from yamabico.props.parser import PropertyError, PropertySyntaxError, parse
from yamabico.props.report import Point, PropertyResult, Report, Witness

__all__ = [
    "Point",
    "Property",
    "PropertyError",
    "PropertyResult",
    "PropertySyntaxError",
    "PropsChecker",
    "Report",
    "Witness",
    "check",
    "load",
    "parse",
    "properties",
    "validate",
]
