"""What a property can talk about: one topic per kernel event kind and per ``/sim/*``
channel, each with the trace's fields and readable derived ones.

Kernel topics are the event kinds of the trace contract (``msg_send``, ``state``,
``svc``, ...; ``/msg_send`` is accepted too, as HPL writes topics). Their fields are
the event's own (``seq``, ``t`` [us], ``pu``, ...) plus:

* ``process`` and ``name`` where the event has a ``pid``: ``"brain/WALW"``, ``"WALW"``
  (pid 0 is ``RCS``, as in docs/programs.md);
* on ``msg_send``, ``msg_deliver``, ``msg_receive``, ``link_tx`` and ``link_rx``: the
  message's ``src``, ``dst`` (``"brain/WALW"``), ``src_name``, ``dst_name``, ``key``,
  ``len`` and ``args``, its parameters decoded by :mod:`yamabico.props.messages`
  (``args.t``, ``args.d``, ``args.front``, ...). A message's later events are joined
  to its ``msg_send`` by the message id.

``/sim/*`` topics carry the simulator's samples as recorded; ``/sim/pose`` adds the
robot's ``clearance`` to the nearest wall [m] (centre distance minus the robot's
radius, from ``/sim/world``'s walls, computed exactly), ``wall_distance`` [m],
``exit_distance`` [m] and ``in_exit``; ``/sim/world`` adds ``has_exit``. A sample
has no ``seq`` of its own: witnesses give it the ``seq`` of the last kernel event
before it.

The field names of the ``/sim/*`` channels repeat ``yamabico/sim/channels.py``
(props may not import the simulator); a test keeps the two equal.
"""

from __future__ import annotations

import difflib
import math
import operator
from typing import Any, Final

import msgspec

from yamabico.props import messages
from yamabico.props.clearance import Walls, segment
from yamabico.trace.events import KINDS, Event, MsgSend, Proc

_COMMON_DERIVED: Final = ("kind", "process", "name")
_MSG_DERIVED: Final = ("src", "dst", "src_name", "dst_name", "key", "len", "args", "data")
MESSAGE_KINDS: Final = frozenset({"msg_send", "msg_deliver", "msg_receive", "link_tx", "link_rx"})


def _struct_fields(cls: type[msgspec.Struct]) -> tuple[str, ...]:
    return tuple(f.encode_name for f in msgspec.structs.fields(cls))


#: Fields of each kernel topic.
KERNEL_FIELDS: Final[dict[str, frozenset[str]]] = {
    kind: frozenset(_struct_fields(cls))
    | set(_COMMON_DERIVED)
    | (set(_MSG_DERIVED) if kind in MESSAGE_KINDS else set())
    for kind, cls in KINDS.items()
}

SIM_FIELDS: Final[dict[str, frozenset[str]]] = {
    "/sim/world": frozenset(
        {"t", "walls", "exit", "robot_radius", "obstacles", "transducers", "has_exit"}
    ),
    "/sim/pose": frozenset(
        {"t", "x", "y", "theta", "cause", "clearance", "wall_distance"}
        | {"exit_distance", "in_exit"}
    ),
    "/sim/sonar": frozenset(
        {"t", "sensor", "range", "x", "y", "direction", "half_width", "t_echo"}
    ),
    "/sim/motion": frozenset({"t", "command", "v", "omega", "duration_us", "x", "y", "theta"}),
    "/sim/obstacles": frozenset({"t", "centres"}),
}

#: Fields of ``/sim/pose`` that need the world's walls.
POSE_DERIVED: Final = frozenset({"clearance", "wall_distance", "exit_distance", "in_exit"})

#: Fields under which any sub-field may be asked for (``svc``'s ``args`` are per SVC).
OPEN_FIELDS: Final = frozenset({("svc", "args"), ("proc", "children"), ("proc", "servers")})

TOPICS: Final[tuple[str, ...]] = tuple(KERNEL_FIELDS) + tuple(SIM_FIELDS)


