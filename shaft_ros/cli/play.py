"""``shaft-ros play``: publish a bag's recorded messages with their QoS and timing."""

import sys
import threading

from shaft_ros.cli import CliError
from shaft_ros.progress import Progress


def _remap(text):
    source, sep, target = text.partition(":=")
    if not sep or not source or not target:
        raise CliError(f"--remap {text!r}: expected FROM:=TO")
    return source, target


def add_arguments(parser):
    parser.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1; 0 = as fast as possible)")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    parser.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM on TO")
    parser.add_argument("--clock", nargs="?", type=float, const=40.0, metavar="HZ",
                        help="publish the bag time on /clock (default 40 Hz)")
    parser.add_argument("--start-paused", action="store_true", help="wait for ~/resume or ~/toggle_paused")


def run(args):
    if args.rate < 0:
        raise CliError(f"--rate must be >= 0, got {args.rate}")
    if args.start_offset < 0:
        raise CliError(f"--start-offset must be >= 0, got {args.start_offset}")
    if args.clock is not None and args.clock <= 0:
        raise CliError(f"--clock rate must be positive, got {args.clock}")
    remap = dict(_remap(r) for r in args.remap)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from shaft_ros.bag.player import Player
    from shaft_ros.bag.reader import BagReader

    with BagReader(args.bag) as reader:
        for line in reader.problems:
            print(f"shaft-ros play: warning: {line}", file=sys.stderr)
        unknown = set(args.topics or ()) - set(reader.topics)
        if unknown:
            raise CliError(f"{args.bag}: no topic {', '.join(sorted(unknown))} in the bag")
        rclpy.init(args=args.ros_args)
        spinner = player = None
        try:
            player = Player(reader, rate=args.rate, start_offset_s=args.start_offset, topics=args.topics,
                            remap=remap, clock_hz=args.clock, start_paused=args.start_paused)
            executor = SingleThreadedExecutor()
            executor.add_node(player)
            # Services and /clock are served beside the publishing loop, which must not wait on them.
            spinner = threading.Thread(target=executor.spin, daemon=True)
            spinner.start()
            with Progress((reader.end_ns - reader.start_ns) * 1e-9, "play", unit=" s") as progress:
                player.create_timer(0.25, lambda: progress.update(
                    player.position_s, f"x{args.rate:g} {player.published} msgs{' paused' if player.paused else ''}"))
                while True:
                    player.play(should_stop=lambda: not rclpy.ok())
                    if not args.loop or not rclpy.ok():
                        break
                if rclpy.ok():
                    player.wait_for_delivery()
        except KeyboardInterrupt:
            pass
        finally:
            # The spinning thread must end before the interpreter does, or rclpy aborts the process.
            rclpy.try_shutdown()
            if spinner is not None:
                spinner.join(timeout=5)
        print(f"{args.bag}: played {player.published if player else 0} messages", file=sys.stderr)
        return 1 if reader.problems else 0
