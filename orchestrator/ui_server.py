"""`parkour registry ui`: MLflow's server on the store, run as a child process group that ends with the command.

`mlflow server` is a tree (the CLI, uvicorn's supervisor, its workers, a job runner): stopping only the process we
started leaves the workers serving the port. So the tree gets its own process group, and stopping the command
(Ctrl-C, `kill`) signals the whole group; the CLI process also gets SIGTERM if the command dies without cleaning up
(Linux `PR_SET_PDEATHSIG`)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Callable

STOP_GRACE_S = 5.0


def port_in_use(host: str, port: int) -> str:
    """Why `host:port` cannot be served ("" when it can)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds: TIME_WAIT is no conflict
        try:
            s.bind((host, port))
        except OSError as e:
            return e.strerror or str(e)
    return ""


def server_command(uri: str, artifact_root: Path | None, host: str, port: int) -> list[str]:
    cmd = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", uri, "--host", host, "--port", str(port),
           "--workers", "1"]  # one browsing user: one worker starts (and stops) in a fraction of four's time
    if artifact_root is not None:
        cmd += ["--default-artifact-root", artifact_root.as_uri()]
    return cmd


def _die_with_parent() -> None:
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _answers(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1.0) as r:
            return r.status == 200
    except OSError:
        return False


def stop_group(proc: subprocess.Popen) -> None:
    """SIGTERM to the server's process group, SIGKILL to whatever is left of it after the grace period."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + STOP_GRACE_S
    while time.monotonic() < deadline:
        try:
            proc.wait(timeout=0.1)
            os.killpg(proc.pid, 0)  # the leader is gone; are its children?
        except subprocess.TimeoutExpired:
            continue
        except ProcessLookupError:
            return
        time.sleep(0.1)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def serve(cmd: list[str], url: str, log: Path, echo: Callable[[str], None]) -> int:
    """Run the server until it exits or the command is stopped (KeyboardInterrupt, SIGTERM: see clitools); the
    server's own output goes to `log`. Returns the exit code for the command."""
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}  # browsing runs no MLflow jobs
    log.parent.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    with log.open("ab") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                start_new_session=True, preexec_fn=_die_with_parent)
    try:
        ready = False
        while proc.poll() is None:
            if not ready and _answers(url):
                ready = True
                echo(f"serving {url} (up in {time.monotonic() - start:.0f} s); Ctrl-C stops it")
            time.sleep(0.25 if not ready else 1.0)
        tail = log.read_text(errors="replace").strip().splitlines()[-1:] if log.exists() else []
        echo(f"error: the MLflow server exited with code {proc.returncode}"
             + (f": {tail[0].strip()}" if tail else "") + f" (its log: {log})")
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        stop_group(proc)
