"""Scenarios: schema validation (one line naming the file, the event and the rule), events applied on the
sample grid, re-made runs bit for bit, ice events, the ground truth of active faults and its timeline, and the
shipped scenarios."""

import math
import re

import numpy as np
import pytest
import yaml
from test_faults import FAULT_FIELDS

from shaft_ros.errors import DivergenceError, ParameterError
from shaft_ros.physics.ground_truth import (
    Fault,
    FaultChange,
    FaultTracker,
    active_faults,
)
from shaft_ros.physics.params import load_params
from shaft_ros.physics.runtime_params import (
    RUNTIME_FIELDS,
    runtime_change,
)
from shaft_ros.physics.scenario import (
    ScenarioError,
    check_scenario,
    grid_sample,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)
from shaft_ros.physics.scenario_run import (
    AppliedEvent,
    Runner,
    ScenarioClock,
    run_scenario,
)
from shaft_ros.physics.stepper import Stepper

FS = 1000.0
PARAMS = load_params()
CUT_3 = [1, 1, 0, 1, 1, 1]
ICE = {"torque": 1.5e6, "angle": 1.5708, "count": 4}


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def scenario(events, duration=1.0, rpm=105, **top):
    return parse_scenario({"duration": duration, "rpm": rpm, "events": events, **top}, "test.yaml")


def collect(chunks):
    """(rows, applied events, fault changes) of a whole run."""
    chunks = list(chunks)
    return (np.concatenate([c.samples.rows for c in chunks]), [e for c in chunks for e in c.events],
            [f for c in chunks for f in c.changes])


# ---------------------------------------------------------------------------------------------
# Schema and validation: each rule, one line naming the file, the event and the rule

