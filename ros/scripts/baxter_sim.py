#!/usr/bin/env python3
"""rosrun neuroceril baxter_sim.py: the simulated Baxter (see ros/README.md)."""

from neuroceril.ros.sim_node import main

if __name__ == "__main__":
    main()
