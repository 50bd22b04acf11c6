"""shaft_ros: a nonlinear torsional-longitudinal model of a marine diesel propeller shafting, live on ROS 2.

The Python API (README, "Python API"); every name below is imported on first use (PEP 562), so ``import
shaft_ros`` loads neither rclpy nor numba, and an analyst's script that only reads bags never loads the
kernel::

    import shaft_ros
    run = shaft_ros.simulate(rpm=105, duration=10)      # Samples: t [s], beta [rad], y [m], torque [N m], ...
    data = shaft_ros.load_run("bags/gas_105rpm", "/shaft/torsional")
    spectra = shaft_ros.channel_spectra(data, data.names)

Units are SI throughout, speed in rev/min; each function's docstring names its own.
"""

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> the module that holds it
_API = {
    # parameters
    "ShaftParams": "shaft_ros.physics.params",
    "FieldSpec": "shaft_ros.physics.params",
    "load_params": "shaft_ros.physics.params",
    "field_specs": "shaft_ros.physics.params",
    "preset_names": "shaft_ros.physics.params",
    # simulation and scenarios
    "Samples": "shaft_ros.physics.stepper",
    "Stepper": "shaft_ros.physics.stepper",
    "simulate": "shaft_ros.physics.batch",
    "run_chunks": "shaft_ros.physics.batch",
    "Scenario": "shaft_ros.physics.scenario",
    "load_scenario": "shaft_ros.physics.scenario",
    "run_scenario": "shaft_ros.physics.scenario_run",
    "load_dataset": "shaft_ros.datasets.load",
    "Instruments": "shaft_ros.physics.instruments",
    "MeasuringGear": "shaft_ros.physics.instruments",
    "PulseCheck": "shaft_ros.physics.instruments",
    "Transducer": "shaft_ros.physics.instruments",
    "mass_angles": "shaft_ros.physics.instruments",
    "mass_axial": "shaft_ros.physics.instruments",
    "modal_analysis": "shaft_ros.physics.modes",
    "ModalResult": "shaft_ros.physics.modes",
    # bags
    "BagReader": "shaft_ros.bag.reader",
    "RunData": "shaft_ros.analysis.run_arrays",
    "load_run": "shaft_ros.analysis.run_arrays",
    "load_runs": "shaft_ros.analysis.run_arrays",
    # spectra
    "Spectrum": "shaft_ros.analysis.spectrum",
    "amplitude_spectrum": "shaft_ros.analysis.spectrum",
    "time_order_spectrum": "shaft_ros.analysis.spectrum",
    "order_tracked_spectrum": "shaft_ros.analysis.order_tracking",
    "channel_spectra": "shaft_ros.analysis.run_spectrum",
    "Peak": "shaft_ros.analysis.peaks",
    "find_peaks": "shaft_ros.analysis.peaks",
    # class rules and scoring
    "assess_sweep": "shaft_ros.analysis.assessment",
    "Assessment": "shaft_ros.analysis.assessment",
    "fault_episodes": "shaft_ros.analysis.scoring",
    "score": "shaft_ros.analysis.scoring",
    "Score": "shaft_ros.analysis.scoring",
    "CylinderPhases": "shaft_ros.analysis.misfire",
    "order_phase": "shaft_ros.analysis.misfire",
    # errors
    "ShaftError": "shaft_ros.errors",
    "ParameterError": "shaft_ros.errors",
    "DivergenceError": "shaft_ros.errors",
    "ScenarioError": "shaft_ros.errors",
    "BagError": "shaft_ros.errors",
    "AnalysisError": "shaft_ros.errors",
    "CasesError": "shaft_ros.errors",
    "DatasetError": "shaft_ros.errors",
    "EngineError": "shaft_ros.errors",
}

__all__ = ["__version__", *_API]

if TYPE_CHECKING:  # what type checkers see of the names above (tests/test_api.py keeps the two lists equal)
    from shaft_ros.analysis.assessment import Assessment, assess_sweep
    from shaft_ros.analysis.misfire import CylinderPhases, order_phase
    from shaft_ros.analysis.order_tracking import order_tracked_spectrum
    from shaft_ros.analysis.peaks import Peak, find_peaks
    from shaft_ros.analysis.run_arrays import RunData, load_run, load_runs
    from shaft_ros.analysis.run_spectrum import channel_spectra
    from shaft_ros.analysis.scoring import Score, fault_episodes, score
    from shaft_ros.analysis.spectrum import Spectrum, amplitude_spectrum, time_order_spectrum
    from shaft_ros.bag.reader import BagReader
    from shaft_ros.datasets.load import load_dataset
    from shaft_ros.errors import (
        AnalysisError,
        BagError,
        CasesError,
        DatasetError,
        DivergenceError,
        EngineError,
        ParameterError,
        ScenarioError,
        ShaftError,
    )
    from shaft_ros.physics.batch import run_chunks, simulate
    from shaft_ros.physics.instruments import (
        Instruments,
        MeasuringGear,
        PulseCheck,
        Transducer,
        mass_angles,
        mass_axial,
    )
    from shaft_ros.physics.modes import ModalResult, modal_analysis
    from shaft_ros.physics.params import FieldSpec, ShaftParams, field_specs, load_params, preset_names
    from shaft_ros.physics.scenario import Scenario, load_scenario
    from shaft_ros.physics.scenario_run import run_scenario
    from shaft_ros.physics.stepper import Samples, Stepper


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'shaft_ros' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
