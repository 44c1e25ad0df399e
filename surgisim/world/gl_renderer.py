"""OpenGL rendering of a Scene's PyBullet world: the TinyRenderer's image, drawn by moderngl over EGL.

What is drawn is what the PyBullet client holds: every body's visual shapes (getVisualShapeData:
geometry, local frame, colour), posed at each render from getBasePositionAndOrientation and
getLinkStates, with the textures the Scene loaded. Geometry goes to the GPU once per visual shape;
a frame updates poses and colours only. The shading, rasterization and texture conventions are
PyBullet 3.2.7's TinyRenderer's (bullet3 examples/TinyRenderer/TinyRenderer.cpp Shader, our_gl.cpp,
model.cpp; examples/SharedMemory/plugins/tinyRendererPlugin/TinyRendererVisualShapeConverter.cpp),
so that both renderers give the same image of the same scene up to rounding at triangle edges:
  - colour c = floor(texel * rgba) per channel (the texel is white without a texture; texel
    (floor(u W), floor(v H)) counted from the image's bottom row, nearest, u and v wrapped);
  - pixel = min(floor(ambient c + (diffuse max(0, n . l) + specular s) c), 255), l the unit light
    direction (world), n the interpolated, normalized world normal, s = max(r_z, 0)^2 with r the
    reflection of l about n (world z: TinyRenderer's own convention); no shadows (shadow=0);
  - back faces culled (counter-clockwise seen from the camera is the front), a fragment as near
    as the one drawn replaces it (draw order: body ids, then links), white background;
  - primitives tessellated as TinyRenderer does: a box as its six faces; a cylinder, capsule or
    sphere as the convex hull of its support points in 42 directions (an icosahedron's 12 vertices
    and 30 edge midpoints: Bullet's btShapeHull), the cylinder's 32-gon rims (and a capsule's
    poles) pushed out by a 1 mm margin along each direction (a sphere's by its radius), with
    vertex normals pointing from the shape's centre (TinyRendererVisualShapeConverter).
Raster: TinyRenderer samples pixel (i, j) at integer raster coordinates, OpenGL at pixel centres
(i + 1/2, j + 1/2), so the projection from camera/model.py is followed by a shift of one pixel's
half in x and y (normalized device coordinates +1/W, +1/H): both renderers then put a point
where K projects it (camera/model.py, tests/test_gl_renderer.py).

This module reads the world and plans each frame (world/rasterizer.py's FramePlan: which shapes,
their matrices and colours); a Rasterizer draws it, in the loop's process, or a render process
of its own does ([camera] render_process = "own", world/render_process.py): the same GL commands
in the same order, the same images.
"""
import functools
import itertools
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surgisim.errors import ScenarioError
from surgisim.quiet import quiet_c_output
from surgisim.world.rasterizer import FramePlan, Geometry, GLUnavailable, Rasterizer, egl_context

with quiet_c_output():
    import pybullet as pb

# Bullet's margin around a convex hull shape (TinyRendererVisualShapeConverter: setMargin(0.001)), m.
HULL_MARGIN = 0.001
CYLINDER_STEPS = 32

_RESOLVED: dict = {}


#: Environment variable that makes "auto" resolve to "gl" or "tiny" (a whole test suite or sweep
#: rerun with one renderer; a machine whose GL misbehaves).
RENDERER_VARIABLE = "SURGISIM_RENDERER"


def resolve(renderer: str) -> str:
    """"gl" or "tiny" for a [camera] renderer; "auto" is resolved once per process: as
    $SURGISIM_RENDERER says if it is set, else gl when an EGL context can be made, tiny otherwise,
    said in one line on stderr (once per process). A scenario that names gl or tiny gets it whatever the variable says."""
    if renderer != "auto":
        return renderer
    forced = os.environ.get(RENDERER_VARIABLE, "")
    if forced:
        if forced not in ("gl", "tiny"):
            raise ScenarioError(f"{RENDERER_VARIABLE}: expected gl or tiny (or unset), got {forced!r}")
        if forced not in _RESOLVED:
            _RESOLVED[forced] = forced
            print(f"surgisim: renderer {forced} ({RENDERER_VARIABLE}={forced})", file=sys.stderr)
        return forced
    if "auto" not in _RESOLVED:
        try:
            context = egl_context()
            _RESOLVED["auto"] = "gl"
            print(f"surgisim: renderer gl ({context.info['GL_RENDERER']}, OpenGL {context.info['GL_VERSION']})",
                  file=sys.stderr)
        except GLUnavailable as exc:
            _RESOLVED["auto"] = "tiny"
            print(f"surgisim: renderer tiny (no EGL context: {exc})", file=sys.stderr)
    return _RESOLVED["auto"]


