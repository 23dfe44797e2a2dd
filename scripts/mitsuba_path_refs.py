#!/usr/bin/env python3
"""Mitsuba 3 reference images for Glint's `path` integrator, and the scenes they show.

Each scene below is described once, in Python, and written out for both renderers: a Glint
TOML file (with its OBJ meshes and environment map, paths relative to the TOML) and a Mitsuba
scene dictionary of the same geometry, materials, lights and camera. Mitsuba renders it with
its `path` integrator (unidirectional path tracing, next-event estimation, MIS) into
`tests/path_refs/`:
    <scene>.toml, meshes (*.obj) and maps (*.exr) it names, shared ones written once;
    <scene>_ref.exr             high-spp reference (--ref-spp, default per scene);
    <scene>_mitsuba_<N>spp.exr  independent renders at N = 16, 64, 256 spp (other seeds),
                                the noise level a Glint render of N spp is compared with;
    manifest.json               spp, seeds, variant, render seconds, and the relMSE of each
                                independent render against the reference.
relMSE = mean over pixels and RGB of (a - b)^2 / (b^2 + 0.01), b the reference.
Images are 64x64 float32 RGB EXR, box-filtered pixels, linear radiance.

Mapping, Glint -> Mitsuba:
- camera: `perspective`, fov_axis y, look_at; film `hdrfilm` rgb with a `box` filter.
- max_depth (bounces after the primary hit) -> Mitsuba max_depth + 2 (Mitsuba counts path
  segments, the one to the emitter included: 1 = emitters seen directly).
- rr_depth r (the ray to bounce r, the r-th surface after the primary hit, and every later
  one survive Russian roulette with probability q) -> Mitsuba rr_depth r: after its vertex
  `depth` (primary hit = 1) Mitsuba plays roulette when depth >= rr_depth, deciding whether
  the path goes on to vertex depth + 1 = bounce depth. q = min(max_rgb(throughput) eta^2,
  0.95), eta the product of relative IORs crossed. Roulette leaves the expectation alone, so
  it only matters for the noise of the independent renders.
- lambert -> `diffuse`; metal (albedo 1, so Schlick's F = 1) -> `roughconductor` ggx,
  alpha = roughness^2, material `none` (F = 1); plastic -> `roughplastic` ggx, alpha =
  roughness^2, nonlinear false (roughness 0 -> `plastic`); transparency 1 -> `dielectric`.
  All IORs explicit, ext_ior 1 (Mitsuba's default is air, 1.000277). Mitsuba's non-dielectric
  BSDFs reflect on their front side only, Glint's on both: each is wrapped in `twosided`.
- emission (front side only) -> an `area` emitter on the shape; a mesh's front is the side
  its counter-clockwise winding faces (Mitsuba: cross(p1 - p0, p2 - p0), face_normals on),
  a sphere's the outside. A quad light (`[[lights]]`) -> `rectangle` with to_world columns
  edge_u / 2, edge_v / 2, unit normal, centre (so it faces edge_u x edge_v), an area emitter
  of radiance I color / |edge_u x edge_v| and a black BSDF: it blocks rays and is hit by BSDF
  samples, as the glass caustic needs.
- [environment] color -> `constant`; map -> `envmap` with scale = intensity and to_world =
  rotation of rotate_deg about +y (a world direction d reads the map at R_y(-rotate_deg) d).
  Mitsuba reads the map bilinearly with texel i at u = (i + 0.5) / width (wrapping) and row
  j at v = j / (height - 1) (rows at the poles). The map is sampled at texel centres, u =
  (i + 0.5) / width, v = (j + 0.5) / height; a renderer reading it that way sees the sky
  shifted by up to half a row (0.7 degrees) from what Mitsuba sees: on envmap_sun that is a
  relMSE of 4e-5 (the 64-spp noise is ~6e-3) and a 0.6% darker mean.

Setup and run (CPU only; llvm_ad_rgb, the faster variant, needs libllvm; scalar_rgb does not):
    python3 -m venv target/mitsuba-venv
    target/mitsuba-venv/bin/pip install mitsuba==3.9.1 drjit==1.5.0 numpy
    apt-get install -y libllvm19     # optional, for llvm_ad_rgb
    target/mitsuba-venv/bin/python scripts/mitsuba_path_refs.py [--scene NAME] [--ref-spp N]
        [--variant llvm_ad_rgb|scalar_rgb] [--out tests/path_refs]
    target/mitsuba-venv/bin/python scripts/mitsuba_path_refs.py --timing [--scene NAME]
--timing renders each scene at 256 spp with llvm_ad_rgb (once to compile, then timed with
another seed), compares it with the committed reference and writes
target/bench/mitsuba_path_times.json; it writes nothing under tests/.
"""

