#!/usr/bin/env python3
"""peridyn on 1 and 2 MPI ranks (one thread each) and LAMMPS peri/pmb on 2 ranks, one block, one run.

The block, its LAMMPS input and its peridyn case are compare_with_lammps.py's
(Problem): simple cubic, spacing h, horizon 3.0001 h, the study's foam, a small
stretch rate so no bond breaks. Each code is timed by its own loop timer
(peridyn: summary.json kernel_s, the slowest rank's; LAMMPS: "Loop time").
Also measured: each run's decomposition (ghost fraction, bonds evaluated on
two ranks, bytes of one ghost exchange) on --decomposition-ranks, from
one-step runs. The last line reads
  mpi_speedup_2=S ratio_2rank=R
S = peridyn's bond evaluations per second on 2 ranks over 1 rank; R = peridyn
over LAMMPS on 2 ranks. Every figure is measured in this run.

With --repeat N the 1-rank and 2-rank runs alternate N times (1, 2, 1, 2, ...), so that
a slow spell of a shared host falls on both; S and R use each configuration's fastest
run, and the ratios of the N adjacent pairs are printed beside them (min, median, max).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_with_lammps as cwl  # noqa: E402


def peridyn_on_ranks(exe, mpirun, problem, ranks, steps, workdir):
    os.makedirs(workdir, exist_ok=True)
    case_path = os.path.join(workdir, "case.json")
    with open(case_path, "w") as f:
        json.dump(problem.peridyn_case(steps), f, indent=1)
    out_dir = os.path.join(workdir, "out")
    shutil.rmtree(out_dir, ignore_errors=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    cmd = [os.path.abspath(exe), "run", case_path, "--out", out_dir, "--threads", "1", "--quiet"]
    if ranks > 1:  # one rank: the plain process, as users start it
        cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    rc, wall = cwl.run_logged(cmd, env, workdir, os.path.join(workdir, "run.out"))
    if rc != 0:
        raise RuntimeError(f"peridyn on {ranks} ranks exited {rc}; see {workdir}\n{cwl.tail(os.path.join(workdir, 'run.out'))}")
    s = json.load(open(os.path.join(out_dir, "summary.json")))
    r = {"code": "peridyn", "cores": ranks, "particles": s["particles"], "bonds": s["bonds"], "steps": s["steps"],
         "loop_s": s["kernel_s"], "wall_s": wall, "ranks": s.get("ranks"), "decomposition": s.get("decomposition"),
         "other_load_cores": cwl.last_other_load["cores"], "bond_kernel": s.get("bond_kernel", "not reported")}
    cwl.rates(r)
    # kernel_s also holds the forces of the initial configuration (steps + 1 force
    # evaluations): the summary's rate counts them all.
    r["bond_evals_per_s"] = s["bond_evaluations_per_s"]
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--peridyn", required=True)
    ap.add_argument("--lmp", default=shutil.which("lmp") or "lmp")
    ap.add_argument("--mpirun", default=shutil.which("mpirun") or "mpirun")
    ap.add_argument("--edge", type=int, default=100, help="particles = edge^3")
    ap.add_argument("--target-s", type=float, default=5.0, help="peridyn's 1-rank loop time to aim for")
    ap.add_argument("--lammps-steps", type=int, default=3)
    ap.add_argument("--decomposition-ranks", default="2,4,8")
    ap.add_argument("--repeat", type=int, default=1, help="alternate the 1- and 2-rank runs N times")
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    problem = cwl.Problem(a.edge)
    print(f"block {problem.label}: {problem.particles} particles, {problem.bonds} bonds; "
          f"{cwl.machine_line(a.peridyn)}", flush=True)

    # Steps for about target_s on one rank, from a short calibration run.
    cal = peridyn_on_ranks(a.peridyn, a.mpirun, problem, 1, 5, os.path.join(a.work, "calibrate"))
    steps = max(cwl.MIN_STEPS, min(cwl.MAX_STEPS, int(a.target_s * cal["bond_evals_per_s"] / problem.bonds)))
    if a.repeat < 1:
        ap.error("--repeat: must be at least 1")
    runs = {1: [], 2: []}
    for rep in range(a.repeat):
        for ranks in (1, 2):
            r = peridyn_on_ranks(a.peridyn, a.mpirun, problem, ranks, steps, os.path.join(a.work, f"peridyn-{ranks}"))
            runs[ranks].append(r)
            print(f"peridyn {ranks} rank(s): {r['steps']} steps, loop {r['loop_s']:.3f} s, "
                  f"{r['bond_evals_per_s']:.4g} bond evaluations/s, bond kernel {r['bond_kernel']} "
                  f"(other load {r['other_load_cores']:.2f} cores)" + (f", run {rep + 1} of {a.repeat}" if a.repeat > 1 else ""),
                  flush=True)
    results = [max(runs[n], key=lambda r: r["bond_evals_per_s"]) for n in (1, 2)]
    if a.repeat > 1:
        pairs = sorted(b["bond_evals_per_s"] / o["bond_evals_per_s"] for o, b in zip(runs[1], runs[2]))
        print(f"2-rank over 1-rank rate of the {len(pairs)} adjacent pairs: min {pairs[0]:.3f}, "
              f"median {pairs[len(pairs) // 2]:.3f}, max {pairs[-1]:.3f}; fastest runs: "
              f"{results[0]['bond_evals_per_s']:.4g} (1 rank), {results[1]['bond_evals_per_s']:.4g} (2 ranks)", flush=True)
    lammps = cwl.Lammps(a.lmp, a.mpirun)
    lr = cwl.rates(lammps.run(problem, 2, a.lammps_steps, os.path.join(a.work, "lammps-2")))
    print(f"LAMMPS {lammps.version} peri/pmb 2 ranks: {lr['steps']} steps, loop {lr['loop_s']:.3f} s, "
          f"{lr['bond_evals_per_s']:.4g} bond evaluations/s (other load {lr['other_load_cores']:.2f} cores)", flush=True)

    decomposition = {}
    for ranks in [int(x) for x in a.decomposition_ranks.split(",") if x]:
        r = results[1] if ranks == 2 else peridyn_on_ranks(a.peridyn, a.mpirun, problem, ranks, 1,
                                                           os.path.join(a.work, f"decomposition-{ranks}"))
        d = r["decomposition"] or {}
        decomposition[ranks] = d
        print(f"decomposition on {ranks} ranks: ghost fraction {d.get('ghost_fraction', float('nan')):.4f}, "
              f"bonds on two ranks {d.get('duplicated_bond_fraction', float('nan')):.4f}, "
              f"exchange {d.get('exchange_bytes_per_step', 0) / 1e6:.3f} MB per step in all, "
              f"{d.get('max_rank_exchange_bytes_per_step', 0) / 1e6:.3f} MB on the busiest rank", flush=True)
    with open(os.path.join(a.work, "results.json"), "w") as f:
        json.dump({"peridyn": results, "lammps": lr, "decomposition": decomposition}, f, indent=1, default=str)
    S = results[1]["bond_evals_per_s"] / results[0]["bond_evals_per_s"]
    R = results[1]["bond_evals_per_s"] / lr["bond_evals_per_s"]
    print(f"mpi_speedup_2={S:.3f} ratio_2rank={R:.2f}")


if __name__ == "__main__":
    main()
