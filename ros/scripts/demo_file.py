#!/usr/bin/env python3
"""rosrun neuroceril demo_file.py NAME_OR_PATH: print the .demo file a demonstration name
stands for (a bundled name such as remove_red_drive_1, or a path to a .demo file), after
reading it; or print one line saying what is wrong and exit 2.  demo.launch runs it when
the launch file is read, so a bad demo:= stops roslaunch before any node starts."""

import sys

from neuroceril.ros.demos import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
