"""The progress protocol of long work: a :data:`Tracker` gives an ``update(done)`` per part
(standard library only, so that ``skillnet/`` may report progress without the simulator)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager

#: ``tracker(label, unit, total)``: a context manager that gives ``update(done, status="")``
#: for a job of ``total`` units (the CLI passes ``skillsim.terminal.progress``)
Tracker = Callable[[str, str, int], AbstractContextManager[Callable[..., None]]]


@contextlib.contextmanager
def untracked(label: str, unit: str, total: int) -> Iterator[Callable[..., None]]:
    """The :data:`Tracker` that shows nothing."""
    yield lambda *args, **kwargs: None