import argparse
import json
import math
import os
import sys
import time

import mitsuba as mi
import numpy as np

W = H = 64
TEST_SPP = 64
INDEPENDENT_SPP = (16, 64, 256)
# Seeds: independent render of N spp uses seed N; reference chunk k uses REF_SEED + k.
REF_SEED = 1000
# Reference passes are split so that one llvm wavefront stays near 4M lanes (~1 GB).
CHUNK_SPP = 1024
TIMING_SPP, TIMING_WARMUP_SEED, TIMING_SEED = 256, 7, 8

# ---------------------------------------------------------------------------------------------
# Geometry: triangle lists in world space (no object transforms, so both renderers read the
# same numbers). A quad is given like a Glint quad light: centre and full edges, front side
# toward edge_u x edge_v.


def quad(center, edge_u, edge_v):
    c, u, v = (np.asarray(x, float) for x in (center, edge_u, edge_v))
    p = [c - u / 2 - v / 2, c + u / 2 - v / 2, c + u / 2 + v / 2, c - u / 2 + v / 2]
    return [(p[0], p[1], p[2]), (p[0], p[2], p[3])]


def rot_y(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def box(center, size, yaw_deg=0.0):
    """A closed box, faces outward, turned yaw_deg about +y (right-handed)."""
    r, h = rot_y(yaw_deg), np.asarray(size, float) / 2
    tris = []
    for axis in range(3):
        for sign in (-1, 1):
            n = np.zeros(3)
            n[axis] = sign
            a, b = (axis + 1) % 3, (axis + 2) % 3
            eu, ev = np.zeros(3), np.zeros(3)
            eu[a], ev[b] = 2 * h[a], 2 * h[b]
            if sign < 0:
                eu, ev = ev, eu
            tris += quad(center + r @ (n * h), r @ eu, r @ ev)
    return tris


def l_block(corner, size, yaw_deg=0.0):
    """A box with its top +x quarter notched out (an L extruded along z), faces outward."""
    sx, sy, sz = size
    prof = [(0, 0), (sx, 0), (sx, sy / 2), (sx / 2, sy / 2), (sx / 2, sy), (0, sy)]
    r, o = rot_y(yaw_deg), np.asarray(corner, float)
    front = [o + r @ np.array([x, y, sz]) for x, y in prof]
    back = [o + r @ np.array([x, y, 0.0]) for x, y in prof]
    tris = []
    # Caps: a fan from the reflex corner (index 3) stays inside the L.
    for i, j in ((4, 5), (5, 0), (0, 1), (1, 2)):
        tris.append((front[3], front[i], front[j]))
        tris.append((back[3], back[j], back[i]))
    for i in range(6):
        j = (i + 1) % 6
        tris += [(back[i], back[j], front[j]), (back[i], front[j], front[i])]
    return tris


def icosphere(center, radius, subdivisions):
    t = (1 + 5 ** 0.5) / 2
    verts = [np.array(v, float) for v in [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                                          (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
             (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    tris = [tuple(verts[i] / np.linalg.norm(verts[i]) for i in f) for f in faces]
    for _ in range(subdivisions):
        nxt = []
        for a, b, c in tris:
            ab, bc, ca = (x / np.linalg.norm(x) for x in (a + b, b + c, c + a))
            nxt += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        tris = nxt
    # Wind every face counter-clockwise seen from outside.
    tris = [(a, b, c) if np.dot(np.cross(b - a, c - a), a + b + c) > 0 else (a, c, b) for a, b, c in tris]
    return [tuple(np.asarray(center) + radius * p for p in tri) for tri in tris]


def obj_text(tris, comment):
    lines = [f"# {comment}"]
    for tri in tris:
        lines += ["v " + " ".join(f"{x:.6f}" for x in p) for p in tri]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(tris))]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# The environment map of `envmap_sun`: a blue-to-white sky, a darker ground and a small bright
# sun, all smooth at the map's texel scale.

SKY_W, SKY_H = 256, 128
SUN_ELEVATION_DEG, SUN_AZIMUTH_DEG = 35.0, 150.0  # map frame: azimuth atan2(x, -z)
SUN_RADIANCE, SUN_CORE_DEG, SUN_EDGE_DEG = 200.0, 3.0, 6.0


def sky_radiance(d):
    """Radiance of map-frame unit directions d (..., 3): zenith blue to horizon white, brighter
    toward the sun's azimuth (so that rotate_deg turns the whole sky, not only the sun), a
    darker ground below the horizon, and the sun: a disc of SUN_CORE_DEG fading to 0 at
    SUN_EDGE_DEG."""
    y = d[..., 1:2]
    el, az = math.radians(SUN_ELEVATION_DEG), math.radians(SUN_AZIMUTH_DEG)
    sun = np.array([math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az)])
    zenith, horizon = np.array([0.15, 0.35, 0.9]), np.array([1.0, 1.0, 1.0])
    sky = horizon + (zenith - horizon) * np.clip(y, 0, 1)
    sky = sky * (1 + 0.4 * np.cos(np.arctan2(d[..., 0:1], -d[..., 2:3]) - az))
    t = np.clip(-y / 0.3, 0, 1)
    sky = sky * (1 - 0.6 * t * t * (3 - 2 * t))
    ang = np.degrees(np.arccos(np.clip(d @ sun, -1, 1)))[..., None]
    s = np.clip((SUN_EDGE_DEG - ang) / (SUN_EDGE_DEG - SUN_CORE_DEG), 0, 1)
    return sky + SUN_RADIANCE * np.array([1.0, 0.95, 0.85]) * s * s * (3 - 2 * s)


def sky_map():
    """The map sampled at texel centres: u = (i + 0.5) / W, v = (j + 0.5) / H, row 0 up."""
    u = (np.arange(SKY_W) + 0.5) / SKY_W
    v = (np.arange(SKY_H) + 0.5) / SKY_H
    phi, theta = np.meshgrid(2 * math.pi * u, math.pi * v)
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], axis=-1)
    return sky_radiance(d).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Scenes. Objects: ("sphere", centre, radius, material) or ("mesh", obj file, material).
