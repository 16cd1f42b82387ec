# Shared by check_deploy.sh and check_install.sh (sourced, not run).

# unit_flags UNIT DB WEB: sets the array `args` to UNIT's ExecStart flags with this test's
# paths: a free loopback port, DB for --db and WEB for --web.
unit_flags() {
  local unit="$1" db="$2" web="$3" a i
  local -a exec_start
  read -r -a exec_start <<<"$(sed -n 's/^ExecStart=//p' "$unit")"
  args=()
  for ((i = 1; i < ${#exec_start[@]}; i++)); do
    a="${exec_start[i]}"
    case "$a" in
      --listen) args+=("$a" 127.0.0.1:0); ((i++)) ;;
      --db) args+=("$a" "$db"); ((i++)) ;;
      --web) args+=("$a" "$web"); ((i++)) ;;
      *) args+=("$a") ;;
    esac
  done
}

# listening_port STDOUT PID: the port peridynd (PID, writing STDOUT) says it listens on, once it
# has said so; empty if PID ends first or nothing comes within 10 s.
listening_port() {
  local out="$1" pid="$2" port="" _
  for _ in $(seq 1 100); do
    port="$(sed -n 's|^peridynd listening on http://127\.0\.0\.1:\([0-9]*\)$|\1|p' "$out")"
    [[ -n "$port" ]] && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  echo "$port"
}
