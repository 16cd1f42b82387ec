#!/usr/bin/env bash
# Proves the test cluster of cluster.sh works: a batch job runs to COMPLETED and
# wrote its output, a sleeping job is cancelled, a running job requeued with
# `scontrol requeue` runs again (SLURM_RESTART_COUNT=1) and completes; then the
# daemons are stopped by pid and are gone.
#
#   tests/slurm/check_cluster.sh [DIR]   (default: a new folder under $TMPDIR)
# Exit codes: 0 every check passed, 1 a check failed, 77 Slurm cannot start here
# (not root, or slurm-wlm/munge not installed: the reason is printed).
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
dir="${1:-$(mktemp -d "${TMPDIR:-/tmp}/peridyn-slurm.XXXXXX")}"
cluster="$here/cluster.sh"

failures=0
pass() { echo "ok   $*"; }
fail() { echo "FAIL $*"; failures=$((failures + 1)); }

"$cluster" start "$dir"
rc=$?
if ((rc == 2)); then
  echo "SKIP: Slurm cannot start on this machine (reason above)"
  exit 77
fi
((rc == 0)) || { echo "FAIL cluster.sh start exited $rc"; exit 1; }
pids=("$(cat "$dir/run/slurmd.pid")" "$(cat "$dir/run/slurmctld.pid")" "$(cat "$dir/munge/munged.pid")")
trap '"$cluster" stop "$dir"' EXIT
export SLURM_CONF="$dir/slurm.conf"
mkdir -p "$dir/jobs"

# state_of ID: the job's state as squeue reports it (finished jobs included).
state_of() { squeue --noheader --states=all --jobs="$1" --format=%T 2>/dev/null | head -n1; }
# wait_for ID STATE SECONDS
wait_for() {
  local i s=""
  for ((i = 0; i < $3 * 2; i++)); do
    s=$(state_of "$1")
    [[ "$s" == "$2" ]] && return 0
    sleep 0.5
  done
  echo "     job $1 is '$s', not $2, after $3 s" >&2
  return 1
}

id=$(sbatch --parsable --chdir="$dir/jobs" --output="$dir/jobs/%j.out" --wrap hostname)
if [[ "$id" =~ ^[0-9]+$ ]] && wait_for "$id" COMPLETED 60; then
  grep -qx "$(hostname)" "$dir/jobs/$id.out" && pass "sbatch --wrap hostname: job $id COMPLETED, printed $(cat "$dir/jobs/$id.out")" ||
    fail "job $id completed without printing the host name (output: $(cat "$dir/jobs/$id.out" 2>/dev/null))"
else
  fail "sbatch --wrap hostname (id '$id') did not complete"
fi

id=$(sbatch --parsable --chdir="$dir/jobs" --output="$dir/jobs/%j.out" --wrap 'sleep 300')
if wait_for "$id" RUNNING 60 && scancel "$id" && wait_for "$id" CANCELLED 30; then
  pass "scancel: sleeping job $id RUNNING then CANCELLED"
else
  fail "scancel of sleeping job $id"
fi

id=$(sbatch --parsable --requeue --open-mode=append --chdir="$dir/jobs" --output="$dir/jobs/%j.out" \
  --wrap 'echo "run ${SLURM_RESTART_COUNT:-0}"; sleep 4; echo finished')
if wait_for "$id" RUNNING 60 && sleep 1 && scontrol requeue "$id"; then
  # A requeued job waits two minutes before it is eligible again; once it is back
  # in the queue, let it start now.
  wait_for "$id" PENDING 30 && scontrol update jobid="$id" StartTime=now
  if wait_for "$id" COMPLETED 90 && grep -qx 'run 1' "$dir/jobs/$id.out" && grep -qx finished "$dir/jobs/$id.out"; then
    restarts=$(scontrol show job "$id" | grep -o 'Restarts=[0-9]*')
    pass "scontrol requeue: job $id ran again ($restarts) and COMPLETED"
  else
    fail "requeued job $id did not run again to COMPLETED (output: $(tr '\n' ' ' <"$dir/jobs/$id.out"))"
  fi
else
  fail "scontrol requeue of running job $id"
fi

"$cluster" stop "$dir"
trap - EXIT
for p in "${pids[@]}"; do
  if kill -0 "$p" 2>/dev/null; then fail "daemon pid $p still running after stop"; fi
done
((failures == 0)) && pass "stop: slurmd, slurmctld and munged (pids ${pids[*]}) gone"

rm -rf "$dir"
((failures == 0)) || { echo "$failures check(s) failed"; exit 1; }