# Lights: ("quad", centre, edge_u, edge_v, intensity, color).

FLOOR = quad((0, 0, 0), (0, 0, 8), (8, 0, 0))  # 8 x 8 at y = 0, facing +y


def lambert(name, albedo, emission=None):
    return dict(name=name, kind="lambert", albedo=albedo, emission=emission)


def quad_light_toward(center, target, size):
    """Edges of a square light at `center` facing `target`."""
    n = np.asarray(target, float) - center
    n /= np.linalg.norm(n)
    u = np.cross(n, (0, 1, 0))
    u /= np.linalg.norm(u)
    v = np.cross(n, u)  # u x v = n
    return list(np.round(size * u, 6)), list(np.round(size * v, 6))


CAUSTIC_LIGHT = (-1.47, 2.22, -1.97)
CAUSTIC_EDGES = quad_light_toward(np.array(CAUSTIC_LIGHT), (0, 0.5, 0), 0.8)

MESHES = {
    "floor.obj": (FLOOR, "8 x 8 floor at y = 0, facing +y"),
    "cornell_white.obj": (
        quad((0, 0, 0), (0, 0, 2), (2, 0, 0)) + quad((0, 2, 0), (2, 0, 0), (0, 0, 2))
        + quad((0, 1, -1), (2, 0, 0), (0, 2, 0)),
        "Cornell box floor, ceiling and back wall, facing inward"),
    "cornell_red.obj": (quad((-1, 1, 0), (0, 2, 0), (0, 0, 2)), "left wall x = -1, facing +x"),
    "cornell_green.obj": (quad((1, 1, 0), (0, 0, 2), (0, 2, 0)), "right wall x = 1, facing -x"),
    "cornell_lamp.obj": (quad((0, 1.98, 0), (0.5, 0, 0), (0, 0, 0.5)), "lamp under the ceiling, facing -y"),
    "cornell_block.obj": (box((0.38, 0.55, -0.3), (0.5, 1.1, 0.5), 20.0), "tall block"),
    "notched_block_ball.obj": (
        l_block((-1.25, 0, -0.55), (1.0, 1.0, 0.6), 25.0) + icosphere((0.65, 0.45, 0.1), 0.45, 2),
        "notched block and a flat icosphere (subdivision 2)"),
}

