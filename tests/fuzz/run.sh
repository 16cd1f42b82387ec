#!/usr/bin/env bash
# Builds a fuzz target (tests/fuzz/build.sh) and runs it for a bounded time on a
# corpus seeded from proto/examples and proto/cases. Exits non-zero on any crash,
# leak, timeout or sanitizer report; the failing input is left in OUT_DIR.
#   tests/fuzz/run.sh OUT_DIR TARGET SECONDS
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:?usage: run.sh OUT_DIR TARGET SECONDS}" target="${2:?}" seconds="${3:?}"
"$here/build.sh" "$out" "$target"
seeds="$out/$target-seeds" corpus="$out/$target-corpus"
http=OFF; [[ "$target" == fuzz_http_request ]] && http=ON
cmake -DPROTO="$root/proto" -DOUT="$seeds" -DHTTP="$http" -P "$here/seed.cmake"
rm -rf "$corpus"; mkdir -p "$corpus"
rm -rf "$out/$target-tmp"; mkdir -p "$out/$target-tmp"
export OMP_NUM_THREADS=1 PERIDYN_PROTO_DIR="$root/proto" PERIDYN_FUZZ_TMP="$out/$target-tmp"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
cd "$out"
exec "$out/$target" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -max_len=65536 \
  -print_final_stats=1 -artifact_prefix="$out/$target-" "$corpus" "$seeds"