# --- geometry (vertices in the shape's own frame, metres) -------------------------------------------
def read_obj(path: Path, scale) -> Geometry:
    """A Wavefront OBJ's faces (v, v/vt, v//vn or v/vt/vn corners; polygons as fans), scaled per
    axis. With vn, one vertex per distinct corner; without, each triangle's corners get its face
    normal; without vt, uv = (0.5, 0.5) (as PyBullet's OBJ loader does)."""
    v, vt, vn, corners = [], [], [], []
    for line in Path(path).read_text().splitlines():
        tag, _, rest = line.partition(" ")
        if tag in ("v", "vn"):
            (v if tag == "v" else vn).append([float(x) for x in rest.split()[:3]])
        elif tag == "vt":
            vt.append([float(x) for x in rest.split()[:2]])
        elif tag == "f":
            face = [tuple(int(p) - 1 if p else -1 for p in (token.split("/") + ["", ""])[:3]) for token in rest.split()]
            corners += [c for k in range(1, len(face) - 1) for c in (face[0], face[k], face[k + 1])]
    corners = np.array(corners)
    has_uv, has_normals = bool(vt) and (corners[:, 1] >= 0).all(), bool(vn) and (corners[:, 2] >= 0).all()
    if has_normals:
        corners, triangles = np.unique(corners, axis=0, return_inverse=True)
        normals = np.array(vn)[corners[:, 2]]
    else:
        p = np.array(v)[corners[:, 0]].reshape(-1, 3, 3)
        normals = np.repeat(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), 3, axis=0)
        triangles = np.arange(len(corners))
    uv = np.array(vt)[corners[:, 1]] if has_uv else np.full((len(corners), 2), 0.5)
    positions = np.array(v)[corners[:, 0]] * np.asarray(scale, dtype=float)
    return Geometry(positions, _unit(normals), uv, np.asarray(triangles).reshape(-1, 3))


@functools.lru_cache(maxsize=32)
def _read_obj_once(file: str, scale: tuple, mtime_ns: int) -> Geometry:
    """read_obj, once per process for a file as it is (the arrays made read-only: scenes share them)."""
    geometry = read_obj(Path(file), scale)
    for array in (geometry.positions, geometry.normals, geometry.uv, geometry.triangles):
        array.flags.writeable = False
    return geometry


def box(half_extents) -> Geometry:
    """A box's six faces, four vertices each with the face's normal."""
    h = np.asarray(half_extents, dtype=float)
    positions, normals, triangles = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            b, c = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
            if sign < 0:
                b, c = c, b                              # keep b x c = n: counter-clockwise outside
            base = len(positions)
            for sb, sc in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append(h * (n + sb * b + sc * c))
                normals.append(n)
            triangles += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return Geometry(np.array(positions), np.array(normals), np.full((24, 2), 0.5), np.array(triangles))


