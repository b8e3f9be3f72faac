"""Which controller a run gets: the compiled tick (`compiled.py`, the default) or its Python
specification (`controller.py`), by `ControllerParams.kernel`. Its own module because the compiled
one imports the controller's types: choosing between them inside controller.py would be a cycle."""

from __future__ import annotations

import dataclasses
import importlib

from .controller import ControllerParams, WalkingController
from .dynamics import BipedModel


class KernelUnavailable(RuntimeError):
    """The compiled kernel was asked for and is not built."""


def require_kernel(kernel: str) -> None:
    """Fail before anything runs when `kernel` cannot be loaded; never fall back to the other one."""
    if kernel == "compiled":
        try:
            importlib.import_module(f"{__package__}.compiled")
        except ImportError as error:
            raise KernelUnavailable(str(error)) from error


def as_run(params: ControllerParams) -> ControllerParams:
    """The parameters as the controller runs them: the compiled tick is WBOS only, so any other law
    runs in the Python controller, and says so (kernel=python) in the run's params."""
    return params if params.law == "wbos" else dataclasses.replace(params, kernel="python")


def make_controller(model: BipedModel, params: ControllerParams) -> WalkingController:
    """The controller `params.kernel` names (after `as_run`); both have the same `step` and `gait`."""
    if as_run(params).kernel == "python":
        return WalkingController(model, params)
    from .compiled import CompiledController  # imports the built extension, or says how to build it

    return CompiledController(model, params)
