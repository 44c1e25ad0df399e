"""The parts a user can replace, one at a time (docs/architecture.md): their data and how one is
found from a scenario key by import path.

  perception.perceive(frame) -> Measurement   a delivered frame to named measurements;
  controller.command(t, measurement, encoders) -> command or None (None: hold still); a command
                                              is the plant's `inputs` numbers (runner.py checks);
  controller.measure(measurement)             optional: every measurement as it arrives (laws that
                                              learn from each frame: Broyden, repetitive, predictors);
  observer.start(sim), .frame(sim, frame, measurement), .state(sim), .close()   all optional;
  observer.fault(sim, kind, text)             optional: each injected fault as it strikes (faults.py);
  observer.metrics(sim) -> dict               optional: metrics of its own, added to the run's.

A part that raises ends the run where it raised (interrupt.PartFailure names it; the command line
shows its traceback and keeps the metrics so far and the recording).

A part named in a scenario (`[controller] law = "package.module:Class"`, `[vision] perception =
...`) is built as Class(params, context): params the part's own keys (its class attribute Params,
a frozen dataclass whose fields are declared with surgisim.fields like the bundled tables, or
plainly with defaults; none without it), context what the task tells its parts (ControlContext).
The bundled parts are found the same way.
"""
import dataclasses
import importlib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surgisim.errors import ScenarioError
from surgisim.interrupt import building


@dataclass(frozen=True)
class Measurement:
    """What perception made of one frame: its exposure's timestamp (s, the camera's Frame.stamp),
    the encoders latched at the exposure, and named features (pixels, metres, ...), each None when
    lost. detail: what the detector saw (blobs, matches), for recorders; not for control."""

    t: float
    encoders: np.ndarray
    features: dict
    detail: object = None

    def get(self, name: str):
        """The feature's value, None when lost or absent."""
        return self.features.get(name)


@dataclass(frozen=True)
class ControlContext:
    """What a task tells its law: the control period (s), the plant's model as the controller
    believes it (a FulcrumHolder for the holder tasks: Jacobians from the encoders), the camera's
    intrinsics as calibrated (a belief), and the goal of each feature (pixels)."""

    period_s: float
    model: object
    calibration: object
    desired: dict


def find_class(spec: str, key: str, where: str) -> type:
    """The class named "package.module:Class" by the key `key` of the scenario file `where`. A
    module not found on the path is looked for in the scenario's folder, then the current
    directory. Errors name the file and the key."""
    folders = (Path(where).parent, Path.cwd())
    module_name, colon, name = spec.partition(":")
    if not colon or not module_name or not name:
        raise ScenarioError(f"{where}: {key}: expected \"package.module:Class\", got {spec!r}")
    try:
        module = _import(module_name, folders)
    except ModuleNotFoundError as exc:
        looked = " or ".join(dict.fromkeys(str(f) for f in folders))
        raise ScenarioError(f"{where}: {key}: no module {exc.name!r} (from {spec!r}) on the path, in {looked}") from None
    except Exception as exc:   # the user's module fails on import: say where, in one line
        raise ScenarioError(f"{where}: {key}: importing {module_name!r} failed: {type(exc).__name__}: {exc}") from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise ScenarioError(f"{where}: {key}: expected a class {name!r} in {module_name!r}, got "
                            f"{'nothing' if cls is None else type(cls).__name__}")
    return cls


def _import(module_name: str, folders: tuple):
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name != module_name.split(".")[0] or not folders:
            raise
    for folder in folders:
        if (Path(folder) / (module_name.split(".")[0] + ".py")).is_file() or (Path(folder) / module_name.split(".")[0]).is_dir():
            sys.path.insert(0, str(folder))
            try:
                return importlib.import_module(module_name)
            finally:
                sys.path.remove(str(folder))
    return importlib.import_module(module_name)


#: The parts a table may name by a key of that name, and the method each must have.
PART_KEYS = {"law": "command(t, measurement, encoders)", "perception": "perceive(frame)"}
#: The role in a run of the part each key names.
ROLES = {"law": "controller", "perception": "perception"}


def part_class(spec: str, key: str, where: str) -> type:
    """The class a part key names (key: "controller.law", "vision.perception"): one with the part's
    method (PART_KEYS) and, if it has keys, a Params frozen dataclass."""
    cls = find_class(spec, key, where)
    signature = PART_KEYS[key.rpartition(".")[2]]
    if not callable(getattr(cls, signature.partition("(")[0], None)):
        raise ScenarioError(f"{where}: {key}: expected a class with a {signature} method, got {spec!r}")
    params = getattr(cls, "Params", None)
    if params is not None and not dataclasses.is_dataclass(params):
        raise ScenarioError(f"{where}: {key}: expected {spec}.Params to be a dataclass of the law's keys, "
                            f"got {type(params).__name__}")
    return cls


def build_part(table, section: str, key: str, where: str, context):
    """The part that the key of the table [section] names (e.g. controller.law), built as
    Class(params, context) with its own keys read from the validated table."""
    cls = part_class(getattr(table, key), f"{section}.{key}", where)
    with building(ROLES[key], cls):
        return cls(part_params(cls, table), context)


def part_params(cls: type, table) -> object:
    """The part's own keys read from its validated table."""
    params = getattr(cls, "Params", None)
    if params is None:
        return None
    return params(**{f.name: getattr(table, f.name) for f in dataclasses.fields(params)})
