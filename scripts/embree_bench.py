"""Embree 4's side of `cargo bench --bench embree`: builds and traces what the bench wrote.

Setup (once; the bench looks for this Python, or the one named by GLINT_EMBREE_PYTHON):

    python3 -m venv target/mitsuba-venv && target/mitsuba-venv/bin/pip install embreex numpy

Usage: embree_bench.py MESH_DIR, then commands on stdin, one JSON object a line, each
answered by one JSON line on stdout (the first line out says the scene is ready, with the
versions). The bench drives it so that Embree's and Glint's repetitions alternate, and a
busy spell on the machine slows both:

- {"op": "build", "threads": N}: seconds of one `rtcCommitScene` on a new scene sharing the
  buffers (no copy), through the C API by ctypes on the library embreex ships, on a device
  made with "threads=N" (embreex's own `EmbreeDevice` takes no configuration string);
- {"op": "trace", "rays": NAME, "query": Q, "threads": N}: seconds and hit count of one
  pass over the set through embreex's `EmbreeScene.run` (one `rtcIntersect1` /
  `rtcOccluded1` a ray, in a Cython loop that holds the GIL). N = 1 is one call over all the
  rays; N > 1 is N processes forked from this one (sharing the committed scene), each tracing
  every Nth block of 4096 rays, started together at a barrier, timed from the first start to
  the last finish;
- {"op": "results", "rays": NAME, "query": Q}: writes the per-ray results (one thread,
  untimed): `NAME.prim.i32` and `NAME.t.f32` (closest hit: primitive id or -1, distance or
  inf) or `NAME.occluded.u8`; answers the hit count and SHA-256 checksums of the files;
- {"op": "binding", "rays": NAME, "query": Q}: nanoseconds a ray that the binding and
  Embree's entry cost: as many rays, from outside the mesh's box, pointing away from it.

MESH_DIR holds what the bench wrote for one mesh (raw little-endian files):

- `manifest.json`: {"name", "triangles", "rays": [{"name", "query", "count", "file"}]},
  `query` being "closest" or "occluded" (two sets may share a file);
- `vertices.f32`: 3 * triangles vertices, x y z each (world space, Glint's triangle order);
- `indices.u32`: triangles * 3 vertex indices;
- each ray file: 8 f32 per ray, origin x y z, tnear, direction x y z, tfar.

embreex fixes tnear at 0 (the bench's rays all have tnear 0; checked here). Both scenes use
Embree's default flags and build quality (not RTC_SCENE_FLAG_ROBUST). Exits with status 3
when embreex or numpy is missing.
"""

import argparse
import ctypes
import glob
import hashlib
import json
import multiprocessing as mp
import os
import sys
import time

try:
    import numpy as np
    import embreex
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    from embreex.rtcore import EmbreeDevice
except ImportError as e:
    print(f"embree_bench.py: embreex or numpy is not installed for {sys.executable}: {e}", file=sys.stderr)
    sys.exit(3)

BLOCK = 4096

# Embree 4 enums (rtcore_common.h, rtcore_buffer.h, rtcore_geometry.h).
RTC_GEOMETRY_TYPE_TRIANGLE = 0
RTC_BUFFER_TYPE_INDEX = 0
RTC_BUFFER_TYPE_VERTEX = 1
RTC_FORMAT_UINT3 = 0x5003
RTC_FORMAT_FLOAT3 = 0x9003


def embree_lib():
    """The Embree 4 library embreex links (already loaded by the import above)."""
    libs = glob.glob(os.path.join(os.path.dirname(embreex.__file__) + ".libs", "libembree4*"))
    if not libs:
        raise SystemExit("embree_bench.py: embreex.libs/libembree4* not found")
    lib = ctypes.CDLL(libs[0])
    vp = ctypes.c_void_p
    for name, res, args in [
        ("rtcNewDevice", vp, [ctypes.c_char_p]),
        ("rtcReleaseDevice", None, [vp]),
        ("rtcGetDeviceError", ctypes.c_int, [vp]),
        ("rtcNewScene", vp, [vp]),
        ("rtcReleaseScene", None, [vp]),
        ("rtcCommitScene", None, [vp]),
        ("rtcNewGeometry", vp, [vp, ctypes.c_int]),
        ("rtcSetSharedGeometryBuffer", None, [vp, ctypes.c_int, ctypes.c_uint, ctypes.c_int, vp] + [ctypes.c_size_t] * 3),
        ("rtcCommitGeometry", None, [vp]),
        ("rtcAttachGeometry", ctypes.c_uint, [vp, vp]),
        ("rtcReleaseGeometry", None, [vp]),
    ]:
        f = getattr(lib, name)
        f.restype, f.argtypes = res, args
    return lib, libs[0]


