#!/usr/bin/env python3
"""Peak memory per particle, measured, and the largest body that fits in this machine's memory.

Runs peridyn (a few steps or one ADR increment: every solver array is allocated by then)
under GNU time on
  - the benchmark's free block (bench/compare_with_lammps.py: delta = 3.0001 h, partial
    volumes, no surface correction), explicit;
  - the mode-I SCB specimen (proto/cases/scb-mode1.json) with a true 3D lattice through the
    thickness, at finer spacings, explicit and ADR;
each at about 1e6 and 4e6 particles, and fits peak = a + b N per kind of run. The largest
body of each kind that fits in the machine's memory (MemTotal, less 1 GiB for the system)
follows from the fit.

    python3 bench/largest_specimen.py --peridyn build/tools/cli/peridyn --work /tmp/largest
"""
import argparse
import copy
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_with_lammps as cmp  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SCB_VOLUME_M3 = None  # set from the case: half disc x thickness


def mem_total_bytes():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no MemTotal in /proc/meminfo")


def block_case(edge):
    doc = cmp.Problem(edge).peridyn_case(3)
    doc["outputs"]["curve_every"] = 1
    return doc


def scb_case(particles, solver):
    doc = json.load(open(os.path.join(HERE, "..", "proto", "cases", "scb-mode1.json")))
    g = doc["geometry"]
    volume = 0.5 * 3.141592653589793 * g["radius"] ** 2 * g["thickness"]
    h = (volume / particles) ** (1 / 3)
    doc["name"] = f"scb-lattice-{round(particles)}-{solver}"
    doc["discretization"]["spacing"] = h
    doc["discretization"]["thickness"] = {"mode": "lattice"}
    doc["outputs"]["snapshot_every"] = 0
    stage = doc["stages"][0]
    if solver == "explicit":
        stage["end"] = {"type": "steps", "steps": 3}
        stage["max_steps"] = 4
    else:
        doc["solver"] = {"type": "adr", "increment": 1e-6, "max_iterations": 10}
        stage["end"] = {"type": "steps", "steps": 1}
        stage["max_steps"] = 2
    return doc


def run(peridyn, doc, workdir):
    os.makedirs(workdir, exist_ok=True)
    case = os.path.join(workdir, "case.json")
    with open(case, "w") as f:
        json.dump(doc, f, indent=1)
    v = subprocess.run([peridyn, "validate", case, "--json", "--max-particles", "100000000"],
                       capture_output=True, text=True)
    size = json.loads(v.stdout) if v.stdout.strip().startswith("{") else {}
    peak_file = os.path.join(workdir, "peak_kib")
    r = subprocess.run(["/usr/bin/time", "-f", "%M", "-o", peak_file, peridyn, "run", case, "--out",
                        os.path.join(workdir, "out"), "--threads", "1", "--max-particles", "100000000"],
                       capture_output=True, text=True)
    peak = int(open(peak_file).read().split()[-1]) * 1024
    summary = {}
    path = os.path.join(workdir, "out", "summary.json")
    if os.path.exists(path):
        summary = json.load(open(path))
    return {"particles": summary.get("particles", size.get("particles")),
            "bonds": summary.get("bonds", size.get("bonds")), "peak_bytes": peak,
            "estimate_bytes": size.get("memory_bytes"), "status": summary.get("status", f"exit {r.returncode}")}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--peridyn", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--sizes", default="1e6,4e6", help="particle counts (about)")
    ap.add_argument("--kinds", default="block,scb-explicit,scb-adr", help="which runs")
    args = ap.parse_args()
    sizes = [float(s) for s in args.sizes.split(",")]
    mem = mem_total_bytes()
    budget = mem - (1 << 30)
    all_kinds = {
        "block": ("block, explicit", lambda n: block_case(round(n ** (1 / 3)))),
        "scb-explicit": ("SCB (3D lattice), explicit", lambda n: scb_case(n, "explicit")),
        "scb-adr": ("SCB (3D lattice), ADR", lambda n: scb_case(n, "adr")),
    }
    kinds = dict(all_kinds[k] for k in args.kinds.split(","))
    lines = [f"Machine memory (MemTotal) {mem / 2**30:.1f} GiB; budget for one run {budget / 2**30:.1f} GiB "
             "(1 GiB left to the system). peridyn run --threads 1 (each further thread adds a 24 B/particle force buffer), peak = GNU time max RSS."]
    lines.append(f"{'run':28s} {'particles':>10s} {'bonds':>12s} {'bonds/particle':>14s} {'peak MiB':>9s} "
                 f"{'B/particle':>10s} {'validate estimate MiB':>22s}")
    for kind, make in kinds.items():
        points = []
        for n in sizes:
            tag = kind.split(",")[0].split()[0].lower() + "-" + kind.split(", ")[1].lower() + f"-{n:.0e}"
            r = run(args.peridyn, make(n), os.path.join(args.work, tag))
            points.append(r)
            est = f"{r['estimate_bytes'] / 2**20:.0f}" if r["estimate_bytes"] else "n/a"
            lines.append(f"{kind:28s} {r['particles']:>10,} {r['bonds']:>12,} {r['bonds'] / r['particles']:>14.1f} "
                         f"{r['peak_bytes'] / 2**20:>9.0f} {r['peak_bytes'] / r['particles']:>10.0f} {est:>22s}"
                         f"  ({r['status']})")
            print(lines[-1], flush=True)
        (n1, p1), (n2, p2) = [(p["particles"], p["peak_bytes"]) for p in points[:2]]
        b = (p2 - p1) / (n2 - n1)
        a = p1 - b * n1
        largest = (budget - a) / b
        lines.append(f"  fit: peak = {a / 2**20:.0f} MiB + {b:.0f} B x particles -> largest that fits: "
                     f"{largest / 1e6:.0f} million particles ({largest * points[1]['bonds'] / points[1]['particles'] / 1e9:.1f} "
                     "billion bonds at the same bonds per particle)")
    text = "\n".join(lines)
    with open(os.path.join(args.work, "report.txt"), "w") as f:
        f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
