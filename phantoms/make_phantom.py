"""Generate the abdominal phantom: a liver-like organ mesh in a cavity, with tissue textures.

Run from the repository root: ``python phantoms/make_phantom.py``. Writes, next to this file,
``liver.obj`` + ``liver_texture.png`` (about 6k triangles), ``cavity.obj`` +
``cavity_texture.png``, and a small heart (``heart.obj`` + ``heart_texture.png``, about 1.2k
triangles: cheap enough for a 500 Hz camera). Deterministic (fixed seeds), so the committed
files can be regenerated.

Frames and units: phantom frame o, metres, z up. The organ's base lies on z = 0 and its top at
about z = 0.035; the cavity is a bowl around it whose floor is slightly below z = 0.
"""
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
RNG = np.random.default_rng(7)


def smooth_noise(shape, sigma, rng):
    """Zero-mean, unit-std smooth noise image of the given shape (float32)."""
    n = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma)
    return (n - n.mean()) / (n.std() + 1e-9)


def tissue_texture(size, base_bgr, vessel_bgr, n_vessels, rng):
    """Procedural tissue: mottled base colour, darker lobules and thin branching vessels."""
    img = np.zeros((size, size, 3), np.float32)
    img[:] = base_bgr
    mottling = 0.10 * smooth_noise((size, size), size / 40, rng) + 0.06 * smooth_noise((size, size), size / 150, rng)
    img *= (1.0 + mottling)[..., None]
    vessels = np.zeros((size, size), np.uint8)
    for _ in range(n_vessels):
        p = rng.uniform(0, size, 2)
        heading = rng.uniform(0, 2 * np.pi)
        pts = [p.copy()]
        for _ in range(int(rng.integers(15, 40))):
            heading += rng.normal(0, 0.35)
            p = p + 6.0 * np.array([np.cos(heading), np.sin(heading)])
            pts.append(p.copy())
        cv2.polylines(vessels, [np.int32(pts)], False, 255, int(rng.integers(1, 4)), cv2.LINE_AA)
    alpha = cv2.GaussianBlur(vessels.astype(np.float32) / 255.0, (0, 0), 1.0)[..., None] * 0.7
    img = img * (1 - alpha) + np.float32(vessel_bgr) * alpha
    return np.clip(img, 0, 255).astype(np.uint8)


def liver_surface(n_theta=50, n_phi=60):
    """Deformed half-flattened ellipsoid: rows of latitude theta in [0, pi], longitude phi."""
    a, b, c = 0.085, 0.060, 0.035
    bumps = [(rng_a, k1, k2, ph) for rng_a, k1, k2, ph in zip(
        RNG.uniform(0.01, 0.03, 6), RNG.integers(1, 4, 6), RNG.integers(1, 4, 6), RNG.uniform(0, 2 * np.pi, 6))]
    th = np.linspace(0.0, np.pi, n_theta + 1)
    ph = np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    r = np.ones_like(T)
    for amp, k1, k2, phase in bumps:
        r += amp * np.sin(k1 * T + phase) * np.cos(k2 * P + phase)
    # A liver-like asymmetry: thicker right lobe (x > 0), thin left lobe.
    x = a * r * np.sin(T) * np.cos(P)
    y = b * r * np.sin(T) * np.sin(P)
    z = c * r * np.cos(T) * (1.0 + 0.35 * np.sin(T) * np.cos(P))
    z = np.where(z < 0, 0.15 * z, z)  # flattened base resting on z = 0
    return np.stack([x, y, z - z.min()], axis=-1)


def heart_surface(n_theta=18, n_phi=36):
    """A heart's anterior wall as a dome: the upper half of an ellipsoid (5 x 4 x 3 cm semi-axes)
    with gentle bulges, its base on z = 0."""
    a, b, c = 0.05, 0.04, 0.03
    th = np.linspace(0.0, np.pi / 2, n_theta + 1)
    ph = np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    r = 1.0 + 0.04 * np.sin(2 * T) * np.cos(3 * P + 0.5)
    return np.stack([a * r * np.sin(T) * np.cos(P), b * r * np.sin(T) * np.sin(P), c * r * np.cos(T)], axis=-1)


def bowl_surface(n_theta=10, n_phi=24):
    """Cavity bowl (inner surface), open at the top: rim at z = 0.12, floor at z = -0.02."""
    a, b, c = 0.22, 0.18, 0.14
    th = np.linspace(np.pi / 2, np.pi, n_theta + 1)  # equator (rim) to the bottom
    ph = np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    x = a * np.sin(T) * np.cos(P)
    y = b * np.sin(T) * np.sin(P)
    z = c * np.cos(T)
    return np.stack([x, y, z + 0.12], axis=-1)