def build_seconds(lib, vertices, indices, threads):
    """Seconds of rtcCommitScene on a device with `threads` threads."""
    device = lib.rtcNewDevice(f"threads={threads}".encode())
    if not device:
        raise SystemExit("rtcNewDevice failed")
    # Embree reads vertex buffers with 16-byte loads: one float of padding after the last.
    vbuf = np.zeros(vertices.size + 1, np.float32)
    vbuf[: vertices.size] = vertices.ravel()
    ibuf = np.ascontiguousarray(indices, np.uint32)
    scene = lib.rtcNewScene(device)
    geom = lib.rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE)
    lib.rtcSetSharedGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vbuf.ctypes.data, 0, 12, len(vertices)
    )
    lib.rtcSetSharedGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, ibuf.ctypes.data, 0, 12, len(ibuf)
    )
    lib.rtcCommitGeometry(geom)
    lib.rtcAttachGeometry(scene, geom)
    lib.rtcReleaseGeometry(geom)
    t = time.perf_counter()
    lib.rtcCommitScene(scene)
    secs = time.perf_counter() - t
    err = lib.rtcGetDeviceError(device)
    if err != 0:
        raise SystemExit(f"Embree error {err} building the scene")
    lib.rtcReleaseScene(scene)
    lib.rtcReleaseDevice(device)
    return secs


def embreex_query(query):
    return {"closest": "INTERSECT", "occluded": "OCCLUDED"}[query]


def trace_forked(scene, origins, dirs, tfar, query, threads):
    """Wall seconds of `threads` forked processes tracing interleaved blocks of rays, and the
    number of rays that hit (all processes' results together)."""
    ctx = mp.get_context("fork")
    barrier = ctx.Barrier(threads)
    stamps = ctx.Array("d", 2 * threads, lock=False)
    hits = ctx.Array("q", threads, lock=False)
    n = len(origins)
    blocks = [np.arange(s, min(s + BLOCK, n)) for s in range(0, n, BLOCK)]

    def child(k):
        mine = blocks[k::threads]
        idx = np.concatenate(mine) if mine else np.zeros(0, np.int64)
        o, d, f = (np.ascontiguousarray(a[idx]) for a in (origins, dirs, tfar))
        barrier.wait()
        t0 = time.perf_counter()
        ids = scene.run(o, d, dists=f, query=embreex_query(query))
        t1 = time.perf_counter()
        stamps[2 * k], stamps[2 * k + 1] = t0, t1
        hits[k] = int(np.count_nonzero(ids != -1))
        os._exit(0)

    procs = [ctx.Process(target=child, args=(k,)) for k in range(threads)]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
        if p.exitcode != 0:
            raise SystemExit(f"tracing process failed ({p.exitcode})")
    return max(stamps[1::2]) - min(stamps[0::2]), int(sum(hits))


def checksum(a):
    """SHA-256 of the array's little-endian bytes, hex (the per-ray files hold the same bytes)."""
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


