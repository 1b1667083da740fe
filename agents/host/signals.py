"""What SIGTERM and SIGINT do to a run: while it compiles a Ctrl-C ends it (``CompileInterrupts``); while it
trains they stop it after the chunk in progress, with a checkpoint (``StopRequest``). Main thread only."""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import threading
import time

import jax


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class StopRequest:
    """SIGTERM / SIGINT while training: ``signum`` is set, the loop stops after the chunk. A repeat within REPEAT_S
    is the same request (launchers signal a wrapper and its group); a later one exits at once, 128 + signal."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)
    REPEAT_S = 2.0

    def __init__(self, stream=None):
        self.signum, self.t, self.stream = None, 0.0, stream

    def __call__(self, signum, frame):
        if self.signum is None:
            self.signum, self.t = signum, time.monotonic()
            print(
                f"{self.name} received: finishing the chunk in progress, then saving a checkpoint and stopping "
                f"(the same signal again, more than {self.REPEAT_S:g} s later, stops at once without that "
                f"checkpoint)",
                file=self.stream,
                flush=True,
            )
        elif time.monotonic() - self.t >= self.REPEAT_S:
            print(
                f"\n{signal.Signals(signum).name} again: stopping at once, without a checkpoint of the chunk in "
                f"progress; mjx-push train resume=<run dir> continues from the last checkpoint",
                file=self.stream,
                flush=True,
            )
            os._exit(128 + signum)

    @property
    def name(self):
        return None if self.signum is None else signal.Signals(self.signum).name

    @contextlib.contextmanager
    def installed(self):
        old = {s: signal.signal(s, self) for s in self.SIGNALS} if _main_thread() else {}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)  # None: a handler set from C


def _in_gc_callback(frame) -> bool:
    codes = {getattr(cb, "__code__", None) for cb in gc.callbacks}
    while frame is not None:
        if frame.f_code in codes:
            return True
        frame = frame.f_back
    return False


class CompileInterrupts:
    """Ctrl-C while compiling raises KeyboardInterrupt; one in a garbage-collector callback (XLA runs one while it
    compiles; Python would print it and go on) is noted, for ``raise_if_hit`` or the block's end to raise."""

    def __enter__(self):
        self.hit = False
        self.prev = signal.signal(signal.SIGINT, self._handler) if _main_thread() else None
        return self

    def _handler(self, signum, frame):
        self.hit = True
        if not _in_gc_callback(frame):
            raise KeyboardInterrupt

    def raise_if_hit(self) -> None:
        if self.hit:
            raise KeyboardInterrupt

    def __exit__(self, exc_type, exc, tb):
        if self.prev is not None:
            signal.signal(signal.SIGINT, self.prev)
        if exc_type is None and self.hit:
            raise KeyboardInterrupt
        return False


def wait_ready(tree, poll_s: float = 0.002) -> None:
    """Wait for ``tree``'s arrays by polling: Python runs signal handlers only between bytecodes, so a SIGTERM is
    answered within ``poll_s``, not after the chunk."""
    leaves = [x for x in jax.tree.leaves(tree) if isinstance(x, jax.Array)]
    while not all(x.is_ready() for x in leaves):
        time.sleep(poll_s)