def hull_directions() -> np.ndarray:
    """Bullet's 42 sample directions (btShapeHull): the 12 vertices of an icosahedron with poles on
    z (rings at z = +-1/sqrt(5), the upper at azimuths 72 k degrees, the lower at 36 + 72 k) and
    the normalized midpoints of its 30 edges."""
    z, r = 1 / math.sqrt(5), 2 / math.sqrt(5)
    ring = [(r * math.cos(math.radians(a)), r * math.sin(math.radians(a))) for a in range(0, 360, 72)]
    lower = [(r * math.cos(math.radians(a)), r * math.sin(math.radians(a))) for a in range(36, 360, 72)]
    vertices = np.array([[0, 0, -1.0], *[[x, y, -z] for x, y in lower], *[[x, y, z] for x, y in ring], [0, 0, 1.0]])
    edges = [(i, j) for i in range(12) for j in range(i + 1, 12) if vertices[i] @ vertices[j] > 0.4]
    midpoints = np.array([vertices[i] + vertices[j] for i, j in edges])
    return np.vstack([vertices, _unit(midpoints)])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Triangles (counter-clockwise seen from outside) of the convex hull of a few points: every
    triple with all points on its inner side (coplanar points give overlapping triangles)."""
    i, j, k = np.array(list(itertools.combinations(range(len(points)), 3))).T
    normals = np.cross(points[j] - points[i], points[k] - points[i])
    length = np.linalg.norm(normals, axis=1)
    keep = length > 1e-15
    i, j, k, normals = i[keep], j[keep], k[keep], normals[keep] / length[keep, None]
    side = np.einsum("tc,tpc->tp", normals, points[None, :, :] - points[i][:, None, :])
    eps = 1e-12
    outward = (side <= eps).all(axis=1)
    inward = (side >= -eps).all(axis=1)
    return np.vstack([np.column_stack([i, j, k])[outward], np.column_stack([i, k, j])[inward & ~outward]])


def support_hull(points: np.ndarray, margin: float) -> Geometry:
    """TinyRenderer's mesh of a convex shape: the hull of its support points in the 42 directions
    d (the first of the points farthest along d, pushed out by margin along d), vertex normals
    from the centre (btShapeHull; TinyRendererVisualShapeConverter)."""
    d = hull_directions()
    support = points[np.argmax(d @ points.T, axis=1)] + margin * d
    support = np.unique(support, axis=0)
    return Geometry(support, _unit(support), np.full((len(support), 2), 0.5), convex_hull(support))


def cylinder(length: float, radius: float, capsule: bool = False) -> Geometry:
    """A cylinder along z (a capsule: with its poles), as TinyRenderer tessellates it."""
    theta = 2 * np.pi * np.arange(CYLINDER_STEPS) / CYLINDER_STEPS
    rim = np.column_stack([radius * np.sin(theta), radius * np.cos(theta)])
    points = np.stack([np.column_stack([rim, np.full(CYLINDER_STEPS, z)]) for z in (length / 2, -length / 2)], axis=1)
    points = points.reshape(-1, 3)                    # top and bottom vertex of each step, as Bullet orders them
    if capsule:
        points = np.vstack([points, [[0, 0, length / 2 + radius], [0, 0, -length / 2 - radius]]])
    return support_hull(points, HULL_MARGIN)


def sphere(radius: float) -> Geometry:
    """A sphere as TinyRenderer tessellates it: the hull of 42 points on it."""
    return support_hull(np.zeros((1, 3)), radius)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 0, v / np.where(norm > 0, norm, 1.0), [1.0, 0.0, 0.0])


def _pose(position, quaternion) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = np.array(pb.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    M[:3, 3] = position
    return M


def bounding_sphere(positions: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere holding every vertex: the centre of their bounding box (homogeneous, the shape's
    frame) and the largest distance to it (m)."""
    centre = (positions.min(axis=0) + positions.max(axis=0)) / 2
    return np.append(centre, 1.0), float(np.linalg.norm(positions - centre, axis=1).max())


_PLANE_ROWS = [0, 0, 1, 1, 2, 2]
_PLANE_SIGNS = np.array([[1.0], [-1.0], [1.0], [-1.0], [1.0], [-1.0]])


def frustum_planes(PV: np.ndarray) -> np.ndarray:
    """The six planes (6, 4) bounding what a projection x view matrix PV keeps (-w <= x, y, z <= w
    in clip space), in world coordinates, each scaled so that plane . (X, 1) is X's signed
    distance (m), positive inside."""
    planes = PV[3] + _PLANE_SIGNS * PV[_PLANE_ROWS]
    return planes / np.sqrt((planes[:, :3] ** 2).sum(axis=1))[:, None]


# A shape is left out of a frame where its bounding sphere lies more than this beyond a frustum
# plane (m): room for the rounding of the test here (doubles) against the GPU's clipping (floats).
CULL_MARGIN = 1e-6


@dataclass
class _Draw:
    """One visual shape: its body and index among the body's visual shapes, the row of its link's
    pose in the frame's pose array, its local frame (link -> shape) and its bounding sphere (centre
    homogeneous, shape frame; radius m). The k-th draw is the rasterizer's k-th shape."""

    body: int
    shape_index: int
    slot: int
    local: np.ndarray
    centre: np.ndarray
    radius: float


