"""``shaft-ros bench``: print benchmark tables. Without a flag, the stepping kernel."""

import importlib
import os

__all__ = ["add_arguments", "run"]

SUITES = {
    "kernel": "stepping kernel vs scipy solve_ivp and a numpy RK4 (default)",
    "node": "the simulation node at 1 kHz with an independent subscriber process",
    "record": "MCAP recording and replay throughput",
    "spectrum": "offline spectra, waterfall and the live analysis node",
    "stops": "time from SIGINT / SIGTERM to exit of each long-running command, during start-up and running",
    "assess": "shaft-ros assess of the default preset, 60-130 rpm in 1 rpm steps (target < 1 min)",
    "operating_range": "the ship preset at every speed 20-130 rpm and on a run-up, healthy and each cylinder "
                       "misfiring: divergence and the largest shaft-line twist",
    "dataset": "shaft-ros dataset: 500 runs x 60 s at 200 Hz on 1 and 2 local workers and on Dask with 2",
    "misfire_ias": "the misfire_ias limit set (free-end IAS) scored over each cylinder's misfire at 105, 84 and "
                   "63 rpm and over the measuring gear's sensor faults",
}


def add_arguments(parser):
    for name, help_text in SUITES.items():
        if name != "kernel":
            parser.add_argument(f"--{name.replace('_', '-')}", dest=name, action="store_true", help=help_text)
    parser.add_argument("--all", action="store_true", help="every suite, one after the other")
    parser.add_argument("--quick", action="store_true", help="shorter runs (for a smoke check, not for figures)")
    parser.add_argument("--seconds", type=float, metavar="S",
                        help="length of the node's main 1 kHz window "
                             "(default 60; e.g. 600 for the 10-minute drift check)")


def run(args):
    # Benchmarks send DDS traffic only on this machine, in a domain of their own unless one is given.
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
    chosen = [n for n in SUITES if n != "kernel" and getattr(args, n, False)]
    if args.all:
        chosen = list(SUITES)
    elif not chosen:
        chosen = ["kernel"]
    status = 0
    for name in chosen:
        status |= importlib.import_module(f"shaft_ros.benchmarks.{name}").run(args) or 0
    return status
