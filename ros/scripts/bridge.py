#!/usr/bin/env python3
"""rosrun neuroceril bridge.py: the NeuroCERIL bridge node (see ros/README.md)."""

from neuroceril.ros.bridge_node import main

if __name__ == "__main__":
    main()
