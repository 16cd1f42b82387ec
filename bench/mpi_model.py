#!/usr/bin/env python3
"""Strong and weak scaling of peridyn on MPI ranks to 1024 ranks, modelled from measurements.

Inputs measured by bench/mpi.sh (its results.json): the one-rank rate of bond
evaluations per core, and per rank count the ghost fraction, the bonds
evaluated on two ranks and the bytes exchanged per step. The model:

  per step and rank   T = T_bonds + T_exchange + T_reduce
  T_bonds    = (bonds owned by the rank) * (1 + duplicated fraction) / rate
  T_exchange = k * alpha + 24 * ghosts / beta      (k neighbours, one message each way)
  T_reduce   = 2 * log2(P) * alpha                 (one MPI_Allreduce: the end condition's mean)

Ghosts per part are counted exactly for the lattice (a part is a box of sites
from the same recursive bisection the code uses; a ghost is a site of the body
within 3.0001 spacings of the box); the count is printed beside the measured
one for the rank counts measured. Bonds on two ranks are taken in proportion to
the ghosts, at the measured ratio. The network is stated on the command line.
"""
import argparse
import json
import math

HORIZON = 3.0001  # spacings, as the benchmark block


def parts(dims, ranks):
    """Box parts (in sites) of a dims[0] x dims[1] x dims[2] block by recursive bisection."""
    def split(lo, hi, r):
        if r == 1:
            return [(lo, hi)]
        ext = [hi[a] - lo[a] for a in range(3)]
        a = max(range(3), key=lambda k: ext[k])
        left = r // 2
        cut = lo[a] + round(ext[a] * left / r)
        h1, l2 = list(hi), list(lo)
        h1[a], l2[a] = cut, cut
        return split(lo, h1, left) + split(l2, hi, r - left)
    return split([0, 0, 0], list(dims), ranks)


def ghosts(part, dims, reach=HORIZON):
    lo, hi = part
    k_max = int(math.floor(reach))
    counts = []
    for a in range(3):
        c = [hi[a] - lo[a]]
        for k in range(1, k_max + 1):
            c.append((lo[a] - k >= 0) + (hi[a] - 1 + k < dims[a]))
        counts.append(c)
    total = 0
    for kx in range(k_max + 1):
        for ky in range(k_max + 1):
            for kz in range(k_max + 1):
                if (kx, ky, kz) != (0, 0, 0) and kx * kx + ky * ky + kz * kz <= reach * reach:
                    total += counts[0][kx] * counts[1][ky] * counts[2][kz]
    neighbours = 0
    return total


def model(n_particles, ranks, rate, bonds_per_particle, dup_per_ghost, alpha, beta):
    e = round(n_particles ** (1 / 3))
    dims = (e, e, e)
    ps = parts(dims, ranks)
    worst = max(ps, key=lambda p: ghosts(p, dims))
    g = ghosts(worst, dims)
    owned = math.prod(worst[1][a] - worst[0][a] for a in range(3))
    k = min(26, ranks - 1)
    t_bonds = owned * bonds_per_particle * (1 + dup_per_ghost * g / owned) / rate
    t_x = (k * alpha + 24 * g / beta) if ranks > 1 else 0.0
    t_r = 2 * math.log2(ranks) * alpha if ranks > 1 else 0.0
    return owned, g, t_bonds, t_x + t_r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True, help="bench/mpi.sh's results.json")
    ap.add_argument("--rate", type=float, help="bond evaluations per s per core (default: the measured 1-rank rate)")
    ap.add_argument("--alpha-us", type=float, default=1.5, help="message latency, microseconds")
    ap.add_argument("--beta-gbs", type=float, default=12.5, help="bandwidth per rank, GB/s")
    a = ap.parse_args()
    res = json.load(open(a.results))
    one = res["peridyn"][0]
    edge = round(one["particles"] ** (1 / 3))
    bpp = one["bonds"] / one["particles"]
    rate = a.rate or one["bond_evals_per_s"]
    alpha, beta = a.alpha_us * 1e-6, a.beta_gbs * 1e9
    print(f"rate {rate:.3g} bond evaluations/s per core, {bpp:.1f} bonds per particle, "
          f"network alpha {a.alpha_us} us, beta {a.beta_gbs} GB/s")
    ratios = []
    print("measured vs counted ghosts (block %d^3):" % edge)
    for r, d in sorted(res["decomposition"].items(), key=lambda x: int(x[0])):
        r = int(r)
        dims = (edge, edge, edge)
        counted = sum(ghosts(p, dims) for p in parts(dims, r)) / one["particles"]
        print(f"  {r} ranks: ghost fraction measured {d['ghost_fraction']:.4f}, counted {counted:.4f}; "
              f"bonds on two ranks {d['duplicated_bond_fraction']:.4f}; "
              f"{d['max_rank_exchange_bytes_per_step'] / 1e6:.3f} MB per step on the busiest rank")
        ratios.append(d["duplicated_bond_fraction"] / d["ghost_fraction"] * bpp)
    dup_per_ghost = sum(ratios) / len(ratios) / bpp if ratios else 0.2
    print(f"bonds on two ranks per ghost (measured mean): {dup_per_ghost * bpp:.1f} of {bpp:.1f} bonds per particle")
    for label, n, weak in (("strong, 10^6 particles", 10**6, False), ("strong, 10^8 particles", 10**8, False),
                           ("weak, 10^6 particles per rank", 10**6, True)):
        print(f"{label}:")
        print("  ranks  owned/rank  ghosts/rank  bonds ms  exchange ms  efficiency")
        base = None
        for p in (1, 2, 8, 64, 512, 1024):
            total = n * p if weak else n
            owned, g, tb, tx = model(total, p, rate, bpp, dup_per_ghost, alpha, beta)
            t = tb + tx
            if base is None:
                base = t
            eff = base / t if weak else base / (p * t)
            print(f"  {p:5d}  {owned:10d}  {g:11d}  {tb * 1e3:8.3f}  {tx * 1e3:11.4f}  {eff:9.2f}")


if __name__ == "__main__":
    main()