@dataclass
class _Body:
    """A body with visual shapes: whether its base has some, its links that have some, the base's
    link frame from its inertial frame (None: the same), and its first row in the frame's pose
    array (the base's if it has shapes, then its links' in this order)."""

    body: int
    base: bool
    links: list
    base_from_inertial: np.ndarray | None
    base_slot: int


class GLRenderer:
    """Draws one PyBullet client's bodies: each frame planned here, drawn by a rasterizer
    (rasterizer.Rasterizer in this process, or render_process.RenderProcess).

    textures: {body: texture file} of the textured meshes (PyBullet does not return texture file
    names); meshes: {body: Geometry} of the meshes made from vertices (no file either).

    A frame reads each drawn body's base pose and its drawn links' states (one call each), and
    its visual shapes' colours only where one of its shapes is in view; a shape whose bounding
    sphere lies outside the view frustum (a marker hidden 10 m away, the endoscope's own links
    behind its camera) is left out, which leaves the image as it is (GL clips it whole).
    """

    def __init__(self, client, textures: dict, meshes: dict, rasterizer=None):
        self.client, self.textures, self.meshes = client, textures, meshes
        self.rasterizer = Rasterizer() if rasterizer is None else rasterizer
        # PyBullet's functions bound to this client (BulletClient looks each call up anew).
        cid = client._client
        self._num_bodies = functools.partial(pb.getNumBodies, physicsClientId=cid)
        self._base_pose = functools.partial(pb.getBasePositionAndOrientation, physicsClientId=cid)
        self._link_states = functools.partial(pb.getLinkStates, computeForwardKinematics=True, physicsClientId=cid)
        self._shape_data = functools.partial(pb.getVisualShapeData, physicsClientId=cid)
        self.draws: list[_Draw] = []
        self.bodies: list[_Body] = []
        self.seen_bodies = 0               # bodies of the client looked at so far
        self.poses = np.zeros((0, 4, 4))  # a frame's world pose of each drawn link frame (rows: slots)
        self.locals = self.centres = self.reach = self.slots = None   # the draws', stacked
        self.shifted_projections: dict = {}   # (width, height, projection): shift @ projection

    def release(self) -> None:
        """Free the GPU objects of this scene (the frame in flight read first: a frame queued for
        delivery keeps its image); a renderer released draws nothing more."""
        self.rasterizer.release()

    # --- what the client holds --------------------------------------------------------------------
    def _sync_bodies(self) -> None:
        """Upload the bodies created since the last frame (geometry once per visual shape)."""
        c = self.client
        count = self._num_bodies()
        if count == self.seen_bodies:
            return
        slots, uploads = len(self.poses), []
        for i in range(self.seen_bodies, count):
            body = c.getBodyUniqueId(i)
            shapes = c.getVisualShapeData(body)
            if not shapes:
                continue
            inertial = c.getDynamicsInfo(body, -1)
            # the base's link frame from its inertial frame (what getBasePositionAndOrientation gives)
            base_from_inertial = np.linalg.inv(_pose(inertial[3], inertial[4]))
            links = sorted({shape[1] for shape in shapes})
            base = links[0] == -1
            entry = _Body(body, base, links[base:],
                          None if np.array_equal(base_from_inertial, np.eye(4)) else base_from_inertial, slots)
            slot = {link: slots + k for k, link in enumerate(links)}
            slots += len(links)
            for index, shape in enumerate(shapes):
                geometry = self._geometry(body, shape)
                texture = self.textures.get(body)
                uploads.append((geometry, None if texture is None else str(texture)))
                self.draws.append(_Draw(body, index, slot[shape[1]], _pose(shape[5], shape[6]),
                                        *bounding_sphere(geometry.positions)))
            self.bodies.append(entry)
        self.rasterizer.add_shapes(uploads)
        self.seen_bodies = count
        self.poses = np.zeros((slots, 4, 4))
        self.poses[:, 3, 3] = 1.0
        self.locals = np.array([d.local for d in self.draws]).reshape(-1, 4, 4)
        self.centres = np.array([d.centre for d in self.draws]).reshape(-1, 4, 1)
        self.reach = -(np.array([d.radius for d in self.draws]).reshape(-1, 1) + CULL_MARGIN)
        self.slots = np.array([d.slot for d in self.draws], dtype=int)

    def _geometry(self, body: int, shape) -> Geometry:
        kind, dims, file = shape[2], shape[3], shape[4].decode()
        if kind == pb.GEOM_MESH:
            if body in self.meshes:
                return self.meshes[body]
            if not file:
                raise ValueError(f"body {body}: a mesh made from vertices outside Scene.add_mesh, which GL cannot see")
            return _read_obj_once(file, tuple(dims), os.stat(file).st_mtime_ns)
        if kind == pb.GEOM_BOX:
            return box(np.asarray(dims) / 2)
        if kind in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE):
            return cylinder(dims[0], dims[1], capsule=kind == pb.GEOM_CAPSULE)
        if kind == pb.GEOM_SPHERE:
            return sphere(dims[0])
        raise ValueError(f"body {body}: visual geometry type {kind} is not drawn by the GL renderer")

    def _read_poses(self) -> np.ndarray:
        """self.poses filled: the world pose (4x4) of every drawn link frame, bases included, read
        with one call per base and one per body's links."""
        positions, rotations = [], []
        for entry in self.bodies:
            if entry.base:
                position, quaternion = self._base_pose(entry.body)
                positions.append(position)
                rotations.append(pb.getMatrixFromQuaternion(quaternion))
            if entry.links:
                for state in self._link_states(entry.body, entry.links):
                    positions.append(state[4])
                    rotations.append(pb.getMatrixFromQuaternion(state[5]))
        poses = self.poses
        poses[:, :3, :3] = np.reshape(rotations, (-1, 3, 3))
        poses[:, :3, 3] = positions
        for entry in self.bodies:
            if entry.base and entry.base_from_inertial is not None:
                poses[entry.base_slot] = poses[entry.base_slot] @ entry.base_from_inertial
        return poses

    # --- a frame ----------------------------------------------------------------------------------
    def _shifted_projection(self, projection: list, width: int, height: int) -> np.ndarray:
        """The projection (column-major, as getCameraImage takes it) followed by the shift of half
        a pixel to pixel centres (module docstring), made once per projection and frame size."""
        key = (width, height, tuple(projection))
        if key not in self.shifted_projections:
            shift = np.eye(4)
            shift[0, 3], shift[1, 3] = 1.0 / width, 1.0 / height
            self.shifted_projections[key] = shift @ np.asarray(projection, dtype=float).reshape(4, 4).T
        return self.shifted_projections[key]

    def render(self, view: list, projection: list, width: int, height: int,
               light_direction: np.ndarray, lighting) -> np.ndarray:
        """RGB image (height, width, 3) uint8: view and projection as getCameraImage takes them
        (column-major 4x4), light_direction (world) towards the light, lighting's coefficients."""
        return self.start(view, projection, width, height, light_direction, lighting)()

    def start(self, view: list, projection: list, width: int, height: int,
              light_direction: np.ndarray, lighting):
        """render's frame planned and handed to the rasterizer (drawn and flushed there); returns
        the function that reads its image back (rasterizer.Rasterizer.start)."""
        self._sync_bodies()
        PV = self._shifted_projection(projection, width, height) @ np.reshape(view, (4, 4)).T
        light = np.asarray(light_direction, dtype=float)
        shapes, mvp, rotation, rgba = [], np.zeros((0, 4, 4), "f4"), np.zeros((0, 3, 3), "f4"), []
        if self.draws:
            models = self._read_poses()[self.slots] @ self.locals               # world <- shape, per draw
            distances = (models @ self.centres)[:, :, 0] @ frustum_planes(PV).T
            in_view = np.flatnonzero((distances > self.reach).all(axis=1))
            colours = {}
            for i in in_view:
                draw = self.draws[i]
                if draw.body not in colours:
                    colours[draw.body] = self._shape_data(draw.body)
                draw_rgba = colours[draw.body][draw.shape_index][7]
                if draw_rgba[3] != 0:                            # TinyRenderer skips invisible shapes
                    shapes.append(int(i))
                    rgba.append(draw_rgba)
            models = models[shapes]
            mvp = np.ascontiguousarray((PV @ models).transpose(0, 2, 1), dtype="f4")
            rotation = np.ascontiguousarray(models[:, :3, :3].transpose(0, 2, 1), dtype="f4")
        return self.rasterizer.start(FramePlan(width, height, tuple(light / np.linalg.norm(light)),
                                               (lighting.ambient, lighting.diffuse, lighting.specular),
                                               tuple(shapes), mvp, rotation, tuple(rgba)))
