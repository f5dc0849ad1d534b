#!/usr/bin/env python3
"""Two or more labelmesh binaries on one map, runs taken in turn: the fastest of the runs for each
phase (the report's phase seconds), the fastest wall time, the largest peak memory, and whether
the meshes are the same bytes. On a shared virtual machine single runs vary by 25-40% (twice for
one memory-bound phase); alternating the binaries and taking the fastest of several runs compares
code, not the hour. Not part of the ctest run (tests/benchmarks/README.md).

  tests/benchmarks/compare_binaries.py [options] BINARY BINARY...

  --map FILE       the label map (default: examples/data/brodmann/brodmann.nii.gz)
  --size S         --size for labelmesh (default: 2)
  --threads T      --threads for labelmesh (default: 2)
  --repeat N       runs of each binary (default: 3)
  --warm MIB       touch and free MIB of memory before each run (warm_memory.cc), so that no
                   run pays for memory fresh from the host (default: 0, off)
  --cool SECONDS   wait this long before each run instead, so that every run pays for it
                   (memory a process freed goes back to the host within about 20 s)
  --out DIR        meshes and reports (default: /tmp/labelmesh-compare)
"""
import argparse
import filecmp
import json
import os
import pathlib
import subprocess
import sys
import time

here = pathlib.Path(__file__).resolve().parent
root = here.parent.parent
parser = argparse.ArgumentParser(usage=__doc__.split("\n\n")[1].strip())
parser.add_argument("binaries", nargs="+")
parser.add_argument("--map", default=str(root / "examples/data/brodmann/brodmann.nii.gz"))
parser.add_argument("--size", default="2")
parser.add_argument("--threads", default="2")
parser.add_argument("--repeat", type=int, default=3)
parser.add_argument("--warm", type=int, default=0)
parser.add_argument("--cool", type=float, default=0)
parser.add_argument("--out", default="/tmp/labelmesh-compare")
args = parser.parse_args()
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)
warm = out / "warm_memory"
if args.warm > 0:
    subprocess.run(["c++", "-O2", str(here / "warm_memory.cc"), "-o", str(warm)], check=True)

fastest = [dict() for _ in args.binaries]
wall = [float("inf")] * len(args.binaries)
peak = [0.0] * len(args.binaries)
for r in range(args.repeat):
    for i, binary in enumerate(args.binaries):
        mesh, report = out / f"b{i}.vtu", out / f"b{i}.json"
        for f in (mesh, report):
            if f.exists():
                f.unlink()
        if args.warm > 0:
            subprocess.run([str(warm), str(args.warm)], check=True)
        elif args.cool > 0:
            time.sleep(args.cool)
        print(f"[{time.strftime('%H:%M:%S')}] binary {i}, run {r + 1} of {args.repeat}",
              file=sys.stderr)
        start = time.time()
        subprocess.run([binary, "mesh", args.map, "-o", str(mesh), "--size", args.size,
                        "--threads", args.threads, "--report", str(report), "--quiet"], check=True)
        wall[i] = min(wall[i], time.time() - start)
        data = json.load(open(report))
        peak[i] = max(peak[i], data["peak_memory_mib"])
        for phase in data["phases"]:
            fastest[i][phase["name"]] = min(fastest[i].get(phase["name"], float("inf")),
                                            phase["seconds"])

print(f"{args.map} --size {args.size} --threads {args.threads}, fastest of {args.repeat} runs"
      + (f", {args.warm} MiB warmed before each" if args.warm else "")
      + (f", {args.cool:g} s idle before each" if args.cool and not args.warm else ""))
print("| phase | " + " | ".join(f"binary {i}" for i in range(len(args.binaries))) + " |")
print("|---|" + "---|" * len(args.binaries))
for name in fastest[0]:
    print(f"| {name} | " + " | ".join(f"{f.get(name, float('nan')):.3f}" for f in fastest) + " |")
print("| all phases | " + " | ".join(f"{sum(f.values()):.3f}" for f in fastest) + " |")
print("| wall | " + " | ".join(f"{w:.3f}" for w in wall) + " |")
print("| peak MiB | " + " | ".join(f"{p:.1f}" for p in peak) + " |")
same = [filecmp.cmp(out / "b0.vtu", out / f"b{i}.vtu", shallow=False)
        for i in range(1, len(args.binaries))]
for i, s in enumerate(same, 1):
    print(f"binary {i}'s last mesh is {'the same bytes as' if s else 'not the same as'} binary 0's")
for i, binary in enumerate(args.binaries):
    print(f"binary {i}: {os.path.realpath(binary)}")
