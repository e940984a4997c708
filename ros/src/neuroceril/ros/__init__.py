"""The ROS 1 side of NeuroCERIL: the bridge node, the simulated Baxter and their helpers.

``convert`` (messages <-> the library's models) and ``sender`` (acknowledged commands with
timeout and retry) import no ROS module; ``master`` (re-registration after a master
restart), ``bridge_node`` and ``sim_node`` need rospy.
"""
