"""``effinav replay``: open a recording in the native viewer, or serve it to a browser.

Both start Rerun's viewer binary itself, not the ``rerun`` console script: that script is a
wrapper whose death leaves the real viewer running, so stopping it would orphan the viewer.
``--serve`` runs it as ``--serve-web``: a gRPC server holding at most
``--server-memory-limit`` and the web viewer, both bound to 127.0.0.1 unless ``--bind`` says
otherwise (the SDK's own web server cannot be bound, the binary's can). The recording keeps
the blueprint it was saved with. Ctrl-C (or SIGTERM) stops the viewer and waits for it.
A killed run's file, whose last message is torn, is served up to that message.
Live runs use the SDK sinks instead: ``effinav run ... --serve`` or ``--connect URL``.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from app.commands.common import add_parser
from app.recording_reader import is_torn, whole_messages_copy
from app.sinks import (
    SinkOptions,
    add_server_args,
    require_free_ports,
    serve_hint,
    server_settings,
)

VIEWER_STOP_S = 5.0
"""How long the viewer gets to exit after Ctrl-C before it is killed."""


def register(sub) -> None:
    parser = add_parser(
        sub, "replay", "Open a recording in the Rerun viewer, or serve it to a browser.",
        "effinav replay recordings/frontier-generated_3-0.rrd --serve   (then open the URL)",
    )
    parser.add_argument("recording", metavar="FILE.rrd", help="recording to open")
    parser.add_argument("--serve", action="store_true",
                        help="serve it over gRPC with the web viewer instead of a native window")
    add_server_args(parser, memory_limit="1GiB")
    parser.set_defaults(handler=main)


def main(args) -> int:
    settings = server_settings(args)
    path = Path(args.recording)
    if not path.is_file():
        raise FileNotFoundError(f"no recording at {path}")
    with tempfile.TemporaryDirectory() as tmp:
        if is_torn(path):
            print(f"replay: {path} ends in a torn message (a killed run); serving its whole "
                  "messages", file=sys.stderr)
            path = whole_messages_copy(path, Path(tmp))
        if args.serve:
            options = SinkOptions(**settings)
            require_free_ports(options, web_address=options.bind)  # the binary binds both
            command = [viewer_binary(), "--serve-web", "--bind", options.bind,
                       "--port", str(options.grpc_port),
                       "--web-viewer-port", str(options.web_port),
                       "--server-memory-limit", options.server_memory_limit, str(path)]
            print(f"serving {args.recording} at {serve_hint(options)}  (Ctrl-C to stop)",
                  flush=True)
        else:
            command = [viewer_binary(), str(path)]
        return run_viewer(command)


def viewer_binary() -> str:
    """The real viewer executable the ``rerun`` console script would start."""
    if "RERUN_CLI_PATH" in os.environ:
        return os.environ["RERUN_CLI_PATH"]
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise FileNotFoundError("the Rerun viewer is not installed (pip install rerun-sdk)")
    binary = Path(spec.origin).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if not binary.is_file():
        raise FileNotFoundError(f"the Rerun viewer binary is missing at {binary}")
    return str(binary)


def run_viewer(command: list[str]) -> int:
    """Run the viewer until it exits; on Ctrl-C (or SIGTERM) stop it and wait for it."""
    viewer = subprocess.Popen(command)
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        return viewer.wait()
    except KeyboardInterrupt:
        viewer.terminate()
        try:
            viewer.wait(timeout=VIEWER_STOP_S)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait()
        print("replay: viewer stopped", file=sys.stderr)
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt
