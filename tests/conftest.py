"""Shared fixtures of the cross-language end-to-end tests: the built programs, free ports, and
subscriber processes that are always cleaned up."""
from __future__ import annotations

import itertools
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BUILD = REPO / "build"
NATIVE_LIB = BUILD / "native" / "lib"
PUBLISHER = BUILD / "native" / "bin" / "vrprop_scripted_publisher"
CSHARP_LISTENER = BUILD / "csharp" / "VRPropListen.exe"
VRPROP_CLI = [sys.executable, "-m", "vrprop"]


def _require(path: Path) -> Path:
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make build` first")
    return path


@pytest.fixture(scope="session")
def native_lib_dir() -> Path:
    _require(NATIVE_LIB / "libvrprop.so")
    return NATIVE_LIB


# Listeners' ports come from below Linux's ephemeral range (32768-60999), so no outgoing connection of
# another test can take one between this check and the listener's bind; each pytest-xdist worker has
# its own block, so two workers never hand out the same port.
FIRST_PORT = 20000
PORTS_PER_WORKER = 1000
_handed_out = itertools.count()


def free_port() -> int:
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
    first = FIRST_PORT + PORTS_PER_WORKER * worker
    for _ in range(PORTS_PER_WORKER):
        port = first + next(_handed_out) % PORTS_PER_WORKER
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue   # in use by something outside this suite
            return port
    raise RuntimeError(f"no free port in {first}-{first + PORTS_PER_WORKER - 1}")


def wait_listening(port: int, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    """Until something accepts TCP connections on 127.0.0.1:port (the subscriber's zenoh session is up)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"subscriber exited early with {proc.returncode}: {output(proc)[1]}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing listens on port {port} after {timeout} s")


class Processes:
    """Starts programs with their output in files (a pipe that fills up would stall them) and kills
    whatever is still running at the end of the test."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.procs: list[subprocess.Popen] = []

    def start(self, argv: list[str], env: dict[str, str] | None = None) -> subprocess.Popen:
        env = dict(os.environ, **(env or {}), LD_LIBRARY_PATH=f"{NATIVE_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}")
        n = len(self.procs)
        out, err = open(self.folder / f"{n}.out", "w+"), open(self.folder / f"{n}.err", "w+")
        p = subprocess.Popen(argv, stdout=out, stderr=err, text=True, env=env, cwd=REPO)
        p.out_file, p.err_file = out, err
        self.procs.append(p)
        return p

    def publisher(self, *args: str) -> subprocess.Popen:
        return self.start([str(_require(PUBLISHER)), *args])

    def python_listener(self, *args: str) -> subprocess.Popen:
        return self.start([*VRPROP_CLI, "listen", "--json", *args])

    def csharp_listener(self, *args: str) -> subprocess.Popen:
        return self.start(["mono", str(_require(CSHARP_LISTENER)), "--json", *args])

    def kill_all(self):
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
                p.wait()


@pytest.fixture
def processes(tmp_path):
    ps = Processes(tmp_path)
    yield ps
    ps.kill_all()


SETTLE_S = 0.5  # routes to a just-matched subscriber settle after matching


def publish(ports: list[int], messages) -> None:
    """Connects to listeners on `ports` and puts `messages`, a list of (key, encode(now_ns) -> bytes), in order,
    once every key's publisher has a match (or after 20 s)."""
    import zenoh
    config = {"mode": "peer", "connect": {"endpoints": [f"tcp/127.0.0.1:{p}" for p in ports]},
              "scouting": {"multicast": {"enabled": False}}}
    with zenoh.open(zenoh.Config.from_json5(json.dumps(config))) as session:
        publishers = {key: session.declare_publisher(key) for key in dict.fromkeys(k for k, _ in messages)}
        deadline = time.monotonic() + 20
        while not all(p.matching_status.matching for p in publishers.values()) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(SETTLE_S)
        for key, make in messages:
            publishers[key].put(make(time.time_ns()))
            time.sleep(0.005)
        time.sleep(SETTLE_S)


def output(proc: subprocess.Popen) -> tuple[str, str]:
    proc.out_file.seek(0)
    proc.err_file.seek(0)
    return proc.out_file.read(), proc.err_file.read()


def finish(proc: subprocess.Popen, timeout: float = 90.0) -> tuple[list[dict], dict]:
    """Waits for a --json listener; returns its messages and its summary."""
    proc.wait(timeout=timeout)
    out, err = output(proc)
    assert proc.returncode == 0, f"listener failed ({proc.returncode}): {err}"
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert lines and "summary" in lines[-1], f"no summary line; stderr: {err}"
    return lines[:-1], lines[-1]["summary"]
