"""Which identified model a law's lead comes from (the tasks' controller.loop_model and
tracking.loop_model = "identified"): drives.py's one lag behind the compute delay first; where it
fits the record worse than MIN_FIT, a model of higher order (linear.py, its order chosen by
MDL), if it fits better and its mean lag is finite and not negative (a lead shorter than the
delay is not a drive's); where neither fits, the calibration's beliefs.
"""
import numpy as np

from surgisim.identification import drives, linear
from surgisim.identification.drives import DriveModel, DriveRecord

MIN_FIT = 90.0             # percent: an identified model that fits worse is not used


def loop_model(record: DriveRecord, period_s: float, resolution, believed: tuple[float, float]):
    """(compute delay s, drives' time constant or mean lag s, the DriveModel or None) for a law's
    lead, from the record on the axes commanded over a count of the encoders (resolution, per
    joint) per period at least (module docstring); the beliefs (delay, time constant) when
    nothing was so commanded or no model fits."""
    model = drives.identify(record.commands, record.encoders, period_s, min_rate=np.asarray(resolution) / period_s)
    if model is not None and model.fit_percent < MIN_FIT:
        higher = linear.identify(record.commands, record.encoders, period_s, model.axes)
        if higher is not None and higher.fit_percent > model.fit_percent and np.isfinite(higher.time_constant_s) \
                and higher.time_constant_s >= 0:
            model = higher
    if model is None or model.fit_percent < MIN_FIT:
        return (*believed, model)
    return model.delay_s, model.time_constant_s, model


def metrics(model: DriveModel | None) -> dict:
    """A task's loop_* metrics of the identified model (none without one)."""
    if model is None:
        return {}
    return {"loop_delay_s": model.delay_s, "loop_lag_s": model.time_constant_s, "loop_order": model.order,
            "loop_fit_percent": model.fit_percent, "loop_validation_percent": model.validation_percent}
