"""Where a recording goes: a file, a running viewer, a served gRPC + web viewer, or several.

The flags follow ``rr.script_add_args`` (``--save`` is spelled ``--out`` here, as every
effinav command writes a file by default). Serving binds the gRPC server, which holds the
data, to 127.0.0.1 unless ``--bind`` asks for another address, and it keeps at most
``--server-memory-limit`` of data, dropping the oldest first, so a long live run cannot eat the
machine. The SDK's web-viewer HTTP server (static viewer files, no data) cannot be bound and
listens on every interface; ``effinav replay --serve`` uses the viewer binary, which binds both.
"""

from __future__ import annotations

import argparse
import errno
import math
import re
import socket
from dataclasses import dataclass
from pathlib import Path

import rerun as rr

from app.commands.common import require_writable_file

APPLICATION_ID = "effinav"
"""One application id for every recording, so one blueprint serves all of them."""

CHECKOUT = Path(__file__).resolve().parents[1]
"""The folder above ``app/``: a checkout (it holds pyproject.toml) for an editable install, or
site-packages for an installed wheel."""


def default_recordings_dir() -> Path:
    """Where a recording goes without ``--out``: the checkout's ``recordings/`` when run from
    a checkout (the quick start), else ``recordings/`` in the working directory, since an
    installed wheel's folder is site-packages, no place for a user's files."""
    if (CHECKOUT / "pyproject.toml").is_file():
        return CHECKOUT / "recordings"
    return Path.cwd() / "recordings"


def add_sink_args(parser: argparse.ArgumentParser, default_out: bool = True) -> None:
    parser.add_argument(
        "--out", metavar="FILE.rrd",
        help="write the recording here (default: recordings/<run>-<scene>-<episode>.rrd in "
        "the checkout, or in the working directory for an installed wheel)"
        if default_out else "write the recording to this file",
    )
    if default_out:
        parser.add_argument("--no-save", action="store_true", help="write no recording file")
    parser.add_argument(
        "--connect", metavar="URL", nargs="?", const="rerun+http://127.0.0.1:9876/proxy",
        help="stream to a running viewer (default URL rerun+http://127.0.0.1:9876/proxy)",
    )
    parser.add_argument(
        "--serve", action="store_true", help="host a gRPC server and the web viewer"
    )
    add_server_args(parser, memory_limit="512MiB")


SERVER_FLAGS = {"bind": "--bind", "grpc_port": "--grpc-port", "web_port": "--web-port",
                "server_memory_limit": "--server-memory-limit"}
"""The flags that say how ``--serve`` serves, by their argparse names."""


def add_server_args(parser: argparse.ArgumentParser, memory_limit: str) -> None:
    """--bind, --grpc-port, --web-port and --server-memory-limit: how --serve serves. Their
    defaults are None so that one given without --serve can be refused (see
    :func:`server_settings`); ``memory_limit`` is the command's own default."""
    parser.add_argument("--bind", help="address --serve binds to (default 127.0.0.1)")
    parser.add_argument("--grpc-port", type=port_number,
                        help="gRPC port for --serve (default 9876)")
    parser.add_argument("--web-port", type=port_number,
                        help="web viewer port for --serve (default 9090)")
    parser.add_argument(
        "--server-memory-limit", type=memory_limit_text,
        help="how much data --serve keeps before dropping the oldest "
             f"(e.g. 512MiB, 2GiB; default {memory_limit})",
    )
    parser.set_defaults(server_memory_default=memory_limit)


def check_sink_args(args: argparse.Namespace) -> None:
    """A ValueError for sink flags that contradict each other or would be dropped; cheap, so
    a command that opens devices calls it first."""
    out = getattr(args, "out", None)
    if out is not None and getattr(args, "no_save", False):
        raise ValueError(f"--no-save writes no recording file and --out {out} writes one: "
                         "give one of them")
    server_settings(args)


def server_settings(args: argparse.Namespace) -> dict:
    """``bind``, ``grpc_port``, ``web_port`` and ``server_memory_limit`` as given, defaults
    filled in. Given without ``--serve`` they were dropped without a word (``--bind 0.0.0.0``
    served nobody): a ValueError naming them."""
    settings = {name: getattr(args, name, None) for name in SERVER_FLAGS}
    given = [SERVER_FLAGS[name] for name, value in settings.items() if value is not None]
    if given and not getattr(args, "serve", False):
        raise ValueError(f"{' and '.join(given)} {'says' if len(given) == 1 else 'say'} how "
                         "--serve serves: add --serve, or leave "
                         f"{'it' if len(given) == 1 else 'them'} out")
    defaults = SinkOptions(server_memory_limit=getattr(args, "server_memory_default",
                                                       SinkOptions.server_memory_limit))
    return {name: getattr(defaults, name) if value is None else value
            for name, value in settings.items()}


MEMORY_UNITS = ("KiB", "MiB", "GiB", "TiB", "kB", "MB", "GB", "TB", "B")
"""The byte units Rerun's memory limits take (``10KB`` and ``1G`` are refused)."""


