"""Keep DDS traffic of a test run on this machine and in a domain of its own, so parallel runs don't cross-talk;
mark every test by what it needs, so ``pytest -m "not slow"`` runs the fast part alone."""

import os

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# CI or a developer may pin the domain; otherwise derive one from the pid (Fast DDS accepts 0-232 on localhost).
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))

# Test modules that start shaft-ros or other ROS processes and talk to them over DDS (each test seconds long).
E2E = {"test_analyze_misfire", "test_bag_ros", "test_feedback", "test_foxglove_view", "test_play_delivery",
       "test_scenario_node", "test_sim_e2e", "test_stops", "test_stress_node", "test_wire_exact"}
# Test modules with DDS nodes in this process only.
ROS = {"test_node_inprocess", "test_parameter_rules", "test_sensor_faults", "test_spectrum_node"}


def pytest_collection_modifyitems(items):
    for item in items:
        module = item.module.__name__.rpartition(".")[2]
        if module in E2E:
            for name in ("e2e", "ros", "slow"):
                item.add_marker(getattr(pytest.mark, name))
        elif module in ROS:
            item.add_marker(pytest.mark.ros)


@pytest.fixture
def context():
    """An rclpy context of the test's own (nodes made in it are independent of any other test's)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()