SCENES = {
    "cornell_emissive": dict(
        camera=dict(position=[0, 1, 3.6], look_at=[0, 1, 0], vfov_deg=40),
        max_depth=8, rr_depth=5, ref_spp=16384,
        materials=[lambert("white", [0.75, 0.75, 0.75]), lambert("red", [0.65, 0.08, 0.06]),
                   lambert("green", [0.12, 0.5, 0.1]), lambert("lamp", [0, 0, 0], emission=[16, 13, 9])],
        objects=[("mesh", "cornell_white.obj", "white"), ("mesh", "cornell_red.obj", "red"),
                 ("mesh", "cornell_green.obj", "green"), ("mesh", "cornell_lamp.obj", "lamp"),
                 ("mesh", "cornell_block.obj", "white"), ("sphere", [-0.4, 0.3, 0.3], 0.3, "white")],
    ),
    "rough_metal_plastic": dict(
        camera=dict(position=[0, 1.7, 4.6], look_at=[0, 0.4, 0], vfov_deg=42),
        max_depth=6, rr_depth=5, ref_spp=16384,
        materials=[lambert("floor", [0.5, 0.5, 0.5]),
                   dict(name="metal", kind="metal", albedo=[1, 1, 1], roughness=0.35),
                   dict(name="rough_plastic", kind="plastic", albedo=[0.7, 0.15, 0.1], roughness=0.25, ior=1.5),
                   dict(name="smooth_plastic", kind="plastic", albedo=[0.1, 0.3, 0.7], roughness=0.0, ior=1.5),
                   lambert("lamp", [0, 0, 0], emission=[60, 60, 60])],
        objects=[("mesh", "floor.obj", "floor"), ("sphere", [-1.15, 0.5, 0], 0.5, "metal"),
                 ("sphere", [0, 0.5, 0], 0.5, "rough_plastic"), ("sphere", [1.15, 0.5, 0], 0.5, "smooth_plastic"),
                 ("sphere", [-1.5, 2.6, 1.5], 0.25, "lamp")],
        environment=dict(color=[0.25, 0.3, 0.4]),
    ),
    "sky_only_mesh": dict(
        camera=dict(position=[0, 1.6, 3.8], look_at=[-0.1, 0.4, 0], vfov_deg=34),
        max_depth=6, rr_depth=5, ref_spp=16384,
        materials=[lambert("floor", [0.6, 0.6, 0.6]), lambert("clay", [0.8, 0.55, 0.35])],
        objects=[("mesh", "floor.obj", "floor"), ("mesh", "notched_block_ball.obj", "clay")],
        environment=dict(color=[0.6, 0.7, 0.9]),
    ),
    "envmap_sun": dict(
        camera=dict(position=[0, 1.5, 3.8], look_at=[0, 0.4, 0], vfov_deg=40),
        max_depth=6, rr_depth=5, ref_spp=16384,
        materials=[lambert("floor", [0.6, 0.6, 0.6]), lambert("grey", [0.7, 0.7, 0.7]),
                   dict(name="plastic", kind="plastic", albedo=[0.8, 0.3, 0.1], roughness=0.2, ior=1.5)],
        objects=[("mesh", "floor.obj", "floor"), ("sphere", [-0.6, 0.5, 0], 0.5, "grey"),
                 ("sphere", [0.6, 0.5, 0], 0.5, "plastic")],
        environment=dict(map="sky_sun.exr", intensity=0.5, rotate_deg=30.0),
    ),
    "glass_caustic": dict(
        camera=dict(position=[0.6, 2.0, 3.2], look_at=[0.2, 0.3, 0.2], vfov_deg=35),
        max_depth=10, rr_depth=5, ref_spp=65536,
        materials=[lambert("floor", [0.8, 0.8, 0.8]),
                   dict(name="glass", kind="lambert", albedo=[0, 0, 0], transparency=1.0, ior=1.5)],
        objects=[("mesh", "floor.obj", "floor"), ("sphere", [0, 0.5, 0], 0.5, "glass")],
        lights=[("quad", list(CAUSTIC_LIGHT), CAUSTIC_EDGES[0], CAUSTIC_EDGES[1], 30.0, [1, 1, 1])],
    ),
}

