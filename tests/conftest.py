"""Keep DDS traffic of a test run on this machine and in a domain of its own, so parallel runs don't cross-talk."""

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# CI or a developer may pin the domain; otherwise derive one from the pid (Fast DDS accepts 0-232 on localhost).
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
