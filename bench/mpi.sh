#!/usr/bin/env bash
# peridyn on 1 and 2 MPI ranks (one thread each) and LAMMPS peri/pmb on 2 ranks,
# a 10^6-particle block (compare_with_lammps.py's), in one run:
#   bench/mpi.sh                  edge 100 (10^6 particles)
#   bench/mpi.sh --edge 46        a smaller block
# Also measures the decomposition (ghost fraction, bytes exchanged per step) on
# 2, 4 and 8 ranks. Last line: mpi_speedup_2=S ratio_2rank=R.
# Environment: PERIDYN_BUILD_DIR (default build/), BENCH_WORK_DIR (default
# $PERIDYN_BUILD_DIR/bench-work/mpi).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
build_dir="${PERIDYN_BUILD_DIR:-$here/build}"
work_dir="${BENCH_WORK_DIR:-$build_dir/bench-work/mpi}"
peridyn="$build_dir/tools/cli/peridyn"
if [[ ! -x "$peridyn" ]]; then
  echo "building peridyn in $build_dir ..." >&2
  PERIDYN_BUILD_DIR="$build_dir" tools/bootstrap.sh build >&2
fi
for tool in mpirun lmp /usr/bin/time; do
  command -v "$tool" >/dev/null || { echo "mpi.sh: $tool is missing (tools/bootstrap.sh test installs openmpi-bin, lammps and time)" >&2; exit 1; }
done
exec python3 bench/mpi_scaling.py --peridyn "$peridyn" --work "$work_dir" "$@"
