"""Controllers composed in time: one runs until the next can take over (parts.py controllers).

TakeOver(first, ready, start): `first` commands until ready(t) holds at a control step; then
start(t) builds the second controller, which commands from that step on (Krupa's identify,
retrieve and position stages, then the heart's tracking: tasks/heart.py; the breathing task's
excitation, then its compensator). Measurements go to the controller active when they come, if
it learns per frame (its measure()).
"""


class TakeOver:
    def __init__(self, first, ready, start):
        self.first = first
        self.ready = ready
        self.start = start
        self.second = None

    @property
    def active(self):
        return self.first if self.second is None else self.second

    def measure(self, measurement) -> None:
        if hasattr(self.active, "measure"):
            self.active.measure(measurement)

    def command(self, t: float, measurement, encoders):
        if self.second is None and self.ready(t):
            self.second = self.start(t)
        return self.active.command(t, measurement, encoders)
