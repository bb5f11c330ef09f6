"""Worker processes that never take the CPU from the window's frame.

The whole-mesh crossing check after a stroke runs in a worker process of
its own (:mod:`curlsculpt.app.checker`); it is exact and slow (seconds on
large meshes) and may still run when the user starts the next stroke.
On a machine with few cores such a process, at the window's priority,
takes a core from the engine's two-thread kernels and from the draw.

Decision: the worker lowers its own priority to the idle scheduling
class (Linux ``SCHED_IDLE``: it runs only on a core nothing else wants),
or where that is missing to the lowest nice value.  Only a process of its
own does this: a thread of the window's process at idle priority can be
preempted while it holds Python's GIL and stall the window, so the live
check on a thread gives the CPU back by pausing instead
(:mod:`curlsculpt.app.live_check`).
"""
from __future__ import annotations

import os


def lower_priority() -> str:
    """Put the calling process (a worker; call it before it starts threads) at the lowest CPU priority.

    Returns
    -------
    str
        What was set: ``"idle"`` (the ``SCHED_IDLE`` class, which threads
        started later inherit), ``"nice"`` (nice value 19), or
        ``"unchanged"`` where the platform offers neither.
    """
    policy = getattr(os, "SCHED_IDLE", None)
    if policy is not None and hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, policy, os.sched_param(0))
            return "idle"
        except OSError:
            pass
    if hasattr(os, "setpriority") and hasattr(os, "PRIO_PROCESS"):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, 19)
            return "nice"
        except OSError:
            pass
    return "unchanged"
