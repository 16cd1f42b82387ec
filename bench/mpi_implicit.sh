#!/usr/bin/env bash
# The implicit solver on 1 and 2 MPI ranks (bench/mpi_implicit.py says what it runs):
#   bench/mpi_implicit.sh                     spacing 0.5 mm (4,800 particles)
#   bench/mpi_implicit.sh --spacing 0.00033   a finer one
# Last line: implicit_speedup_2=S cg_ratio_2=C.
# Environment: PERIDYN_BUILD_DIR (default build/), BENCH_WORK_DIR (default
# $PERIDYN_BUILD_DIR/bench-work/mpi-implicit).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
build_dir="${PERIDYN_BUILD_DIR:-$here/build}"
work_dir="${BENCH_WORK_DIR:-$build_dir/bench-work/mpi-implicit}"
peridyn="$build_dir/tools/cli/peridyn"
if [[ ! -x "$peridyn" ]]; then
  echo "building peridyn in $build_dir ..." >&2
  PERIDYN_BUILD_DIR="$build_dir" tools/bootstrap.sh build >&2
fi
command -v mpirun >/dev/null || { echo "mpi_implicit.sh: mpirun is missing (tools/bootstrap.sh test installs openmpi-bin)" >&2; exit 1; }
exec python3 bench/mpi_implicit.py --peridyn "$peridyn" --proto "$here/proto" --work "$work_dir" "$@"
