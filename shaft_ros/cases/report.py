"""The Markdown written next to the bags: README.md (what each bag holds) and report.md (orders against the paper)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from shaft_ros.analysis.peaks import SIGNIFICANT_DB
from shaft_ros.cases.catalog import CASES_PRESET
from shaft_ros.cases.orders import (
    BLOCK_REVS,
    MAX_ORDER,
    N_PEAKS,
    ORDER_TOLERANCE,
    SMALL,
    WATERFALL_MODES,
    WATERFALL_ORDERS,
)
from shaft_ros.interfaces import DATA_TOPICS, absolute
from shaft_ros.physics.modes import modal_analysis
from shaft_ros.physics.params import load_params
from shaft_ros.table import format_table

if TYPE_CHECKING:
    from pathlib import Path

    from shaft_ros.cases.catalog import Case
    from shaft_ros.cases.orders import ChannelOrders, SweepSummary
    from shaft_ros.physics.modes import ModalResult
    from shaft_ros.physics.params import ShaftParams

__all__ = ["MODES_SHOWN", "bags_readme", "report", "settling"]

MODES_SHOWN = 3  # natural frequencies turned into engine orders: the three lowest of each family
BAG_COLUMNS = ["bag", "load case", "preset", "overrides (`--set`)", "rpm", "recorded [s]", "sample rate [Hz]", "size"]


def _overrides(case):
    return ", ".join(f"`{o}`" for o in case.overrides) or "none"


def _rpm(case):
    return f"{case.rpm:g} -> {case.rpm_to:g}" if case.is_sweep else f"{case.rpm:g}"


def bags_readme(cases, sizes, command):
    """README.md of the bag directory: ``cases`` (Case), ``sizes`` (name -> bytes), the regenerating ``command``."""
    topics = ", ".join(f"`{absolute(topic)}` ({kind.rsplit('/', 1)[-1]})" for topic, kind in DATA_TOPICS.values())
    rows = [[f"`{c.name}/`", c.title, CASES_PRESET, _overrides(c), _rpm(c), f"{c.duration_s:g}",
             f"{c.sample_rate_hz:g}", f"{sizes[c.name] / 2**20:.2f} MiB"] for c in cases]
    return f"""# Reference bags: the paper's Section 4 cases

Generated; do not edit. Regenerate everything in this directory (bags, PNGs, this file, `report.md`,
`cases.json`) with

```bash
{command}
```

Each bag is a directory in the rosbag2 layout (`metadata.yaml` and one zstd-compressed MCAP file) holding
{topics}, one message per sample, stamped on the simulation clock. `torsional` carries the relative twist
beta_i [rad] and its rate, `longitudinal` the relative axial displacement y_i [m] and its rate, for the six
segments `propeller_crank1` ... `crank5_crank6`; `crank` the crank angle [rad] and speed [rad/s]; `rpm` the
speed [rev/min]; the instruments' topics what a ship measures of that motion (msg_docs/): `measuring_gear` the
free end's vibratory angle [rad] and IAS [rad/s] (from the first counted revolution on), `torque` the shaft
line's torque [N m], `axial_probe` the fore end's axial position [m]. The MCAP metadata record
`shaft_ros.parameters` holds every model value of the run.

{format_table(BAG_COLUMNS, rows)}

