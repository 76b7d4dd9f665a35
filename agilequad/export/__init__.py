"""Export a pilot for a flight computer: ``.npz`` (numpy, :mod:`agilequad.deploy`), a C99 header,
and ONNX. Each carries the observation normalisation, the network, the bounded mean and the
mapping to newtons, so its input is the raw observation and its output thrusts in newtons."""

from agilequad.export.formats import FORMATS, export_pilot, policy_arrays

__all__ = ["FORMATS", "export_pilot", "policy_arrays"]
