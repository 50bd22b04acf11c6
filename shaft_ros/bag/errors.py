"""The one exception every bag module raises for a bad file, path or type."""

from shaft_ros.errors import ShaftError


class BagError(ShaftError):
    """A bag cannot be read or written; the message names the file and the problem in one line."""
