"""Sensor faults: what the published and recorded data report of the physics, which they leave untouched.

Every data topic reports channels of the stepper's samples (:data:`CHANNELS`): a channel is
``topic/field/joint`` (``torsional/position/crank2_crank3``); ``topic/field`` names all the joints of a field
(``torsional/position``), ``rpm`` the one value of shaft/rpm, and a dropout names a topic alone (a message
carries all its joints, so a whole message goes missing). A fault is one of :data:`KINDS`, with its values:

==============  ===========================================  =================================================
kind            values                                       the reported value x of the true value v
==============  ===========================================  =================================================
gain            factor [-]                                   x = factor * v
bias            offset [channel unit]                        x + offset
drift           rate [channel unit / s]                      x + rate * (t - t_on), t_on the fault's start
noise           std [channel unit]                           x + std * N(0, 1), white, one draw per sample
spikes          rate [1/s], amplitude [channel unit]         x +/- amplitude on a sample with probability
                                                             rate / sample_rate, either sign equally likely
quantization    step [channel unit]                          step * round(x / step) (an ADC's resolution)
stuck           value [channel unit] (optional)              value, or else the reported value of the first
                                                             sample the fault shapes (a frozen reading)
dropout         rate [1/s] (optional), length [s]            messages of the topic missing from the stamp grid:
                                                             gaps of length (at least one sample) starting with
                                                             probability rate / sample_rate per sample; without
                                                             rate, every message while the fault is active (on
                                                             ``torque``: the telemetry's dropout)
==============  ===========================================  =================================================

The measuring gear's pulse train has faults of its own, named on its topic alone (``measuring_gear``); they act on
the pulses the counter times, before the IAS and the vibratory angle are computed from them (physics.instruments):

==============  ===========================================  =================================================
kind            values                                       the pulses
==============  ===========================================  =================================================
tooth_spacing   std [-, of a tooth pitch]                    every tooth off its nominal angle by a fixed
                                                             pattern drawn N(0, std), clipped to 0.4 pitch
butt_joint      error [-, of a tooth pitch]                  tooth 0 off by error (a zebra tape's joint: a
                                                             false once-per-revolution spike)
missing_pulses  probability [-]                              each pulse lost with that probability
extra_pulses    probability [-]                              an extra pulse before a pulse with that
                                                             probability, at a uniform point of the interval
==============  ===========================================  =================================================

The faults of a channel apply in that order (the chain from transducer to converter), each as often as it is
active on the channel. The crank angle is reported wrapped to [0, 2 pi) and wrapped again after its faults.

Faults are drawn from random streams that are reproducible: fault activation number j of a run (counted from
0 in the order faults are set, by scenario events and node parameters alike) draws from
PCG64(SeedSequence([seed, j])), the same values per sample whatever the batches the run is stepped in. A fault
set at stepper sample k (the time t_k = k / sample_rate of its event) shapes samples k + 1 on, as a physics event
does; its ground truth (``sensor <kind> <channel>``) is stamped t_k.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, TypeGuard

import numpy as np
import numpy.typing as npt
import yaml

from shaft_ros.errors import ParameterError
from shaft_ros.interfaces import CHANNELS
from shaft_ros.physics.instruments import Instruments, PulseFaults
from shaft_ros.physics.params import _Loader

if TYPE_CHECKING:  # the bag writers report Samples without the stepping kernel
    from shaft_ros.physics.params import ShaftParams
    from shaft_ros.physics.stepper import Samples

__all__ = ["CHANNELS", "GEAR", "GEAR_KINDS", "KINDS", "Measured", "SensorChain", "SensorFault", "TWO_PI", "joined",
    "parse_sensor_fault", "parse_sensor_fault_text", "true_columns"]

TWO_PI = 2.0 * math.pi
SENSOR_FAULT_FORM = "{kind: noise, channel: torsional/position, std: 1e-5}"  # an example, for messages

GEAR = "measuring_gear"  # the topic key of the measuring gear, whose pulse faults name it alone
# kind -> {value key: (required, rule, test)}; the order of KINDS is the order of the chain
_POSITIVE = ("a finite number > 0", lambda v: math.isfinite(v) and v > 0)
_FINITE = ("a finite number", math.isfinite)
KIND_VALUES: dict[str, dict[str, tuple[bool, str, Callable[[float], bool]]]] = {
    "gain": {"factor": (True, *_FINITE)},
    "bias": {"offset": (True, *_FINITE)},
    "drift": {"rate": (True, *_FINITE)},
    "noise": {"std": (True, *_POSITIVE)},
    "spikes": {"rate": (True, *_POSITIVE), "amplitude": (True, *_POSITIVE)},
    "quantization": {"step": (True, *_POSITIVE)},
    "stuck": {"value": (False, *_FINITE)},
    "dropout": {"rate": (False, *_POSITIVE), "length": (False, *_POSITIVE)},
    "tooth_spacing": {"std": (True, "a number above 0 and below 0.5", lambda v: 0 < v < 0.5)},
    "butt_joint": {"error": (True, "a number above -0.5 and below 0.5, not 0", lambda v: -0.5 < v < 0.5 and v != 0)},
    "missing_pulses": {"probability": (True, "a number above 0 and below 1", lambda v: 0 < v < 1)},
    "extra_pulses": {"probability": (True, "a number above 0 and below 1", lambda v: 0 < v < 1)},
}
KINDS = tuple(KIND_VALUES)
GEAR_KINDS = ("tooth_spacing", "butt_joint", "missing_pulses", "extra_pulses")  # on the gear's pulses
_CHAIN = tuple(k for k in KINDS if k not in ("dropout",) + GEAR_KINDS)  # the kinds that change values
_NO_GAP = np.iinfo(np.int64).min  # the start of "the latest gap" before any


def _number(v: object) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True, kw_only=True)
class SensorFault:
    """One sensor fault: ``kind`` (a KINDS name), ``topic`` (a CHANNELS key), ``field`` (None for a dropout),
    ``joint`` (a joint name, None for all the joints of the field) and ``values`` {key: float} (KIND_VALUES)."""

    kind: str
    topic: str
    field: str | None
    joint: str | None
    values: dict[str, float]

    @property
    def channel(self) -> str:
        """The channel as written: ``topic``, ``topic/field`` or ``topic/field/joint`` (``rpm`` for shaft/rpm)."""
        if self.topic == "rpm" and self.field is not None:
            return "rpm"
        return "/".join(p for p in (self.topic, self.field, self.joint) if p is not None)

    @property
    def key(self) -> tuple[str, str]:
        """What a later fault of the same kind on the same channel replaces, and ``clear`` removes."""
        return self.kind, self.channel

    @property
    def unit(self) -> str:
        """Unit of the channel's values [text]."""
        return dict(CHANNELS[self.topic][0])[self.field] if self.field is not None else ""

    def to_dict(self) -> dict[str, str | float]:
        """The mapping :func:`parse_sensor_fault` reads back to this fault."""
        return {"kind": self.kind, "channel": self.channel, **self.values}


