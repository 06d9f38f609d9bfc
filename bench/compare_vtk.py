#!/usr/bin/env python3
"""Side-by-side benchmark: voxcast against VTK's CPU ray caster, same scenes, one run.

Run through `bench/compare-vtk.sh`, which sets up the venv and the voxcast binary; see
bench/README.md. For every scene it

1. writes the volume once as NRRD with `voxcast convert`, so both renderers read the same
   voxels (and checks VTK's reading of it against `voxcast info --json`);
2. times voxcast (`voxcast bench ... --json`: one warm-up frame, then --frames frames, the
   median) and VTK (`vtk_render.py`: vtkFixedPointVolumeRayCastMapper, one warm-up, the
   median of --frames renWin.Render() calls), alternating for --rounds rounds (each side's
   figure is then the median of its round medians);
3. renders voxcast's image (`voxcast render`); VTK's is its last timed frame;
4. compares the two 8-bit RGB images: mean and max |difference| in 8-bit levels per channel
   over all pixels, the mean signed difference (VTK - voxcast), and the share of pixels whose
   largest channel difference exceeds 8 levels.

It prints a table and writes it as JSON and Markdown, with the images and magnified
difference images, under the results folder.
"""

import argparse
import datetime
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

try:
    import numpy as np
    import vtk
    from vtk.util import numpy_support
except ImportError as e:  # pragma: no cover - depends on the venv
    print(f"compare_vtk.py: error: {e}; run bench/compare-vtk.sh", file=sys.stderr)
    sys.exit(2)

# VTK's fixed-point compositing stops a ray once the remaining transparency drops below
# 0xff / 0x8000 (VTKKWRCHelper_CompositeColorAndCheckEarlyTermination), i.e. at an
# accumulated opacity of 1 - 255/32768. voxcast is given the same threshold.
VTK_ERT = 1.0 - 255.0 / 32768.0

SHADING = ["--ambient", "0.2", "--diffuse", "0.7", "--specular", "0.2", "--shininess", "10"]


