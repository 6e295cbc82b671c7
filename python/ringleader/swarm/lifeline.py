"""Every process the orchestrator starts (robots, standby interpreters, relays, routers) dies
with it, a SIGKILLed orchestrator included: the child asks the kernel for SIGKILL when its
parent dies (PR_SET_PDEATHSIG, Linux), first thing in its ``main``.

Decision (session 10): the child does this itself, told by an environment variable
(:func:`child_env`). The orchestrator used to do it with ``preexec_fn``, Python code run in the
forked child before exec. Python's documentation says that is not safe in a process with threads,
and the orchestrator has Zenoh's threads: one run here hung for good. The forked child sat on a
lock that another thread had held when it was forked, and the orchestrator waited for its exec.
Without ``preexec_fn``, subprocess runs no Python code between fork and exec. If the
orchestrator dies before the child has asked (while the child is still starting), the child
sees that its parent is no longer the one that started it and kills itself.
"""

from __future__ import annotations

import os
import signal

__all__ = ["ENV", "child_env", "hold_on"]

#: The orchestrator's pid, for the child to check against its parent.
ENV = "RINGLEADER_DIE_WITH"
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def child_env(env: dict) -> dict:
    """``env`` for a child that is to die with this process (call Popen from the main thread:
    the kernel's signal comes when the thread that started the child ends)."""
    env[ENV] = str(os.getpid())
    return env


def hold_on() -> None:
    """In a child started with :func:`child_env`: SIGKILL when the parent dies, or now if it
    already has. Does nothing when the variable is not set (a process started by hand). The
    variable is removed, so that a process this one starts does not inherit it."""
    value = os.environ.pop(ENV, None)
    if not value:
        return
    try:
        parent = int(value)
    except ValueError:
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: no parent-death signal
        return
    if os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGKILL)