def canonical(topic: str) -> str | None:
    """The topic's canonical name (``/msg_send`` -> ``msg_send``), or None if unknown."""
    if topic in SIM_FIELDS or topic in KERNEL_FIELDS:
        return topic
    bare = topic.removeprefix("/")
    return bare if bare in KERNEL_FIELDS else None


def suggest(word: str, choices: Any) -> str:
    """``; did you mean 'x'?`` or nothing."""
    close = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def fields_of(topic: str) -> frozenset[str]:
    """The top-level field names of a canonical topic."""
    return KERNEL_FIELDS.get(topic) or SIM_FIELDS[topic]


def check_field(topic: str, path: tuple[str, ...]) -> str | None:
    """Why ``path`` is not a field of ``topic`` (with a suggestion), or None if it is."""
    top = path[0]
    known = fields_of(topic)
    if top not in known:
        return f"{topic} has no field {top!r}{suggest(top, known)}"
    if len(path) == 1 or (topic, top) in OPEN_FIELDS:
        return None
    if top == "args" and topic in MESSAGE_KINDS:
        if len(path) == 2 and path[1] in messages.ARG_NAMES:
            return None
        sub = ".".join(path[1:])
        return f"no message has a parameter {sub!r}{suggest(sub, messages.ARG_NAMES)}"
    return f"{topic}'s field {top!r} has no sub-field {'.'.join(path[1:])!r}"


#: Fields a lean record may hold undecoded (a :class:`Lazy`), read through ``_get``.
LAZY_FIELDS: Final = frozenset({"args"})
_NAMED: Final = frozenset({"src", "dst", "src_name", "dst_name"})
#: A message's fields that depend only on its sender, receiver and key (and the names).
HEAD_FIELDS: Final = _NAMED | {"key"}
_NO_FIELDS: Final[dict[str, Any]] = {}
Tables = dict[tuple[str, int], frozenset[tuple[str, int]]]
#: A sent message as its later events need it: its head fields (shared, never changed),
#: a free dict for the checker's answers about that head (per topic, the monitors it
#: concerns), its ``msg_send``, and the process tables of its time (names, children,
#: servers).
Sent = tuple[dict[str, Any], dict[str, Any], MsgSend, dict[tuple[str, int], str], Tables, Tables]


def _decode_args(
    ev: MsgSend, src_name: str, dst_name: str, children: Tables, servers: Tables
) -> dict[str, Any]:
    """A message's parameters, decoded by its sender, receiver and key."""
    if ev.key is None:
        return {}
    src, dst = (ev.src_pu, ev.src_pid), (ev.dst_pu, ev.dst_pid)
    if src in children.get(dst, ()):
        relation = messages.CHILD
    elif src in servers.get(dst, ()):
        relation = messages.SERVER
    else:
        relation = messages.OTHER
    layout = messages.layout(src_name, dst_name, ev.key, relation)
    if layout is None:
        return {}
    try:
        data = bytes.fromhex(ev.data)
    except ValueError:
        data = b""
    return messages.decode(data, layout, relation == messages.SERVER and src_name == "SONAR")


class Lazy:
    """A message's ``args``, decoded the first time a predicate reads them.

    Most messages a property looks at are told apart by their names and key; decoding
    every message's parameters cost more than all the rest of its fields. The
    compiled predicates read fields through ``compiler._get``, which calls
    :meth:`value`.
    """

    __slots__ = ("_ev", "_tables", "_value")

    def __init__(
        self, names: dict[tuple[str, int], str], children: Tables, servers: Tables, ev: MsgSend
    ) -> None:
        self._tables = (names, children, servers)
        self._ev = ev
        self._value: dict[str, Any] | None = None

    def value(self) -> dict[str, Any]:
        """The decoded parameters (computed once)."""
        if self._value is None:
            names, children, servers = self._tables
            ev = self._ev
            src_name = _name(names, ev.src_pu, ev.src_pid)
            dst_name = _name(names, ev.dst_pu, ev.dst_pid)
            self._value = _decode_args(ev, src_name, dst_name, children, servers)
        return self._value


