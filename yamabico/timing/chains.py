"""End-to-end latency of message flows A -> B -> C, observed per message.

A chain instance starts with a job of A (its release). A message A sends to B during
that job carries the instance; the job of B that receives it carries it on, and so
on; the instance ends when the job of the last process that received it ends. The
latency is that end minus A's release. Each hop (send to delivery) is timed too,
for the holistic bound of inter-PU links.

Discussion: memory is flat. Only messages in flight that carry an instance are kept
(removed when received), and one origin per process and chain.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from yamabico.timing.declared import ChainSpec
from yamabico.timing.stats import Top


@dataclass(slots=True)
class ChainTiming:
    """Counters of one chain."""

    spec: ChainSpec
    ends: list[tuple[str, int] | None] = field(default_factory=list)  # resolved (pu, pid)
    instances: int = 0
    lat_max: int | None = None
    lat_max_seq: int = 0  # the release seq of the worst instance's first job
    lat_top: Top = field(default_factory=Top)
    hop_max: list[int | None] = field(default_factory=list)  # send -> delivery, per hop [us]
    hop_seq: list[int] = field(default_factory=list)  # the delivery of each worst hop


class ChainTracker:
    """Told of releases, sends, deliveries, receives and job ends by the job deriver."""

    def __init__(self, specs: Sequence[ChainSpec]) -> None:
        self.chains = [
            ChainTiming(
                s,
                [None] * len(s.path),
                hop_max=[None] * (len(s.path) - 1),
                hop_seq=[0] * (len(s.path) - 1),
            )
            for s in specs
        ]
        # (pu, pid) -> [(chain index, position)]
        self.where: dict[tuple[str, int], list[tuple[int, int]]] = {}
        # (pu, pid, chain) -> origin (release t, release seq) of the instance its job carries
        self.origin: dict[tuple[str, int, int], tuple[int, int]] = {}
        # msg id -> (chain, position of the receiver, origin, send t)
        self.flying: dict[int, tuple[int, int, tuple[int, int], int]] = {}
        self.arrived: dict[int, tuple[int, int, tuple[int, int]]] = {}  # delivered, not received

    def named(self, pu: str, pid: int, name: str) -> None:
        """A ``proc`` event: place the process in the chains that name it."""
        for ci, c in enumerate(self.chains):
            for pos, n in enumerate(c.spec.path):
                if n == name:
                    c.ends[pos] = (pu, pid)
                    self.where.setdefault((pu, pid), []).append((ci, pos))

    def released(self, pu: str, pid: int, t: int, seq: int) -> None:
        """A job of ``pu``/``pid`` starts: a new instance of every chain it heads."""
        for ci, pos in self.where.get((pu, pid), ()):
            if pos == 0:
                self.origin[(pu, pid, ci)] = (t, seq)

    def sent(self, msg: int, src: tuple[str, int], dst: tuple[str, int], t: int) -> None:
        """``src`` sends ``msg`` to ``dst``: it carries the instance if ``dst`` is next."""
        for ci, pos in self.where.get(src, ()):
            c = self.chains[ci]
            if pos + 1 < len(c.ends) and c.ends[pos + 1] == dst:
                o = self.origin.get((src[0], src[1], ci))
                if o is not None:
                    self.flying[msg] = (ci, pos + 1, o, t)

    def delivered(self, msg: int, t: int, seq: int) -> None:
        """``msg`` is queued for its receiver: time the hop."""
        f = self.flying.pop(msg, None)
        if f is None:
            return
        ci, pos, o, t_send = f
        c = self.chains[ci]
        hop = t - t_send
        cur = c.hop_max[pos - 1]
        if cur is None or hop > cur:
            c.hop_max[pos - 1] = hop
            c.hop_seq[pos - 1] = seq
        self.arrived[msg] = (ci, pos, o)

    def received(self, msg: int, pu: str, pid: int) -> None:
        """The receiver takes ``msg``: its job carries the instance on."""
        a = self.arrived.pop(msg, None)
        if a is None:
            return
        ci, _pos, o = a
        key = (pu, pid, ci)
        if key not in self.origin:
            self.origin[key] = o

    def ended(self, pu: str, pid: int, t: int) -> None:
        """A job of ``pu``/``pid`` ends: an instance completes if it is the chain's last."""
        for ci, pos in self.where.get((pu, pid), ()):
            o = self.origin.pop((pu, pid, ci), None)
            c = self.chains[ci]
            if o is None or pos != len(c.ends) - 1:
                continue
            lat = t - o[0]
            c.instances += 1
            c.lat_top.add(lat)
            if c.lat_max is None or lat > c.lat_max:
                c.lat_max = lat
                c.lat_max_seq = o[1]
