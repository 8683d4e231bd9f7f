"""Controllers: the protocol, the built-in families and their compiled decision code."""

from .builtin import BuiltinController, control_params
from .compiled import CompiledController
from .protocol import Controller, Measurement

__all__ = ["BuiltinController", "CompiledController", "Controller", "Measurement", "control_params"]
