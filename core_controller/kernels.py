"""Which controller a run gets: the compiled tick (`compiled.py`, the default) or its Python
specification (`controller.py`), by `ControllerParams.kernel`. Its own module because the compiled
one imports the controller's types: choosing between them inside controller.py would be a cycle."""

from __future__ import annotations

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


def make_controller(model: BipedModel, params: ControllerParams) -> WalkingController:
    """The controller `params.kernel` names; both have the same `step` and `gait`."""
    if params.kernel == "python":
        return WalkingController(model, params)
    from .compiled import CompiledController  # imports the built extension, or says how to build it

    return CompiledController(model, params)
