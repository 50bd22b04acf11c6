"""Batch runs of the model without a ROS graph: a run is a sequence of Samples chunks."""

from shaft_ros.stepper import Stepper

CHUNK_S = 1.0


def run_chunks(params, rpm, duration, sample_rate=1000.0, ramp_to=None, chunk=CHUNK_S):
    """Yield Samples of ``chunk`` seconds until ``duration`` [s] of simulated time.

    Starts at ``rpm`` [rev/min]; with ``ramp_to`` the set point moves there at t = 0 and the speed ramps at
    ``params.ramp_rate``. Raises DivergenceError (its ``.samples`` are the good rows) if the state runs away.
    """
    stepper = Stepper(params, sample_rate=sample_rate, initial_rpm=rpm)
    if ramp_to is not None:
        stepper.set_speed(ramp_to)
    total = round(duration * sample_rate)
    per_chunk = max(1, round(chunk * sample_rate))
    done = 0
    while done < total:
        n = min(per_chunk, total - done)
        yield stepper.run(n)
        done += n
