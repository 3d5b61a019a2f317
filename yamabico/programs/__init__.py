"""The paper's processes, written against the public kernel API only.

WALW (walk along left walls) is the main process; FLW (follow left walls) and
MF (monitor front) are its children; CD (change direction) is FLW's child. SONAR
and LEG serve them on the sonar and leg PUs. ``relay`` is the kernel-only demo.
"""

from __future__ import annotations

from yamabico.programs.cd import cd
from yamabico.programs.flw import flw
from yamabico.programs.leg import leg
from yamabico.programs.mf import mf
from yamabico.programs.relay import child as relay_child
from yamabico.programs.relay import parent as relay_parent
from yamabico.programs.sonar import sonar
from yamabico.programs.walw import walw

__all__ = ["cd", "flw", "leg", "mf", "relay_child", "relay_parent", "sonar", "walw"]
