"""The signature of a scenario's sensor faults: what the recording reports against the physics of the same run.

Sensor faults leave the physics alone, so the signature is the difference between the bag (grid.GridRecord) and
the run's own physics on the same grid (grid.physics_grid), in every stretch of the ground truth with a sensor
fault: per fault, the samples missing from the stamp grid and their gaps, the samples changed and the error's
mean (a bias), spread (noise) and largest value (spikes); per vibration channel a value fault names, the noise
floor of its order spectrum against the physics' and against what white noise of the error's spread gives,
while the lines (the physics) stay. Outside those stretches the recording must equal the physics.
"""

import math
from dataclasses import dataclass

import numpy as np

from shaft_ros.analysis.run_spectrum import channel_spectra
from shaft_ros.cases.catalog import DIRECTIONS
from shaft_ros.cases.grid import window_run
from shaft_ros.cases.orders import MAX_ORDER
from shaft_ros.cases.signatures import whole_orders
from shaft_ros.interfaces import MODEL_CHANNELS
from shaft_ros.physics.sensors import CHANNELS, parse_sensor_fault

__all__ = ["MIN_ORDER", "SensorSignature", "TWO_PI", "sensor_signature"]

MIN_ORDER = 0.5  # the noise floor is the median amplitude from this order to MAX_ORDER, the peak table's band
# The Hann-windowed amplitude spectrum of white noise of std s in n samples: every bin is Rayleigh distributed
# with E[A^2] = 4 s^2 sum(w^2) / (n mean(w))^2 = 6 s^2 / n, whose median is s sqrt(6 ln 2 / n).
HANN_NOISE_MEDIAN = 6.0 * math.log(2.0)
TRACE_REVS = 1.5  # revolutions of the trace drawn from just before the first gap (or a stretch's start)
TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class ChannelError:
    """One sensor fault as the recording shows it over a stretch: ``channel``, ``kind`` and the ``configured``
    values {key: float} (ground truth), the channel's ``unit``; of the ``samples`` on the grid, ``missing`` in
    ``gaps`` runs (the longest ``longest_gap_s`` [s]); of those present, ``changed`` differ from the physics, by
    ``bias`` (mean), ``std`` and ``max_abs`` [unit] (None for a dropout, which changes no value)."""

    channel: str
    kind: str
    configured: dict
    unit: str
    samples: int
    missing: int
    gaps: int
    longest_gap_s: float
    changed: int | None
    bias: float | None
    std: float | None
    max_abs: float | None


@dataclass(frozen=True)
class FloorRise:
    """The order spectrum of one vibration channel (``topic/field/joint``) measured and true over a stretch: the
    noise floors [unit] (median amplitude, orders MIN_ORDER..MAX_ORDER), ``expected_floor``, the physics' floor
    and that of white noise of the error's std over the present samples added in power, ``missing`` [-] the
    fraction of samples filled by
    interpolation, and the largest whole order of the physics, ``line_order``, in both."""

    channel: str
    unit: str
    true_floor: float
    measured_floor: float
    expected_floor: float
    missing: float
    line_order: int
    true_line: float
    measured_line: float

    @property
    def rise_db(self):
        return 20.0 * math.log10(self.measured_floor / self.true_floor) if self.true_floor > 0 else math.inf

    @property
    def over_expected_db(self):
        """How far the measured floor lies above the expected one [dB]: what the filled gaps add."""
        return 20.0 * math.log10(self.measured_floor / self.expected_floor) if self.expected_floor > 0 else math.inf

    @property
    def line_db(self):
        return 20.0 * math.log10(self.measured_line / self.true_line)


@dataclass(frozen=True)
class Stretch:
    """One stretch ``t0``..``t1`` [s] of the ground truth with sensor faults ``faults`` (names): ChannelError per
    fault, FloorRise per vibration channel a value fault names, and the (true, measured) Spectrum of the largest
    floor rise (None without one)."""

    t0: float
    t1: float
    faults: tuple
    errors: tuple
    floors: tuple
    spectra: tuple | None


@dataclass(frozen=True)
class Trace:
    """A short stretch of one channel for the figure: ``t`` [s], ``true`` and ``measured`` (NaN where missing)."""

    channel: str
    unit: str
    t: np.ndarray
    true: np.ndarray
    measured: np.ndarray


