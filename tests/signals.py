"""Subprocesses that a test interrupts with Ctrl-C (SIGINT)."""

from __future__ import annotations

import signal


def default_sigint() -> None:
    """``preexec_fn`` for a child the test will send SIGINT: give it the default handler, as a
    terminal does. A shell that starts a job in the background (``nohup ... &``, some CI
    runners) hands it SIGINT *ignored*, the child inherits that, and the app rightly respects
    an ignored SIGINT, so without this the test would measure how it was launched."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
