"""Step-matched joining of inputs for lockstep nodes (pure Python).

A lockstep node computes step k once it holds every input stamped k
(e.g. the cable controller needs the state and the wrench of step k). The
plant may resend a step while the graph is still discovering itself, so
inputs can arrive twice: a step already answered is answered again with the
cached output (idempotent), older steps are dropped.
"""
from __future__ import annotations

from typing import Any, Callable, Hashable


class StepJoin:
    """Collect one message per required key for each step; fire when complete.

    ``on_complete(step, inputs: dict) -> output`` computes the answer; it is
    cached and ``publish(output)`` is called for the first completion and for
    every repeat of the last completed step.
    """

    def __init__(self, keys: list[Hashable], on_complete: Callable[[int, dict], Any],
                 publish: Callable[[Any], None], keep: int = 4):
        self.keys = keys
        self.on_complete = on_complete
        self.publish = publish
        self.keep = keep
        self.pending: dict[int, dict] = {}
        self.last_step: int | None = None
        self.last_output: Any = None

    @property
    def keys(self) -> list:
        """The inputs a step needs (settable: the payload node needs fewer in real time)."""
        return list(self._keys)

    @keys.setter
    def keys(self, keys) -> None:
        self._keys = frozenset(keys)

    def offer(self, key: Hashable, step: int, msg: Any) -> None:
        if self.last_step is not None and step <= self.last_step:
            if step == self.last_step and self.last_output is not None:
                self.publish(self.last_output)
            return
        slot = self.pending.setdefault(step, {})
        slot[key] = msg
        if slot.keys() >= self._keys:
            del self.pending[step]
            if self.pending:          # (usually empty: one step in flight)
                for old in [s for s in self.pending if s < step]:
                    del self.pending[old]
            out = self.on_complete(step, slot)
            self.last_step, self.last_output = step, out
            if out is not None:
                self.publish(out)
        elif len(self.pending) > self.keep:
            del self.pending[min(self.pending)]
