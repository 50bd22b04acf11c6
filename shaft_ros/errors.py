"""Exceptions a user can cause; the CLI prints them as one line without a traceback."""


class ShaftError(Exception):
    """Base of every user-facing shaft_ros error."""


class ParameterError(ShaftError, ValueError):
    """A parameter set breaks a rule; the message names the field and the rule."""


class DivergenceError(ShaftError, ArithmeticError):
    """The integrated state became non-finite or ran away.

    Attributes: ``time`` [s] of the first bad step, ``segment`` (1-6), ``quantity`` (name of the channel).
    """

    def __init__(self, time, segment, quantity, value):
        self.time = float(time)
        self.segment = int(segment)
        self.quantity = quantity
        self.value = float(value)
        super().__init__(
            f"simulation diverged at t = {self.time:.6f} s in segment {self.segment}: "
            f"{quantity} = {self.value:.6g} (non-finite or beyond the runaway limit)"
        )