def _parse_channel(text: object, kind: str) -> tuple[str, str | None, str | None]:
    if not isinstance(text, str) or not text:
        raise ParameterError(f"channel: must be text like torsional/position/crank2_crank3, got {text!r}")
    parts = text.split("/")
    topic = parts[0]
    if topic not in CHANNELS:
        raise ParameterError(f"channel {text!r}: unknown topic {topic!r} (one of {', '.join(CHANNELS)})")
    fields, joints = CHANNELS[topic]
    if kind in GEAR_KINDS:
        if text != GEAR:
            raise ParameterError(f"channel {text!r}: a {kind} fault is the measuring gear's, name its topic alone "
                                 f"({GEAR})")
        return topic, None, None
    if kind == "dropout":
        if len(parts) > 1:
            raise ParameterError(f"channel {text!r}: a dropout takes whole messages, name the topic alone "
                                 f"({topic})")
        return topic, None, None
    if topic == "rpm":
        if parts[1:] not in ([], ["data"]):
            raise ParameterError(f"channel {text!r}: shaft/rpm has one value, name it rpm")
        return topic, "data", None
    names = [f for f, _ in fields]
    if len(parts) < 2 or parts[1] not in names:
        raise ParameterError(f"channel {text!r}: name a field of {topic}: {', '.join(f'{topic}/{f}' for f in names)}")
    if len(parts) > 3 or (len(parts) == 3 and parts[2] not in joints):
        raise ParameterError(f"channel {text!r}: the joints of {topic} are {', '.join(joints)} "
                             f"(or leave the joint out for all of them)")
    return topic, parts[1], parts[2] if len(parts) == 3 else None


