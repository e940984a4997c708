#!/usr/bin/env python3
"""rosrun neuroceril stream_demo.py _demo:=NAME_OR_PATH [_execute:=true]: stream a .demo
file to the bridge action by action, print each updated explanation's top level, and
(with _execute) execute the plan through the bridge's execute action, printing every
command sent and its outcome.  Exit status 0 when everything succeeded, 1 when the
bridge refused something or the execution did not succeed, 2 for bad parameters.
_end_launch:=true (demo.launch) ends the roslaunch that started it when done."""

import os
import signal
import sys
from pathlib import Path

import rospy
from neuroceril.ros.demos import load_named_demo
from neuroceril.ros.params import ParamError, flag, number, text
from neuroceril.ros.streamer import DemoStreamer, ExecuteClient, StreamError


def say(line: str) -> None:
    print(line, flush=True)


def end_launch() -> None:
    """Ask the roslaunch that started this node to shut everything down (SIGINT, as a
    Ctrl-C would), so demo.launch ends without a 'REQUIRED process has died' alarm."""
    parent = os.getppid()
    try:
        cmdline = Path(f"/proc/{parent}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return
    if any(part.endswith(b"roslaunch") for part in cmdline[:2]):
        os.kill(parent, signal.SIGINT)


def run() -> int:
    def get(name, default):
        return rospy.get_param("~" + name, default)

    try:
        name = text(get, "demo", "remove_red_drive_1")
        execute = flag(get, "execute", True)
        timeout = number(get, "timeout", 120.0, strict=True)
        connect = number(get, "connect_timeout", 60.0, strict=True)
        demo = load_named_demo(name)
    except (ParamError, ValueError) as err:
        rospy.logfatal("stream_demo: %s", err)
        return 2
    streamer = DemoStreamer(timeout=timeout)
    try:
        streamer.wait_connected(connect)
    except TimeoutError as err:
        say(f"stream_demo: {err}")
        return 1
    say(f"streaming {demo.name}: {len(demo.actions)} actions")
    try:
        res = streamer.stream(
            demo,
            on_action=lambda i, e, dt: say(
                f"after action {i:2d} ({dt * 1000:6.1f} ms): {', '.join(e.top_level)}"
            ),
        )
    except StreamError as err:
        say(f"stream_demo: {err}")
        return 1
    say(res.last.text.rstrip() if res.last else "(no explanation)")
    if not execute:
        return 0
    client = ExecuteClient()
    if not client.wait_server(connect):
        say("stream_demo: the bridge's execute action is not available")
        return 1
    say("executing the plan on the robot:")
    try:
        _, result = client.run(
            lambda fb: say(
                f"  command {fb.index + 1}/{fb.total} {fb.command.primitive}[{fb.command.arm}]"
                f"({', '.join(fb.command.args)}): {fb.outcome}"
                f"{' (' + fb.message + ')' if fb.message and fb.outcome != 'accepted' else ''}"
            ),
            timeout=timeout,
        )
    except TimeoutError as err:
        say(f"stream_demo: {err}")
        return 1
    say(f"execution {result.state}: {result.message}")
    return 0 if result.state == "succeeded" else 1


def main() -> int:
    rospy.init_node("stream_demo")
    code = run()
    if rospy.get_param("~end_launch", False):
        end_launch()
    return code


if __name__ == "__main__":
    sys.exit(main())
