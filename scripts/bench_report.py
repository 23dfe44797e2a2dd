#!/usr/bin/env python3
"""Writes the figures of docs/performance.md from the benchmarks' output in target/bench/.

Each table of current figures in docs/performance.md sits between two markers,
`<!-- bench:NAME -->` and `<!-- /bench:NAME -->`; this script replaces what is between them
with a table made from the file the benchmark writes (`cargo bench --bench embree` writes
target/bench/embree.json, and so on; see the table at the top of docs/performance.md). A
table whose file is missing is left as it is, and the script says so. The prose around the
tables (the design, what each figure means) is written by hand.

    python3 scripts/bench_report.py            # rewrite docs/performance.md in place
    python3 scripts/bench_report.py --check    # exit 1 if a table is not what the files give

Standard library only.
"""

import csv
import json
import math
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.join(ROOT, "target", "bench")
DOC = os.path.join(ROOT, "docs", "performance.md")


def load(name):
    path = os.path.join(BENCH, name)
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f) if name.endswith(".json") else list(csv.DictReader(f))


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def f(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def ratio(x):
    return "-" if x is None else f"{x:.2f}x"


def embree_rays(d):
    rows = []
    for r in d["rays"]:
        e = r.get("embree") or {}
        goal = r.get("goal_ratio")
        met = "-" if r.get("ratio") is None or goal is None else ("met" if r["ratio"] >= goal else "short")
        rows.append([r["mesh"], f'{r["rays"]} ({r["query"]})', r["threads"], f(r["glint"]["mrays_s"]),
                     f(e.get("mrays_s")), ratio(r.get("ratio")), f(e.get("mrays_s_less_binding")),
                     ratio(r.get("ratio_to_embree_less_binding")), f"{goal:.1f}x" if goal else "-", met])
    return table(["mesh", "rays (query)", "threads", "Glint Mrays/s", "Embree Mrays/s", "ratio",
                  "Embree less binding", "ratio to that", "goal", ""], rows)


def embree_builds(d):
    rows = []
    for b in d["builds"]:
        e = b.get("embree_build_ms")
        speed = None if e is None else e / b["glint_build_ms"]
        rows.append([b["mesh"], b["triangles"], b["threads"], f(b["glint_build_ms"], 1), f(e, 1),
                     ratio(speed), f(b["glint_bytes_per_triangle"], 0)])
    return table(["mesh", "triangles", "threads", "Glint build ms", "Embree build ms",
                  "Glint's speed (Embree ms / Glint ms)", "Glint bytes/triangle"], rows)


def obvhs(d):
    rows = []
    for r in d:
        g, o = r["glint"], r["obvhs"]
        rows.append([r["scene"], r["triangles"], r["threads"], f"{f(g['build_ms'], 1)} / {f(o['build_ms'], 1)}",
                     f"{f(g['primary_mrays_s'])} / {f(o['primary_mrays_s'])}",
                     f"{f(g['shadow_mrays_s'])} / {f(o['shadow_mrays_s'])}",
                     ratio(g["primary_mrays_s"] / o["primary_mrays_s"]),
                     ratio(g["shadow_mrays_s"] / o["shadow_mrays_s"]),
                     f"{g['bytes_per_triangle']:.0f} / {o['bytes_per_triangle']:.0f}"])
    return table(["scene", "triangles", "threads", "build ms (Glint / obvhs)", "primary Mrays/s",
                  "shadow Mrays/s", "primary ratio", "shadow ratio", "bytes/triangle"], rows)


def instancing(d):
    fl, inst = d["flat"], d["instanced"]
    same = fl["hits"] == inst["hits"]
    rows = [
        ["build after a transform edit", f'{d["flat_build_ms"]:.0f} ms (everything)',
         f'{d["transform_edit_build_ms"]:.3f} ms (top level)'],
        ["primary / shadow Mrays/s", f'{fl["primary_mrays_s"]:.2f} / {fl["shadow_mrays_s"]:.2f}',
         f'{inst["primary_mrays_s"]:.2f} / {inst["shadow_mrays_s"]:.2f}'],
        ["memory (triangles + BVH)", f'{fl["memory_bytes"] / 1e6:.0f} MB', f'{inst["memory_bytes"] / 1e6:.1f} MB'],
        ["hits", "-", "identical" if same else "DIFFER"],
    ]
    return table(["", f'flat (one {d["triangles"]:,}-triangle mesh)', "16 instances"], rows)


TARGETS = {"camera": (16, 300), "material": (None, 60), "light_color": (None, 60), "path_camera": (16, 500)}
LABELS = {"camera": "camera move (default scene)", "material": "material albedo (teapot)",
          "light_color": "light colour and intensity", "light_move": "light move",
          "path_camera": "camera move, path mode (cornell_emissive)"}


def interactive(d):
    rows = []
    for r in d:
        coarse, full = TARGETS.get(r["edit"], (None, None))
        worker = r.get("worker_full_res_ms")
        verdict = []
        if coarse is not None:
            verdict.append(f"{coarse} ms: {'met' if r['first_coarse_ms'] <= coarse else 'over'}")
        if full is not None:
            verdict.append(f"{full} ms: {'met' if r['full_res_ms'] <= full else 'over'}")
        no_cache = r.get("no_reshade_full_res_ms")
        rows.append([LABELS.get(r["edit"], r["edit"]), f(r["first_coarse_ms"], 1),
                     f(r["full_res_ms"], 0) + ("" if worker is None else f" (worker {worker:.0f})"),
                     "-" if no_cache is None else f"{no_cache:.0f}", " / ".join(verdict) or "-"])
    size = f'{d[0]["width"]}x{d[0]["height"]}, {d[0]["threads"]} threads' if d else ""
    return table(["edit", "first coarse image ms", f"full resolution, 1 spp, ms ({size})",
                  "without re-shading ms", "target"], rows)


def path_vs_mitsuba(d):
    rows = [[r["scene"], f(r["mitsuba_seconds"], 3), f"{r['mitsuba_rel_mse']:.2e}",
             f"{r['glint_seconds']:.3f} ({r['glint_spp']:.0f})", ratio(r["speedup"]),
             f"{r['glint_adaptive_seconds']:.3f} ({r['glint_adaptive_spp']:.0f}; {r['adaptive_threshold']:.3f})",
             ratio(r["adaptive_speedup"])] for r in d["rows"]]
    rows.append(["geometric mean", "", "", "", f"**{ratio(d['geometric_mean_speedup'])}**", "",
                 f"**{ratio(d['geometric_mean_adaptive_speedup'])}**"])
    src = d["rows"][0]["mitsuba_source"] if d["rows"] else ""
    return table(["scene", f"Mitsuba 256 spp: s ({src})", "its relMSE", "Glint uniform: s to that error (spp)",
                  "faster by", "Glint adaptive: s (mean spp; threshold)", "faster by"], rows)


def convergence(d):
    def cell(s, spp):
        return "never" if s is None else f"{s:.3f} s ({spp:.1f} spp)"
    rows = [[r["scene"], r["integrator"], f'{r["width"]}x{r["height"]}', f'{r["target_rmse"] * 255:.1f}/255',
             cell(r["uniform_seconds"], r["uniform_spp"]), cell(r["adaptive_seconds"], r["adaptive_spp"]),
             ratio(r["time_ratio"]), ratio(r["sample_ratio"])] for r in d]
    geo = [r["time_ratio"] for r in d if r["time_ratio"]]
    if geo:
        rows.append(["geometric mean", "", "", "", "", "",
                     ratio(math.exp(sum(math.log(x) for x in geo) / len(geo))), ""])
    return table(["scene", "integrator", "size", "target RMSE", "uniform", "adaptive",
                  "adaptive sooner by (time)", "(samples)"], rows)


def image_cost(d):
    rows = []
    for r in d["primary"]:
        t = r["image_seconds"]
        rows.append([f'primary only ({r["scene"]}, no lights, max_depth 0)', str(r["threads"]),
                     f'{r["image_mrays_per_second"]:.2f} Mrays/s',
                     f'{r["traversal_mrays_per_second"]:.2f} Mrays/s'
                     + (f' (8x8 packets: {r["packet_traversal_mrays_per_second"]:.2f})'
                        if "packet_traversal_mrays_per_second" in r else ""),
                     f'{r["ratio"]:.2f}x (goal {r["goal"]}x)',
                     f'traversal {100 * r["traversal_seconds"] / t:.0f}%, camera rays {100 * r["camera_seconds"] / t:.0f}%, '
                     f'the rest {100 * r["rest_seconds"] / t:.0f}%'])
    for r in d["path"]:
        rows.append([f'path ({r["scene"]}, 1 spp)', str(r["threads"]),
                     f'{r["mrays_per_second"]:.2f} Mrays/s, {r["samples_per_second"] / 1e6:.2f} Msamples/s', "-", "-",
                     f'traversal {100 * r["traversal_share"]:.0f}%, sampling {100 * r["sampling_share"]:.0f}%, '
                     f'shading {100 * r["shading_share"]:.0f}%'])
    return table(["image (1280x720)", "threads", "image rate", "its rays' traversal alone", "ratio",
                  "the image's time"], rows)


def skips(d):
    rows = [[r["skip"], f(r["on_ms"], 1), f(r["off_ms"], 1), f"{(1 - r['on_ms'] / r['off_ms']) * 100:.0f}%",
             f"{r['rays_off'] / max(r['rays_on'], 1):.3f}", f"{r['max_abs_diff']:.1e}"] for r in d]
    return table(["skip", "on ms", "off ms", "time saved", "rays off / on", "largest pixel difference"], rows)


SECTIONS = {
    "embree-rays": ("embree.json", embree_rays),
    "embree-builds": ("embree.json", embree_builds),
    "obvhs": ("throughput.json", obvhs),
    "instancing": ("instancing.json", instancing),
    "interactive": ("interactive.json", interactive),
    "path-vs-mitsuba": ("path_vs_mitsuba.json", path_vs_mitsuba),
    "convergence": ("convergence.json", convergence),
    "skips": ("skips.json", skips),
    "image-cost": ("image_cost.json", image_cost),
}


def main():
    check = "--check" in sys.argv[1:]
    with open(DOC, encoding="utf-8") as fh:
        doc = fh.read()
    new = doc
    for name, (source, make) in SECTIONS.items():
        pattern = re.compile(rf"(<!-- bench:{name} -->\n)(.*?)(<!-- /bench:{name} -->)", re.S)
        if not pattern.search(new):
            print(f"docs/performance.md has no {name} section", file=sys.stderr)
            return 2
        data = load(source)
        if data is None:
            print(f"{name}: no target/bench/{source} (run its bench); the table is left as it is", file=sys.stderr)
            continue
        body = make(data) + "\n"
        new = pattern.sub(lambda m: m.group(1) + body + m.group(3), new)
    if check:
        if new != doc:
            print("docs/performance.md differs from target/bench/; run scripts/bench_report.py", file=sys.stderr)
            return 1
        return 0
    if new != doc:
        tmp = DOC + ".tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(new)
        os.replace(tmp, DOC)
        print("updated docs/performance.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