@dataclass(frozen=True)
class SensorSignature:
    """``stretches`` (Stretch, in time order); ``differing``: the value channels (``topic/field/joint``) whose
    reported values differ from the physics in them; ``named``: those the faults change; ``channels``: how many
    the topics carry; ``clean_outside``: outside the stretches every sample is there and equals the physics;
    ``trace``: Trace around the first gap (or the first stretch's start)."""

    stretches: tuple
    differing: tuple
    named: tuple
    channels: int
    clean_outside: bool
    trace: Trace


def _fault(kind, channel):
    """The sensors.SensorFault (values left out) of a ground-truth kind and channel."""
    return parse_sensor_fault({"kind": kind, "channel": channel, "clear": True})[0]


def _value_channels():
    """Every reported value of the model's topics as (topic, field, joint index, or None for shaft/rpm's one
    value): the physics grid holds the model's state, not what the instruments make of it."""
    return [(topic, field, j) for topic in MODEL_CHANNELS for field, _ in CHANNELS[topic][0]
            for j in (range(len(CHANNELS[topic][1])) if CHANNELS[topic][1] else [None])]


def _name(topic, field, j):
    return "rpm" if j is None else f"{topic}/{field}/{CHANNELS[topic][1][j]}"


def _joints(fault):
    """The joint indices a value fault changes (None: shaft/rpm's one value)."""
    joints = CHANNELS[fault.topic][1]
    if not joints:
        return [None]
    return [joints.index(fault.joint)] if fault.joint else list(range(len(joints)))


def _values(record, topic, field, j, part):
    column = record.columns[topic][field][part]
    return column if j is None else column[:, j]


def _error(record, truth, topic, field, j, mine, theirs):
    """Reported minus true value at the samples present in the slices ``mine``/``theirs``; the crank angle's wrapped
    to -pi..pi (both are reported wrapped to 0..2 pi)."""
    present = record.present[topic][mine]
    d = _values(record, topic, field, j, mine)[present] - _values(truth, topic, field, j, theirs)[present]
    return np.mod(d + np.pi, TWO_PI) - np.pi if (topic, field) == ("crank", "position") else d


def _common(record, truth, t0, t1):
    """Slices of ``record`` and ``truth`` over the same grid samples in t0..t1 [s]."""
    a, b = record.span(t0, t1), truth.span(t0, t1)
    lo = max(a.start + record.first, b.start + truth.first)
    hi = max(lo, min(a.stop + record.first, b.stop + truth.first))
    return slice(lo - record.first, hi - record.first), slice(lo - truth.first, hi - truth.first)


