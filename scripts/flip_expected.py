#!/usr/bin/env python3
"""Expected LDR-FLIP values for tests/tracer/flip.rs, computed with NVIDIA's reference implementation
(the `flip-evaluator` package on PyPI, version 1.7).

It builds the same small image pairs as tests/tracer/flip.rs does (every value is a multiple of 1/2048,
so Python and Rust hold identical numbers), runs the reference on each pair the way it runs on
LDR files (each channel clamped to [0, 1] and sRGB-encoded, then `evaluate(..., "LDR")`, which
decodes back to linear), and writes into tests/data/flip/:
  - NAME.f32: the error map, little-endian float32, row-major, top row first;
  - means.txt: one line per pair, `NAME PPD MEAN`, PPD the pixels per degree the reference used.
It also runs each pair once more as linear input (`inputsRGB=False`, no sRGB round trip) and
prints how far that map is from the first, and the largest error of each map.

Not run by CI (it needs the reference). Setup and run from the repository root:
    python3 -m venv target/flip-venv
    target/flip-venv/bin/pip install flip-evaluator==1.7 numpy
    target/flip-venv/bin/python scripts/flip_expected.py
"""

from pathlib import Path

import flip_evaluator as flip
import numpy as np

W, H = 48, 40
OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "flip"

MASK = 0xFFFFFFFF


def hash32(x, y, seed):
    """The integer hash of tests/tracer/flip.rs (wrapping u32 arithmetic)."""
    h = (x * 374761393 + y * 668265263 + seed * 2246822519) & MASK
    h = ((h ^ (h >> 13)) * 1274126177) & MASK
    return h ^ (h >> 16)


def noise(x, y, seed):
    """A value in [-127.5, 127.5] / 1024, exact in float32."""
    return ((hash32(x, y, seed) & 255) - 127.5) / 1024.0


def image(f):
    return np.array([[f(x, y) for x in range(W)] for y in range(H)], dtype=np.float32)


def gradient(x, y):
    return (x / 64.0, y / 64.0, (x + y) / 128.0)


def noisy(x, y):
    g = gradient(x, y)
    return tuple(g[c] + noise(x, y, c + 1) for c in range(3))


def edge_at(k):
    dark, light = (0.0625, 0.0625, 0.25), (0.875, 0.75, 0.5)
    return lambda x, y: dark if x < k else light


def patch(colour):
    return lambda x, y: colour if 16 <= x < 32 and 12 <= y < 28 else gradient(x, y)


def bright(x, y):
    return tuple(4.0 * v for v in gradient(x, y))


def bright_noisy(x, y):
    return tuple(4.0 * v for v in noisy(x, y))


# (name, test, reference, pixels per degree or None for the reference's default).
PAIRS = [
    ("noise", noisy, gradient, None),
    ("edge", edge_at(22), edge_at(20), None),
    ("colour", patch((0.25, 0.375, 0.125)), patch((0.5, 0.25, 0.125)), None),
    ("bright", bright_noisy, bright, None),
    ("identical", noisy, noisy, None),
    ("noise_ppd30", noisy, gradient, 30.0),
]


def srgb_encode(linear):
    """Clamp to [0, 1], then the sRGB transfer function, in float64."""
    c = np.clip(linear.astype(np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055).astype(np.float32)


def evaluate(reference, test, ppd, srgb):
    params = {} if ppd is None else {"ppd": ppd}
    error, mean, used = flip.evaluate(reference, test, "LDR", inputsRGB=srgb, applyMagma=False, parameters=params)
    return error[:, :, 0].astype(np.float32), float(mean), float(used["ppd"])


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    lines = []
    for name, test_f, ref_f, ppd in PAIRS:
        test, ref = image(test_f), image(ref_f)
        error, mean, used_ppd = evaluate(srgb_encode(ref), srgb_encode(test), ppd, True)
        linear, linear_mean, _ = evaluate(np.clip(ref, 0, 1), np.clip(test, 0, 1), ppd, False)
        error.astype("<f4").tofile(OUT / f"{name}.f32")
        lines.append(f"{name} {used_ppd!r} {mean!r}")
        print(
            f"{name:12} ppd {used_ppd:.6f}  mean {mean:.8f}  max {error.max():.6f}  "
            f"linear input: mean {linear_mean:.8f}, largest pixel difference {np.abs(linear - error).max():.2e}"
        )
    (OUT / "means.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
