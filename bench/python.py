"""voxcast from Python against the CLI on the same scene: median ms/frame of
voxcast.Renderer.render (the volume set up once, as in an orbit) and of `voxcast bench`
(the same library, timed inside one process), interleaved run by run on a quiet machine.

    python bench/python.py [--binary target/release/voxcast] [--frames 10] [--runs 3]

Needs the package installed (pip install ./crates/voxcast-py) and a release CLI binary.
Scenes: Marschner–Lobb 256³ u8 at 512², step 0.5: DVR, shaded DVR and MIP, 2 threads.
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np

import voxcast

SCENES = {
    "dvr": {},
    "dvr shaded": {"shading": True},
    "mip": {"mode": "mip"},
}
FLAGS = {"dvr": [], "dvr shaded": ["--shading", "on"], "mip": ["--mode", "mip"]}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--binary", default="target/release/voxcast")
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    array = np.ascontiguousarray(voxcast.open("phantom:marschner-lobb:256:u8").array).copy()
    renderer = voxcast.Renderer(voxcast.Volume(array), size=(512, 512), step=0.5, threads=args.threads,
                                azimuth=30, elevation=20)
    print(f"{'scene':<12} {'python ms':>10} {'cli ms':>8} {'ratio':>6}")
    for name, options in SCENES.items():
        py, cli = [], []
        for _ in range(args.runs):
            renderer.render(**options)  # warm-up, as bench's
            times = []
            for _ in range(args.frames):
                t = time.perf_counter()
                renderer.render(**options)
                times.append(1000 * (time.perf_counter() - t))
            py.append(statistics.median(times))
            out = subprocess.run(
                [args.binary, "bench", "phantom:marschner-lobb:256:u8", "--size", "512x512", "--step", "0.5",
                 "--azimuth", "30", "--elevation", "20", "--threads", str(args.threads),
                 "--frames", str(args.frames), "--json", *FLAGS[name]],
                capture_output=True, text=True, check=True)
            cli.append(json.loads(out.stdout)["median_ms"])
        a, b = statistics.median(py), statistics.median(cli)
        print(f"{name:<12} {a:>10.1f} {b:>8.1f} {a / b:>6.3f}")


if __name__ == "__main__":
    main()
