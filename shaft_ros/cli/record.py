"""``shaft-ros record``: record topics into a rosbag2 MCAP bag until SIGINT or SIGTERM."""

import sys

from shaft_ros.bag.writer import COMPRESSIONS
from shaft_ros.cli import CliError


def add_arguments(parser):
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="bag directory to create")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to record")
    which.add_argument("-a", "--all", action="store_true", help="every topic, including ones that appear later")
    parser.add_argument("--max-duration", type=float, metavar="S", help="start a new file after S seconds")
    parser.add_argument("--max-size", type=int, metavar="BYTES", help="start a new file past this size")
    parser.add_argument("--compression", choices=COMPRESSIONS, default="zstd", help="chunk compression (default zstd)")


def run(args):
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from shaft_ros.bag.recorder import Recorder
    from shaft_ros.bag.writer import BagWriter

    for name, value in (("--max-duration", args.max_duration), ("--max-size", args.max_size)):
        if value is not None and value <= 0:
            raise CliError(f"{name} must be positive, got {value}")
    writer = BagWriter(args.output, compression=args.compression, max_duration_s=args.max_duration,
                       max_size_bytes=args.max_size)
    try:
        rclpy.init(args=args.ros_args)  # its SIGINT/SIGTERM handlers end the spin below
        node = Recorder(writer, None if args.all else args.topics)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    finally:
        writer.close()
        rclpy.try_shutdown()
    print(f"{args.output}: {writer.message_count} messages", file=sys.stderr)
    return 0