# ---------------------------------------------------------------------------------------------
# Glint TOML


INTEGER_KEYS = {"width", "height", "spp", "seed", "max_depth", "rr_depth"}


def toml_value(key, v):
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"
    return str(int(v)) if key in INTEGER_KEYS else repr(float(v))


def table(header, fields):
    return ["", header] + [f"{k} = {toml_value(k, v)}" for k, v in fields.items() if v is not None]


def glint_toml(name, s):
    out = [f"# {name}: reference scene for the path integrator, written by scripts/mitsuba_path_refs.py."]
    out += table("[camera]", dict(s["camera"], up=[0, 1, 0]))
    out += table("[render]", dict(width=W, height=H, spp=TEST_SPP, seed=0, integrator="path",
                                  max_depth=s["max_depth"], rr_depth=s["rr_depth"]))
    if "environment" in s:
        out += table("[environment]", s["environment"])
    for m in s["materials"]:
        out += table("[[materials]]", m)
    for kind, center, eu, ev, intensity, color in s.get("lights", []):
        out += table("[[lights]]", dict(kind=kind, position=center, edge_u=eu, edge_v=ev,
                                        intensity=intensity, color=color))
    for o in s["objects"]:
        if o[0] == "sphere":
            out += table("[[objects]]", dict(kind="sphere", center=o[1], radius=o[2], material=o[3]))
        else:
            out += table("[[objects]]", dict(kind="mesh", path=o[1], material=o[2], shading="flat"))
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------------
# Mitsuba scene


def rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def mitsuba_bsdf(m):
    if m.get("transparency", 0.0) == 1.0:
        return {"type": "dielectric", "int_ior": m["ior"], "ext_ior": 1.0}
    kind, r = m["kind"], m.get("roughness", 0.0)
    if kind == "lambert":
        inner = {"type": "diffuse", "reflectance": rgb(m["albedo"])}
    elif kind == "metal":
        # Glint's Schlick F with F0 = albedo is exactly 1 only for a white metal; `none` is Mitsuba's F = 1.
        assert list(m["albedo"]) == [1, 1, 1], "only white metal maps exactly onto Mitsuba"
        inner = {"type": "roughconductor", "distribution": "ggx", "alpha": r * r, "material": "none"} if r > 0 \
            else {"type": "conductor", "material": "none"}
    elif kind == "plastic":
        inner = {"type": "plastic" if r == 0 else "roughplastic", "int_ior": m["ior"], "ext_ior": 1.0,
                 "diffuse_reflectance": rgb(m["albedo"]), "nonlinear": False}
        if r > 0:
            inner.update(distribution="ggx", alpha=r * r)
    else:
        raise ValueError(f"material kind {kind}")
    return {"type": "twosided", "bsdf": inner}


