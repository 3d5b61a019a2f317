"""The burst compiled again for the machines that never run some of its statements.

Discussion: :func:`burst.run_burst` is written once, for every machine: it tests
``trace`` before it builds each event's record and ``chooser`` around each program
step (a chooser may be asked from inside a step). A machine without a chooser, and
one with tracing off, never take those branches, yet the tests cost bytecodes at
every event of every run. So the fast loop runs :data:`run_burst_plain` and
:data:`run_burst_quiet`: the same source, compiled again at import with those
statements removed from its syntax tree (line numbers kept, so tracebacks and
coverage point at ``burst.py``). The machine with a chooser runs ``run_burst``
itself. ``tests/kernel/test_fast_path.py`` holds each variant to the general path:
tracing off and on, without a chooser; ``test_choice_fast.py`` with one.
"""

from __future__ import annotations

import ast
import inspect
from collections.abc import Callable
from typing import Any, Final

from yamabico.kernel.burst import run_burst


class _Specialize(ast.NodeTransformer):
    """Drop the statements of :func:`run_burst` that a kind of machine never runs.

    Without records (tracing off): each ``if trace:`` or ``if trace and ...:``
    without an ``else``. Without a chooser: each ``if chooser is not None ...:``
    (its ``else``, if any, stays), and ``if chooser is None: A else: B`` becomes A.
    """

    def __init__(self, *, trace: bool) -> None:
        self.trace = trace

    def visit_If(self, node: ast.If) -> Any:
        test = node.test
        first = (
            test.values[0]
            if isinstance(test, ast.BoolOp) and isinstance(test.op, ast.And)
            else test
        )
        if not self.trace and _is_name(first, "trace") and not node.orelse:
            return None
        if _is_test(first, "chooser", ast.IsNot):
            return [self.visit(stmt) for stmt in node.orelse] or None
        if _is_test(test, "chooser", ast.Is):
            return [self.visit(stmt) for stmt in node.body]
        return self.generic_visit(node)

    def generic_visit(self, node: ast.AST) -> ast.AST:
        super().generic_visit(node)
        if getattr(node, "body", None) == []:  # every statement of a block was dropped
            node.body = [ast.Pass()]  # type: ignore[attr-defined]
        return node


def _is_name(node: ast.expr, name: str) -> bool:
    return isinstance(node, ast.Name) and node.id == name


def _is_test(node: ast.expr, name: str, op: type) -> bool:
    """``node`` is ``name is None`` (op ``Is``) or ``name is not None`` (``IsNot``)."""
    return (
        isinstance(node, ast.Compare)
        and _is_name(node.left, name)
        and len(node.ops) == 1
        and isinstance(node.ops[0], op)
        and isinstance(node.comparators[0], ast.Constant)
        and node.comparators[0].value is None
    )


def _specialized(burst: Callable[..., None], name: str, *, trace: bool) -> Callable[..., None]:
    """``burst`` compiled again for a machine without a chooser, with or without records.

    The same source, its line numbers kept, with the statements such a machine never
    runs removed by :class:`_Specialize`, so that it does not test ``trace`` at each
    event nor ``chooser`` at each step. It is defined as ``name`` in ``burst``'s own
    module, so that it reads the same globals (a test that patches one patches all).
    Where the source cannot be read (a frozen install), ``burst`` itself, which tests
    both.
    """
    try:
        lines, first = inspect.getsourcelines(burst)
    except (OSError, TypeError):
        return burst
    tree = ast.parse("".join(lines))
    ast.increment_lineno(tree, first - 1)
    tree = ast.fix_missing_locations(_Specialize(trace=trace).visit(tree))
    function = tree.body[0]
    assert isinstance(function, ast.FunctionDef)
    function.name = name
    space = burst.__globals__
    exec(compile(tree, burst.__code__.co_filename, "exec"), space)
    done: Callable[..., None] = space[name]
    return done


#: :func:`run_burst` for a machine without a chooser (``kernel/loop.py``).
run_burst_plain: Final = _specialized(run_burst, "run_burst_plain", trace=True)
#: The same with tracing off (``Machine(trace=False)``).
run_burst_quiet: Final = _specialized(run_burst, "run_burst_quiet", trace=False)
