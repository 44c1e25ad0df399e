"""A rasterizer in a process of its own: the GL renderer's frames drawn beside the loop, on another
core ([camera] render_process = "own").

The loop's process plans each frame (world/gl_renderer.py) and sends the plan; this process
draws it with a rasterizer.Rasterizer (the same GL commands in the same order as in the loop's
process: the same images) and sends the RGB image back, which the loop reads when vision
receives the frame, after the camera's latency. Meanwhile the loop goes on (vision on the frame
before, control, the plant, the next exposure's lights): the frame's GL work no longer adds to
the loop's time where a second core is free.

The process is a fresh interpreter (subprocess, not multiprocessing: a sweep's run may be in a
daemonic process, which multiprocessing forbids children), talking over a socket pair with
multiprocessing's Connection (pickled plans one way, raw image bytes the other). It ignores
SIGINT (a terminal's Ctrl-C reaches the whole process group: the loop decides) and ends when
told to or when the loop's end of the socket closes (the loop's process gone). If it dies, the
loop says so on stderr and draws in its own process from then on, the frame in flight again
first: the run goes on with the same images.
"""
import multiprocessing.connection
import os
import signal
import socket
import subprocess
import sys

import numpy as np

from surgisim import ROOT
from surgisim.world.rasterizer import Rasterizer


class RenderProcess:
    """The Rasterizer's interface (add_shapes, start, release), drawn in a process of its own
    while it lives, in this one after."""

    def __init__(self):
        mine, theirs = socket.socketpair()
        # the package importable there as here, wherever it was imported from
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
        with theirs:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "surgisim.world.render_process", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL, env=env)
        self.connection = multiprocessing.connection.Connection(mine.detach())
        self.shapes: list = []          # every shape added, for a rasterizer here if the process dies
        self.local: Rasterizer | None = None
        self._in_flight = None

    def add_shapes(self, shapes: list) -> None:
        """Rasterizer.add_shapes, in the render process (the frame in flight read first: neither end
        then sends while the other does)."""
        if self._in_flight is not None:
            self._in_flight()
        self.shapes += shapes
        if self.local is None:
            self._sent(("add_shapes", shapes))    # not sent: the fall-back has every shape
        else:
            self.local.add_shapes(shapes)

    def start(self, plan):
        """Rasterizer.start: plan sent to be drawn; the function returned waits for its image."""
        if self._in_flight is not None:
            self._in_flight()
        if self.local is not None or not self._sent(("start", plan)):
            return self.local.start(plan)
        image = []

        def read() -> np.ndarray:
            if not image:
                out = np.empty((plan.height, plan.width, 3), np.uint8)
                try:
                    self.connection.recv_bytes_into(out.reshape(-1))   # flat: its length in bytes
                except (EOFError, OSError):
                    self._fall_back()
                    out = self.local.start(plan)()
                image.append(out)
                self._in_flight = None
            return image[0]

        self._in_flight = read
        return read

    def release(self) -> None:
        """Read the frame in flight, tell the process to end and wait for it; a second call does
        nothing."""
        if self._in_flight is not None:
            self._in_flight()
        if self.local is not None:
            self.local.release()
        if not self.connection.closed:
            try:
                self.connection.send(("release",))
            except OSError:              # it has died already: nothing to tell it
                pass
            self._ended()

    def _sent(self, message: tuple) -> bool:
        """Whether message reached the process (False: it has died, and drawing falls back here)."""
        try:
            self.connection.send(message)
            return True
        except OSError:
            self._fall_back()
            return False

    def _ended(self) -> int:
        """Close this end and wait for the process to end (killed if it has not in 10 s): its exit status."""
        self.connection.close()
        try:
            return self.process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:      # alive, but its socket broken or deaf
            self.process.kill()
            return self.process.wait()

    def _fall_back(self) -> None:
        """The process has died: say so, and draw in this process from now on (once)."""
        if self.local is not None:
            return
        code = self._ended()
        print(f"surgisim: the render process (pid {self.process.pid}) ended with exit status {code}: "
              f"the frames are drawn in this process from here on (the same images)", file=sys.stderr)
        self.local = Rasterizer()
        self.local.add_shapes(self.shapes)


def serve(fd: int) -> None:
    """The render process: plans drawn until told to end or the loop's end closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    connection = multiprocessing.connection.Connection(fd)
    rasterizer = Rasterizer()
    try:
        while True:
            command, *args = connection.recv()
            if command == "start":
                connection.send_bytes(rasterizer.start(*args)().reshape(-1))   # flat: Connection counts items
            elif command == "add_shapes":
                rasterizer.add_shapes(*args)
            else:                      # release
                rasterizer.release()
                return
    except (EOFError, OSError):    # the loop's end closed (reset, where a frame sent was left unread): its process has gone
        return


if __name__ == "__main__":
    serve(int(sys.argv[1]))
