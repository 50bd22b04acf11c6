"""``shaft-ros spectrum BAG``: order spectra of a recorded run, as a peak table, JSON, CSV or the paper's panels."""

import csv
import json
import sys

from shaft_ros.interfaces import TOPIC_LONGITUDINAL


def add_arguments(parser):
    parser.add_argument("bag", help="rosbag2 directory or .mcap file")
    add_run_arguments(parser)
    parser.add_argument("--channel", action="append", metavar="NAME", help="segment to analyse (repeatable; default: all)")
    parser.add_argument("--window", choices=("hann", "flattop", "rect"), default="hann",
                        help="FFT window; flattop reads amplitudes between bins best (default: hann)")
    parser.add_argument("--method", choices=("auto", "fft", "order-tracking"), default="auto",
                        help="auto: time FFT at steady speed, computed order tracking when the speed varies by over 1 %%")
    parser.add_argument("--max-order", type=float, default=25.0, help="highest engine order in tables and plots (default 25)")
    parser.add_argument("--peaks", type=int, default=6, help="peaks listed per channel (default 6)")
    out = parser.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the peaks as JSON")
    out.add_argument("--csv", action="store_true", help="print the peaks as CSV")
    parser.add_argument("--plot", metavar="FILE.png", help="draw time response, phase diagram and spectrum per channel")


def add_run_arguments(parser):
    """Arguments shared by the commands that read one vibration topic of a bag."""
    parser.add_argument("--topic", default="/" + TOPIC_LONGITUDINAL, help="JointState vibration topic (default /shaft/longitudinal)")
    parser.add_argument("--start", type=float, metavar="S", help="start [s] from the beginning of the recording")
    parser.add_argument("--end", type=float, metavar="S", help="end [s] from the beginning of the recording")


def peak_rows(spectra, count, max_order):
    """(channel, Peak) for the ``count`` largest peaks up to ``max_order`` of each spectrum in ``spectra``."""
    from shaft_ros.analysis.peaks import find_peaks

    return [(name, p) for name, s in spectra.items() for p in find_peaks(s, count=count, max_order=max_order)]


def run(args):
    from shaft_ros.analysis.run_data import load_run
    from shaft_ros.analysis.run_spectrum import channel_spectra, choose_method
    from shaft_ros.benchmarks.table import format_table

    run_data = load_run(args.bag, args.topic, args.start, args.end)
    names = args.channel or list(run_data.names)
    spectra = channel_spectra(run_data, names, args.window, args.method)
    rows = peak_rows(spectra, args.peaks, args.max_order)
    method = choose_method(run_data, args.method)
    unit = run_data.unit
    if args.json:
        json.dump({
            "bag": str(args.bag), "topic": run_data.topic, "rpm": run_data.rpm, "method": method,
            "window": args.window, "unit": unit,
            "channels": {n: {"mean": s.mean, "hz_per_order": s.hz_per_order,
                             "peaks": [{"order": p.order, "hz": p.hz, "amplitude": p.amplitude} for c, p in rows if c == n]}
                         for n, s in spectra.items()},
        }, sys.stdout, indent=2)
        print()
    elif args.csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(["channel", "order", "hz", "amplitude", "unit"])
        writer.writerows([c, f"{p.order:.4f}", f"{p.hz:.4f}", f"{p.amplitude:.6g}", unit] for c, p in rows)
    else:
        duration = run_data.t[-1] - run_data.t[0]
        print(f"{args.bag} {run_data.topic}: {run_data.rpm:.2f} rpm mean (speed spread {100 * run_data.speed_variation:.2f} %), "
              f"{duration:.1f} s, {method}, {args.window} window")
        for name in names:
            print(f"\n{name} (mean {spectra[name].mean:.6g} {unit})")
            print(format_table(["order", "Hz", f"amplitude [{unit}]"],
                               [[f"{p.order:.2f}", f"{p.hz:.3f}", f"{p.amplitude:.4g}"] for c, p in rows if c == name]))
    if args.plot:
        from shaft_ros.analysis.plots import paper_panels

        paper_panels(args.plot, run_data, spectra, args.max_order)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
