"""surgisim: a simulator for visual servoing of surgical scopes.

Frames, units and signs follow the conventions in README.md: SI units, OpenCV camera frames
(z forward, x right, y down), twists [v; w], transforms named like ViSP (``wMc``).
"""
from pathlib import Path

__version__ = "0.1.0"

#: Repository root in a checkout: holds robots/, phantoms/ and scenarios/ next to the package. An
#: installed wheel ships them inside the package; surgisim.data.root() finds them in either case.
ROOT = Path(__file__).resolve().parent.parent
