#!/usr/bin/env python3
"""Independent check of Glint's Whitted images against Mitsuba 3 (optional; not run by CI).

On diffuse-only scenes lit by point lights, Mitsuba's `direct` integrator computes what
Glint's Whitted tracer computes: albedo / pi * I * cos / d^2 with hard shadows, box-filtered
pixels. This script builds the same scenes for both renderers, renders them (Glint through
`glint render ... -o out.exr`, Mitsuba with the `scalar_rgb` variant) and prints per-scene
figures: mean absolute error relative to the mean pixel, and the fraction of pixels more than
5% (of the image mean) apart. It exits non-zero when a scene's mean error exceeds 1%.

Not run by the default CI. Setup and run:
    python3 -m venv target/mitsuba-venv && target/mitsuba-venv/bin/pip install mitsuba numpy
    cargo build --release --no-default-features
    target/mitsuba-venv/bin/python scripts/mitsuba_check.py [--glint target/release/glint]
"""

import argparse
import math
import os
import subprocess
import sys
import tempfile

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")

W, H, SPP = 160, 120, 256

# Each scene: camera, point lights (position, intensity W/sr), spheres (centre, radius,
# albedo), floor quads (half size, height, albedo).
SCENES = {
    "sphere_on_floor": dict(
        eye=(0.0, 2.0, 5.0), target=(0.0, 0.5, 0.0), vfov=40.0,
        lights=[((3.0, 5.0, 3.0), 60.0)],
        spheres=[((0.0, 1.0, 0.0), 1.0, (0.7, 0.5, 0.3))],
        floors=[(4.0, 0.0, (0.8, 0.8, 0.8))],
    ),
    "two_spheres_two_lights": dict(
        eye=(1.0, 3.0, 6.0), target=(0.0, 0.6, 0.0), vfov=45.0,
        lights=[((-3.0, 4.0, 2.0), 40.0), ((2.0, 3.0, -1.0), 25.0)],
        spheres=[((-0.8, 0.6, 0.0), 0.6, (0.2, 0.6, 0.8)), ((0.9, 0.4, 0.5), 0.4, (0.9, 0.9, 0.2))],
        floors=[(5.0, 0.0, (0.5, 0.5, 0.5))],
    ),
}

FLOOR_OBJ = """v -0.5 0 -0.5
v 0.5 0 -0.5
v 0.5 0 0.5
v -0.5 0 0.5
vn 0 1 0
f 1//1 4//1 3//1 2//1
"""


def glint_toml(s):
    out = [
        "[camera]",
        f"position = {list(s['eye'])}",
        f"look_at = {list(s['target'])}",
        f"vfov_deg = {s['vfov']}",
        "[render]",
        f"width = {W}\nheight = {H}\nspp = {SPP}\nmax_depth = 0",
    ]
    names = []
    for i, (_, _, a) in enumerate(s["spheres"]):
        names.append(("s", i, a))
    for i, (_, _, a) in enumerate(s["floors"]):
        names.append(("f", i, a))
    for kind, i, a in names:
        out += ["[[materials]]", f'name = "{kind}{i}"', f"albedo = {list(a)}"]
    for p, inten in s["lights"]:
        out += ["[[lights]]", 'kind = "point"', f"position = {list(p)}", f"intensity = {inten}"]
    for i, (c, r, _) in enumerate(s["spheres"]):
        out += ["[[objects]]", 'kind = "sphere"', f"center = {list(c)}", f"radius = {r}", f'material = "s{i}"']
    for i, (half, y, _) in enumerate(s["floors"]):
        out += ["[[objects]]", 'kind = "mesh"', 'path = "floor.obj"', f'material = "f{i}"',
                f"scale = [{2 * half}, 1.0, {2 * half}]", f"translate = [0.0, {y}, 0.0]"]
    return "\n".join(out) + "\n"


def mitsuba_scene(s, only_light):
    """The scene with one light only: Mitsuba's `direct` picks one emitter per sample at
    random, which would add noise that Glint (every light, every sample) does not have; the
    images of single lights are summed instead (radiance is linear in the lights)."""
    d = {
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": s["vfov"],
            "to_world": mi.ScalarTransform4f().look_at(origin=s["eye"], target=s["target"], up=(0, 1, 0)),
            "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": SPP},
        },
    }
    for i, (p, inten) in enumerate(s["lights"]):
        if i != only_light:
            continue
        d[f"light{i}"] = {"type": "point", "position": p, "intensity": {"type": "rgb", "value": [inten] * 3}}
    for i, (c, r, a) in enumerate(s["spheres"]):
        d[f"sphere{i}"] = {"type": "sphere", "center": c, "radius": r,
                           "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(a)}}}
    for i, (half, y, a) in enumerate(s["floors"]):
        # Mitsuba's rectangle spans [-1, 1]^2 in z = 0 facing +z: rotate it to face +y.
        to_world = mi.ScalarTransform4f().translate([0, y, 0]) @ mi.ScalarTransform4f().rotate([1, 0, 0], -90) \
            @ mi.ScalarTransform4f().scale([half, half, 1])
        d[f"floor{i}"] = {"type": "rectangle", "to_world": to_world,
                          "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(a)}}}
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--glint", default=os.path.join("target", "release", "glint"))
    args = ap.parse_args()
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "floor.obj"), "w") as f:
            f.write(FLOOR_OBJ)
        for name, s in SCENES.items():
            scene_path = os.path.join(tmp, f"{name}.toml")
            with open(scene_path, "w") as f:
                f.write(glint_toml(s))
            exr = os.path.join(tmp, f"{name}.exr")
            subprocess.run([args.glint, "render", scene_path, "-o", exr, "--quiet"], check=True)
            g = np.array(mi.Bitmap(exr).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32))[..., :3]
            m = sum(
                np.array(mi.render(mi.load_dict(mitsuba_scene(s, k)), spp=SPP))[..., :3] for k in range(len(s["lights"]))
            )
            mean = float(m.mean())
            err = np.abs(g - m).mean(axis=2)
            mae = float(err.mean()) / mean
            # Mirrored images would agree in mean but not per pixel: report both orientations.
            mae_flip = float(np.abs(g[:, ::-1] - m).mean()) / mean
            off = float((err > 0.05 * mean).mean())
            worst = max(worst, mae)
            print(f"{name}: mean |glint - mitsuba| = {mae:.4%} of the mean, pixels > 5% off: {off:.3%}, "
                  f"(mirrored: {mae_flip:.4%}), mean glint {float(g.mean()):.5f} mitsuba {mean:.5f}")
    print(f"worst mean error {worst:.4%}")
    return 0 if worst < 0.01 else 1


if __name__ == "__main__":
    sys.exit(main())