Every run starts from rest and first settles at its start speed for {cases[0].settle_s:.3g} s, which is \
simulated but not
recorded (see [report.md](report.md)): the stamps start there. The sweep then ramps at the `ramp_rate` shown. \
Read them with
`shaft-ros bag info DIR`, `shaft-ros spectrum DIR`, `shaft-ros waterfall DIR` or `shaft-ros play DIR`.
The analysis is in [report.md](report.md); `cases.json` holds its numbers and marks this directory as the
command's output.
"""


def _peaks(r):
    return ", ".join(f"**{p.order:.2f}**" if i == 0 else f"{p.order:.2f}" for i, p in enumerate(r.peaks)) + \
        f" (largest {r.largest.amplitude:.2g} {r.unit})"


def _claim(r):
    c = r.claim
    if c is None:
        return "no statement"
    parts = ([f"orders {', '.join(f'{o:g}' for o in c.orders)}"] if c.orders else []) + \
        ([f"largest {c.largest:g}"] if c.largest is not None else []) + \
        ([f"no or little {', '.join(f'{o:g}' for o in c.absent)}"] if c.absent else [])
    return f"§{c.section}: " + ("; ".join(parts) or "no orders named")


def orders_table(channels, cases):
    by_name = {c.name: c for c in cases}
    rows = [[r.case, _rpm(by_name[r.case]), r.direction, r.segment, _peaks(r), _claim(r), r.verdict()]
            for r in channels]
    return format_table(["case", "rpm", "direction", "segment", f"{N_PEAKS} largest orders, largest first",
                         "paper", "comparison"], rows)


def modes_table(params):
    modal = modal_analysis(params)
    rows = [[family, i + 1, f"{f:.2f}", f"{60 * f / 105:.2f}", f"{60 * f / 130:.2f}"]
            for family, freqs in (("axial", modal.axial_hz), ("torsional", modal.torsional_hz))
            for i, f in enumerate(freqs[:MODES_SHOWN])]
    return format_table(["family", "mode", "natural frequency [Hz]", "order at 105 rpm", "order at 130 rpm"], rows)


def amplitudes_table(channels):
    cells: dict[str, dict[tuple[str, str], str]] = {}  # case -> (direction, segment) -> largest |value|
    for r in channels:
        scale, unit = (180 / math.pi, "deg") if r.unit == "rad" else (1e3, "mm")
        cells.setdefault(r.case, {})[(r.direction, r.segment)] = f"{scale * r.extreme:.3g} {unit}"
    keys = sorted({k for row in cells.values() for k in row})
    return format_table(["case"] + [f"max abs {d} {s}" for d, s in keys],
                        [[case] + [row[k] for k in keys] for case, row in cells.items()])


def sweep_table(sweeps):
    rows = [[s.direction, s.segment, f"{s.rpm_range[0]:.0f}-{s.rpm_range[1]:.0f}", f"{s.rpm:.1f}", f"{s.order:.2f}",
             f"{s.amplitude:.3g} {s.unit}",
             "; ".join(f"{c.order} x mode {c.mode} ({c.frequency_hz:.1f} Hz) at {c.rpm:.0f}" for c in s.critical)]
            for s in sweeps]
    return format_table(["direction", "segment", "rpm covered", "largest at rpm", "largest at order", "amplitude",
                         "critical speeds in range (order x mode at rpm)"], rows)


def _figures(cases, pngs):
    return "\n".join(f"- {c.name}: " + ", ".join(f"[{p.name}]({p.name})" for p in pngs[c.name]) for c in cases)


def _percent(values):
    return "/".join(f"{100 * v:.2f}" for v in values[:MODES_SHOWN]) + " %"


def settling(cases, params):
    """How long the runs settle before recording, in time constants of the slowest mode of ``params``."""
    modal = modal_analysis(params)
    slow, settle = modal.slowest_decay(), cases[0].settle_s
    n = settle / slow.time_constant_s
    return f"""Every run starts from rest at its start speed and settles there for {settle:.3g} s, \
