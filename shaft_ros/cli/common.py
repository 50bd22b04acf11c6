"""Arguments shared by the subcommands that build a parameter set."""

from shaft_ros.params import load_params


def add_model_arguments(parser):
    parser.add_argument("--preset", default="default", help="parameter preset (default, paper)")
    parser.add_argument("--params-file", metavar="YAML", help="YAML parameter file applied over the preset")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one parameter (value in YAML: 1e8, true, [1, 2, 3]); repeatable")
    parser.add_argument("--allow-unstable", action="store_true",
                        help="accept parameter sets that break k_c^2 < k_t k_l (the paper's own)")


def params_from_args(args):
    return load_params(args.preset, args.params_file, args.overrides, allow_unstable=args.allow_unstable or None)