class Mesh:
    """One mesh directory: the triangles, the ray sets, embreex's scene over them."""

    def __init__(self, d):
        self.dir = d
        with open(os.path.join(d, "manifest.json")) as f:
            self.manifest = json.load(f)
        self.vertices = np.fromfile(os.path.join(d, "vertices.f32"), "<f4").reshape(-1, 3)
        self.indices = np.fromfile(os.path.join(d, "indices.u32"), "<u4").reshape(-1, 3)
        assert len(self.indices) == self.manifest["triangles"], "triangle count"
        self.lib, self.lib_path = embree_lib()
        # The tracing scene: embreex's own (it copies the buffers), committed by its first
        # query. Default scene flags (not RTC_SCENE_FLAG_ROBUST), as the ctypes build.
        self.scene = rtcore_scene.EmbreeScene(robust=False)
        TriangleMesh(self.scene, self.vertices, self.indices.astype(np.int32))
        one = np.zeros((1, 3), np.float32)
        self.scene.run(one, one + np.float32(1.0))
        self.rays = {}
        for rs in self.manifest["rays"]:
            if rs["file"] in self.rays:
                continue
            raw = np.fromfile(os.path.join(d, rs["file"]), "<f4").reshape(-1, 8)
            assert len(raw) == rs["count"], rs["name"]
            if np.any(raw[:, 3] != 0.0):
                raise SystemExit(f"{rs['name']}: embreex traces from tnear 0 only")
            self.rays[rs["file"]] = tuple(np.ascontiguousarray(a) for a in (raw[:, 0:3], raw[:, 4:7], raw[:, 7]))

    def ray_set(self, name, query):
        for rs in self.manifest["rays"]:
            if rs["name"] == name and rs["query"] == query:
                return self.rays[rs["file"]]
        raise SystemExit(f"no ray set {name} {query}")

    def trace(self, name, query, threads):
        origins, dirs, tfar = self.ray_set(name, query)
        if threads == 1:
            f = tfar.copy()
            s = time.perf_counter()
            ids = self.scene.run(origins, dirs, dists=f, query=embreex_query(query))
            return time.perf_counter() - s, int(np.count_nonzero(ids != -1))
        return trace_forked(self.scene, origins, dirs, tfar, query, threads)

    def results(self, name, query):
        """Writes the per-ray results (single thread, untimed); returns hits and checksums."""
        origins, dirs, tfar = self.ray_set(name, query)
        base = os.path.join(self.dir, name)
        if query == "closest":
            r = self.scene.run(origins, dirs, dists=tfar.copy(), query="INTERSECT", output=1)
            prim = r["primID"].astype("<i4")
            t_hit = np.where(prim >= 0, r["tfar"], np.float32(np.inf)).astype("<f4")
            prim.tofile(base + ".prim.i32")
            t_hit.tofile(base + ".t.f32")
            return {"hits": int(np.count_nonzero(prim >= 0)), "checksum": {"prim": checksum(prim), "t": checksum(t_hit)}}
        occ = (self.scene.run(origins, dirs, dists=tfar.copy(), query="OCCLUDED") != -1).astype(np.uint8)
        occ.tofile(base + ".occluded.u8")
        return {"hits": int(occ.sum()), "checksum": {"occluded": checksum(occ)}}

    def binding(self, name, query):
        """Nanoseconds a ray of the binding and Embree's entry: as many rays as the set, from
        outside the mesh's box, pointing away from it."""
        n = len(self.ray_set(name, query)[0])
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        far = np.tile(hi + (hi - lo) + 1.0, (n, 1)).astype(np.float32)
        away = np.tile(np.float32([1.0, 1.0, 1.0]) / np.float32(np.sqrt(3.0)), (n, 1)).astype(np.float32)
        s = time.perf_counter()
        self.scene.run(far, away, dists=np.full(n, np.inf, np.float32), query=embreex_query(query))
        return (time.perf_counter() - s) / n * 1e9


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh_dir")
    args = ap.parse_args()
    mesh = Mesh(args.mesh_dir)

    def reply(v):
        sys.stdout.write(json.dumps(v) + "\n")
        sys.stdout.flush()

    reply(
        {
            "ready": True,
            "embree_version": repr(EmbreeDevice()),
            "library": os.path.basename(mesh.lib_path),
            "embreex_version": embreex.__version__,
        }
    )
    for line in sys.stdin:
        if not line.strip():
            continue
        c = json.loads(line)
        op = c["op"]
        if op == "build":
            reply({"seconds": build_seconds(mesh.lib, mesh.vertices, mesh.indices, c["threads"])})
        elif op == "trace":
            secs, hits = mesh.trace(c["rays"], c["query"], c["threads"])
            reply({"seconds": secs, "hits": hits})
        elif op == "results":
            reply(mesh.results(c["rays"], c["query"]))
        elif op == "binding":
            reply({"ns_per_ray": mesh.binding(c["rays"], c["query"])})
        else:
            raise SystemExit(f"unknown op {op}")


if __name__ == "__main__":
    main()