EV = "duration: 60\nrpm: 105\nevents:\n"
BAD = [
    ("duration: [1", r"not valid YAML \(while parsing a flow sequence\)"),
    ("- 1\n- 2", r"must hold a mapping with duration, rpm, seed, params, events"),
    ("duration: 60\nrpm: 105\nspeed: 90",
     r"unknown key 'speed' \(a scenario has duration, rpm, seed, params, events\)"),
    ("rpm: 105", r"missing 'duration' \(a positive time \[s\] of sim time\)"),
    ("duration: -1\nrpm: 105", r"duration: must be a positive time \[s\] of sim time, got -1"),
    ("duration: .inf\nrpm: 105", r"duration: must be a positive time \[s\] of sim time, got inf"),
    ("duration: 60", r"missing 'rpm' \(a finite initial speed >= 0 rev/min\)"),
    ("duration: 60\nrpm: -5", r"rpm: must be a finite initial speed >= 0 rev/min, got -5"),
    ("duration: 60\nrpm: 200", r"rpm: 200 rev/min is above max_rpm = 150 rev/min"),
    ("duration: 60\nrpm: 105\nseed: 1.5", r"seed: must be a whole number >= 0, got 1.5"),
    ("duration: 60\nrpm: 105\nseed: true", r"seed: must be a whole number >= 0, got True"),
    ("duration: 60\nrpm: 105\nparams: [1]", r"params: must be a mapping \{parameter: value, ...\}, got \[1\]"),
    ("duration: 60\nrpm: 105\nparams: {stiffness: 2}", r"params: stiffness: unknown parameter"),
    ("duration: 60\nrpm: 105\nparams: {k_t: [1, 2]}", r"params: k_t: needs a list of 6 numbers"),
    ("duration: 60\nrpm: 105\nevents: {at: 1}", r"events: must be a list of events like \{at: 10, speed: 90\}"),
    (EV + "  - 5", r"events\[0\]: must be a mapping like \{at: 10, speed: 90\}, got 5"),
    (EV + "  - {speed: 90}", r"events\[0\]: missing 'at' \(time \[s\]\)"),
    (EV + "  - {at: ten, speed: 90}", r"events\[0\]: at: must be a finite time \[s\], got 'ten'"),
    (EV + "  - {at: -1, speed: 90}", r"events\[0\] \(at -1 s\): at: must be from 0 to duration = 60 s"),
    (EV + "  - {at: 61, speed: 90}", r"events\[0\] \(at 61 s\): at: must be from 0 to duration = 60 s"),
    (EV + "  - {at: 10, speed: 90}\n  - {at: 5.5, speed: 80}",
     r"events\[1\] \(at 5.5 s\): comes before events\[0\] \(at 10 s\); events must be in time order"),
    (EV + "  - {at: 10}", r"events\[0\] \(at 10 s\): needs one of speed, set, ice, sensor"),
    (EV + "  - {at: 10, speed: 90, ice: {}}",
     r"events\[0\] \(at 10 s\): has speed and ice: one action per event \(give several events at the same time\)"),
    (EV + "  - {at: 10, rpm: 90}",
     r"events\[0\] \(at 10 s\): unknown key 'rpm' \(an event has 'at' and one of speed, set, ice, sensor\)"),
    (EV + "  - {at: 10, sensor: {torsional: dropout}}",
     r"events\[0\] \(at 10 s\): sensor: kind: must be one of gain, bias, drift, noise, spikes, quantization, "
     r"stuck, dropout, tooth_spacing, butt_joint, missing_pulses, extra_pulses, got None"),
    (EV + "  - {at: 10, sensor: {kind: noise, channel: torsional, std: 1}}",
     r"events\[0\] \(at 10 s\): sensor: channel 'torsional': name a field of torsional: torsional/position, "),
    (EV + "  - {at: 10, sensor: {kind: noise, channel: torsional/position/crank9, std: 1}}",
     r"sensor: channel 'torsional/position/crank9': the joints of torsional are propeller_crank1, "),
    (EV + "  - {at: 10, sensor: {kind: dropout, channel: rpm/data}}",
     r"sensor: channel 'rpm/data': a dropout takes whole messages, name the topic alone \(rpm\)"),
    (EV + "  - {at: 10, sensor: {kind: noise, channel: rpm, std: -1}}", r"sensor: noise: std: must be a finite "
     r"number > 0, got -1"),
    (EV + "  - {at: 10, sensor: {kind: spikes, channel: rpm, rate: 1}}", r"sensor: spikes: missing amplitude"),
    (EV + "  - {at: 10, sensor: {kind: gain, channel: rpm, factor: 2, std: 1}}",
     r"sensor: gain: unknown key 'std' \(a gain fault takes factor; or clear: true\)"),
    (EV + "  - {at: 10, sensor: {kind: dropout, channel: crank, rate: 2}}",
     r"sensor: dropout: a rate of gaps needs their length \[s\]"),
    (EV + "  - {at: 10, sensor: {kind: bias, channel: rpm, clear: true}}",
     r"events\[0\] \(at 10 s\): sensor: clear: no bias fault is active on rpm at this time"),
    (EV + "  - {at: 10, sensor: {kind: bias, channel: rpm, offset: 1, clear: true}}",
     r"sensor: clear: takes true and no values"),
    (EV + "  - {at: 10, speed: -3}", r"events\[0\] \(at 10 s\): speed: must be a finite speed >= 0 rev/min, got -3"),
    (EV + "  - {at: 10, speed: fast}", r"speed: must be a finite speed >= 0 rev/min, got 'fast'"),
    (EV + "  - {at: 10, speed: 160}", r"events\[0\] \(at 10 s\): speed: 160 rev/min is above max_rpm = 150 rev/min"),
    (EV + "  - {at: 10, set: {max_rpm: 100}}",
     r"events\[0\] \(at 10 s\): set: max_rpm: 100 rev/min is below the initial speed, 105 rev/min"),
    (EV + "  - {at: 10, set: {max_rpm: 200}}\n  - {at: 11, speed: 180}\n  - {at: 12, set: {max_rpm: 170}}",
     r"events\[2\] \(at 12 s\): set: max_rpm: 170 rev/min is below the speed set point in effect, 180 rev/min"),
    (EV + "  - {at: 10, set: {stiffness: 2}}",
     r"events\[0\] \(at 10 s\): set: stiffness: unknown parameter \(see 'shaft-ros params --help-fields'\)"),
    (EV + "  - {at: 10, set: {time_step: 5.0e-5}}",
     r"events\[0\] \(at 10 s\): set: time_step: is fixed for a run; runtime parameters: "
     r"damping_ratio_torsional, damping_ratio_axial, "),
    (EV + "  - {at: 10, set: {k_t: [1, 1, 1, 1, 1, 1]}}", r"set: k_t: is fixed for a run"),
    (EV + "  - {at: 10, set: {preset: paper}}", r"set: preset: is fixed for a run"),
    (EV + "  - {at: 20, set: {cylinder_gas_scale: [1, 1, -1, 1, 1, 1]}}",
     r"events\[0\] \(at 20 s\): set: cylinder_gas_scale\[2\]: must not be negative \(1 healthy, 0 cut out\), got -1.0"),
    (EV + "  - {at: 20, set: {k_t_factor: [1, 1, 1]}}", r"set: k_t_factor: needs a list of 6 numbers"),
    (EV + "  - {at: 20, set: {gas: off}}", r"set: gas: must be true or false, got 'off'"),  # YAML 1.2: a string
    (EV + "  - {at: 20, set: {}}", r"events\[0\] \(at 20 s\): set: names no parameter"),
    (EV + "  - {at: 20, set: [1]}", r"set: must be a mapping \{parameter: value, ...\}, got \[1\]"),
    (EV + "  - {at: 30, ice: {torque: 1e6, blades: 3}}",
     r"events\[0\] \(at 30 s\): ice: unknown key 'blades' \(torque \[N m\], angle \[rad\], count\)"),
    (EV + "  - {at: 30, ice: {}}",
     r"events\[0\] \(at 30 s\): ice: ice_impact_torque is 0 N m, so no impact can start; give torque"),
    (EV + "  - {at: 30, ice: {torque: 1e6, angle: 7}}",
     r"ice: ice_impact_angle: must be above 0 and at most 2 pi rad, got 7.0"),
    (EV + "  - {at: 30, ice: {torque: 1e6, count: 0}}", r"ice: ice_impact_count: must be a whole number >= 1, got 0"),
    (EV + "  - {at: 30, ice: 1e6}", r"ice: must be a mapping \{torque: N m, angle: rad, count: n\}"),
]


