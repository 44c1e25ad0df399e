"""The PyBullet world of one simulation: its own BulletClient, bodies, rendering and ray casts.

Each Scene owns a DIRECT-mode BulletClient, so several simulations live side by side in one
process. Bodies are posed kinematically (the robot's joints are reset from the simulated joint
state every physics step); nothing here integrates dynamics. World frame w: metres, z up.
A scene renders with PyBullet's TinyRenderer ("tiny") or with OpenGL ("gl", world/gl_renderer.py:
the same image, drawn by Mesa over EGL); "auto" is gl where this process can make an EGL context.
"""
import functools
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from surgisim.quiet import quiet_c_output
from surgisim.world import gl_renderer
from surgisim.world.render_process import RenderProcess

with quiet_c_output():
    import pybullet as pb
    from pybullet_utils.bullet_client import BulletClient


@dataclass(frozen=True)
class Lighting:
    """Scope-mounted light (both renderers): coefficients of TinyRenderer's Phong shading, in [0, 1]."""

    ambient: float = 0.55
    diffuse: float = 0.45
    specular: float = 0.0


def _quaternion(R: np.ndarray) -> list:
    """PyBullet quaternion (x, y, z, w) of a rotation matrix (Pinocchio's conversion is exact
    near 180 degrees, where sqrt(1 + trace) is not)."""
    return pin.Quaternion(R).coeffs().tolist()