def with_material(shape, m):
    shape["bsdf"] = mitsuba_bsdf(m)
    if m.get("emission") is not None:
        shape["emitter"] = {"type": "area", "radiance": rgb(m["emission"])}
    return shape


def mitsuba_scene(s, out_dir, spp):
    c = s["camera"]
    d = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": s["max_depth"] + 2, "rr_depth": s["rr_depth"],
                       "hide_emitters": False},
        "sensor": {
            "type": "perspective", "fov_axis": "y", "fov": c["vfov_deg"],
            "to_world": mi.ScalarTransform4f().look_at(origin=c["position"], target=c["look_at"], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
    }
    mats = {m["name"]: m for m in s["materials"]}
    for i, o in enumerate(s["objects"]):
        if o[0] == "sphere":
            shape = {"type": "sphere", "center": o[1], "radius": o[2]}
        else:
            shape = {"type": "obj", "filename": os.path.join(out_dir, o[1]), "face_normals": True}
        d[f"object{i}"] = with_material(shape, mats[o[-1]])
    for i, (_, center, eu, ev, intensity, color) in enumerate(s.get("lights", [])):
        eu, ev = np.asarray(eu, float), np.asarray(ev, float)
        n = np.cross(eu, ev)
        area = float(np.linalg.norm(n))
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = eu / 2, ev / 2, n / area, center
        d[f"light{i}"] = {"type": "rectangle", "to_world": mi.ScalarTransform4f(m.tolist()),
                          "bsdf": {"type": "diffuse", "reflectance": rgb([0, 0, 0])},
                          "emitter": {"type": "area", "radiance": rgb(np.asarray(color) * intensity / area)}}
    env = s.get("environment")
    if env and "color" in env:
        d["environment"] = {"type": "constant", "radiance": rgb(env["color"])}
    elif env:
        d["environment"] = {"type": "envmap", "filename": os.path.join(out_dir, env["map"]),
                            "scale": env["intensity"],
                            "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], env["rotate_deg"])}
    return d


# ---------------------------------------------------------------------------------------------
# Rendering and files


def write_exr(path, img):
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(path)


def read_exr(path):
    return np.array(mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32))


def rel_mse(a, ref):
    return float(np.mean((a - ref) ** 2 / (ref ** 2 + 0.01)))


def render(scene, spp, seed):
    """One render (wall seconds included, JIT compile too on a first call)."""
    t0 = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)[..., :3]
    return img, time.perf_counter() - t0


def render_ref(scene, spp):
    """The mean of passes of at most CHUNK_SPP samples, pass k with seed REF_SEED + k."""
    acc, seconds, passes, done = np.zeros((H, W, 3)), 0.0, 0, 0
    while done < spp:
        n = min(CHUNK_SPP, spp - done)
        img, t = render(scene, n, REF_SEED + passes)
        acc += img * n
        seconds += t
        done += n
        passes += 1
    return acc / spp, seconds, dict(first_seed=REF_SEED, passes=passes, spp_per_pass=min(CHUNK_SPP, spp))


def write_inputs(name, s, out_dir):
    names = [o[1] for o in s["objects"] if o[0] == "mesh"]
    for n in names:
        tris, comment = MESHES[n]
        with open(os.path.join(out_dir, n), "w") as f:
            f.write(obj_text(tris, comment))
    env = s.get("environment", {})
    if "map" in env:
        write_exr(os.path.join(out_dir, env["map"]), sky_map())
    with open(os.path.join(out_dir, f"{name}.toml"), "w") as f:
        f.write(glint_toml(name, s))


def check_image(name, img):
    assert np.isfinite(img).all(), f"{name}: non-finite pixels"
    mean = img.reshape(-1, 3).mean(axis=0)
    print(f"  mean RGB {mean[0]:.4f} {mean[1]:.4f} {mean[2]:.4f}, max {img.max():.3f}")