@pytest.mark.parametrize("text, rule", BAD)
def test_each_rule_is_one_line_naming_the_file_and_the_rule(tmp_path, text, rule):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path, PARAMS)
    message = str(err.value)
    assert "\n" not in message
    assert re.match(re.escape(f"scenario {str(path)!r}: ") + r".*" + rule, message), message


def test_the_rule_checks_the_parameter_set_in_effect_at_each_event(tmp_path):
    # a later event sees the earlier ones: the raised max_rpm admits 180 rev/min
    path = write(tmp_path, EV + "  - {at: 10, set: {max_rpm: 200}}\n  - {at: 11, speed: 180}")
    s = load_scenario(path, PARAMS)
    assert [e.kind for e in s.events] == ["set", "speed"]
    assert [p.max_rpm for p in check_scenario(s, PARAMS)] == [200.0, 200.0]  # the set in effect after each event
    # and the run's own parameter set counts: an ice torque from --set makes `ice: {}` valid
    path = write(tmp_path, EV + "  - {at: 30, ice: {}}")
    assert load_scenario(path, PARAMS.replace(ice_impact_torque=1e6)).events[0].value == {}
    with pytest.raises(ScenarioError, match="ice_impact_torque is 0 N m"):
        load_scenario(path, PARAMS)


def test_unreadable_file_named(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match=re.escape(f"scenario {str(missing)!r}: cannot read it (No such file")):
        load_scenario(missing, PARAMS)
    with pytest.raises(ScenarioError, match=re.escape(f"scenario {str(tmp_path)!r}: cannot read it (Is a directory")):
        load_scenario(tmp_path, PARAMS)
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="not a text file"):
        load_scenario(binary, PARAMS)


