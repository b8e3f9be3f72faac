"""Which controller a run gets: the compiled tick (`compiled.py`, the default) or its Python
specification (`controller.py`), by `ControllerParams.kernel`. Its own module because the compiled
one imports the controller's types: choosing between them inside controller.py would be a cycle."""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING

from .controller import ControllerParams, WalkingController
from .dynamics import BipedModel
from .tsid_law import load_tsid

if TYPE_CHECKING:
    from .compiled import CompiledController


class ControllerUnavailable(RuntimeError):
    """The compiled kernel or the TSID law was asked for and cannot be loaded."""


def require_controller(params: ControllerParams) -> None:
    """Fail before anything runs when what `params` ask for (after `as_run`) cannot be loaded: the
    compiled kernel (built from these sources: its parameters are core_controller's), TSID; never
    fall back to another kernel or law."""
    run = as_run(params)
    try:
        if run.kernel == "compiled":
            importlib.import_module(f"{__package__}.compiled").to_kernel(run)
        if run.law == "tsid":
            load_tsid()
    except ImportError as error:
        raise ControllerUnavailable(str(error)) from error


def as_run(params: ControllerParams) -> ControllerParams:
    """The parameters as the controller runs them: the compiled tick is WBOS only, so any other law
    runs in the Python controller, and says so (kernel=python) in the run's params."""
    return params if params.law == "wbos" else dataclasses.replace(params, kernel="python")


def make_controller(model: BipedModel, params: ControllerParams) -> WalkingController | CompiledController:
    """The controller `params.kernel` names (after `as_run`); both have the same `step` and `gait`."""
    if as_run(params).kernel == "python":
        return WalkingController(model, params)
    from .compiled import CompiledController  # imports the built extension, or says how to build it

    return CompiledController(model, params)
