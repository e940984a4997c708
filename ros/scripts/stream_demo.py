#!/usr/bin/env python3
"""rosrun neuroceril stream_demo.py _demo:=NAME_OR_PATH [_execute:=true]: stream a .demo
file to the bridge action by action, print each updated explanation's top level, and
(with _execute) have the plan executed and print its outcome."""

import sys
import time

import rospy
from neuroceril import msg as types
from neuroceril.data import demo_path
from neuroceril.demo import load_demo
from neuroceril.ros.streamer import DemoStreamer


def main() -> int:
    rospy.init_node("stream_demo")
    name = str(rospy.get_param("~demo", "remove_red_drive_1"))
    execute = bool(rospy.get_param("~execute", True))
    demo = load_demo(name if name.endswith(".demo") or "/" in name else demo_path(name))
    outcome = []
    rospy.Subscriber("execution", types.Execution,
                     lambda m: outcome.append(m) if m.state not in ("running",) else None)
    streamer = DemoStreamer(timeout=float(rospy.get_param("~timeout", 120.0)))
    streamer.wait_connected(float(rospy.get_param("~connect_timeout", 60.0)))
    res = streamer.stream(demo, execute=execute)
    for i, (e, dt) in enumerate(zip(res.explanations, res.latencies)):
        print(f"after action {i:2d} ({dt * 1000:6.1f} ms): {', '.join(e.top_level)}")
    print(res.last.text if res.last else "(no explanation)")
    if not execute:
        return 0
    end = time.monotonic() + 120
    while not rospy.is_shutdown() and time.monotonic() < end:
        done = [m for m in outcome if m.demo == demo.name]
        if done:
            print(f"execution {done[-1].state}: {done[-1].message}")
            return 0 if done[-1].state == "succeeded" else 1
        time.sleep(0.1)
    print("no execution outcome received", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