def _gaps(present):
    """(number of runs of missing samples, the longest run [samples])."""
    edges = np.diff(np.r_[0, (~present).astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return len(starts), int((ends - starts).max()) if len(starts) else 0


def _differing(record, truth, mine, theirs):
    """The value channels whose present samples differ from the physics in the slices ``mine``/``theirs``."""
    return [_name(t, f, j) for t, f, j in _value_channels() if np.any(_error(record, truth, t, f, j, mine, theirs))]


def _numeric(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _channel_error(record, truth, mine, theirs, status):
    fault = _fault(status.values["kind"], status.values["channel"])
    present = record.present[fault.topic][mine]
    gaps, longest = _gaps(present)
    configured = {k: float(v) for k, v in status.values.items() if k not in ("kind", "channel", "unit") and _numeric(v)}
    common = dict(channel=fault.channel, kind=fault.kind, configured=configured, unit=fault.unit,
                  samples=int(present.size),
                  missing=int((~present).sum()), gaps=gaps, longest_gap_s=longest / record.sample_rate)
    if fault.field is None:
        return ChannelError(changed=None, bias=None, std=None, max_abs=None, **common)
    d = np.concatenate([_error(record, truth, fault.topic, fault.field, j, mine, theirs) for j in _joints(fault)])
    return ChannelError(changed=int(np.count_nonzero(d)), bias=float(d.mean()), std=float(d.std()),
                        max_abs=float(np.abs(d).max()), **common)


def _named(faults):
    """The value channels (``topic/field/joint`` names) the sensor faults change, in order."""
    return list(dict.fromkeys(_name(f.topic, f.field, j) for f in faults if f.field is not None for j in _joints(f)))


def _floors(record, truth, t0, t1, named):
    """FloorRise of every named vibration channel over t0..t1 [s], and the (true, measured) spectra of the
    largest rise (or None)."""
    floors, spectra = [], {}
    mine, theirs = _common(record, truth, t0, t1)
    for direction in DIRECTIONS:
        for field, unit in CHANNELS[direction][0]:
            joints = [n.rsplit("/", 1)[1] for n in named if n.startswith(f"{direction}/{field}/")]
            if not joints:
                continue
            (true_run, _), (run, missing) = (window_run(r, direction, t0, t1, field) for r in (truth, record))
            true_spectra, measured_spectra = channel_spectra(true_run, joints), channel_spectra(run, joints)
            for joint in joints:
                a, b = true_spectra[joint], measured_spectra[joint]
                band = (a.orders >= MIN_ORDER) & (a.orders <= MAX_ORDER)
                lines_true, lines_measured = whole_orders(a), whole_orders(b)
                k = int(np.argmax(lines_true))
                std = float(_error(record, truth, direction, field, CHANNELS[direction][1].index(joint), mine,
                                   theirs).std())
                n = 2 * (a.amplitude.size - 1)  # samples in the spectrum (whole revolutions)
                channel = f"{direction}/{field}/{joint}"
                true_floor = float(np.median(a.amplitude[band]))
                # the error and the physics are independent: their floors add in power
                expected = math.hypot(true_floor, std * math.sqrt(HANN_NOISE_MEDIAN / n))
                floors.append(FloorRise(channel, unit, true_floor, float(np.median(b.amplitude[band])), expected,
                                        missing, k + 1, float(lines_true[k]), float(lines_measured[k])))
                spectra[channel] = (a, b)
    best = max(floors, key=lambda f: f.rise_db, default=None)
    return tuple(floors), (spectra[best.channel] if best else None)


def _trace(record, truth, stretches):
    """A Trace of TRACE_REVS revolutions of the first joint of the topic with the most missing samples, from just
    before its first gap; without gaps, of the first fault's channel from the first stretch's start."""
    stretch, error = max(((s, e) for s in stretches for e in s.errors), key=lambda se: se[1].missing)
    if not error.missing:
        stretch, error = stretches[0], stretches[0].errors[0]
    fault = _fault(error.kind, error.channel)
    field = fault.field or CHANNELS[fault.topic][0][0][0]
    j = _joints(fault)[0] if fault.field else (0 if CHANNELS[fault.topic][1] else None)
    mine, _ = _common(record, truth, stretch.t0, stretch.t1)
    rpm = float(np.nanmean(record.columns["crank"]["velocity"][mine, 0])) * 60.0 / TWO_PI
    length = TRACE_REVS * 60.0 / rpm
    start = stretch.t0
    if error.missing:
        start = max(stretch.t0, record.t[mine][np.argmin(record.present[fault.topic][mine])] - 0.2 * length)
    a, b = _common(record, truth, start, start + length)
    measured = np.where(record.present[fault.topic][a], _values(record, fault.topic, field, j, a), np.nan)
    return Trace(_name(fault.topic, field, j), dict(CHANNELS[fault.topic][0])[field], record.t[a],
                 _values(truth, fault.topic, field, j, b), measured)


def _shaped(state, rate):
    """(t0, t1) [s] whose samples t0 <= t < t1 the state shapes: an event at t_k shapes samples k + 1 on
    (physics.scenario_run), so a stretch's samples are those after its start up to its end."""
    return state.start + 0.5 / rate, state.end + 0.5 / rate


def sensor_signature(record, truth, states):
    """The SensorSignature of the recording ``record`` (GridRecord of the bag) against ``truth`` (GridRecord of the
    run's physics) over the stretches of ``states`` (signatures.State list, the bag's ground truth) with sensor
    faults; None if none has one."""
    stretches, differing, named = [], [], []
    for state in states:
        if not state.sensor:
            continue
        t0, t1 = _shaped(state, record.sample_rate)
        mine, theirs = _common(record, truth, t0, t1)
        faults = [_fault(f.values["kind"], f.values["channel"]) for f in state.sensor]
        names = _named(faults)
        floors, spectra = _floors(record, truth, t0, t1, names)
        stretches.append(Stretch(state.start, state.end, tuple(f.name for f in state.sensor),
                                 tuple(_channel_error(record, truth, mine, theirs, f) for f in state.sensor),
                                 floors, spectra))
        differing += _differing(record, truth, mine, theirs)
        named += names
    if not stretches:
        return None
    clean = True
    for state in (s for s in states if not s.sensor):
        mine, theirs = _common(record, truth, *_shaped(state, record.sample_rate))
        clean &= all(record.present[t][mine].all() for t in MODEL_CHANNELS) and not _differing(record, truth, mine,
                                                                                                  theirs)
    return SensorSignature(tuple(stretches), tuple(dict.fromkeys(differing)), tuple(dict.fromkeys(named)),
                           len(_value_channels()), clean, _trace(record, truth, stretches))
