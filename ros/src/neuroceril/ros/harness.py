"""Starting a private ROS graph on loopback: a roscore on a free port and nodes started with
rosrun, as processes (used by the integration tests and benchmarks/ros_bench.py).

``ROS_MASTER_URI`` is ``http://localhost:PORT`` and ``ROS_HOSTNAME`` ``localhost``, so
nothing leaves the machine; logs go to ``logdir``, and ``ROS_HOME`` (where the bridge
keeps its journal) is ``logdir/ros_home``, so runs never see each other's journals.
The calling process's environment is updated to match, so it can then be a node of the
same graph (``rospy.init_node``).
Imports no ROS module.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
import xmlrpc.client
from pathlib import Path

__all__ = ["free_port", "sourced_env", "RosGraph"]


def free_port() -> int:
    """Return a TCP port that is free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def sourced_env(setup: Path) -> dict[str, str]:
    """Take a catkin setup.bash; return the environment after sourcing it."""
    out = subprocess.run(
        ["bash", "-c", f"source '{setup}' && env -0"], check=True, capture_output=True
    ).stdout.decode()
    return dict(item.split("=", 1) for item in out.split("\0") if "=" in item)


class RosGraph:
    """A roscore and nodes on loopback (see the module docstring)."""

    def __init__(self, setup: Path, logdir: Path) -> None:
        self.port = free_port()
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.env = dict(
            sourced_env(setup),
            ROS_MASTER_URI=f"http://localhost:{self.port}",
            ROS_HOSTNAME="localhost",
            ROS_LOG_DIR=str(self.logdir / "ros"),
            ROS_HOME=str(self.logdir / "ros_home"),
        )
        self.env.setdefault("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))
        self.env.pop("ROS_IP", None)
        os.environ.pop("ROS_IP", None)
        for key in (
            "ROS_MASTER_URI",
            "ROS_HOSTNAME",
            "ROS_LOG_DIR",
            "ROS_PACKAGE_PATH",
            "ROS_HOME",
        ):
            if key in self.env:
                os.environ[key] = self.env[key]
        self.procs: dict[str, subprocess.Popen] = {}

    @property
    def master_uri(self) -> str:
        return self.env["ROS_MASTER_URI"]

    def log(self, name: str) -> Path:
        return self.logdir / f"{name}.log"

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        """Start a process (its own session, output to logdir/NAME.log)."""
        with open(self.log(name), "ab") as fh:
            p = subprocess.Popen(
                cmd,
                env=self.env,
                stdout=fh,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        self.procs[name] = p
        return p

    def node(
        self, name: str, script: str, ns: str = "", node_name: str = "", **params: object
    ) -> subprocess.Popen:
        """rosrun neuroceril SCRIPT [__ns:=NS] [__name:=NODE_NAME] _param:=value ..."""
        args = [f"_{k}:={v}" for k, v in params.items()]
        if ns:
            args.append(f"__ns:={ns}")
        if node_name:
            args.append(f"__name:={node_name}")
        return self.start(name, ["rosrun", "neuroceril", script, *args])

    def master_pid(self) -> int | None:
        try:
            code, _, pid = xmlrpc.client.ServerProxy(self.master_uri).getPid("/probe")
            return int(pid) if code == 1 else None
        except OSError:
            return None

    def start_master(self, timeout: float = 30.0) -> None:
        """Start roscore and wait until the master answers."""
        self.start("roscore", ["roscore", "-p", str(self.port)])
        end = time.monotonic() + timeout
        while self.master_pid() is None:
            if time.monotonic() > end or self.procs["roscore"].poll() is not None:
                raise RuntimeError(f"roscore did not start; see {self.log('roscore')}")
            time.sleep(0.1)

    def restart_master(self) -> None:
        self.stop("roscore")
        time.sleep(0.5)
        self.start_master()

    def alive(self, *names: str) -> bool:
        return all(n in self.procs and self.procs[n].poll() is None for n in names)

    def stop(self, name: str) -> None:
        """Stop a process group: SIGINT, then SIGKILL after 10 s."""
        p = self.procs.pop(name, None)
        if p is None or p.poll() is not None:
            return
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5)

    def kill(self, name: str) -> None:
        """Kill a process group at once (SIGKILL: no clean-up, as a crash)."""
        p = self.procs.pop(name, None)
        if p is None or p.poll() is not None:
            return
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(5)

    def close(self) -> None:
        """Stop every node, then the master."""
        for name in [n for n in self.procs if n != "roscore"]:
            self.stop(name)
        self.stop("roscore")