def make_refs(name, s, out_dir, ref_spp, variant):
    write_inputs(name, s, out_dir)
    spp = ref_spp or s["ref_spp"]
    scene = mi.load_dict(mitsuba_scene(s, out_dir, spp))
    ref, ref_seconds, ref_passes = render_ref(scene, spp)
    print(f"{name}: reference {spp} spp in {ref_seconds:.1f} s")
    check_image(name, ref)
    write_exr(os.path.join(out_dir, f"{name}_ref.exr"), ref)
    entry = dict(scene=f"{name}.toml", variant=variant, width=W, height=H, glint_spp=TEST_SPP,
                 glint_max_depth=s["max_depth"], mitsuba_max_depth=s["max_depth"] + 2, rr_depth=s["rr_depth"],
                 reference=dict(file=f"{name}_ref.exr", spp=spp, seconds=round(ref_seconds, 2), **ref_passes),
                 independent=[])
    for n in INDEPENDENT_SPP:
        img, t = render(scene, n, n)
        check_image(name, img)
        fname = f"{name}_mitsuba_{n}spp.exr"
        write_exr(os.path.join(out_dir, fname), img)
        e = rel_mse(img.astype(np.float32), ref.astype(np.float32))
        print(f"  {n} spp: {t:.2f} s, relMSE vs reference {e:.5f}")
        entry["independent"].append(dict(file=fname, spp=n, seed=n, seconds=round(t, 3), rel_mse=e))
    return entry


def timing(names, ref_dir):
    rows = []
    for name in names:
        s = SCENES[name]
        scene = mi.load_dict(mitsuba_scene(s, ref_dir, TIMING_SPP))
        render(scene, TIMING_SPP, TIMING_WARMUP_SEED)
        img, t = render(scene, TIMING_SPP, TIMING_SEED)
        e = rel_mse(img.astype(np.float32), read_exr(os.path.join(ref_dir, f"{name}_ref.exr")))
        print(f"{name}: {TIMING_SPP} spp in {t:.3f} s, relMSE {e:.5f}")
        rows.append(dict(scene=name, spp=TIMING_SPP, seconds=t, rel_mse=e, seed=TIMING_SEED))
    os.makedirs(os.path.join("target", "bench"), exist_ok=True)
    path = os.path.join("target", "bench", "mitsuba_path_times.json")
    with open(path, "w") as f:
        json.dump(dict(variant="llvm_ad_rgb", threads=os.cpu_count(), renders=rows), f, indent=2)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=sorted(SCENES), action="append",
                    help="only this scene (repeatable); default all")
    ap.add_argument("--ref-spp", type=int, help="reference spp for every chosen scene (default per scene)")
    ap.add_argument("--variant", help="Mitsuba variant (default llvm_ad_rgb where it loads, else scalar_rgb)")
    ap.add_argument("--out", default=os.path.join("tests", "path_refs"))
    ap.add_argument("--timing", action="store_true", help="time 256-spp llvm_ad_rgb renders; write target/bench")
    args = ap.parse_args()
    names = args.scene or list(SCENES)

    if args.timing:
        mi.set_variant("llvm_ad_rgb")
        timing(names, args.out)
        return 0
    variant = args.variant
    if variant is None:
        try:
            mi.set_variant("llvm_ad_rgb")
            variant = "llvm_ad_rgb"
        except Exception as err:  # no libLLVM: the scalar variant needs nothing
            print(f"llvm_ad_rgb unavailable ({err}); using scalar_rgb")
            variant = "scalar_rgb"
    mi.set_variant(variant)

    os.makedirs(args.out, exist_ok=True)
    manifest_path = os.path.join(args.out, "manifest.json")
    manifest = {}
    if os.path.exists(manifest_path):
        with open(manifest_path) as f:
            manifest = json.load(f)
    for name in names:
        manifest.setdefault("scenes", {})[name] = make_refs(name, SCENES[name], args.out, args.ref_spp, variant)
    manifest["mitsuba"] = mi.__version__
    manifest["rel_mse"] = "mean over pixels and RGB of (a - ref)^2 / (ref^2 + 0.01)"
    manifest["scenes"] = dict(sorted(manifest["scenes"].items()))
    with open(manifest_path, "w") as f:
        json.dump(manifest, f, indent=2)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
