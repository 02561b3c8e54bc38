"""A signal during training stops it at the end of the step in progress, with a checkpoint there.

Without this a stopped run kept only its last periodic checkpoint (up to checkpoint_every - 1 steps
lost). Inside `StopAtStepEnd` the first SIGINT or SIGTERM is only recorded; the training loop asks
`pending` after each step, saves a checkpoint at that step (a whole step: the weights, optimiser,
EMA, scheduler and RNG all after it, so `--resume` goes on exactly as an unstopped run would), then
calls `forward`, which hands the signal to the handler that was installed before (the CLI's: one
line, exit 130 / 143; the default one where there is none). A second signal is handed on at once:
Ctrl-C twice stops now. Only in the main thread of a single process: a rank of a distributed run
cannot save alone, and signals reach only the main thread.
"""
from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopAtStepEnd:
    def __init__(self, enabled: bool = True):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.signum: int | None = None
        self._before: dict[int, object] = {}

    def __enter__(self) -> "StopAtStepEnd":
        if self.enabled:
            for s in SIGNALS:
                self._before[s] = signal.getsignal(s)
                signal.signal(s, self._record)
        return self

    def __exit__(self, *exc) -> None:
        self._restore()

    @property
    def pending(self) -> bool:
        return self.signum is not None

    def forward(self) -> None:
        """Hand the recorded signal on (see the module docstring); nothing if none came."""
        if self.signum is not None:
            self._hand_on(self.signum)

    def _record(self, signum, frame) -> None:
        if self.signum is not None:          # the second one: now
            self._hand_on(signum)
        self.signum = signum

    def _hand_on(self, signum: int) -> None:
        handler = self._before.get(signum, signal.SIG_DFL)
        self._restore()
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)          # the default action, now restored
        # SIG_IGN: ignored, as before

    def _restore(self) -> None:
        for s, h in self._before.items():
            signal.signal(s, h)
        self._before = {}
