"""shaft_ros: a nonlinear torsional-longitudinal model of a marine diesel propeller shafting, live on ROS 2."""

__version__ = "0.1.0"