def grid_mesh(grid, close_first, close_last):
    """Triangles over a (rows, cols, 3) latitude/longitude grid, longitude wrapping around.

    A row that closes a pole (all its points at one place) becomes a single vertex with a fan of
    triangles, so the pole has no degenerate triangles or undefined normals.
    """
    rows, cols, _ = grid.shape
    first, last = (1 if close_first else 0), (rows - 1 if close_last else rows)
    verts = list(grid[first:last].reshape(-1, 3))
    idx = np.arange(len(verts)).reshape(last - first, cols)
    faces = []
    for i in range(last - first - 1):
        for j in range(cols):
            a, b = idx[i, j], idx[i, (j + 1) % cols]
            c, d = idx[i + 1, j], idx[i + 1, (j + 1) % cols]
            faces += [(a, c, b), (b, c, d)]
    for close, row, pole in ((close_first, 0, grid[0].mean(axis=0)), (close_last, -1, grid[-1].mean(axis=0))):
        if close:
            verts.append(pole)
            faces += [(len(verts) - 1, idx[row, (j + 1) % cols], idx[row, j]) for j in range(cols)]
    return np.array(verts), np.array(faces)


def vertex_normals(verts, faces):
    fn = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    vn = np.zeros_like(verts)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    return vn / (np.linalg.norm(vn, axis=1, keepdims=True) + 1e-12)


def orient_outward(verts, faces):
    """Flip faces so normals point away from the centroid (closed organ surface)."""
    centre = verts.mean(axis=0)
    fn = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    outward = np.einsum("ij,ij->i", fn, verts[faces].mean(axis=1) - centre) >= 0
    faces[~outward] = faces[~outward][:, ::-1]
    return faces


def write_obj(path, verts, faces, uv, texture_name):
    vn = vertex_normals(verts, faces)
    lines = [f"# generated by phantoms/make_phantom.py\nmtllib {path.stem}.mtl\nusemtl tissue"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in uv]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vn]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".mtl").write_text(f"newmtl tissue\nKd 1 1 1\nmap_Kd {texture_name}\n")


def planar_uv(verts, repeat):
    lo, hi = verts[:, :2].min(axis=0), verts[:, :2].max(axis=0)
    return repeat * (verts[:, :2] - lo) / (hi - lo)


def write_tissue(name, verts, faces, uv_repeat, texture):
    """name.obj with its faces, planar texture coordinates and name_texture.png (an image)."""
    write_obj(HERE / f"{name}.obj", verts, faces, planar_uv(verts, uv_repeat), f"{name}_texture.png")
    cv2.imwrite(str(HERE / f"{name}_texture.png"), texture)


def main():
    verts, faces = grid_mesh(liver_surface(), close_first=True, close_last=True)
    faces = orient_outward(verts, faces)
    write_tissue("liver", verts, faces, 1.0, tissue_texture(512, (50, 60, 150), (40, 30, 95), 40, RNG))

    bowl = bowl_surface()
    bverts, bfaces = grid_mesh(bowl, close_first=False, close_last=True)
    centre = np.array([0.0, 0.0, 0.3])  # above the bowl: normals must face it (inward)
    fn = np.cross(bverts[bfaces[:, 1]] - bverts[bfaces[:, 0]], bverts[bfaces[:, 2]] - bverts[bfaces[:, 0]])
    away = np.einsum("ij,ij->i", fn, centre - bverts[bfaces].mean(axis=1)) < 0
    bfaces[away] = bfaces[away][:, ::-1]
    write_tissue("cavity", bverts, bfaces, 3.0, tissue_texture(256, (80, 90, 140), (60, 60, 110), 15, RNG))
    rng_heart = np.random.default_rng(11)   # its own stream: the liver and cavity files stay as they were
    hverts, hfaces = grid_mesh(heart_surface(), close_first=True, close_last=False)
    hfaces = orient_outward(hverts, hfaces)
    write_tissue("heart", hverts, hfaces, 1.0, tissue_texture(256, (45, 45, 135), (90, 160, 200), 12, rng_heart))
    print(f"liver: {len(verts)} vertices, {len(faces)} triangles; cavity: {len(bfaces)} triangles; "
          f"heart: {len(hfaces)} triangles")


if __name__ == "__main__":
    main()