def test_schema_values_and_round_trip(tmp_path):
    path = write(tmp_path, "duration: 2\nrpm: 100\nseed: 7\nparams: {ramp_rate: 4}\nevents:\n"
                           "  - {at: 0, speed: 110}\n  - {at: 1e-3, set: {cylinder_gas_scale: [1, 1, 0, 1, 1, 1]}}\n"
                           "  - {at: 1e-3, ice: {torque: 1.5e6}}")
    s = load_scenario(path, PARAMS)
    assert (s.duration, s.rpm, s.seed, s.params) == (2.0, 100.0, 7, {"ramp_rate": 4})
    # YAML 1.2 numbers (PyYAML alone reads 1e-3 as a string)
    assert [(e.index, e.at, e.kind, e.value) for e in s.events] == [
        (0, 0.0, "speed", 110.0), (1, 0.001, "set", {"cylinder_gas_scale": CUT_3}),
        (2, 0.001, "ice", {"torque": 1.5e6})]
    assert s.start_params(PARAMS).ramp_rate == 4.0
    again = parse_scenario(yaml.safe_load(yaml.safe_dump(s.to_dict())), "again")
    assert again.to_dict() == s.to_dict() and again.events == s.events
    minimal = parse_scenario({"duration": 5, "rpm": 90})
    assert (minimal.seed, minimal.params, minimal.events) == (0, {}, ())


def test_runtime_fields():
    assert set(FAULT_FIELDS) <= set(RUNTIME_FIELDS) <= set(PARAMS.to_dict())
    assert "time_step" not in RUNTIME_FIELDS and "preset" not in RUNTIME_FIELDS
    changed = runtime_change(PARAMS, {"cylinder_gas_scale": CUT_3, "ramp_rate": 3})
    assert changed.cylinder_gas_scale == (1.0, 1.0, 0.0, 1.0, 1.0, 1.0) and changed.ramp_rate == 3.0
    with pytest.raises(ParameterError, match=r"^sign_smoothing: is fixed for a run"):
        runtime_change(PARAMS, {"sign_smoothing": 1e-3})
    # every runtime field can change mid-run
    new = {"ramp_rate": 3.0, "max_rpm": 120.0, "gas": False, "reciprocating_inertia": False, "propeller_thrust": False,
           "propeller_torque": False, "damping_ratio_torsional": 0.03, "damping_ratio_axial": 0.01,
           "cylinder_gas_scale": [1, 0.5, 1, 1, 1, 1], "cylinder_timing_offset": [0.1, 0, 0, 0, 0, 0],
           "k_t_factor": [0.9, 1, 1, 1, 1, 1], "k_l_factor": [1, 0.9, 1, 1, 1, 1], "blade_damage_torque": 4e5,
           "blade_damage_torque_phase": 0.5, "blade_damage_thrust": 3e4, "blade_damage_thrust_phase": 1.0,
           "ice_impact_torque": 1e6, "ice_impact_angle": 1.0, "ice_impact_count": 3, "axial_damper": 1e6}
    assert set(new) == set(RUNTIME_FIELDS)
    stepper = Stepper(PARAMS, FS, 105.0)
    stepper.run(10)
    for name, value in new.items():
        stepper = stepper.continued(runtime_change(stepper.params, {name: value}))
        stepper.run(1)
    assert stepper.params == PARAMS.replace(**new)


# ---------------------------------------------------------------------------------------------
# Events on the sample grid


@pytest.mark.parametrize("t, fs, k", [(0, 1000, 0), (0.1, 1000, 100), (0.3, 1000, 300), (10.001, 1000, 10001),
                                      (0.0005, 1000, 1), (0.25, 2000, 500), (1 / 3, 3, 1), (0.7, 10000, 7000)])
def test_grid_sample_is_the_first_sample_at_or_after_the_time(t, fs, k):
    assert grid_sample(t, fs) == k


