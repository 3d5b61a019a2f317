"""yamabico: record, replay, fuzz and audit the Yamabico 9 Robot Control System."""

from __future__ import annotations

__version__ = "0.1.0"
