"""The abdominal phantom: a textured organ mesh lying in a cavity (phantoms/).

The organ and cavity meshes are Wavefront OBJ files with texture coordinates, made by
phantoms/make_phantom.py. Phantom frame o: metres, z up, the organ's base on z = 0. The world
(world/scene.py) loads them; this module reads them back for recordings. The organ is static
here; its pose wMo is where physiological motion will act.
"""
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np


@dataclass(frozen=True)
class Mesh:
    """Triangle mesh in its own frame: vertices (n, 3) m, triangles (m, 3), uv (n, 2), RGB texture."""

    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    texture: np.ndarray


def load_obj(obj: Path, texture: Path) -> Mesh:
    """Read an OBJ whose faces use matching v/vt indices (as make_phantom.py writes them)."""
    v, vt, f = [], [], []
    for line in obj.read_text().splitlines():
        tag, _, rest = line.partition(" ")
        if tag == "v":
            v.append([float(x) for x in rest.split()])
        elif tag == "vt":
            vt.append([float(x) for x in rest.split()])
        elif tag == "f":
            f.append([int(x.split("/")[0]) - 1 for x in rest.split()])
    rgb = cv2.cvtColor(cv2.imread(str(texture)), cv2.COLOR_BGR2RGB)
    return Mesh(np.array(v), np.array(f), np.array(vt), rgb)