def test_speed_event_applies_at_its_sample_and_on_a_grid_between():
    rows, events, _ = collect(run_scenario(scenario([{"at": 0.25, "speed": 90}, {"at": 0.5004, "speed": 110}]),
                                           PARAMS, FS, 1000))
    assert len(rows) == 1000  # samples 1 .. 1000; row i is sample i + 1
    assert [(e.sample, e.time, e.event.index) for e in events] == [(250, 0.25, 0), (501, 0.501, 1)]
    manual = Stepper(PARAMS, FS, 105.0)
    parts = [manual.run(250)]
    manual.set_speed(90)
    parts.append(manual.run(251))
    assert manual.set_point_rpm == 90.0
    manual.set_speed(110)
    parts.append(manual.run(499))
    assert np.array_equal(rows, np.concatenate([p.rows for p in parts]))
    rpm = rows[:, 2] / (2 * math.pi / 60)
    assert np.all(rpm[:250] == 105.0) and rpm[250] < 105.0  # sample 250 is the last at the old set point
    assert np.all(np.diff(rpm[250:501]) < 0) and rpm[501] > rpm[500]  # from sample 502 on up towards 110


def test_gas_scale_event_changes_the_response_from_its_sample_on_and_reruns_bit_for_bit():
    s = scenario([{"at": 0.3, "set": {"cylinder_gas_scale": CUT_3}},
                  {"at": 0.6, "set": {"cylinder_gas_scale": [1] * 6}}])
    rows, events, changes = collect(run_scenario(s, PARAMS, FS, 1000))
    healthy = Stepper(PARAMS, FS, 105.0).run(1000).rows
    assert np.array_equal(rows[:300], healthy[:300])  # samples 1 .. 300: before the event
    assert not np.array_equal(rows[300, 3:], healthy[300, 3:])  # sample 301 on: the cut-out cylinder shows
    assert np.array_equal(rows[:, :3], healthy[:, :3])  # the speed and crank angle are kinematic
    manual = Stepper(PARAMS, FS, 105.0)
    parts = [manual.run(300)]
    manual = manual.continued(PARAMS.replace(cylinder_gas_scale=CUT_3))
    parts.append(manual.run(300))
    manual = manual.continued(PARAMS)
    parts.append(manual.run(400))
    assert np.array_equal(rows, np.concatenate([p.rows for p in parts]))
    # re-made from the same scenario, and in other chunk sizes (the node's ticks): bit for bit the same
    for chunk in (1000, 137, 1):
        again = collect(run_scenario(s, PARAMS, FS, chunk))
        assert np.array_equal(again[0], rows) and again[1] == events and again[2] == changes
    assert [(c.sample, c.time, [f.name for f in c.faults]) for c in changes] == [
        (0, 0.0, []), (300, 0.3, ["cylinder 3 cut out"]), (600, 0.6, [])]


def test_events_at_zero_and_at_the_same_sample_apply_in_file_order_with_one_ground_truth_change():
    s = scenario([{"at": 0, "set": {"cylinder_gas_scale": CUT_3}},
                  {"at": 0.5, "set": {"cylinder_gas_scale": [1, 1, 0.5, 1, 1, 1]}},
                  {"at": 0.5, "set": {"k_t_factor": [1, 0.8, 1, 1, 1, 1]}}])
    rows, events, changes = collect(run_scenario(s, PARAMS, FS, 300))
    assert [(e.sample, e.event.index) for e in events] == [(0, 0), (500, 1), (500, 2)]
    cut = Stepper(PARAMS.replace(cylinder_gas_scale=CUT_3), FS, 105.0).run(500).rows
    assert np.array_equal(rows[:500], cut)  # at 0: before the first step
    assert [(c.sample, [f.name for f in c.faults]) for c in changes] == [
        (0, ["cylinder 3 cut out"]), (500, ["cylinder 3 weak", "segment 2 stiffness loss"])]


