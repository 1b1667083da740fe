"""A run's four programs compiled side by side, each in a daemon thread (XLA releases the GIL), against
``shapes`` (init's state, which the others keep); ``wait(poll)`` returns them compiled."""

from __future__ import annotations

import contextlib
import threading
from typing import Any, Callable, NamedTuple

import jax


class Compiled(NamedTuple):
    init: Callable  # seed keys -> TrainState
    prefill: Callable  # TrainState -> TrainState (donated)
    train_chunk: Callable  # TrainState -> (TrainState, metrics) (donated)
    evaluate: Callable  # (agent states, eval keys) -> metrics


def matmul_precision(name: str):
    """Context to trace under a float32 matmul precision; "default" keeps JAX's."""
    return contextlib.nullcontext() if name == "default" else jax.default_matmul_precision(name)


class Compiles:
    def __init__(self, program):
        self._out: dict = {}
        self._errors: list = []
        self._threads: list = []
        self._submit("init", program.init.lower(program.seed_keys()))
        self.shapes = program.state_shapes()
        self._submit("train_chunk", program.train_chunk.lower(self.shapes))
        self._submit("evaluate", program.evaluate.lower(self.shapes.agent, program.eval_keys(0)))
        self._submit("prefill", program.prefill.lower(self.shapes))

    def _submit(self, name: str, lowered) -> None:
        def work():
            try:
                self._out[name] = lowered.compile()
            except BaseException as e:  # noqa: BLE001 - raised again by wait, in the caller's thread
                self._errors.append(e)

        t = threading.Thread(target=work, daemon=True, name=f"compile-{name}")
        t.start()
        self._threads.append(t)

    def wait(self, poll: Callable[[], Any] = lambda: None) -> Compiled:
        """The compiled programs, calling ``poll`` (it may raise) while waiting; raises the first compile error."""
        for t in self._threads:
            while t.is_alive():
                t.join(0.1)
                poll()
        if self._errors:
            raise self._errors[0]
        return Compiled(**self._out)
