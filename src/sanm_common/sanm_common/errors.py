"""Exceptions shared by the math libraries and the nodes.

* :class:`ConfigError` - a parameter set is invalid. Raised at start-up; the
  message names the parameter (``"plant.m0 must be > 0, got -1.0"``). Nodes
  and CLIs print it as one line and exit non-zero.
* :class:`InputRejected` - a run-time input (state, command) is unusable
  (NaN/inf, wrong size, degenerate geometry). Controllers raise it *before*
  touching their internal state, so the node can log the reject and hold
  its last valid output.
"""


class ConfigError(ValueError):
    """Invalid configuration; the message names the culprit parameter."""


class InputRejected(ValueError):
    """Unusable run-time input; the message says which input and why."""


def os_error_line(exc: OSError) -> str:
    """``<path>: <cause>`` of an OSError in one line (both paths of a rename when it has two)."""
    where = exc.filename if exc.filename is not None else ""
    if exc.filename2 is not None:
        where = f"{where} -> {exc.filename2}"
    cause = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
    return f"{where}: {cause}" if where else cause