def test_run_ends_at_the_duration_sample_and_an_event_there_shows_in_the_ground_truth():
    s = scenario([{"at": 0.0125, "set": {"blade_damage_torque": 4e5}}], duration=0.0125)
    chunks = list(run_scenario(s, PARAMS, FS, 4))
    assert [len(c.samples) for c in chunks] == [4, 4, 4, 1]  # 13 samples: k / 1000 >= 0.0125 first at 13
    assert chunks[-1].events == [AppliedEvent(13, 0.013, s.events[0])]
    assert chunks[-1].changes[0].sample == 13 and chunks[-1].changes[0].faults[0].name == "propeller blade damage"


def test_runner_in_node_ticks_is_the_batch_run():
    """The live node's use: a Runner advanced to the sample due at each tick (10 samples at 100 Hz)."""
    s = scenario([{"at": 0.0555, "speed": 95}, {"at": 0.2, "set": {"cylinder_gas_scale": CUT_3}},
                  {"at": 0.3, "ice": ICE}], duration=0.5)
    batch = collect(run_scenario(s, PARAMS, FS, 1000))
    clock = ScenarioClock(s, PARAMS, FS)
    runner = Runner(Stepper(clock.start_params, FS, s.rpm), clock)
    ticks = [runner.advance(k) for k in range(10, 501, 10)]
    assert [e.sample for t in ticks for e in t.events] == [56, 200, 300]
    live = collect(ticks)
    assert np.array_equal(live[0], batch[0]) and live[1] == batch[1] and live[2] == batch[2]
    assert clock.next_sample is None and clock.due(10**9) == []  # each event handed out once


def test_divergence_keeps_every_good_row_of_the_chunk():
    paper = load_params("paper", allow_unstable=True)
    s = scenario([{"at": 0.005, "speed": 100}])
    with pytest.raises(DivergenceError) as err:
        collect(run_scenario(s, paper, FS, 1000))
    manual = Stepper(paper, FS, 105.0)
    manual.run(5)
    manual.set_speed(100)
    with pytest.raises(DivergenceError) as ref:
        manual.run(995)
    assert err.value.time == ref.value.time
    assert len(err.value.samples) == 5 + len(ref.value.samples)


def test_a_bad_scenario_runs_nothing():
    with pytest.raises(ScenarioError, match=r"events\[0\] \(at 0.5 s\): speed: 300 rev/min is above max_rpm"):
        run_scenario(scenario([{"at": 0.5, "speed": 300}]), PARAMS, FS, 100)  # raised on the call, not the first chunk


# ---------------------------------------------------------------------------------------------
# Ice events


def test_ice_event_starts_a_sequence_at_its_sample_and_the_ground_truth_ends_where_it_ends():
    s = scenario([{"at": 0.2, "ice": ICE}])
    rows, _, changes = collect(run_scenario(s, PARAMS, FS, 1000))
    ice_params = PARAMS.replace(ice_impact_torque=1.5e6, ice_impact_angle=1.5708, ice_impact_count=4)
    manual = Stepper(PARAMS, FS, 105.0)
    parts = [manual.run(200)]
    manual = manual.continued(ice_params)
    start = manual.start_ice_impact()
    end = None
    while manual.sample_index < 1000:  # sample by sample: where the stepper says the sequence is over
        parts.append(manual.run(1))
        if end is None and not manual.ice_impact_active:
            end = manual.sample_index
    assert np.array_equal(rows, np.concatenate([p.rows for p in parts]))
    assert start == rows[199, 1]  # the crank angle of sample 200
    # 3 blade passages (4 blades) + one impact of 1.5708 rad = 2 pi rad of crank angle: 0.571 s at 105 rpm
    assert end == 200 + math.ceil((1.5 * math.pi + 1.5708) / (105 * 2 * math.pi / 60) * FS - 1e-9)
    ice = Fault("propeller ice impact", {"peak_torque_Nm": "1500000.0", "impact_angle_rad": "1.5708", "impacts": "4",
                                         "start_crank_angle_rad": repr(start)})
    assert changes == [FaultChange(0, 0.0, []), FaultChange(200, 0.2, [ice]), FaultChange(end, end / FS, [])]


