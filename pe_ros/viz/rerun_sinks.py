"""Where a Rerun recording goes: an .rrd file, a spawned viewer, a headless web viewer."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import rerun as rr


@dataclass(frozen=True)
class SinkSettings:
    """Where :func:`open_recording` sends a recording: the .rrd file ``rrd_path``, a spawned native
    viewer, a served web viewer (``bind_address``:``web_port``, gRPC on ``grpc_port``)."""

    rrd_path: str = "pe_ros.rrd"      # "" = no file
    spawn: bool = False               # start the native viewer
    serve: bool = False               # headless web viewer
    bind_address: str = "127.0.0.1"   # where the served viewer listens (loopback default)
    grpc_port: int = 9876
    web_port: int = 9090


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else (shutil.which("rerun") or "rerun")


def open_recording(app_id: str, recording_id: str, settings: SinkSettings,
                   blueprint=None) -> tuple[rr.RecordingStream, subprocess.Popen | None]:  # type: ignore[no-untyped-def]
    """A recording stream writing to every requested sink; the served viewer's process."""
    rec = rr.RecordingStream(app_id, recording_id=recording_id)
    sinks: list = []
    server = None
    if settings.rrd_path:
        Path(settings.rrd_path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(settings.rrd_path))
    if settings.serve:
        # rr.serve_grpc() binds all interfaces; the CLI takes --bind, so serve through it.
        server = subprocess.Popen(
            [_rerun_cli(), "--serve-web", "--bind", settings.bind_address,
             "--port", str(settings.grpc_port), "--web-viewer-port", str(settings.web_port)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(1.0)
        sinks.append(rr.GrpcSink(f"rerun+http://{settings.bind_address}:"
                                 f"{settings.grpc_port}/proxy"))
    if settings.spawn:
        rr.spawn(port=settings.grpc_port, connect=False)
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{settings.grpc_port}/proxy"))
    if sinks:
        rec.set_sinks(*sinks, default_blueprint=blueprint)
    return rec, server


def stop_server(server: subprocess.Popen | None) -> None:
    """Stop the served viewer: the `rerun` entry point is a wrapper, so end its group."""
    if server is None or server.poll() is not None:
        return
    try:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=5)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(server.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
