"""``shaft-ros waterfall BAG``: order-rpm map of a speed sweep with the model's Campbell lines and critical speeds."""

import csv
import math
import sys
from pathlib import Path

from shaft_ros.analysis.spectrum import WINDOWS
from shaft_ros.cli.common import add_model_arguments, check_output_file, params_from_args
from shaft_ros.cli.spectrum import add_run_arguments
from shaft_ros.errors import CliError
from shaft_ros.interfaces import SEGMENT_NAMES, vibration_of

__all__ = ["add_arguments", "run", "write_csv"]


def add_arguments(parser):
    parser.add_argument("bag", help="rosbag2 directory or .mcap file of a speed sweep")
    add_run_arguments(parser)
    parser.add_argument("--channel", metavar="NAME",
                        help=f"segment or joint (default {SEGMENT_NAMES[0]}, or an instrument topic's one joint)")
    parser.add_argument("--block-revs", type=int, default=8,
                        help="revolutions per spectrum; order resolution is 1/this (default 8)")
    parser.add_argument("--max-order", type=float, default=25.0, help="highest engine order drawn (default 25)")
    parser.add_argument("--window", choices=tuple(WINDOWS), default="hann")
    parser.add_argument("--out", metavar="PREFIX",
                        help="writes PREFIX.png and PREFIX.csv (default: waterfall_<channel> here)")
    add_model_arguments(parser)


def write_csv(path, waterfall):
    """Long format, one row per (block, order): rpm, order, hz, amplitude."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["rpm", "order", "hz", f"amplitude_{waterfall.unit}"])
        for rpm, row in zip(waterfall.rpm, waterfall.amplitude):
            writer.writerows([f"{rpm:.3f}", f"{o:.4f}", f"{o * rpm / 60:.4f}", f"{a:.6g}"]
                             for o, a in zip(waterfall.orders, row))


def run(args):
    from shaft_ros.analysis.plots import waterfall_plot
    from shaft_ros.analysis.run_arrays import load_run
    from shaft_ros.analysis.waterfall import campbell_waterfall

    if args.block_revs < 1:
        raise CliError(f"--block-revs must be at least 1 revolution, got {args.block_revs}")
    if not (math.isfinite(args.max_order) and args.max_order > 0):
        raise CliError(f"--max-order must be a positive engine order, got {args.max_order:g}")
    # a segment topic's first segment, or an instrument topic's one joint
    channel = args.channel or (SEGMENT_NAMES[0] if vibration_of(args.topic) else Path(args.topic).name)
    prefix = Path(args.out or f"waterfall_{channel}")
    for suffix in (".csv", ".png"):
        check_output_file(prefix.with_suffix(suffix), "--out")
    run_data = load_run(args.bag, args.topic, args.start, args.end)
    if args.channel is None and not vibration_of(args.topic):
        channel = run_data.names[0]
    waterfall, direction, natural, critical = campbell_waterfall(run_data, channel, params_from_args(args),
                                                                 args.block_revs, args.max_order, args.window)
    write_csv(prefix.with_suffix(".csv"), waterfall)
    waterfall_plot(prefix.with_suffix(".png"), waterfall, f"{run_data.topic} {channel}", {direction: natural},
                   critical)
    print(f"{len(waterfall.rpm)} spectra from {waterfall.rpm.min():.1f} to {waterfall.rpm.max():.1f} rpm; "
          f"wrote {prefix.with_suffix('.png')} and {prefix.with_suffix('.csv')}", file=sys.stderr)
    for c in critical:
        print(f"critical speed: order {c.order} x {direction} mode {c.mode} ({c.frequency_hz:.2f} Hz) "
              f"at {c.rpm:.1f} rpm")
    return 0