class Scene:
    """One PyBullet world: load bodies, pose them, ray-cast, render."""

    RENDERERS = ("auto", "gl", "tiny")

    def __init__(self, renderer: str = "tiny", render_process: str = "loop"):
        """renderer: "tiny", "gl" or "auto" (resolved once per process, gl_renderer.resolve);
        "gl" where no EGL context can be made raises gl_renderer.GLUnavailable. render_process:
        where gl draws, "loop" (this process) or "own" (a process of its own beside it,
        world/render_process.py: the same images); tiny draws in this process."""
        if renderer not in self.RENDERERS:
            raise ValueError(f"renderer: expected one of {', '.join(self.RENDERERS)}, got {renderer!r}")
        self.renderer = gl_renderer.resolve(renderer)
        if self.renderer == "gl":
            gl_renderer.egl_context()          # no context: GLUnavailable before anything is made
        with quiet_c_output():
            self.client = BulletClient(connection_mode=pb.DIRECT)
        self._bind(self.client._client)
        # What the GL renderer cannot read back from PyBullet: the textures' files and the meshes
        # made from vertices, by body.
        self.textures: dict[int, Path] = {}
        self.meshes: dict[int, gl_renderer.Geometry] = {}
        self._gl = None
        if self.renderer == "gl":
            self._gl = gl_renderer.GLRenderer(self.client, self.textures, self.meshes,
                                              RenderProcess() if render_process == "own" else None)
            # moderngl frees nothing itself: a scene dropped unclosed frees its GL objects
            weakref.finalize(self, self._gl.release).atexit = False

    def _bind(self, cid: int) -> None:
        """The calls of every step bound to client cid: BulletClient looks each call up anew (a few
        microseconds a call, several times the call itself). -1 once closed: PyBullet then
        raises, as it does through the client, where the closed id would reach the next Scene's world."""
        self._reset_base = functools.partial(pb.resetBasePositionAndOrientation, physicsClientId=cid)
        self._reset_joints = functools.partial(pb.resetJointStatesMultiDof, physicsClientId=cid)
        self._link_states = functools.partial(pb.getLinkStates, computeForwardKinematics=True, physicsClientId=cid)
        self._ray_test = functools.partial(pb.rayTest, physicsClientId=cid)
        self._ray_test_batch = functools.partial(pb.rayTestBatch, physicsClientId=cid)

    def close(self) -> None:
        """Disconnect the world and free its GL objects (a render process of its own ended); a
        closed scene raises pybullet.error."""
        if self._gl is not None:
            self._gl.release()
            self._gl = None       # its calls are bound to the closed id too: renders go to the client
        self.client.disconnect()
        self._bind(-1)

    # --- bodies -----------------------------------------------------------------------------
    def load_robot(self, urdf: Path, wMt: np.ndarray) -> tuple[int, dict]:
        """Load a fixed-base URDF with its root at wMt; returns (body id, {link name: index}).

        Link index j is also the index of the joint that moves link j (URDF order).
        """
        try:
            with quiet_c_output():
                body = self.client.loadURDF(str(urdf), basePosition=wMt[:3, 3].tolist(),
                                            baseOrientation=_quaternion(wMt[:3, :3]), useFixedBase=True)
        except pb.error:
            raise ValueError(f"PyBullet could not load the URDF {urdf}") from None
        links = {self.client.getJointInfo(body, j)[12].decode(): j for j in range(self.client.getNumJoints(body))}
        return body, links

    def load_textured_mesh(self, obj: Path, texture: Path, wMo: np.ndarray, collide: bool) -> int:
        """A static textured mesh (an organ, a cavity wall); collide=True makes it ray-castable."""
        c = self.client
        with quiet_c_output():
            try:
                visual = c.createVisualShape(pb.GEOM_MESH, fileName=str(obj))
                collision = (c.createCollisionShape(pb.GEOM_MESH, fileName=str(obj),
                                                    flags=pb.GEOM_FORCE_CONCAVE_TRIMESH) if collide else -1)
            except pb.error:
                visual = -1
            if visual < 0 or (collide and collision < 0):
                raise ValueError(f"could not load mesh {obj}")
            body = c.createMultiBody(0.0, collision, visual, wMo[:3, 3].tolist(), _quaternion(wMo[:3, :3]))
            tex = c.loadTexture(str(texture))
            if tex < 0:
                raise ValueError(f"could not load texture {texture}")
            c.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1])
        self.textures[body] = Path(texture)
        return body

    def add_mesh(self, vertices: np.ndarray, indices: np.ndarray, normals: np.ndarray, rgba, position) -> int:
        """A visual-only body (no collision: ray casts pass through it) made of a triangle mesh:
        vertices and unit normals (n, 3) in the body's frame (m), triangles (m, 3) counter-clockwise
        seen from the side they face; its base at position (world, m)."""
        c = self.client
        vertices, normals = np.asarray(vertices, dtype=float), np.asarray(normals, dtype=float)
        indices = np.asarray(indices, dtype=int).reshape(-1, 3)
        visual = c.createVisualShape(pb.GEOM_MESH, vertices=vertices.tolist(), indices=indices.reshape(-1).tolist(),
                                     normals=normals.tolist(), rgbaColor=list(rgba))
        body = c.createMultiBody(0.0, -1, visual, list(position))
        self.meshes[body] = gl_renderer.Geometry(vertices, normals, np.full((len(vertices), 2), 0.5), indices)
        return body

    def add_marker(self, shape: str, size: tuple, rgba: tuple) -> int:
        """A visual-only body (no collision: ray casts pass through it). shape: 'disc', 'ball' or
        'box'.

        disc: size = (radius,), a flat 48-gon in the body's xy plane, seen from +z only (the
        renderer culls back faces); ball: size = (radius,), a sphere about the body's origin (24
        meridians, 12 parallels, normals radial); box: size = (length, width, thickness), metres.
        (PyBullet's own cylinder renders about 0.3 mm off its pose, its sphere as a 42-point hull.)
        """
        c = self.client
        if shape == "ball":
            lat = np.linspace(0.0, np.pi, 13)[:, None]
            lon = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)[None, :]
            radial = np.stack(np.broadcast_arrays(np.sin(lat) * np.cos(lon), np.sin(lat) * np.sin(lon), np.cos(lat)),
                              axis=-1).reshape(-1, 3)
            at = np.arange(13 * 24).reshape(13, 24)   # vertex of (parallel from the +z pole, meridian)
            a, b, c_, d = at[:-1], at[1:], np.roll(at[1:], -1, axis=1), np.roll(at[:-1], -1, axis=1)
            indices = np.stack([a, b, c_, a, c_, d], -1).reshape(-1)
            return self.add_mesh(size[0] * radial, indices, radial, rgba, [0, 0, -10])
        if shape == "disc":
            a = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
            rim = np.column_stack([size[0] * np.cos(a), size[0] * np.sin(a), np.zeros_like(a)])
            vertices = np.vstack([[0.0, 0.0, 0.0], rim])
            indices = [i for k in range(48) for i in (0, 1 + k, 1 + (k + 1) % 48)]
            return self.add_mesh(vertices, indices, np.tile([0.0, 0.0, 1.0], (len(vertices), 1)), rgba, [0, 0, -10])
        visual = c.createVisualShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in size], rgbaColor=rgba)
        return c.createMultiBody(0.0, -1, visual, [0, 0, -10])

    def set_pose(self, body: int, wMb: np.ndarray) -> None:
        """Place a body's base frame at wMb (world, metres)."""
        self._reset_base(body, wMb[:3, 3].tolist(), _quaternion(wMb[:3, :3]))

    def set_joints(self, body: int, q: np.ndarray) -> None:
        """Reset the first len(q) joints (URDF order; rad or m), their rates to zero, without
        dynamics (one call: the links' poses are updated once)."""
        self._reset_joints(body, list(range(len(q))), [[qj] for qj in np.asarray(q, dtype=float).tolist()])

    def link_frame(self, body: int, link: int) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of a link's inertial frame.

        Our URDFs put every link's inertial origin at the link frame, so this is the link frame.
        (PyBullet's own "URDF link frame" output is computed in single precision: ~4e-9 m off.)
        """
        return self.link_frames(body, [link])[0]

    def link_frames(self, body: int, links: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
        """link_frame of several links of a body, in one call."""
        return [(np.array(state[0]), np.array(pb.getMatrixFromQuaternion(state[1])).reshape(3, 3))
                for state in self._link_states(body, links)]

    # --- sensing ----------------------------------------------------------------------------
    def ray_cast(self, a: np.ndarray, b: np.ndarray):
        """First hit on the segment a -> b: (point, normal) in the world, or None."""
        hit = self._ray_test(a.tolist(), b.tolist())[0]
        if hit[0] < 0:
            return None
        return np.array(hit[3]), np.array(hit[4])

    def ray_cast_batch(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits on segments a[i] -> b[i], in one call: points and normals (n, 3) in the
        world, nan rows where nothing is hit (each row as ray_cast would find it)."""
        hits = self._ray_test_batch(a.tolist(), b.tolist())
        out = np.array([h[3] + h[4] if h[0] >= 0 else (np.nan,) * 6 for h in hits]).reshape(len(hits), 6)
        return out[:, :3], out[:, 3:]

    def render(self, view: list, projection: list, width: int, height: int,
               light_direction: np.ndarray, lighting: Lighting) -> np.ndarray:
        """RGB image (height, width, 3) uint8 with the scene's renderer: view and projection
        column-major (camera/model.py), light_direction (world) towards the light."""
        return self.start_render(view, projection, width, height, light_direction, lighting)()

    def start_render(self, view: list, projection: list, width: int, height: int,
                     light_direction: np.ndarray, lighting: Lighting):
        """render's image as a function that returns it: gl has drawn it, or its render process is
        drawing it (gl_renderer.GLRenderer.start), and reads it back at the call; tiny has drawn
        and read it already."""
        if self._gl is not None:
            return self._gl.start(view, projection, width, height, light_direction, lighting)
        img = self.client.getCameraImage(
            width, height, viewMatrix=view, projectionMatrix=projection,
            renderer=pb.ER_TINY_RENDERER, flags=pb.ER_NO_SEGMENTATION_MASK, shadow=0,
            lightDirection=light_direction.tolist(), lightAmbientCoeff=lighting.ambient,
            lightDiffuseCoeff=lighting.diffuse, lightSpecularCoeff=lighting.specular)
        image = np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
        return lambda: image