def parse_sensor_fault(data: object) -> tuple[SensorFault, bool]:
    """(SensorFault, clear) from a mapping ``{kind: K, channel: C, <values>}`` or ``{kind: K, channel: C,
    clear: true}`` (clear: True, the fault's values empty). ParameterError (one line) on any rule broken."""
    if not isinstance(data, dict):
        raise ParameterError(f"must be a mapping like {SENSOR_FAULT_FORM}, got {data!r}")
    kind = data.get("kind")
    if kind not in KIND_VALUES:
        raise ParameterError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    if "channel" not in data:
        raise ParameterError("missing 'channel' (e.g. torsional/position, torsional/position/crank2_crank3, rpm)")
    topic, field, joint = _parse_channel(data["channel"], kind)
    rules = KIND_VALUES[kind]
    given = {k: v for k, v in data.items() if k not in ("kind", "channel")}
    if "clear" in given:
        if given != {"clear": True}:
            raise ParameterError("clear: takes true and no values (it removes the fault of that kind and channel)")
        return SensorFault(kind=kind, topic=topic, field=field, joint=joint, values={}), True
    values: dict[str, float] = {}
    for key, value in given.items():
        if key not in rules:
            raise ParameterError(f"{kind}: unknown key {key!r} (a {kind} fault takes "
                                 f"{', '.join(rules) or 'no values'}; or clear: true)")
        _, rule, test = rules[key]
        if not _number(value) or not test(value):
            raise ParameterError(f"{kind}: {key}: must be {rule}, got {value!r}")
        values[key] = float(value)
    missing = [k for k, (required, _, _) in rules.items() if required and k not in values]
    if missing:
        raise ParameterError(f"{kind}: missing {', '.join(missing)}")
    if kind == "dropout" and "rate" in values and "length" not in values:
        raise ParameterError("dropout: a rate of gaps needs their length [s]")
    return SensorFault(kind=kind, topic=topic, field=field, joint=joint, values=values), False


def parse_sensor_fault_text(text: str) -> SensorFault:
    """A SensorFault from the flow-mapping text of a node parameter entry, e.g.
    ``"{kind: noise, channel: torsional/position, std: 1e-5}"``; ParameterError naming the entry otherwise."""
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise ParameterError(f"{text!r}: not a YAML mapping ({str(exc).splitlines()[0]})") from None
    except RecursionError:
        raise ParameterError(f"{text!r}: nested too deeply to read (YAML)") from None
    glued = [k for k in data if isinstance(k, str) and ":" in k] if isinstance(data, dict) else []
    if glued:
        # YAML reads "{kind:noise}" as the key "kind:noise" without a value
        raise ParameterError(f"{text!r}: read as {data!r}, keys without values; expected {SENSOR_FAULT_FORM} "
                             "(a space after each colon)")
    try:
        fault, clear = parse_sensor_fault(data)
    except ParameterError as exc:
        raise ParameterError(f"{text!r}: {exc}") from None
    if clear:
        raise ParameterError(f"{text!r}: clear: leave the entry out of the list instead")
    return fault


class Measured(NamedTuple):
    """What the data topics report of a Samples batch: ``columns`` {topic key: tuple of arrays, one per field
    of CHANNELS in message order, (n, joints) for a JointState field, (n,) for shaft/rpm} and ``keep``
    {topic key: (n,) bool array of the samples published, or None for all}."""

    columns: dict[str, tuple[npt.NDArray[np.float64], ...]]
    keep: dict[str, npt.NDArray[np.bool_] | None]

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))[0])


def true_columns(samples: Samples) -> Measured:
    """Measured of healthy sensors: views of ``samples`` (stepper Samples), the crank angle wrapped."""
    return Measured({"torsional": (samples.beta, samples.beta_dot, samples.torque),
                     "longitudinal": (samples.y, samples.y_dot, samples.force),
                     "crank": (np.mod(samples.crank_angle, TWO_PI), samples.omega),
                     "rpm": (samples.rpm,)}, dict.fromkeys(CHANNELS))


def joined(pieces: Sequence[Measured]) -> Measured:
    """One Measured of consecutive Measured ``pieces`` (at least one)."""
    if len(pieces) == 1:
        return pieces[0]
    columns = {key: tuple(np.concatenate([p.columns[key][i] for p in pieces]) for i in range(len(cols)))
               for key, cols in pieces[0].columns.items()}
    keep: dict[str, npt.NDArray[np.bool_] | None] = {}
    for key in pieces[0].keep:
        masks = [p.keep[key] for p in pieces]
        keep[key] = (None if all(m is None for m in masks) else
                     np.concatenate([np.ones(len(p), bool) if m is None else m for p, m in zip(pieces, masks)]))
    return Measured(columns, keep)


