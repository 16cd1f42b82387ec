#!/usr/bin/env bash
# The README's quick commands, as the README writes them, from a fresh clone.
#
#   tests/docs/readme_quick_commands.sh SOURCE_DIR PERIDYN PERIDYND
#
# The commands are read from the README itself: each fenced block after a line
# `<!-- quick-commands: KIND -->`, in order. KIND is
#   build   the build; run in the clone when PERIDYN_README_BUILD=1, otherwise the clone's
#           build/tools/cli/peridyn and build/server/peridynd are links to PERIDYN and
#           PERIDYND (the binaries ctest built from this same source: a second full build
#           would double the suite's compile time for no other check)
#   shell   run in one shell, in the clone, one block after the other (variables carry on)
#   server  the server, which the README runs in a second terminal: started in the
#           background with its 127.0.0.1:8080 replaced by port 0 (any free port), followed
#           until it prints the port it listens on; later blocks get that port for 8080
# Then it checks what the README says these commands produce: the smoke run's files, one
# job and a sweep of two members that succeeded, the sweep's table, and stops the server by
# its pid. The clone is `git clone SOURCE_DIR` plus the uncommitted changes of tracked files
# (so an edited README is the one tested); untracked files are left out, as from any clone.
# Nothing waits for a time: every wait is for an event (a line, the end of an event
# stream), bounded overall by PERIDYN_README_TIMEOUT seconds (default 3300: the four smoke
# runs take seconds each on a quiet machine, many minutes on one loaded by other builds).
set -euo pipefail

src=$(cd "$1" && pwd)
peridyn_bin=$(realpath "$2")
peridynd_bin=$(realpath "$3")
timeout_s=${PERIDYN_README_TIMEOUT:-3300}

fail() {
    echo "readme_quick_commands: $*" >&2
    exit 1
}

git -C "$src" rev-parse --git-dir >/dev/null 2>&1 || {
    echo "readme_quick_commands: $src is not a git checkout; nothing to clone (skipped)"
    exit 77
}

work=$(mktemp -d "${TMPDIR:-/tmp}/peridyn-readme.XXXXXX")
clone="$work/peridyn"
blocks="$work/blocks"
server_pid_file="$work/server.pid"
cleanup() {
    if [[ -s $server_pid_file ]]; then
        local pid
        pid=$(cat "$server_pid_file")
        if kill -0 "$pid" 2>/dev/null; then
            kill "$pid" 2>/dev/null || true
        fi
    fi
    if [[ ${PERIDYN_README_KEEP:-0} == 1 ]]; then
        echo "kept $work"
    else
        rm -rf "$work"
    fi
}
trap cleanup EXIT

git clone --quiet "$src" "$clone"
if ! git -C "$src" diff --quiet HEAD; then
    git -C "$src" diff --binary HEAD | git -C "$clone" apply --whitespace=nowarn
    echo "carried the uncommitted changes of: $(git -C "$src" diff --name-only HEAD | tr '\n' ' ')"
fi
readme="$clone/README.md"
[[ -f $readme ]] || fail "the clone has no README.md"