def _name(names: dict[tuple[str, int], str], pu: str, pid: int) -> str:
    return "RCS" if pid == 0 else names.get((pu, pid), str(pid))


class _Plan:
    """How to build one kernel topic's lean field dict: which struct fields to take."""

    def __init__(self, kind: str, want: frozenset[str]) -> None:
        cls = KINDS[kind]
        # The keys kernel() gives: asdict's attribute names, "from_" renamed "from".
        pairs = [
            (key, f.name)
            for f in msgspec.structs.fields(cls)
            if (key := "from" if f.name == "from_" else f.name) in want
        ]
        self.names = tuple(k for k, _ in pairs)
        attrs = [a for _, a in pairs]
        self.getter = operator.attrgetter(*attrs) if attrs else None
        self.want = want
        self.kind_field = "kind" in want
        has_pid = any(f.name == "pid" for f in msgspec.structs.fields(cls))
        self.named = has_pid and bool(want & {"name", "process"})
        self.message = kind in MESSAGE_KINDS


class Context:
    """Turns trace records into the field dicts properties read; remembers what it must.

    It keeps the names of the processes (from ``proc`` events), the messages in flight
    (to join their later events to their ``msg_send``) and the world (for ``/sim/pose``).
    ``kinds`` are the kernel topics some property reads; ``join`` whether any reads a
    message event other than ``msg_send``; ``pose_derived`` whether any reads a field
    that needs the walls.
    """

    def __init__(
        self,
        *,
        join: bool,
        pose_derived: bool,
        fields: dict[str, frozenset[str]] | None = None,
    ) -> None:
        self.join = join
        #: Per kernel topic, the top-level fields some property reads; None: all of them.
        self.fields = fields
        self._plans: dict[str, _Plan] = {}
        # A message's fields are stored at its msg_send for its later events: the
        # fields any message topic reads.
        self._message_want = frozenset(
            f for k in MESSAGE_KINDS for f in (fields or {}).get(k, ()) if f in _MSG_DERIVED
        )
        self.pose_derived = pose_derived
        self.names: dict[tuple[str, int], str] = {}
        self.children: dict[tuple[str, int], frozenset[tuple[str, int]]] = {}
        self.servers: dict[tuple[str, int], frozenset[tuple[str, int]]] = {}
        self.messages: dict[int, dict[str, Any]] = {}
        #: Messages sent and not yet received, for their later events (the lean path).
        self._sent: dict[int, Sent] = {}
        #: A message's head fields per (src_pu, src_pid, dst_pu, dst_pid, key), for the
        #: names as they are now (forgotten at each ``proc`` event).
        self._heads: dict[
            tuple[str, int, str, int, int | None], tuple[dict[str, Any], dict[str, Any]]
        ] = {}
        self._head_want = self._message_want & HEAD_FIELDS
        self._tail_want = self._message_want - HEAD_FIELDS
        self.walls = Walls([])
        self.radius = 0.0
        self.exit: list[float] | None = None
        self.last_seq = 0  # of the last kernel event (0 before the first)

    def note_proc(self, ev: Proc) -> None:
        """Learn a process's name, children and servers."""
        addr = (ev.pu, ev.pid)
        # New tables, not changed ones: a message's undecoded arguments (Lazy) keep the
        # tables of its time.
        self.names = {**self.names, addr: ev.name}
        self.children = {**self.children, addr: frozenset((a[0], a[1]) for a in ev.children)}
        self.servers = {**self.servers, addr: frozenset((a[0], a[1]) for a in ev.servers)}
        self._heads = {}

    def name(self, pu: str, pid: int) -> str:
        """A process's name; ``RCS`` for pid 0, the pid as text when unknown."""
        if pid == 0:
            return "RCS"
        return self.names.get((pu, pid), str(pid))

    def message_fields(self, ev: MsgSend) -> dict[str, Any]:
        """The readable fields of a message: names, and its parameters decoded."""
        src_name = self.name(ev.src_pu, ev.src_pid)
        dst_name = self.name(ev.dst_pu, ev.dst_pid)
        return {
            "src": f"{ev.src_pu}/{src_name}",
            "dst": f"{ev.dst_pu}/{dst_name}",
            "src_name": src_name,
            "dst_name": dst_name,
            "key": ev.key,
            "len": ev.len,
            "data": ev.data,
            "args": _decode_args(ev, src_name, dst_name, self.children, self.servers),
        }

    def _lean_message(self, ev: MsgSend, want: frozenset[str]) -> dict[str, Any]:
        """:meth:`message_fields`, only the ones in ``want``; ``args`` decoded when read."""
        out: dict[str, Any] = {}
        if want & _NAMED:
            names = self.names
            pid = ev.src_pid
            src_name = "RCS" if pid == 0 else names.get((ev.src_pu, pid))
            if src_name is None:
                src_name = str(pid)
            pid = ev.dst_pid
            dst_name = "RCS" if pid == 0 else names.get((ev.dst_pu, pid))
            if dst_name is None:
                dst_name = str(pid)
            if "src" in want:
                out["src"] = f"{ev.src_pu}/{src_name}"
            if "dst" in want:
                out["dst"] = f"{ev.dst_pu}/{dst_name}"
            if "src_name" in want:
                out["src_name"] = src_name
            if "dst_name" in want:
                out["dst_name"] = dst_name
        if "key" in want:
            out["key"] = ev.key
        if "len" in want:
            out["len"] = ev.len
        if "data" in want:
            out["data"] = ev.data
        if "args" in want:
            # The tables as they are now: note_proc replaces them rather than changing
            # them, so a later proc event cannot change what this message decodes to.
            out["args"] = Lazy(self.names, self.children, self.servers, ev)
        return out

    def kernel(self, ev: Event) -> dict[str, Any]:
        """The fields of a kernel event (only those in :attr:`fields`, when it is set)."""
        kind: str = ev.__struct_config__.tag  # type: ignore[assignment]
        if self.fields is not None:
            return self.lean(ev, kind)
        rec: dict[str, Any] = msgspec.structs.asdict(ev)
        rec["kind"] = kind
        if "from_" in rec:
            rec["from"] = rec.pop("from_")
        pid = rec.get("pid")
        if pid is not None:
            name = self.name(ev.pu, pid)
            rec["name"] = rec.get("name", name) if kind == "proc" else name
            rec["process"] = f"{ev.pu}/{name}"
        if kind in MESSAGE_KINDS:
            if isinstance(ev, MsgSend):
                fields = self.message_fields(ev)
                if self.join:
                    self.messages[ev.msg] = fields
            else:
                fields = self.messages.get(rec["msg"], {})
                if kind == "msg_receive":
                    self.messages.pop(rec["msg"], None)
            rec.update(fields)
        return rec

    def lean(self, ev: Event, kind: str) -> dict[str, Any]:
        """:meth:`kernel` of an event of topic ``kind``, the fields in :attr:`fields` only
        (all of them when it is None): the same values."""
        if self.fields is None:
            return self.kernel(ev)
        plan = self._plan(kind)
        rec = _trace_fields(plan, ev, kind)
        if plan.named:
            pid = getattr(ev, "pid", None)
            if pid is not None:
                name = self.name(ev.pu, pid)
                if "name" in plan.want:
                    rec["name"] = ev.name if isinstance(ev, Proc) else name
                if "process" in plan.want:
                    rec["process"] = f"{ev.pu}/{name}"
        if plan.message:
            self._add_message(rec, self.message_head(ev, kind))
        return rec

    def message_head(self, ev: Event, kind: str) -> Sent | None:
        """A message event's :data:`Sent` (None: a later event of a message never sent);
        on ``msg_send`` it is remembered for the message's later events (when joined),
        on ``msg_receive`` forgotten. Call it once per message event, in log order.

        Its head fields (names, key, the ones some property reads) are enough to tell
        which monitors the event concerns; :meth:`message_rec` builds the rest.
        """
        if kind == "msg_send":
            send: MsgSend = ev  # type: ignore[assignment]
            ident = (send.src_pu, send.src_pid, send.dst_pu, send.dst_pid, send.key)
            memo = self._heads.get(ident)
            if memo is None:
                memo = self._heads[ident] = (self._lean_message(send, self._head_want), {})
            sent = (memo[0], memo[1], send, self.names, self.children, self.servers)
            if self.join:
                self._sent[send.msg] = sent
            return sent
        msg: int = ev.msg  # type: ignore[union-attr,assignment]
        if kind == "msg_receive":
            return self._sent.pop(msg, None)
        return self._sent.get(msg)

    def message_rec(self, ev: Event, kind: str, sent: Sent | None) -> dict[str, Any]:
        """:meth:`lean` of a message event whose :meth:`message_head` was ``sent``."""
        plan = self._plan(kind)
        rec = _trace_fields(plan, ev, kind)
        if plan.named:
            pid: int = ev.pid  # type: ignore[union-attr]
            name = self.name(ev.pu, pid)
            if "name" in plan.want:
                rec["name"] = name
            if "process" in plan.want:
                rec["process"] = f"{ev.pu}/{name}"
        self._add_message(rec, sent)
        return rec

    def _add_message(self, rec: dict[str, Any], sent: Sent | None) -> None:
        """The message's fields some property reads, in :meth:`message_fields`' order."""
        if sent is None:
            return
        head, _answers, send, names, children, servers = sent
        rec.update(head)
        want = self._tail_want
        if want:
            if "len" in want:
                rec["len"] = send.len
            if "data" in want:
                rec["data"] = send.data
            if "args" in want:
                # The tables of the message's time: note_proc replaces them rather than
                # changing them, so a later proc event cannot change what it decodes to.
                rec["args"] = Lazy(names, children, servers, send)

    def _plan(self, kind: str) -> _Plan:
        plan = self._plans.get(kind)
        if plan is None:
            plan = self._plans[kind] = _Plan(kind, self._want(kind))
        return plan

    def _want(self, kind: str) -> frozenset[str]:
        assert self.fields is not None
        return self.fields.get(kind, frozenset())

    def sample(self, topic: str, t_us: int, obj: Any) -> dict[str, Any]:
        """The fields of a ``/sim/*`` sample."""
        if isinstance(obj, msgspec.Struct):  # a sample straight from the simulator
            obj = msgspec.to_builtins(obj)
        rec: dict[str, Any] = dict(obj) if isinstance(obj, dict) else {"value": obj}
        rec.setdefault("t", t_us)
        if topic == "/sim/world":
            self.walls = Walls(
                [segment(w) for w in rec.get("walls", []) if isinstance(w, list) and len(w) == 4]
            )
            self.radius = float(rec.get("robot_radius", 0.0) or 0.0)
            ex = rec.get("exit")
            self.exit = ex if isinstance(ex, list) and len(ex) == 3 else None
            rec["has_exit"] = self.exit is not None
        elif topic == "/sim/pose" and self.pose_derived:
            x, y = float(rec.get("x", 0.0)), float(rec.get("y", 0.0))
            if self.walls:
                d = self.walls.nearest(x, y)
                rec["wall_distance"] = d
                rec["clearance"] = d - self.radius
            if self.exit is not None:
                ex, ey, er = self.exit
                rec["exit_distance"] = math.hypot(x - ex, y - ey)
                rec["in_exit"] = rec["exit_distance"] <= er
            else:
                rec["in_exit"] = False
        return rec


def _trace_fields(plan: _Plan, ev: Event, kind: str) -> dict[str, Any]:
    """The trace fields of ``ev`` that ``plan`` names, and its kind if asked for."""
    rec: dict[str, Any]
    if plan.getter is None:
        rec = {}
    elif len(plan.names) == 1:
        rec = {plan.names[0]: plan.getter(ev)}
    else:
        rec = dict(zip(plan.names, plan.getter(ev), strict=True))
    if plan.kind_field:
        rec["kind"] = kind
    return rec