def test_ice_parameters_changed_while_a_sequence_runs_apply_to_it():
    s = scenario([{"at": 0.1, "ice": ICE}, {"at": 0.2, "set": {"ice_impact_count": 2}},
                  {"at": 0.3, "set": {"ice_impact_count": 1}}])
    _, _, changes = collect(run_scenario(s, PARAMS, FS, 1000))
    # at 105 rpm one blade passage (pi / 2) and one impact (1.5708 rad) take 0.143 s each: 2 impacts run to
    # 0.386 s, so the sequence goes on at 0.2 s with 2; one impact would have ended at 0.243 s, so at 0.3 s it ends
    assert [(c.sample, [f.values["impacts"] for f in c.faults]) for c in changes] == [
        (0, []), (100, ["4"]), (200, ["2"]), (300, [])]


# ---------------------------------------------------------------------------------------------
# Ground truth


def test_healthy_has_no_fault_and_settings_without_effect_are_none():
    assert active_faults(PARAMS) == []
    quiet = PARAMS.replace(blade_damage_torque_phase=1.0, blade_damage_thrust_phase=2.0, ice_impact_torque=1e6,
                           ice_impact_angle=1.0, ice_impact_count=3, ramp_rate=5.0, gas=False)
    assert active_faults(quiet) == []


def test_active_faults_name_and_values():
    p = PARAMS.replace(cylinder_gas_scale=[1, 0.5, 0, 1, 1.2, 1], cylinder_timing_offset=[0, 0.1, 0, 0, 0, -0.3],
                       k_t_factor=[0.6, 1, 1, 1, 1, 1], k_l_factor=[1, 1, 1, 1, 1, 0.3], blade_damage_thrust=3e4,
                       blade_damage_thrust_phase=-2.0, ice_impact_torque=1.5e6, ice_impact_count=6)
    assert active_faults(p, ice_start=12.5) == [
        Fault("cylinder 2 weak", {"cylinder": "2", "gas_scale": "0.5"}),
        Fault("cylinder 3 cut out", {"cylinder": "3", "gas_scale": "0.0"}),
        Fault("cylinder 5 overloaded", {"cylinder": "5", "gas_scale": "1.2"}),
        Fault("cylinder 2 timing late", {"cylinder": "2", "timing_offset_rad": "0.1"}),
        Fault("cylinder 6 timing early", {"cylinder": "6", "timing_offset_rad": "-0.3"}),
        Fault("segment 1 stiffness loss", {"segment": "1", "segment_name": "propeller_crank1", "k_t_factor": "0.6",
                                           "k_l_factor": "1.0"}),
        Fault("segment 6 stiffness loss", {"segment": "6", "segment_name": "crank5_crank6", "k_t_factor": "1.0",
                                           "k_l_factor": "0.3"}),
        Fault("propeller blade damage", {"torque_amplitude_Nm": "0.0", "torque_phase_rad": "0.0",
                                         "thrust_amplitude_N": "30000.0", "thrust_phase_rad": "-2.0"}),
        Fault("propeller ice impact", {"peak_torque_Nm": "1500000.0", "impact_angle_rad": repr(math.pi / 2),
                                       "impacts": "6", "start_crank_angle_rad": "12.5"}),
    ]
    # exact values: the label's text reads back as the parameter
    assert float(active_faults(PARAMS.replace(k_t_factor=[1 / 3, 1, 1, 1, 1, 1]))[0].values["k_t_factor"]) == 1 / 3


@pytest.mark.parametrize("name", [f for f in FAULT_FIELDS if "phase" not in f and not f.startswith("ice_")])
def test_every_fault_parameter_is_in_the_ground_truth(name):
    value = getattr(PARAMS, name)
    changed = PARAMS.replace(**{name: (0.5,) + value[1:] if isinstance(value, tuple) else 1e5})
    assert len(active_faults(changed)) == 1