class _Active:
    """An active fault with its random stream, its start and its state (stuck value, dropout's last gap)."""

    def __init__(self, fault: SensorFault, start_sample: int, rng: np.random.Generator) -> None:
        self.fault = fault
        self.start_sample = start_sample
        self.rng = rng
        self.held: float | npt.NDArray[np.float64] | None = fault.values.get("value")
        self.gap_end = -1  # stepper sample index of the first sample after the current dropout gap


# (chain, touched, dropouts, gear): see _plan
_Plan = tuple[list[tuple[_Active, str, int, int | None]], list[tuple[str, int]], list[_Active], list[_Active]]


def _plan(actives: Collection[_Active]) -> _Plan:
    """(chain, touched, dropouts, gear) of the active faults: the value faults in chain order as (active, topic
    key, field index, joint index or None), the (topic key, field index) columns they change, the dropouts and the
    measuring gear's pulse faults."""
    chain: list[tuple[_Active, str, int, int | None]] = []
    for kind in _CHAIN:
        for active in actives:
            fault = active.fault
            if fault.kind == kind:
                assert fault.field is not None  # a dropout, the one fault without a field, changes no values
                fields, joints = CHANNELS[fault.topic]
                index = [f for f, _ in fields].index(fault.field)
                chain.append((active, fault.topic, index, None if fault.joint is None else joints.index(fault.joint)))
    touched = list(dict.fromkeys((topic, index) for _, topic, index, _ in chain))
    return (chain, touched, [a for a in actives if a.fault.kind == "dropout"],
            [a for a in actives if a.fault.kind in GEAR_KINDS])


