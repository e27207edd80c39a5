"""Which pending trial a free local worker takes next: preferably one of the object class it ran last.

A worker that moves to another object class compiles that class's MuJoCo model and uploads it to its GL
context (~0.5 s together on this project's 2-core box), and a scene it has not run yet is settled and
occluded anew (~0.25 s); a worker that stays on its class reuses all of it (``SimWorld``'s model cache, the
settled-state cache, the occluder). Handing trials out strictly in plan order to whichever worker is free
spreads every class over every worker, so each worker repeats that work for most classes: on issue 14's
80-trial workload (20 classes), two workers switched class 39 times against one worker's 20, and 21 times
with this dispatch (``benchmarks/eval_scaling.py`` prints the counts). So a free worker takes, in this order:

1. the next trial of the class it ran last (plan order within a class keeps a scene's generators back to
   back, so the settled scene is reused too);
2. the first trial of a class no other worker is on;
3. the first trial left: near the end of a run a second compile costs less than an idle worker.

The order in which trials execute never changes a row: a trial's outcome depends only on its seed
(``tests/bench/test_rows_unchanged.py`` reproduces the recorded rows in-process and, slow tier, through two
workers; ``tests/bench/test_pool.py`` checks the affinity itself).
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Hashable, Iterable

if TYPE_CHECKING:
    from .pool import Task


def task_class(task: "Task") -> str:
    """The affinity key of a task: its object class (what a worker compiles and caches)."""
    return task[0].category


def busy_classes(last_class: dict[Hashable, str], worker: Hashable, running: Iterable["Task"]) -> set[str]:
    """The classes other workers are on, for :meth:`ClassQueue.take`: the last class of every worker but
    ``worker`` (``last_class`` maps a worker to the class of the task it finished last) and the class of every
    task still running."""
    return {c for w, c in last_class.items() if w != worker} | {task_class(t) for t in running}


class ClassQueue:
    """Pending tasks grouped by object class, each class in plan order, classes in order of first appearance."""

    def __init__(self, tasks: Iterable["Task"] = ()) -> None:
        self._by_class: dict[str, deque["Task"]] = {}
        for task in tasks:
            self._by_class.setdefault(task_class(task), deque()).append(task)

    def __len__(self) -> int:
        return sum(len(q) for q in self._by_class.values())

    def __bool__(self) -> bool:
        return bool(self._by_class)

    def take(self, last_class: str | None, busy_classes: set[str]) -> "Task":
        """The next task for a worker that last ran ``last_class`` (None: a fresh worker) while other workers
        are on ``busy_classes`` (see the module docstring for the order). Raises IndexError when empty."""
        if not self._by_class:
            raise IndexError("take from an empty ClassQueue")
        if last_class in self._by_class:
            return self._pop(last_class)
        free = next((c for c in self._by_class if c not in busy_classes), None)
        return self._pop(free if free is not None else next(iter(self._by_class)))

    def put_back(self, task: "Task") -> None:
        """Return a task that was taken but never ran to the front of its class."""
        cls = task_class(task)
        if cls in self._by_class:
            self._by_class[cls].appendleft(task)
        else:  # its class emptied meanwhile: it goes first, as it was taken early
            self._by_class = {cls: deque([task]), **self._by_class}

    def _pop(self, cls: str) -> "Task":
        q = self._by_class[cls]
        task = q.popleft()
        if not q:
            del self._by_class[cls]
        return task