simulated but not recorded;
the bags hold what follows, and each steady case is analysed whole. The settling time is
{n:.1f} time constants of the slowest-decaying mode of the damped linear model (`shaft-ros modes`):
{slow.direction} mode {slow.mode}, {slow.frequency_hz:.2f} Hz, modal damping {100 * slow.damping_ratio:.2f} %, \
time constant {slow.time_constant_s:.2f} s, so the
start-up transient is down to e^-{n:.1f} = {100 * math.exp(-n):.2g} % of its initial amplitude. The 2 % segment
damping (c = 2 zeta sqrt(k mu) per segment, mu its two masses' reduced inertia or mass) is not 2 % per mode:
the dampers act across the segments like the springs, so the modes 1-{MODES_SHOWN} get
{_percent(modal.torsional_damping)} (torsional) and {_percent(modal.axial_damping)} (axial)."""


def _longitudinal_bullets(modal: ModalResult) -> str:
    """The discussion's bullets on the longitudinal orders, from the axial modes [Hz] of ``modal``."""
    a1, a3 = modal.axial_hz[0], modal.axial_hz[2]
    return f"""\
- **Longitudinal orders agree**: at 105 rpm the largest longitudinal orders are 6 and 13, at 130 rpm 5, 10-11
  and 16, as Sections 4.2 and 4.3 report, and at 105 rpm order 6 is the largest between propeller and crank 1
  (§4.2.1). They are the integer orders nearest the axial modes ({a1:.2f} Hz is order {60 * a1 / 105:.2f} at
  105 rpm and {60 * a1 / 130:.2f} at 130 rpm): the |beta| and sgn(beta) terms turn the torsional harmonics into
  axial forcing at every integer order, and the orders next to an axial mode are amplified. The peaks sit at
  whole orders (6.00, not {60 * a1 / 105:.2f}): the steady response is forced and periodic, not a free mode.
- **Order 20 (105 rpm) and 15 (130 rpm)** become 19 and 16 here: the third axial mode ({a3:.2f} Hz, order
  {60 * a3 / 105:.2f} / {60 * a3 / 130:.2f}) lies between two integer orders, and which neighbour wins depends on
  the forcing harmonics, the coupling and the damping; §4.3.2 itself says 16 at 130 rpm where §4.2.2 says 15.
- **Order 1 is small** in every longitudinal spectrum here, while the paper names the fundamental in all of
  them and calls it the largest at 130 rpm (§4.2.2). Nothing in the model puts a first-order resonance near
  these speeds; a large first order is what an un-detrended record (the static axial offset leaking into
  the lowest bins) or a short, rectangular-windowed record shows, and the paper states none of its figure
  settings."""


def _torsional_bullets(params: ShaftParams, modal: ModalResult) -> str:
    """The discussion's bullets on the torsional orders: the coupling's softening (``params`` against the paper's
    own set) and the propeller torque of eq. (37)."""
    t1 = modal.torsional_hz[0]
    paper = load_params("paper", allow_unstable=True)
    ratio = lambda p, i: p.k_c[i] ** 2 / (p.k_t[i] * p.k_l[i])  # noqa: E731  fraction of the stability limit
    return f"""\
- **Largest torsional order one higher than the paper's** (3 instead of 2 at 105 rpm, 2 instead of 1 at 130
  rpm, gas only): the first torsional mode ({t1:.2f} Hz) is order {60 * t1 / 105:.2f} at 105 rpm and
  {60 * t1 / 130:.2f} at 130 rpm and amplifies the gas-torque harmonic next above it. The coupling lowers the
  torsional stiffness a twisted segment shows by the factor 1 - k_c^2 / (k_t k_l): {1 - ratio(params, 1):.2f} here,
  but {1 - ratio(paper, 1):.2f} in segments 2-5 with the paper's {paper.k_c[1]:.3g} N (and negative, unstable, in
  segments 1 and 6). The paper's shaft is therefore much softer in torsion than this one, its first torsional
  mode lower and so its largest torsional orders lower: the coupling deviation is the likely cause.
- **Propeller order 4 disagrees**: it is the largest torsional order between propeller and crank 1 at both
  105 and 130 rpm here, while §4.3.1 finds "no or few" order-4 components at 105 rpm and conclusion (3) says
  order 4 appears only at 130 rpm. Eq. (37) puts {params.propeller_torque_amplitude / 1e6:.1f} MN m at order 4 \
on the propeller, more than
  the engine's mean torque, across a segment of k_t = {params.k_t[0]:.3g} N m/rad: a quasi-static twist of
  {params.propeller_torque_amplitude / params.k_t[0]:.2f} rad, which neither damping nor the (weak) coupling can
  hide. The equations as printed cannot reproduce the paper's 105 rpm finding; it suggests that the
  propeller torque did not act as printed in the paper's own run."""


def _damping_bullet(modal: ModalResult) -> str:
    """The discussion's bullet on the damping the paper does not give, with the modal damping of ``modal``."""
    return f"""- **Damping** (2 % per segment, the paper gives none; {_percent(modal.torsional_damping)} torsional and
  {_percent(modal.axial_damping)} axial for modes 1-{MODES_SHOWN}) sets the resonant amplitudes and so how many small
  orders rise above the others; it was not varied here. Its form matters as much as its size: with a damping
  matrix diagonal in the relative coordinates, as eq. (27) describes it, the largest longitudinal order between
  propeller and crank 1 becomes 3 at 105 rpm and 2 at 130 rpm (a check run, see the README's "Parameters and
  presets")."""


def discussion(params: ShaftParams) -> str:
    """Why the model and the paper agree where they do and differ where they do; numbers from ``params``' modes."""
    modal = modal_analysis(params)
    # The closing newline leaves two blank lines before the next heading of report.md, as it always had.
    return "\n".join(["## Where the model agrees with the paper, where not, and why", "",
                      "Read with the table above (the verdicts are computed, the reasons are the engineer's):", "",
                      _longitudinal_bullets(modal), _torsional_bullets(params, modal), _damping_bullet(modal)]) + "\n"


def _introduction(cases: Sequence[Case], command: str, params: ShaftParams) -> str:
    """The report's title and its first paragraphs: how it was made, the model, the settling, the spectra."""
    return f"""# The paper's Section 4 cases, simulated

Generated by `{command}`; do not edit (rerun the command). The bags are described in [README.md](README.md).

Model: the `default` preset, i.e. every number of the paper's Section 4.1 except (1) the coupling stiffness,
k_c = 0.2 sqrt(k_t k_l) per segment instead of the paper's 5.25e8 N, which breaks static stability in
segments 1 and 6, and (2) 2 % material damping per segment, which the paper does not quantify. Segments 1 and 2
(`propeller_crank1`, `crank1_crank2`) are the ones the paper's Figs. 10-15 show.

{settling(cases, params)}

Spectra: time FFT at the constant speed, Hann window, peaks refined between bins. The "{N_PEAKS} largest
orders" are the largest spectral peaks between orders 0.5 and {MAX_ORDER:g} that stand at least {SIGNIFICANT_DB:g} dB
over the local noise floor (`shaft-ros spectrum`); a peak within {ORDER_TOLERANCE:g} of an order the paper names
counts as that order, and an order the paper calls absent or small must stay under {100 * SMALL:.0f} % of the \
largest peak."""


def settings_table(cases: Sequence[Case]) -> str:
    """One row per case: its section of the paper, load case, speed, overrides, settled and recorded time, rate."""
    return format_table(
        ["case", "paper", "load case", "rpm", "overrides (`--set`)", "settled, not recorded [s]", "recorded [s]",
         "sample rate [Hz]"],
        [[c.name, f"§{c.section}" if c.section else "-", c.title, _rpm(c), _overrides(c), f"{c.settle_s:.3g}",
          f"{c.duration_s:g}", f"{c.sample_rate_hz:g}"] for c in cases])


AXIAL_MODES_TEXT = """\
The orders 6, 13, 20 (105 rpm) and 5, 10, 15-16 (130 rpm) the paper reports are not engine harmonics of
the excitation (the gas force has orders 1 and 2 per cylinder, the propeller torque order 4): they are the
first three axial natural frequencies divided by the shaft speed, modes kept excited by the non-smooth
coupling k_c sgn(beta) y, k_c |beta|:"""


def _amplitudes_text(params: ShaftParams) -> str:
    """Why the amplitudes are as large as they are: the paper's soft first segment (k_t of ``params``)."""
    return f"""Largest absolute value in the analysed part (the static twist included). These are far beyond what a real
shaft line carries (torsional vibration of a few tenths of a degree, axial vibration below a millimetre):
they follow from the paper's soft first segment (k_t = {params.k_t[0]:.3g} N m/rad, 24 times softer than the
crank segments although §4.3.1 calls the intermediate shaft much stiffer than them) and its propeller torque
of eq. (37); the axial response is the coupling force k_c |beta| of those twists (MN at a few hundredths of a
radian), amplified by the axial modes next to orders 6 and 13 (eq. (31)'s direct axial load is only 0.1 % of
the radial crank-pin force). The paper gives no amplitudes in its text to compare with."""


def _run_up_text(sweeps: Sequence[SweepSummary]) -> str:
    """What the run-up's waterfalls and table show, over the speeds [rev/min] of ``sweeps``."""
    low, high = sweeps[0].rpm_range
    return f"""Order-tracked waterfalls of segment 1 ({low:.0f}-{high:.0f} rpm, blocks of
{BLOCK_REVS} revolutions) with the Campbell lines of the natural frequencies; the table lists the critical speeds
of the lowest {WATERFALL_MODES} modes for orders up to {WATERFALL_ORDERS} (the plots mark those of all orders \
up to {MAX_ORDER:g}):"""


FIGURES_TEXT = """\
Steady cases: time response, phase diagram and order spectrum of segments 1 and 2, one PNG per direction,
as the paper's Figs. 10-15 arrange them; the sweep: waterfalls."""


def report(cases: Sequence[Case], channels: Sequence[ChannelOrders], sweeps: Sequence[SweepSummary],
           pngs: Mapping[str, Sequence[Path]], command: str, params: ShaftParams) -> str:
    """report.md: the case settings, the orders table, the modes as orders, amplitudes, the sweep, the figures.

    ``channels``: ChannelOrders of the steady cases; ``sweeps``: SweepSummary; ``pngs``: case name -> PNG paths;
    ``params``: the default parameter set (its modes are the same for every case: overrides change only loads).
    """
    blocks = [_introduction(cases, command, params),
              "## Cases", settings_table(cases),
              "## Dominant orders against the paper (Sections 4.2 and 4.3)", orders_table(channels, cases),
              "## The axial modes as engine orders", AXIAL_MODES_TEXT, modes_table(params),
              discussion(params),
              "## Amplitudes", _amplitudes_text(params), amplitudes_table(channels),
              "## Run-up 60-130 rpm", _run_up_text(sweeps), sweep_table(sweeps),
              "## Figures", FIGURES_TEXT, _figures(cases, pngs)]
    return "\n\n".join(blocks) + "\n"