class SensorChain:
    """The sensor faults active in a run, applied to each batch of samples as it is produced.

    ``seed``: whole number >= 0 of the run's random streams; ``sample_rate`` [Hz]. :meth:`set`, :meth:`clear`
    and :meth:`update` change the faults at a stepper sample index, :meth:`measure` reports a batch;
    ``faults`` lists the active ones in the order they were set.
    """

    def __init__(self, sample_rate: float, seed: int = 0) -> None:
        self.sample_rate = float(sample_rate)
        self.seed = int(seed)
        self._active: dict[tuple[str, str], _Active] = {}  # SensorFault.key -> _Active, in the order set
        self._activations = 0
        self._plan: _Plan | None = None  # what measure does, worked out once per change of the faults (see _plan)
        self._faults: tuple[SensorFault, ...] | None = None
        self._instruments: Instruments | None = None  # made at the first measure with params

    @property
    def faults(self) -> tuple[SensorFault, ...]:
        """The active SensorFault tuple: the same object until the faults change, so a caller can cache on it."""
        if self._faults is None:
            self._faults = tuple(a.fault for a in self._active.values())
        return self._faults

    def set(self, fault: SensorFault, sample: int) -> None:
        """Activate ``fault`` (SensorFault) from stepper sample ``sample`` on (it shapes sample + 1 on), in
        place of one of the same kind on the same channel."""
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([self.seed, self._activations])))
        self._activations += 1
        self._active.pop(fault.key, None)
        self._active[fault.key] = _Active(fault, sample, rng)
        self._plan = self._faults = None

    def clear(self, key: tuple[str, str]) -> None:
        """Remove the fault of ``key`` (kind, channel); ParameterError if none is active."""
        if self._active.pop(key, None) is None:
            raise ParameterError(f"no {key[0]} fault is active on {key[1]}")
        self._plan = self._faults = None

    def update(self, old: Collection[SensorFault], new: Collection[SensorFault], sample: int) -> None:
        """A list of faults (the node's parameter) changed from ``old`` to ``new`` (SensorFault lists) at
        ``sample``: the faults of ``old`` that ``new`` drops are cleared (if still active), those ``new`` adds or
        changes are set, and the rest, unchanged, carry on, as do faults set otherwise (scenario events)."""
        for fault in old:
            if fault not in new:
                active = self._active.get(fault.key)
                if active is not None and active.fault == fault:
                    del self._active[fault.key]
                    self._plan = self._faults = None
        for fault in new:
            active = self._active.get(fault.key)
            if active is None or active.fault != fault:
                self.set(fault, sample)

    def measure(self, samples: Samples, params: ShaftParams | None = None) -> Measured:
        """The Measured of ``samples`` (Samples, the stepper's latest run; their times t [s] on its grid): the
        model's channels, and with ``params`` (the ShaftParams in effect) the instruments' (physics.instruments),
        whose state carries over the calls of one chain."""
        measured = true_columns(samples)
        if self._plan is None:
            self._plan = _plan(self._active.values())
        chain, touched, dropouts, gear = self._plan
        if params is not None:
            if self._instruments is None:
                self._instruments = Instruments(params, self.sample_rate)
            readings, counted = self._instruments.read(samples, params, self._pulse_faults(gear, params.gear_teeth))
            measured = Measured({**measured.columns, **readings}, {**measured.keep, **counted})
        if not chain and not dropouts:
            return measured
        columns = {key: list(cols) for key, cols in measured.columns.items()}
        for topic, index in touched:
            columns[topic][index] = np.array(columns[topic][index], dtype=float)
        n = len(samples)
        t = samples.t
        for active, topic, index, joint in chain:
            column = columns[topic][index]
            self._apply(active, column if joint is None else column[:, joint], t, n)
        if ("crank", 0) in touched:
            np.mod(columns["crank"][0], TWO_PI, out=columns["crank"][0])
        keep = dict(measured.keep)
        first = round(samples.t[0] * self.sample_rate) if n else 0
        for active in dropouts:
            mask = self._dropout(active, first, n)
            topic = active.fault.topic
            kept = keep[topic]
            keep[topic] = mask if kept is None else kept & mask
        return Measured({key: tuple(cols) for key, cols in columns.items()}, keep)

    @staticmethod
    def _pulse_faults(gear: list[_Active], teeth: int) -> PulseFaults:
        """The PulseFaults of the gear's active faults on a wheel of ``teeth``."""
        if not gear:
            return PulseFaults()
        spacing = np.zeros(teeth)
        spaced = False
        missing, extra = None, None
        pitch = TWO_PI / teeth
        for active in gear:
            v = active.fault.values
            if active.fault.kind == "tooth_spacing":
                if active.held is None:  # the wheel's pattern, drawn once
                    active.held = np.clip(v["std"] * active.rng.standard_normal(teeth), -0.4, 0.4) * pitch
                spacing += active.held
                spaced = True
            elif active.fault.kind == "butt_joint":
                spacing[0] += v["error"] * pitch
                spaced = True
            elif active.fault.kind == "missing_pulses":
                missing = (v["probability"], active.rng)
            else:
                extra = (v["probability"], active.rng)
        # a tape's joint on a tooth of a spaced wheel stays below half a pitch, as a tooth must
        return PulseFaults(np.clip(spacing, -0.45 * pitch, 0.45 * pitch) if spaced else None, missing, extra)

    def _apply(self, active: _Active, x: npt.NDArray[np.float64], t: npt.NDArray[np.float64], n: int) -> None:
        """Apply one fault to ``x`` in place: (n,) or (n, joints) values of a channel at times ``t`` [s]."""
        v = active.fault.values
        kind = active.fault.kind
        if kind == "gain":
            x *= v["factor"]
        elif kind == "bias":
            x += v["offset"]
        elif kind == "drift":
            x += (v["rate"] * (t - active.start_sample / self.sample_rate)).reshape((n,) + (1,) * (x.ndim - 1))
        elif kind == "noise":
            x += v["std"] * active.rng.standard_normal(x.shape)
        elif kind == "spikes":
            u = active.rng.random(x.shape)
            p = v["rate"] / self.sample_rate
            hits = u < p
            if hits.any():  # rare: most batches have none
                x[hits] += np.where(u[hits] < p / 2, v["amplitude"], -v["amplitude"])
        elif kind == "quantization":
            np.multiply(np.round(x / v["step"]), v["step"], out=x)
        elif kind == "stuck" and n:
            if active.held is None:
                active.held = np.array(x[0])
            x[...] = active.held

    def _dropout(self, active: _Active, first: int, n: int) -> npt.NDArray[np.bool_]:
        """The (n,) keep mask of samples ``first`` .. ``first + n - 1`` (stepper indices) under a dropout."""
        v = active.fault.values
        if "rate" not in v:
            return np.zeros(n, bool)
        length = max(1, round(v["length"] * self.sample_rate))
        index = np.arange(first, first + n)
        starts = active.rng.random(n) < v["rate"] / self.sample_rate
        # the start of the latest gap at or before each sample: a sample is missing within length of it
        latest = np.maximum.accumulate(np.where(starts, index, _NO_GAP))
        ends = np.maximum(latest + length, active.gap_end)
        if n:
            active.gap_end = int(ends[-1])
        return index >= ends
