"""The GL side of the GL renderer: a scene's shapes on the GPU of the process's one EGL context
(moderngl), and frames drawn from FramePlans into an offscreen framebuffer and read back.

world/gl_renderer.py reads the PyBullet world and plans each frame (which shapes, their
matrices and colours: plain data); a Rasterizer draws it, in the loop's process or in a render
process of its own (world/render_process.py). The shaders are PyBullet 3.2.7's TinyRenderer's
shading (gl_renderer's module docstring gives the conventions and their sources).

One EGL context per process (egl_context), made with LP_NUM_THREADS=0: Mesa's llvmpipe
rasterizes in the calling thread, tile by tile in a fixed order, and a scene renders
bit-identically run after run. Not in a rasterizer thread of its own: llvmpipe can free a frame's
fence while that thread still holds the fence's lock, which corrupts the heap (docs/reference.md,
"Renderers"). Mesa's disk shader cache is off (MESA_SHADER_CACHE_DISABLE): no writer thread of its
own, no state shared with other processes through ~/.cache; a shader compiled again costs
milliseconds once per process. A frame is started (Rasterizer.start: its draws issued and
flushed, which rasterizes them) and read back when it is needed (the function start returns); a
rasterizer reads its frame in flight back before it draws the next.
"""
import ctypes
import os
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Geometry:
    """An indexed triangle mesh: positions (n, 3) m, unit normals (n, 3), uv (n, 2), triangles (m, 3)
    counter-clockwise seen from outside."""

    positions: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    triangles: np.ndarray


_VERTEX_SHADER = """
#version 400
uniform mat4 mvp;          // shifted projection * view * model
uniform mat3 rotation;     // model -> world, for normals
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec3 normal;
out vec2 uv;
void main() {
    gl_Position = mvp * vec4(in_position, 1.0);
    normal = rotation * in_normal;
    uv = in_uv;
}
"""

# Compiled twice (SPECULAR 0 and 1): without a specular term (every scenario's Lighting) the shader
# skips computing it, and f is the same to the bit (ambient c + (diffuse + 0) c), about 7% less
# time per frame on llvmpipe.
_FRAGMENT_SHADER = """
uniform sampler2D tex;
uniform bool textured;
uniform ivec2 tex_size;
uniform vec4 rgba;
uniform vec3 light;        // unit, world
uniform vec3 coefficients; // ambient, diffuse, specular
in vec3 normal;
in vec2 uv;
out vec4 colour;
void main() {
    vec3 texel = vec3(255.0);
    if (textured) {
        ivec2 t = ivec2(fract(uv) * vec2(tex_size));
        texel = round(texelFetch(tex, ivec2(t.x, tex_size.y - 1 - t.y), 0).rgb * 255.0);
    }
    precise vec3 c = floor(texel * rgba.rgb);
    vec3 n = normalize(normal);
    precise float diffuse = max(0.0, dot(n, light));
#if SPECULAR
    vec3 r = normalize(n * (dot(n, light) * 2.0) - light);
    precise float specular = pow(max(r.z, 0.0), 2.0);
    precise vec3 f = coefficients.x * c + (coefficients.y * diffuse + coefficients.z * specular) * c;
#else
    precise vec3 f = coefficients.x * c + (coefficients.y * diffuse) * c;
#endif
    colour = vec4(min(floor(f), vec3(255.0)) / 255.0, 1.0);
}
"""


class GLUnavailable(RuntimeError):
    """No OpenGL context could be made in this process (moderngl missing, no EGL, no driver)."""


_CONTEXT: dict = {}     # "context": the process's moderngl.Context, or "error": why there is none


def egl_context():
    """The process's one standalone EGL context (moderngl), made at the first call with
    LP_NUM_THREADS=0 (llvmpipe rasterizes in the calling thread) and Mesa's disk shader cache off
    (module docstring); raises GLUnavailable with the reason."""
    if not _CONTEXT:
        os.environ["LP_NUM_THREADS"] = "0"
        os.environ["MESA_SHADER_CACHE_DISABLE"] = "true"   # module docstring
        try:
            import moderngl

            context = moderngl.create_standalone_context(backend="egl")
            programs = {specular: context.program(vertex_shader=_VERTEX_SHADER,
                                                  fragment_shader=f"#version 400\n#define SPECULAR {int(specular)}\n"
                                                                  + _FRAGMENT_SHADER)
                        for specular in (False, True)}
            for program in programs.values():
                program["tex"].value = 0                  # the texture unit every textured draw uses
            _CONTEXT.update(context=context, programs=programs, flush=_gl_flush(context))
        # moderngl and glcontext raise plain Exceptions (a missing libEGL, no display, no config):
        # any of them means no GL here, and its text says which.
        except Exception as exc:
            text = str(exc).strip()
            _CONTEXT["error"] = f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
    if "error" in _CONTEXT:
        raise GLUnavailable(_CONTEXT["error"])
    return _CONTEXT["context"]


def _gl_flush(context):
    """glFlush of the context (the draws issued so far rasterized, before the world moves on),
    loaded through glcontext's loader: moderngl has no flush of its own. A no-op where the loader
    is not there (moderngl other than 5.13's layout): the frame is then drawn when it is read."""
    loader = getattr(context.mglo, "_context", None)
    address = loader.load_opengl_function("glFlush") if hasattr(loader, "load_opengl_function") else 0
    return ctypes.CFUNCTYPE(None)(address) if address else (lambda: None)


