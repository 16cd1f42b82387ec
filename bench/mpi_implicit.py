#!/usr/bin/env python3
"""The implicit solver on 1 and 2 MPI ranks (one thread each), in one run.

The case: proto/examples/valid/box-implicit.json (a precracked box pulled apart) at a
finer spacing (default 0.5 mm: 40 x 20 x 6 particles), its left grip held in y and z
as well, pulled through the crack. Each configuration runs once, in this order: the
default preconditioner (supernodal_cholesky: the whole tangent's factor on one rank,
each rank's owned block on several, i.e. block Jacobi) on 1 and 2 ranks, then
jacobi on 1 and 2 ranks. Prints per run the wall time, the solver's own time split,
load increments, Newton and CG iterations and factorizations, then the load average
of the machine while it ran. Last line:
  implicit_speedup_2=S cg_ratio_2=C
(S: wall time on 1 rank over 2 ranks, default preconditioner; C: CG iterations on 2
ranks over 1 rank, default preconditioner).
"""
import argparse
import json
import os
import subprocess
import sys
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--peridyn", required=True)
    ap.add_argument("--proto", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--spacing", type=float, default=0.0005)
    ap.add_argument("--mpirun", default="mpirun")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    case = json.load(open(os.path.join(a.proto, "examples", "valid", "box-implicit.json")))
    factor = 0.001 / a.spacing
    case["discretization"]["spacing"] = a.spacing
    case["solver"]["increment"] /= factor  # the same load steps per spacing of stretch
    case["constraints"] = [{"region": "left", "component": "y"}, {"region": "left", "component": "z"}]
    case["outputs"]["snapshot_every"] = 0
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    # Ranks that yield while they wait, as the tests run them: on a shared machine a rank
    # spinning in a reduction keeps its partner off the core (measured 4.9 x slower at a
    # load average of 17). On a quiet machine, PERIDYN_BENCH_SPIN=1 leaves Open MPI's default.
    if not os.environ.get("PERIDYN_BENCH_SPIN"):
        env.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")
    rows = []
    load0 = os.getloadavg()[0]
    for pre in ("auto", "jacobi"):
        case["solver"]["preconditioner"] = pre
        case["name"] = f"box-implicit-{pre}"
        path = os.path.join(a.work, case["name"] + ".json")
        json.dump(case, open(path, "w"))
        for n in (1, 2):
            out = os.path.join(a.work, f"{case['name']}-{n}")
            cmd = [a.peridyn, "run", path, "--out", out, "--threads", "1", "--quiet"]
            if n > 1:
                cmd = [a.mpirun, "--allow-run-as-root", "--bind-to", "none", "-np", str(n)] + cmd
            t0 = time.monotonic()
            rc = subprocess.call(cmd, env=env)
            wall = time.monotonic() - t0
            if rc:
                print(f"{case['name']} on {n} ranks failed (exit {rc})", file=sys.stderr)
                return 1
            s = json.load(open(os.path.join(out, "summary.json")))
            rows.append((pre, n, wall, s))
    load1 = os.getloadavg()[0]
    s0 = rows[0][3]
    print(f"particles {s0['particles']}, bonds {s0['bonds']}, spacing {a.spacing} m")
    print("preconditioner ranks wall_s forces_s assembly_s precond_s cg_s increments newton cg factorizations "
          "broken peak_N")
    for pre, n, wall, s in rows:
        t = s["time_s"]
        print(f"{pre:14s} {n:5d} {wall:6.2f} {t['bond_forces']:8.2f} {t['tangent_assembly']:10.2f} "
              f"{t['preconditioner']:9.2f} {t['linear_solves']:5.2f} {s['load_increments']:10d} "
              f"{s['newton_iterations']:6d} {s['linear_iterations']:6d} {s['factorizations']:14d} "
              f"{s['broken_bonds']:6d} {s['observables'][0]['max_force_N']:.6g}")
    print(f"load average (1 min) at the start {load0:.2f}, at the end {load1:.2f}")
    print(f"implicit_speedup_2={rows[0][2] / rows[1][2]:.3f} "
          f"cg_ratio_2={rows[1][3]['linear_iterations'] / rows[0][3]['linear_iterations']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