# Blocks as files N.KIND, with the README line of their marker and their kind in N.line.
mkdir -p "$blocks"
awk -v out="$blocks" '
    function fail(msg) { print "README.md:" NR ": " msg > "/dev/stderr"; bad = 1; exit 1 }
    match($0, /^<!-- quick-commands: [a-z]+ -->$/) {
        if (kind != "") fail("quick-commands marker before the previous one had its block")
        kind = $3; marker = NR; next
    }
    kind != "" && !inblock {
        if ($0 ~ /^```/) { inblock = 1; n++; file = out "/" n "." kind; print marker, kind > (out "/" n ".line"); printf "" > file; next }
        if ($0 !~ /^[[:space:]]*$/) fail("a quick-commands marker must be followed by a fenced block")
        next
    }
    inblock && /^```[[:space:]]*$/ { inblock = 0; kind = ""; next }
    inblock { print >> file }
    END { if (!bad && (kind != "" || inblock)) { NR = marker; fail("quick-commands block not closed") } }
' "$readme" || fail "could not read the quick commands"

count() { find "$blocks" -name "*.$1" | wc -l; }
[[ $(count build) -ge 1 && $(count shell) -ge 1 && $(count server) -eq 1 ]] ||
    fail "README.md must mark at least one build block, shell blocks and one server block; found" \
        "$(count build) build, $(count shell) shell, $(count server) server"
server_block=$(find "$blocks" -name "*.server")
grep -q '127\.0\.0\.1:8080' "$server_block" ||
    fail "the server block must listen on 127.0.0.1:8080 (replaced here by a free port)"
# One command (continued lines allowed), run with exec so that its pid is the server's.
[[ $(grep -cv -e '^[[:space:]]*$' -e '\\$' "$server_block") -eq 1 ]] ||
    fail "the server block must be one command (its pid is the one the test stops)"

if [[ ${PERIDYN_README_BUILD:-0} == 1 ]]; then
    echo "building in the clone, as the README says"
else
    mkdir -p "$clone/build/tools/cli" "$clone/build/server"
    ln -s "$peridyn_bin" "$clone/build/tools/cli/peridyn"
    ln -s "$peridynd_bin" "$clone/build/server/peridynd"
    echo "build blocks not run: build/ links to $peridyn_bin and $peridynd_bin (PERIDYN_README_BUILD=1 builds)"
fi

# One script that runs the blocks in the README's order in one shell, then the checks.
script="$work/quick-commands.sh"
{
    cat <<EOF
set -Eeuo pipefail
cd "$clone"
_rq_port=8080
_rq_where="start"
trap 'echo "readme_quick_commands: README.md \$_rq_where: \\\`\$BASH_COMMAND\\\` failed" >&2' ERR
trap 'exit 143' TERM INT
_rq_block() {  # FILE: the block with the server's port for 8080
    sed "s/127\\.0\\.0\\.1:8080/127.0.0.1:\$_rq_port/g; s/localhost:8080/localhost:\$_rq_port/g" "\$1"
}
_rq_start_server() {  # FILE: the server block in the background, until it listens
    { printf 'exec '; sed 's/127\\.0\\.0\\.1:8080/127.0.0.1:0/g' "\$1"; } > "$work/server.sh"
    bash "$work/server.sh" > "$work/server.log" 2>&1 &
    echo \$! > "$server_pid_file"
    until grep -q "listening on http://" "$work/server.log"; do
        kill -0 "\$(cat "$server_pid_file")" 2>/dev/null ||
            { cat "$work/server.log" >&2; echo "readme_quick_commands: the server stopped" >&2; return 1; }
        sleep 0.1
    done
    _rq_port=\$(sed -n 's|.*listening on http://[^:]*:\([0-9]*\).*|\1|p' "$work/server.log" | head -n 1)
    echo "server pid \$(cat "$server_pid_file") on port \$_rq_port" >&2
}
EOF
    for marker in $(ls "$blocks"/*.line | sort -V); do
        n=$(basename "$marker" .line)
        read -r line kind < "$marker"
        file="$blocks/$n.$kind"
        echo "_rq_where='line $line ($kind block)'"
        echo "echo '== README.md line $line: $kind' >&2"
        case $kind in
            build) [[ ${PERIDYN_README_BUILD:-0} == 1 ]] && echo "source <(_rq_block '$file')" ;;
            shell) echo "source <(_rq_block '$file')" ;;
            server) echo "_rq_start_server '$file'" ;;
            *) fail "README.md line $line: unknown quick-commands kind '$kind' (build, shell, server)" ;;
        esac
    done
    # What the README says the commands produce.
    cat <<EOF
_rq_where="checks after the README's blocks"
echo "== checks" >&2
for f in summary.json curve.csv particles.csv damage.pvd; do
    [[ -s out/smoke/\$f ]] || { echo "readme_quick_commands: out/smoke/\$f missing" >&2; exit 1; }
done
compgen -G 'out/smoke/damage_*.vtu' >/dev/null || { echo "readme_quick_commands: no out/smoke/damage_*.vtu" >&2; exit 1; }
_rq_token=\$(build/server/peridynd token add readme-check --admin --db var/peridyn.db | tail -n 1)
_rq_get() { curl -sf -H "Authorization: Bearer \$_rq_token" "http://127.0.0.1:\$_rq_port\$1"; }
_rq_get '/api/v1/jobs?limit=200' > "$work/jobs.json"
_rq_get '/api/v1/studies' > "$work/studies.json"
_rq_study=\$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["items"][0]["id"])' "$work/studies.json")
_rq_get "/api/v1/studies/\$_rq_study/tables/sweep?format=csv" > "$work/sweep.csv"
python3 - "$work/jobs.json" "$work/studies.json" "$work/sweep.csv" <<'PY'
import csv, json, sys
jobs = json.load(open(sys.argv[1]))["items"]
studies = json.load(open(sys.argv[2]))["items"]
rows = list(csv.reader(open(sys.argv[3])))
problems = []
if len(jobs) != 3:
    problems.append(f"{len(jobs)} jobs, expected 3 (one job and a sweep of two members)")
problems += [f"job {j['id']} is {j['state']}" for j in jobs if j["state"] != "succeeded"]
if len(studies) != 1 or studies[0].get("kind") != "sweep" or studies[0]["state"] != "succeeded":
    problems.append("expected one sweep that succeeded, got " +
                    json.dumps([(s.get("kind"), s["state"]) for s in studies]))
if len(rows) != 3:
    problems.append(f"the sweep table has {len(rows) - 1} rows, expected 2: {rows}")
for p in problems:
    print("readme_quick_commands:", p, file=sys.stderr)
if problems:
    sys.exit(1)
print(f"{len(jobs)} jobs succeeded; sweep table: {rows[0]}")
PY
_rq_pid=\$(cat "$server_pid_file")
kill "\$_rq_pid"
while kill -0 "\$_rq_pid" 2>/dev/null; do sleep 0.1; done  # until the server has exited
echo "server stopped"
EOF
} > "$script"

echo "running $(find "$blocks" -name '*.line' | wc -l) README blocks from $clone"
if ! timeout "$timeout_s" bash "$script"; then
    [[ -f $work/server.log ]] && { echo "--- server log (tail)"; tail -n 30 "$work/server.log"; }
    fail "the README's quick commands failed (above)"
fi
echo "readme_quick_commands: the README's quick commands ran as written"
