"""The order in which a free worker takes pending trials (grasptune_sdk.bench.dispatch)."""

import pytest

from grasptune_sdk.bench.dispatch import ClassQueue
from grasptune_sdk.bench.plan import Trial


def task(cat, i):
    return (Trial("oracle", cat, 0.0, i, 100 + i), ["raw"], None)


def names(t):
    return (t[0].category, t[0].index)


def test_a_worker_stays_on_its_class_then_takes_a_class_nobody_is_on():
    q = ClassQueue([task(c, i) for c in ("a", "b", "c") for i in range(2)])
    assert len(q) == 6
    assert names(q.take(None, set())) == ("a", 0)  # fresh worker: plan order
    assert names(q.take(None, {"a"})) == ("b", 0)  # second fresh worker: a class the first is not on
    assert names(q.take("b", {"a"})) == ("b", 1)  # stays on its class
    assert names(q.take("b", {"a"})) == ("c", 0)  # its class is done: the first free class, not a's
    assert names(q.take("a", {"c"})) == ("a", 1)
    assert names(q.take("a", {"c"})) == ("c", 1)  # nothing free: shares c rather than idle
    assert not q and len(q) == 0
    with pytest.raises(IndexError):
        q.take("a", set())


def test_a_task_put_back_runs_next_in_its_class():
    q = ClassQueue([task("a", 0), task("a", 1), task("b", 0)])
    first = q.take(None, set())
    q.put_back(first)
    assert names(q.take(None, set())) == ("a", 0)
    q.take("a", set())  # a empties
    q.put_back(task("a", 1))
    assert names(q.take("b", set())) == ("b", 0) and names(q.take(None, set())) == ("a", 1)
