"""SIGINT, SIGTERM and SIGHUP as Ctrl-C: a run stops where it is and keeps what ran.

A command that writes a run (``follower run``, ``follower teleop``) wraps it in
:func:`signals_interrupt`; the runner wraps its simulation loop in :func:`interruptible`::

    with signals_interrupt() as signals:      # the application layer
        ...build...                           # a signal here waits (pending)
        with interruptible():                 # the runner's AdvanceTo loop
            simulator.AdvanceTo(t)            # a signal here raises Interrupted
        ...write the outputs...               # a signal here waits: the files are whole
    signals.received                          # the first signal, or None

:class:`Interrupted` is a ``KeyboardInterrupt``, so every ``except KeyboardInterrupt``
(the runner keeps the partial recording) treats a ``kill`` like Ctrl-C. Outside
:func:`signals_interrupt` nothing changes: Python's own SIGINT raises ``KeyboardInterrupt``
anywhere, and SIGTERM / SIGHUP end the process as usual. Handlers are installed only in the
main thread (Python's rule); elsewhere the context does nothing.
"""

import contextlib
import signal
import threading
from dataclasses import dataclass

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """A run ended by a signal (``signum``); ``exit_code`` is the shell's 128 + signal."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)
        self.exit_code = 128 + int(signum)


@dataclass
class SignalState:
    """What :func:`signals_interrupt` saw: ``received`` is the first signal (or None)."""

    received: int | None = None
    armed: bool = False
    installed: bool = False

    @property
    def exit_code(self) -> int:
        """128 + the first signal (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP)."""
        return 128 + (self.received if self.received is not None else signal.SIGINT)


_active: SignalState | None = None


@contextlib.contextmanager
def signals_interrupt(signums=SIGNALS, respect_ignored: bool = False):
    """While active, the first of ``signums`` interrupts the simulation (in
    :func:`interruptible`) or, arriving before it, waits for it; later signals and signals
    after the simulation only are remembered, so the outputs are written whole. With
    ``respect_ignored``, a signal that is ignored on entry stays ignored (``nohup`` ignores
    SIGHUP, a non-interactive shell SIGINT for a background job: the convention that the
    caller meant it so); the sweep does that.

    Yields:
        the :class:`SignalState`.
    """
    global _active
    state = SignalState()
    if threading.current_thread() is not threading.main_thread() or _active is not None:
        yield state
        return

    def handler(signum, frame):
        if state.received is None:
            state.received = signum
        if state.armed:
            state.armed = False
            raise Interrupted(signum)

    if respect_ignored:
        signums = [s for s in signums if signal.getsignal(s) is not signal.SIG_IGN]
    previous = {s: signal.signal(s, handler) for s in signums}
    state.installed = True
    _active = state
    try:
        yield state
    finally:
        _active = None
        for s, old in previous.items():
            signal.signal(s, old)


@contextlib.contextmanager
def interruptible():
    """The code inside ends with :class:`Interrupted` on a signal (at once if one already
    came): the simulation loop. Does nothing outside :func:`signals_interrupt`."""
    state = _active
    if state is None:
        yield
        return
    if state.received is not None:
        raise Interrupted(state.received)
    state.armed = True
    try:
        yield
    finally:
        state.armed = False