@dataclass(frozen=True)
class FramePlan:
    """One frame's GL work: its size (px), the light (unit, world, towards the light) and the
    lighting's coefficients (ambient, diffuse, specular), and its draws in order: the index of
    each drawn shape (in the order they were added), its clip-from-shape matrix (projection, the
    half-pixel shift, view and model) and shape-to-world rotation (for normals), both float32
    and column-major ((k, 4, 4), (k, 3, 3)), and its colour (k RGBA tuples)."""

    width: int
    height: int
    light: tuple
    coefficients: tuple
    shapes: tuple
    mvp: np.ndarray
    rotation: np.ndarray
    rgba: tuple


class Rasterizer:
    """A scene's shapes on the GPU of the process's context, drawn frame by frame.

    add_shapes uploads geometry once per shape (with its texture file, if any); start draws a
    FramePlan and returns the function that reads its image back (RGB (height, width, 3) uint8,
    the same array at every call). Uniforms are set where they change from the draw before (all
    of them at a frame's first), so a frame depends on nothing drawn before it.
    """

    def __init__(self):
        self.context = egl_context()
        # {the lighting has a specular term: (program, {name: its uniform})}
        self.programs = {specular: (program, {name: program[name] for name in (
            "mvp", "rotation", "rgba", "textured", "tex_size", "light", "coefficients")})
            for specular, program in _CONTEXT["programs"].items()}
        self.shapes: list = []             # (vertex arrays by specular, buffers, texture or None)
        self.framebuffers: dict = {}       # (width, height): (framebuffer, its RGBA read-back buffer)
        self.textures: dict = {}           # file: moderngl.Texture
        self._in_flight = None             # the started frame's read, until it is read

    def add_shapes(self, shapes: list) -> None:
        """Upload each (Geometry, texture file or None) of shapes, indexed after those before."""
        ctx = self.context
        for g, texture in shapes:
            data = np.hstack([g.positions, g.normals, g.uv]).astype("f4")
            vbo = ctx.buffer(data.tobytes())
            ibo = ctx.buffer(g.triangles.astype("i4").tobytes())
            vaos = {specular: ctx.vertex_array(program, [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")], ibo)
                    for specular, (program, _) in self.programs.items()}
            self.shapes.append((vaos, (vbo, ibo), None if texture is None else self._texture(texture)))

    def _texture(self, path: str):
        if path not in self.textures:
            rgb = cv2.cvtColor(cv2.imread(path), cv2.COLOR_BGR2RGB)
            texture = self.context.texture((rgb.shape[1], rgb.shape[0]), 3, np.ascontiguousarray(rgb).tobytes(),
                                           alignment=1)
            texture.filter = (self.context.NEAREST, self.context.NEAREST)
            self.textures[path] = texture
        return self.textures[path]

    def _framebuffer(self, width: int, height: int):
        if (width, height) not in self.framebuffers:
            ctx = self.context
            fbo = ctx.framebuffer(ctx.renderbuffer((width, height), 4), ctx.depth_renderbuffer((width, height)))
            self.framebuffers[width, height] = fbo, np.empty((height, width, 4), dtype=np.uint8)
        return self.framebuffers[width, height]

    def start(self, plan: FramePlan):
        """Issue and flush plan's draws (llvmpipe rasterizes them then); returns the function
        that reads the image back. The frame before, if not read yet, is read first."""
        if self._in_flight is not None:
            self._in_flight()
        ctx = self.context
        width, height = plan.width, plan.height
        fbo, readback = self._framebuffer(width, height)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.depth_func = "<="
        ctx.front_face = "ccw"
        fbo.clear(1.0, 1.0, 1.0, 1.0, depth=1.0)
        specular = plan.coefficients[2] != 0
        u = self.programs[specular][1]
        u["light"].value = plan.light
        u["coefficients"].value = plan.coefficients
        rgba = texture = textured = None
        for k, index in enumerate(plan.shapes):
            vaos, _, shape_texture = self.shapes[index]
            u["mvp"].write(plan.mvp[k])
            u["rotation"].write(plan.rotation[k])
            if plan.rgba[k] != rgba:
                u["rgba"].value = rgba = plan.rgba[k]
            if (shape_texture is not None) is not textured:
                textured = shape_texture is not None
                u["textured"].value = textured
            if shape_texture is not None and shape_texture is not texture:
                texture = shape_texture
                texture.use(0)
                u["tex_size"].value = texture.size
            vaos[specular].render()                              # triangles
        _CONTEXT["flush"]()
        image = []

        def read() -> np.ndarray:
            # RGBA as the framebuffer holds it, a copy (RGB makes Mesa convert: 106 us against 12
            # at 160x120), then rows top first and RGB by OpenCV, into a new array (a numpy copy of
            # the RGB channels: 8x slower).
            if not image:
                fbo.read_into(readback, (0, 0, width, height), components=4, alignment=1)
                image.append(cv2.cvtColor(readback[::-1], cv2.COLOR_RGBA2RGB))
                self._in_flight = None
            return image[0]

        self._in_flight = read
        return read

    def release(self) -> None:
        """Free this scene's GPU objects (the context stays for the process), the frame in flight
        read first (a frame queued for delivery keeps its image)."""
        if self._in_flight is not None:
            self._in_flight()
        for vaos, buffers, _ in self.shapes:
            for obj in (*vaos.values(), *buffers):
                obj.release()
        for texture in self.textures.values():
            texture.release()
        for fbo, _ in self.framebuffers.values():
            for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                attachment.release()
            fbo.release()
        self.shapes, self.framebuffers, self.textures = [], {}, {}
        self._in_flight = None
