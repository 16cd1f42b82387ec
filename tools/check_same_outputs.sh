#!/usr/bin/env bash
# Runs the same cases with two peridyn binaries and compares curve.csv and
# particles.csv byte for byte (cmp), on 1 and 2 threads. For a change that must
# not alter results (a refactoring): the reference binary is a build of the
# commit before it, with the same compiler flags (-march=native on both).
#
#   tools/check_same_outputs.sh REF_BIN NEW_BIN [CASE.json ...]
#
# Without cases: a quarter of proto/cases/smoke.json (600 particles, split along
# its notch in a few hundred steps) with pmb and the explicit solver, and its
# variants with the energy surface correction, with model lps (with and without
# its correction), and with the adr and implicit solvers; a few seconds each on
# an idle machine. Exit status 0 when every file agrees.
set -euo pipefail

if [[ $# -lt 2 ]]; then
    sed -n '2,14p' "$0" >&2
    exit 2
fi
ref=$1 new=$2
shift 2
for bin in "$ref" "$new"; do
    [[ -x $bin ]] || { echo "not an executable: $bin" >&2; exit 2; }
done

root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/same_outputs.XXXXXX")
trap 'rm -rf "$work"' EXIT

cases=("$@")
if [[ ${#cases[@]} -eq 0 ]]; then
    python3 - "$root/proto/cases/smoke.json" "$work" <<'EOF'
import copy, json, sys
base = json.load(open(sys.argv[1]))
out = sys.argv[2]
# A quarter of the smoke block (20 x 10 x 3 mm, 600 particles) pulled 0.3 mm: it
# still splits along its notch, in a few hundred steps.
base["geometry"].update({"min": [-0.01, 0.0, 0.0], "max": [0.01, 0.01, 0.003]})
base["precracks"][0]["edge_a"] = [0.0, 0.005, 0.0]
base["regions"] = {
    "left_grip": {"type": "box", "min": [-0.011, -0.001, -0.001], "max": [-0.008, 0.011, 0.004]},
    "right_grip": {"type": "box", "min": [0.008, -0.001, -0.001], "max": [0.011, 0.011, 0.004]}}
base["stages"][0]["end"]["value"] = 0.0003
base["outputs"]["curve_every"] = 10
def variant(name, edit):
    doc = copy.deepcopy(base)
    doc["name"] = "smoke-" + name
    edit(doc)
    json.dump(doc, open(f"{out}/{name}.json", "w"), indent=1)
def lps(doc):
    doc["material"].update({"model": "lps", "nu": 0.3, "influence": "inverse_distance"})
def corrected(doc):
    doc["discretization"]["surface_correction"] = "energy"
variant("pmb", lambda d: None)
variant("pmb-corrected", corrected)
variant("lps", lps)
variant("lps-corrected", lambda d: (lps(d), corrected(d)))
variant("adr", lambda d: d.update(solver={"type": "adr", "increment": 2e-6}))
variant("implicit", lambda d: d.update(solver={"type": "implicit", "increment": 1e-5}))
EOF
    cases=("$work"/pmb.json "$work"/pmb-corrected.json "$work"/lps.json
           "$work"/lps-corrected.json "$work"/adr.json "$work"/implicit.json)
fi

status=0
for case_file in "${cases[@]}"; do
    name=$(basename "$case_file" .json)
    for threads in 1 2; do
        for side in ref new; do
            bin=$ref
            [[ $side == new ]] && bin=$new
            dir="$work/$name-t$threads-$side"
            if ! "$bin" run "$case_file" --out "$dir" --threads "$threads" >"$dir.log" 2>&1; then
                echo "FAIL  $name threads=$threads: $side run failed (see below)"
                tail -5 "$dir.log"
                status=1
                continue 2
            fi
        done
        for file in curve.csv particles.csv; do
            a="$work/$name-t$threads-ref/$file" b="$work/$name-t$threads-new/$file"
            if cmp -s "$a" "$b"; then
                broken=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['broken_bonds'])" \
                    "$work/$name-t$threads-new/summary.json" 2>/dev/null || echo "?")
                echo "same  $name threads=$threads $file ($(wc -l <"$b") lines, $broken broken bonds)"
            else
                echo "DIFF  $name threads=$threads $file"
                cmp "$a" "$b" | head -1 || true
                status=1
            fi
        done
    done
done
exit $status