def fail(message):
    """One line on stderr, exit status 2."""
    print(f"compare_vtk.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def run(cmd, what):
    """Runs a command; returns stdout; fails with its stderr on a non-zero exit."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-5:]
        fail(f"{what} failed (exit {proc.returncode}): {shlex.join(cmd)}\n  " + "\n  ".join(tail))
    return proc.stdout


def datasets(data_dir):
    """name -> (voxcast input, extra flags for reading it, TF for dvr)."""
    return {
        "ml": ("phantom:marschner-lobb:256:u8", [], os.path.join(ROOT, "examples/tf/marschner-lobb.json")),
        "tooth": (
            os.path.join(data_dir, "tooth/tooth_103x94x161_uint8.raw"),
            [],
            os.path.join(ROOT, "examples/tf/tooth.json"),
        ),
        "walnut": (
            os.path.join(data_dir, "walnut/walnut.raw"),
            ["--dims", "128,96,114", "--type", "u16"],
            os.path.join(HERE, "tf/walnut.json"),
        ),
        # bench/gpu.sh: a 1024^3 u16 volume (2 GiB) at 1024x1024; its TF is the ML one scaled
        # to u16 values (written next to the volumes).
        "ml1024": ("phantom:marschner-lobb:1024:u16", [], None),
    }


# Image sizes of the datasets that do not take --size.
SIZES = {"ml1024": "1024x1024"}


def scaled_tf(src, dst, factor):
    """Writes the TF `src` with every value multiplied by `factor`."""
    with open(src, encoding="utf-8") as f:
        tf = json.load(f)
    for key in ("color", "opacity"):
        tf[key] = [[p[0] * factor, *p[1:]] for p in tf[key]]
    with open(dst, "w", encoding="utf-8") as f:
        json.dump(tf, f)


def scenes(names):
    """(dataset, mode label, voxcast/VTK mode, shading) in table order."""
    out = []
    for name in names:
        out.append((name, "dvr", "dvr", False))
        out.append((name, "dvr shaded", "dvr", True))
        if name in ("ml", "ml1024"):
            out.append((name, "mip", "mip", False))
    return out


def read_png(path):
    """An 8-bit PNG as a (h, w, channels) uint8 array, row 0 at the top."""
    reader = vtk.vtkPNGReader()
    if not reader.CanReadFile(path):
        fail(f"cannot read PNG {path}")
    reader.SetFileName(path)
    reader.Update()
    img = reader.GetOutput()
    w, h, _ = img.GetDimensions()
    arr = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
    arr = arr.reshape(h, w, -1)[::-1]  # VTK images start at the bottom row
    if arr.dtype != np.uint8:
        fail(f"{path} is not an 8-bit PNG")
    return np.ascontiguousarray(arr)


def write_png(path, arr):
    """Writes a (h, w, 3) uint8 array as PNG."""
    h, w, c = arr.shape
    img = vtk.vtkImageData()
    img.SetDimensions(w, h, 1)
    flat = np.ascontiguousarray(arr[::-1]).reshape(-1, c)
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(flat, deep=True, array_type=vtk.VTK_UNSIGNED_CHAR))
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(path)
    writer.SetInputData(img)
    writer.Write()


def compare(vtk_png, vox_png, diff_png):
    """Image agreement in 8-bit levels (RGB)."""
    a = read_png(vtk_png)[..., :3].astype(np.int16)
    b = read_png(vox_png)[..., :3].astype(np.int16)
    if a.shape != b.shape:
        fail(f"image sizes differ: VTK {a.shape}, voxcast {b.shape}")
    d = a - b
    ad = np.abs(d)
    write_png(diff_png, np.clip(ad * 8, 0, 255).astype(np.uint8))
    return {
        "mean_abs": float(ad.mean()),
        "max_abs": int(ad.max()),
        "mean_signed": float(d.mean()),
        "over8_pct": float((ad.max(axis=2) > 8).mean() * 100.0),
        "mean_vtk": float(a.mean()),
        "mean_voxcast": float(b.mean()),
    }


def main():
    ap = argparse.ArgumentParser(description="voxcast against VTK's CPU ray caster")
    ap.add_argument("--voxcast", required=True, help="the voxcast binary")
    ap.add_argument("--data", required=True, help="the shared data folder")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=1, help="alternating voxcast/VTK timing rounds")
    ap.add_argument("--only", action="append", choices=["ml", "tooth", "walnut", "ml1024"], help="repeatable")
    ap.add_argument("--backend", choices=["cpu", "gpu", "auto"], default=None,
                    help="voxcast's --backend (bench/gpu.sh: gpu)")
    ap.add_argument("--vtk-mapper", choices=["fixed-point", "gpu"], default="fixed-point",
                    help="VTK's mapper (bench/gpu.sh: gpu, vtkGPUVolumeRayCastMapper)")
    ap.add_argument("--gradients", choices=["on-the-fly", "precomputed", "auto"], default="auto",
                    help="voxcast's --gradients in the shaded scenes (VTK precomputes its normals)")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--step", default="0.5")
    ap.add_argument("--azimuth", default="30")
    ap.add_argument("--elevation", default="20")
    ap.add_argument("--results", default=os.path.join(HERE, "results"))
    ap.add_argument("--target-ratio", type=float, default=3.0,
                    help="the speed-up (VTK ms / voxcast ms) each scene should reach")
    ap.add_argument("--max-mean-diff", type=float, default=3.0,
                    help="the mean |difference| (8-bit levels) each scene should stay within")
    ap.add_argument("--check", action="store_true",
                    help="exit with status 1 when a scene misses either target")
    args = ap.parse_args()

    if args.threads < 1:
        fail("--threads must be at least 1")
    if args.frames < 1:
        fail("--frames must be at least 1")
    if args.rounds < 1:
        fail("--rounds must be at least 1")
    names = args.only or ["ml", "tooth", "walnut"]
    table = datasets(args.data)
    chosen = []
    for name in dict.fromkeys(names):
        src = table[name][0]
        if not src.startswith("phantom:") and not os.path.exists(src):
            if args.only:
                fail(f"{name}: {src} is missing (set VOXCAST_DATA to the data folder)")
            print(f"note: skipping {name}: {src} is missing (set VOXCAST_DATA)", file=sys.stderr)
            continue
        chosen.append(name)
    if not chosen:
        fail("no scene to run")

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = os.path.join(args.results, f"{stamp}-t{args.threads}")
    os.makedirs(run_dir, exist_ok=True)
    work = os.path.join(args.results, "volumes")
    os.makedirs(work, exist_ok=True)
    if "ml1024" in chosen:
        tf1024 = os.path.join(work, "ml1024-tf.json")
        scaled_tf(os.path.join(ROOT, "examples/tf/marschner-lobb.json"), tf1024, 65535.0 / 255.0)
        table["ml1024"] = (table["ml1024"][0], table["ml1024"][1], tf1024)

    vox_version = run([args.voxcast, "--version"], "voxcast --version").strip()
    view = ["--azimuth", args.azimuth, "--elevation", args.elevation, "--size", args.size, "--step", args.step]

    # Volumes: written once per dataset by voxcast, read by both.
    volumes = {}
    for name in chosen:
        src, read_flags, _ = table[name]
        nrrd = os.path.join(work, f"{name}.nrrd")
        info_path = os.path.join(work, f"{name}.info.json")
        run([args.voxcast, "convert", src, nrrd, *read_flags], f"voxcast convert {name}")
        info = run([args.voxcast, "info", nrrd, "--json"], f"voxcast info {name}")
        with open(info_path, "w", encoding="utf-8") as f:
            f.write(info)
        volumes[name] = (nrrd, info_path, json.loads(info))

    rows = []
    commands = []
    for name, label, mode, shaded in scenes(chosen):
        nrrd, info_path, _info = volumes[name]
        tf = table[name][2]
        tag = f"{name}-{label.replace(' ', '-')}"
        vox_png = os.path.join(run_dir, f"{tag}-voxcast.png")
        vtk_png = os.path.join(run_dir, f"{tag}-vtk.png")
        diff_png = os.path.join(run_dir, f"{tag}-diff8x.png")

        size = SIZES.get(name, args.size)
        view = ["--azimuth", args.azimuth, "--elevation", args.elevation, "--size", size, "--step", args.step]
        # VTK's caster samples an exact lattice: voxcast's orbit jitter (its default) off.
        scene = [nrrd, *view, "--ert", f"{VTK_ERT:.6f}", "--jitter", "off"]
        if args.backend:
            scene += ["--backend", args.backend]
        vtk_scene = ["--volume", nrrd, "--expect", info_path, "--azimuth", args.azimuth,
                     "--elevation", args.elevation, "--size", size, "--step", args.step,
                     "--mapper", args.vtk_mapper]
        if mode == "mip":
            scene += ["--mode", "mip"]
            vtk_scene += ["--mode", "mip"]
        else:
            scene += ["--tf", tf]
            vtk_scene += ["--tf", tf]
        if shaded:
            scene += ["--shading", "on", *SHADING, "--gradients", args.gradients]
            vtk_scene += ["--shading", "on", *SHADING]

        bench_cmd = [args.voxcast, "bench", *scene, "--threads", str(args.threads),
                     "--frames", str(args.frames), "--json"]
        render_cmd = [args.voxcast, "render", *scene, "--threads", str(args.threads), "-o", vox_png]
        vtk_cmd = [sys.executable, os.path.join(HERE, "vtk_render.py"), *vtk_scene,
                   "--threads", str(args.threads), "--frames", str(args.frames), "--png", vtk_png]
        commands += [bench_cmd, render_cmd, vtk_cmd]

        # Rounds alternate the two renderers, so that a change in the machine's load hits
        # both; each side's figure is the median of its round medians.
        vox_medians, vtk_medians, mapper_medians = [], [], []
        for rnd in range(args.rounds):
            print(f"[{name} {label}] round {rnd + 1}/{args.rounds}: voxcast ...", file=sys.stderr, flush=True)
            vox = json.loads(run(bench_cmd, "voxcast bench"))
            vox_medians.append(vox["median_ms"])
            print(f"[{name} {label}] round {rnd + 1}/{args.rounds}: VTK ...", file=sys.stderr, flush=True)
            vt = json.loads(run(vtk_cmd, "vtk_render.py"))
            vtk_medians.append(vt["median_ms"])
            mapper_medians.append(vt["mapper_median_ms"])
        run(render_cmd, "voxcast render")
        agreement = compare(vtk_png, vox_png, diff_png)
        rows.append({
            "scene": name,
            "mode": label,
            "vtk_ms": statistics.median(vtk_medians),
            "vtk_mapper_ms": statistics.median(mapper_medians) if None not in mapper_medians else None,
            "voxcast_ms": statistics.median(vox_medians),
            "ratio": statistics.median(vtk_medians) / statistics.median(vox_medians),
            "vtk_round_ms": vtk_medians,
            "voxcast_round_ms": vox_medians,
            "voxcast_samples": vox["samples"],
            **agreement,
            "vtk_threads": vt["threads"],
            "voxcast_threads": vox["threads"],
            "images": {"vtk": vtk_png, "voxcast": vox_png, "diff8x": diff_png},
        })
        vtk_info = vt

    for r in rows:
        verdict = []
        if r["ratio"] < args.target_ratio:
            verdict.append("slow")
        if r["mean_abs"] > args.max_mean_diff:
            verdict.append("differs")
        r["verdict"] = ",".join(verdict) or "ok"
    header = (f"{'scene':<8} {'mode':<11} {'VTK ms':>8} {'voxcast ms':>10} {'VTK/voxcast':>11} "
              f"{'mean|d|':>8} {'max|d|':>6} {'signed':>7} {'>8 %':>6}  verdict")
    lines = [header, "-" * len(header)]
    for r in rows:
        lines.append(
            f"{r['scene']:<8} {r['mode']:<11} {r['vtk_ms']:>8.1f} {r['voxcast_ms']:>10.1f} "
            f"{r['ratio']:>10.2f}x {r['mean_abs']:>8.2f} {r['max_abs']:>6d} {r['mean_signed']:>+7.2f} "
            f"{r['over8_pct']:>6.2f}  {r['verdict']}"
        )
    meta = {
        "date": stamp,
        "threads": args.threads,
        "frames": args.frames,
        "rounds": args.rounds,
        "size": args.size,
        "step": args.step,
        "azimuth": args.azimuth,
        "elevation": args.elevation,
        "voxcast": vox_version,
        "voxcast_ert": VTK_ERT,
        "vtk": vtk_info["vtk_version"],
        "vtk_window": vtk_info["window_class"],
        "vtk_mapper": vtk_info["renderer"],
        "voxcast_backend": args.backend or "cpu",
        "python": platform.python_version(),
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs",
        "cpu": cpu_name(),
        "target_ratio": args.target_ratio,
        "max_mean_diff": args.max_mean_diff,
    }
    missed = [f"{r['scene']} {r['mode']}" for r in rows if r["verdict"] != "ok"]
    summary = (f"targets (VTK/voxcast >= {args.target_ratio:g}x, mean|d| <= {args.max_mean_diff:g} levels): "
               + ("all scenes meet them" if not missed else f"missed by {len(missed)} of {len(rows)}: " + "; ".join(missed)))
    print(f"voxcast ({vox_version}, backend {meta['voxcast_backend']}) vs VTK {meta['vtk']} {meta['vtk_mapper']}; "
          f"{args.threads} thread(s), {args.size}, step {args.step} voxel, azimuth {args.azimuth}, "
          f"elevation {args.elevation}; median of {args.frames} frames after one warm-up"
          + (f", median of {args.rounds} alternating rounds" if args.rounds > 1 else ""))
    print("\n".join(lines))
    print("mean|d|, max|d|: |VTK - voxcast| in 8-bit levels per RGB channel over all pixels; "
          "signed: mean (VTK - voxcast); >8 %: pixels with a channel off by more than 8 levels")
    print(summary)

    with open(os.path.join(run_dir, "results.json"), "w", encoding="utf-8") as f:
        json.dump({"meta": meta, "summary": summary, "rows": rows, "commands": [shlex.join(c) for c in commands]}, f, indent=2)
    with open(os.path.join(run_dir, "results.md"), "w", encoding="utf-8") as f:
        f.write(f"# voxcast vs VTK {meta['vtk']} ({stamp})\n\n")
        f.write(f"{args.threads} thread(s), {args.size}, step {args.step} voxel, azimuth {args.azimuth}, "
                f"elevation {args.elevation}, median of {args.frames} frames after one warm-up "
                f"({args.rounds} round(s)); {meta['cpu']}; {vox_version} (backend {meta['voxcast_backend']}); "
                f"VTK {meta['vtk_mapper']}; voxcast --ert {VTK_ERT:.6f}\n\n")
        f.write("| scene | mode | VTK ms | voxcast ms | VTK/voxcast | mean abs diff | max abs diff | mean signed | >8 levels % | verdict |\n")
        f.write("|---|---|---:|---:|---:|---:|---:|---:|---:|---|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['mode']} | {r['vtk_ms']:.1f} | {r['voxcast_ms']:.1f} | "
                    f"{r['ratio']:.2f}x | {r['mean_abs']:.2f} | {r['max_abs']} | {r['mean_signed']:+.2f} | "
                    f"{r['over8_pct']:.2f} | {r['verdict']} |\n")
        f.write(f"\n{summary}\n")
        f.write("\nCommands:\n\n```\n" + "\n".join(shlex.join(c) for c in commands) + "\n```\n")
    print(f"results: {run_dir}/results.json, results.md (and the images)")
    if args.check and missed:
        sys.exit(1)


def cpu_name():
    """The CPU model, from /proc/cpuinfo where there is one."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


if __name__ == "__main__":
    main()