def memory_limit_text(text: str) -> str:
    """An argparse ``type``: a memory limit Rerun takes, ``512MiB``, ``1.5GB`` or ``50%``.
    Rerun checks it only once its server starts (``replay`` then dies after printing the
    address it serves at; ``--serve`` of a run logs the error on a thread)."""
    value = text.strip()
    share = value.endswith("%")
    unit = "%" if share else next((u for u in MEMORY_UNITS if value.endswith(u)), "")
    amount = _finite(value[: len(value) - len(unit)]) if unit or value == "0" else None
    if amount is None:
        raise argparse.ArgumentTypeError(
            f"must be a size such as 512MiB, 2GiB or 1.5GB, or a share of the RAM such as "
            f"50% (units: {', '.join(MEMORY_UNITS)}), got {text!r}")
    if amount < 0 or (share and amount > 100):
        raise argparse.ArgumentTypeError(f"must be {'from 0 to 100 %' if share else 'at least 0'}"
                                         f", got {text!r}")
    return text


def _finite(text: str) -> float | None:
    try:
        number = float(text)
    except ValueError:
        return None
    return number if math.isfinite(number) else None


def port_number(text: str) -> int:
    """An argparse ``type``: a TCP port, 1..65535 (a larger one was a traceback from the
    socket layer)."""
    port = int(text)  # not an integer: argparse says "invalid port_number value"
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number from 1 to 65535, got {port}")
    return port


@dataclass
class SinkOptions:
    out: Path | None = None
    connect: str | None = None
    serve: bool = False
    bind: str = "127.0.0.1"
    grpc_port: int = 9876
    web_port: int = 9090
    server_memory_limit: str = "512MiB"

    @property
    def any(self) -> bool:
        """Whether any sink is asked for (``--no-save`` alone records nothing)."""
        return self.out is not None or bool(self.connect) or self.serve

    @classmethod
    def from_args(cls, args: argparse.Namespace, default_name: str | None) -> SinkOptions:
        check_sink_args(args)
        out = getattr(args, "out", None)
        if out is None and default_name and not getattr(args, "no_save", False):
            out = default_recordings_dir() / f"{safe_name(default_name)}.rrd"
        return cls(
            out=Path(out) if out else None,
            connect=getattr(args, "connect", None),
            serve=bool(getattr(args, "serve", False)),
            **server_settings(args),
        )


def safe_name(text: str) -> str:
    """A file-name-safe version of a run/scene/episode id."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "recording"


def open_recording(recording_id: str, options: SinkOptions, blueprint=None) -> rr.RecordingStream:
    """A RecordingStream writing to every sink the options ask for."""
    stream = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    sinks: list = []
    if options.out is not None:
        sinks.append(file_sink(options.out))
    if options.connect:
        sinks.append(rr.GrpcSink(options.connect))
    if options.serve:
        require_free_ports(options, web_address="0.0.0.0")  # the SDK's web server binds all
        sinks.append(
            rr.GrpcServerSink(
                bind_ip=options.bind, port=options.grpc_port,
                server_memory_limit=options.server_memory_limit,
            )
        )
    if not sinks:
        raise ValueError("no recording sink: give --out, --connect or --serve")
    # The default blueprint goes to every sink once; sending it again would store a second
    # blueprint in the file, and a viewer keeps any layout the user has changed since.
    try:
        stream.set_sinks(*sinks, default_blueprint=blueprint)
    except RuntimeError as exc:  # Rerun opens the file here: an unwritable --out
        raise ValueError(f"cannot open the recording ({exc})") from None
    if options.serve:
        host = "127.0.0.1" if options.bind in ("0.0.0.0", "::") else options.bind
        rr.serve_web_viewer(
            web_port=options.web_port, open_browser=False,
            connect_to=f"rerun+http://{host}:{options.grpc_port}/proxy",
        )
    return stream


def require_free_ports(options: SinkOptions, web_address: str) -> None:
    """A ValueError naming the flag when --serve cannot bind: the two ports are one, --bind
    is no address of this machine, or a port is taken. Rerun's servers only log a bind
    failure on a thread, and the run dies later with "gRPC server thread shut down"."""
    if options.grpc_port == options.web_port:
        raise ValueError(f"--grpc-port and --web-port are both {options.grpc_port}; the gRPC "
                         "server and the web viewer need a port each")
    require_free_port(options.bind, options.grpc_port, "--grpc-port")
    require_free_port(web_address, options.web_port, "--web-port")


def require_free_port(address: str, port: int, flag: str) -> None:
    """A ValueError naming ``flag`` (or --bind) when ``port`` on ``address`` cannot be bound."""
    family = socket.AF_INET6 if ":" in address else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as a server would
        try:
            probe.bind((address, port))
        except socket.gaierror as exc:  # not an address, or a name that does not resolve
            raise ValueError(f"--bind {address} is not an address ({exc.strerror})") from None
        except OSError as exc:
            if exc.errno == errno.EADDRNOTAVAIL:
                raise ValueError(f"--bind {address} is not an address of this machine "
                                 f"({exc.strerror})") from None
            raise ValueError(f"{flag} {port} on {address} is not free ({exc.strerror}); "
                             f"choose another port or stop what holds it") from None


def file_sink(out: Path) -> rr.FileSink:
    """A file sink at ``out``, its folder made if missing; a folder, or a path that cannot be
    written, is a ValueError naming it before any step runs."""
    require_writable_file(out)
    return rr.FileSink(str(out))


def serve_hint(options: SinkOptions) -> str:
    host = "127.0.0.1" if options.bind in ("0.0.0.0", "::") else options.bind
    return f"http://{host}:{options.web_port}?url=rerun%2Bhttp://{host}:{options.grpc_port}/proxy"