def test_tracker_reports_changes_only_and_the_first_state():
    tracker = FaultTracker(FS)
    stepper = Stepper(PARAMS, FS, 105.0)
    assert tracker.observe(stepper) == FaultChange(0, 0.0, [])
    assert tracker.observe(stepper, stepper.run(20)) is None
    stepper = stepper.continued(PARAMS.replace(blade_damage_torque=4e5))
    change = tracker.observe(stepper)
    assert (change.sample, change.time, [f.name for f in change.faults]) == (20, 0.02, ["propeller blade damage"])
    stepper.run(5)
    assert tracker.observe(stepper) is None


# ---------------------------------------------------------------------------------------------
# Shipped scenarios

SHIPPED = {  # name: (events' samples at 1 kHz, the ground truth's fault names per change)
    "misfire_service_speed": ([20000, 40000], [[], ["cylinder 3 cut out"], []]),
    "cutout_run_up": ([5000, 20000], [[], ["cylinder 5 cut out"]]),
    "cracked_segment": ([20000], [[], ["segment 1 stiffness loss"]]),
    "sensor_dropout_noise": ([20000, 20000, 30000, 40000, 40000, 40000], [
        [], ["sensor noise torsional/position", "sensor spikes longitudinal/position/propeller_crank1"],
        ["sensor noise torsional/position", "sensor spikes longitudinal/position/propeller_crank1",
         "sensor dropout torsional"], []]),
}


def test_shipped_set():
    assert set(shipped_scenarios()) == set(SHIPPED)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_scenario_loads_and_runs(name):
    s = load_scenario(shipped_scenarios()[name], PARAMS)
    samples, changes, events, last = 0, [], [], None
    for chunk in run_scenario(s, PARAMS, FS, 5000):
        samples += len(chunk.samples)
        events += chunk.events
        changes += chunk.changes
        last = chunk.samples
    assert samples == round(s.duration * FS)
    assert ([e.sample for e in events], [[f.name for f in c.faults] for c in changes]) == SHIPPED[name]
    assert last.rpm[-1] == pytest.approx(130.0 if name == "cutout_run_up" else 105.0)


SENSOR_EVENTS = """\
duration: 1
rpm: 105
seed: 5
events:
  - {at: 0.2, sensor: {kind: noise, channel: torsional/position/crank2_crank3, std: 1.0e-3}}
  - {at: 0.3, sensor: {kind: dropout, channel: longitudinal}}
  - {at: 0.5, sensor: {kind: noise, channel: torsional/position/crank2_crank3, clear: true}}
  - {at: 0.6, sensor: {kind: dropout, channel: longitudinal, clear: true}}
"""


def test_sensor_events_shape_the_samples_after_theirs_and_leave_the_physics_alone():
    s = parse_scenario(yaml.safe_load(SENSOR_EVENTS))
    healthy = parse_scenario({"duration": 1, "rpm": 105})
    chunks = list(run_scenario(s, PARAMS, FS, 1000))
    (chunk,), (reference,) = chunks, list(run_scenario(healthy, PARAMS, FS, 1000))
    assert np.array_equal(chunk.samples.rows, reference.samples.rows)  # the physics untouched
    noise = chunk.measured.columns["torsional"][0] - reference.samples.beta
    index = np.round(chunk.samples.t * FS).astype(int)
    noisy = (index > 200) & (index <= 500)  # set at sample 200, cleared at sample 500
    assert np.all(noise[noisy, 2] != 0) and not noise[~noisy, 2].any() and not np.delete(noise, 2, axis=1).any()
    assert np.array_equal(chunk.measured.keep["longitudinal"], ~((index > 300) & (index <= 600)))
    assert [c.sample for c in chunk.changes] == [0, 200, 300, 500, 600]
    assert s.to_dict()["events"][2] == {"at": 0.5, "sensor": {
        "kind": "noise", "channel": "torsional/position/crank2_crank3", "clear": True}}
    assert parse_scenario(s.to_dict(), s.name) == s  # a run record makes the same run
