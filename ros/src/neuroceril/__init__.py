"""NeuroCERIL in a catkin workspace: one namespace package ``neuroceril`` made of the
library (installed by pip), the generated messages (``neuroceril.msg``, ``neuroceril.srv``)
and the ROS nodes (``neuroceril.ros``, in ros/src)."""

from pkgutil import extend_path

__path__ = extend_path(__path__, __name__)
