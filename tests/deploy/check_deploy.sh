#!/usr/bin/env bash
# Checks the files in deploy/:
#   peridynd.service   systemd-analyze verify (no warnings either), the hardening it
#                      must keep, systemd-analyze security below 2.0, and its ExecStart
#                      flags accepted by the built peridynd
#   nginx/peridyn.conf nginx -t inside a throw-away nginx.conf, then a real nginx in
#                      front of a real peridynd: page, API, event stream, body limit,
#                      /metrics closed; a page-like session (a stream ticket, streams
#                      opened with it) leaves no token in the access logs, not even
#                      in a log that records whole request lines
#   install.sh         bash -n and a --dry-run that changes nothing
#   Containerfile      the stages and settings it must keep (no engine here to build it)
#
#   tests/deploy/check_deploy.sh SOURCE_DIR PATH/TO/peridynd
# Needs systemd (systemd-analyze), nginx (nginx-light) and curl. Exits non-zero if any check fails.
set -uo pipefail

src="${1:?usage: check_deploy.sh SOURCE_DIR PERIDYND}"
peridynd="${2:?usage: check_deploy.sh SOURCE_DIR PERIDYND}"
src="$(cd "$src" && pwd)"
deploy="$src/deploy"
unit="$deploy/peridynd.service"
site="$deploy/nginx/peridyn.conf"

source "$(dirname "${BASH_SOURCE[0]}")/unit_flags.sh"

tmp="$(mktemp -d "${TMPDIR:-/tmp}/peridyn-deploy.XXXXXX")"
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  rm -rf "$tmp"
}
trap cleanup EXIT

failures=0
pass() { echo "ok   $*"; }
fail() { echo "FAIL $*"; failures=$((failures + 1)); }
need() { command -v "$1" >/dev/null || { echo "FAIL $1 not found (Debian package: $2)"; exit 1; }; }
need systemd-analyze systemd
need nginx nginx-light
need curl curl
[[ -x "$peridynd" ]] || { echo "FAIL no peridynd at $peridynd"; exit 1; }

# has FILE PATTERN...: every extended regular expression matches a line of FILE.
has() {
  local file="$1" what="$(basename "$1")"; shift
  local p missing=()
  for p in "$@"; do grep -Eq -- "$p" "$file" || missing+=("$p"); done
  if ((${#missing[@]})); then fail "$what lacks: ${missing[*]}"; else pass "$what has its $# required settings"; fi
}

echo "== systemd unit"
has "$unit" '^DynamicUser=yes$' '^StateDirectory=peridyn$' '^ProtectSystem=strict$' '^ProtectHome=(yes|true)$' \
  '^PrivateTmp=(yes|true)$' '^NoNewPrivileges=(yes|true)$' '^CapabilityBoundingSet=$' \
  '^RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX$' '^SystemCallFilter=@system-service$' '^MemoryMax=' \
  '^TasksMax=' '^LimitNOFILE=' '^Environment=OMP_NUM_THREADS=[0-9]+$' '^Restart=on-failure$' '^KillSignal=SIGTERM$' \
  '^TimeoutStopSec=' \
  '^ExecStart=/usr/local/bin/peridynd --listen 127\.0\.0\.1:8080 --db /var/lib/peridyn/peridyn\.db --web /usr/local/share/peridyn/web( |$)'

# verify wants ExecStart's binary to exist: check a copy that runs the built one.
mkdir -p "$tmp/unit"
sed "s|^ExecStart=/usr/local/bin/peridynd |ExecStart=$peridynd |" "$unit" >"$tmp/unit/peridynd.service"
# verify exits 0 on unknown keys and bad values, only warning: any output fails too.
if out="$(systemd-analyze verify "$tmp/unit/peridynd.service" 2>&1)" && [[ -z "$out" ]]; then
  pass "systemd-analyze verify peridynd.service"
else
  fail "systemd-analyze verify peridynd.service:"; printf '%s\n' "$out" | sed 's/^/     /'
fi
if out="$(systemd-analyze security --offline=yes --threshold=20 "$tmp/unit/peridynd.service" 2>&1)"; then
  pass "systemd-analyze security: $(printf '%s\n' "$out" | grep -o 'exposure level.*' | tail -1)"
else
  fail "systemd-analyze security (threshold 2.0):"; printf '%s\n' "$out" | grep -E '✗|exposure' | sed 's/^/     /'
fi

# The unit's ExecStart, with this test's paths, starts the built peridynd: every flag is real.
unit_flags "$unit" "$tmp/store/peridyn.db" "$src/web"
mkdir -p "$tmp/store"
OMP_NUM_THREADS=1 "$peridynd" "${args[@]}" >"$tmp/peridynd.out" 2>"$tmp/peridynd.err" &
pids+=($!)
port="$(listening_port "$tmp/peridynd.out" "${pids[-1]}")"
if [[ -n "$port" ]]; then
  pass "peridynd starts with the unit's flags (${args[*]})"
else
  fail "peridynd did not start with the unit's flags (${args[*]}):"; sed 's/^/     /' "$tmp/peridynd.err"
fi

echo "== nginx site"
has "$site" 'proxy_pass http://(127\.0\.0\.1:8080|peridynd)' 'server 127\.0\.0\.1:8080' '^\s*location /api/' '^\s*location / ' \
  'proxy_buffering off;' 'proxy_cache off;' 'proxy_http_version 1\.1;' 'proxy_set_header Connection "";' \
  'proxy_read_timeout' 'X-Forwarded-For' 'X-Forwarded-Proto' 'client_max_body_size' '^\s*# *ssl_certificate '
# client_max_body_size must be peridynd's --max-body-bytes default.
body_bytes="$("$peridynd" --help | sed -n 's/.*--max-body-bytes UINT=\([0-9]*\).*/\1/p')"
nginx_size="$(sed -n 's/^\s*client_max_body_size \([0-9]*[kKmM]\{0,1\}\);.*/\1/p' "$site")"
case "$nginx_size" in
  *[mM]) nginx_bytes=$((${nginx_size%?} * 1024 * 1024)) ;;
  *[kK]) nginx_bytes=$((${nginx_size%?} * 1024)) ;;
  *) nginx_bytes="$nginx_size" ;;
esac
if [[ -n "$body_bytes" && "$nginx_bytes" == "$body_bytes" ]]; then
  pass "client_max_body_size $nginx_size = peridynd --max-body-bytes $body_bytes"
else
  fail "client_max_body_size '$nginx_size' ($nginx_bytes bytes) differs from peridynd --max-body-bytes '$body_bytes'"
fi

# nginx -t: the site inside a minimal nginx.conf, every path in $tmp (no running nginx needed).
# nginx_conf DIR SITE: writes DIR/nginx.conf including SITE.
nginx_conf() {
  mkdir -p "$1"
  cat >"$1/nginx.conf" <<EOF
pid $1/nginx.pid;
error_log $1/error.log;
worker_processes 1;
events { worker_connections 64; }
http {
    access_log $1/access.log;
    client_body_temp_path $1/client_body;
    proxy_temp_path $1/proxy;
    fastcgi_temp_path $1/fastcgi;
    uwsgi_temp_path $1/uwsgi;
    scgi_temp_path $1/scgi;
    include $2;
}
EOF
}
mkdir -p "$tmp/nginx-t"
sed "s|/var/log/nginx/|$tmp/nginx-t/|g" "$site" >"$tmp/nginx-t/site.conf"
nginx_conf "$tmp/nginx-t" "$tmp/nginx-t/site.conf"
if out="$(nginx -t -q -p "$tmp/nginx-t/" -e "$tmp/nginx-t/error.log" -c "$tmp/nginx-t/nginx.conf" 2>&1)"; then
  pass "nginx -t with peridyn.conf"
else
  fail "nginx -t with peridyn.conf:"; printf '%s\n' "$out" | sed 's/^/     /'
fi

# A real nginx on a free port in front of the peridynd started above. It ignores
# peridynd's X-Accel-Buffering: no, so only the site's proxy_buffering off lets
# the event stream through.
# Ports are drawn below the kernel's ephemeral range, so that no client socket of a test
# running alongside holds one; a port taken anyway (bind: address in use) is drawn again.
free_port() {
  local p low
  low="$(cut -f1 /proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || echo 32768)"
  ((low > 12000)) || low=32768
  for _ in $(seq 1 50); do
    p=$((10000 + RANDOM % (low - 10000)))
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return 0; }
  done
  return 1
}
if [[ -n "$port" ]]; then
  live="$tmp/nginx-live"
  mkdir -p "$live"
  up=0
  for _attempt in 1 2 3 4 5; do
    nport="$(free_port)"
    : >"$live/error.log"
    sed -e "s|/var/log/nginx/|$live/|g" -e "s|server 127\.0\.0\.1:8080;|server 127.0.0.1:$port;|" \
        -e "s|^\(\s*\)listen 80;|\1listen 127.0.0.1:$nport;|" -e '/^\s*listen \[::\]:80;/d' \
        -e '/^\s*server_name /a\    proxy_ignore_headers X-Accel-Buffering;' \
        -e "/^\s*access_log /a\    access_log $live/full.access.log combined;" "$site" >"$live/site.conf"
    nginx_conf "$live" "$live/site.conf"
    nginx -p "$live/" -e "$live/error.log" -c "$live/nginx.conf" -g 'daemon off;' 2>>"$live/error.log" &
    nginx_pid=$!
    pids+=($nginx_pid)
    for _ in $(seq 1 50); do
      curl -sf -o /dev/null "http://127.0.0.1:$nport/api/v1/health" && { up=1; break; }
      grep -q 'Address already in use' "$live/error.log" && break
      sleep 0.1
    done
    ((up == 1)) && break
    grep -q 'Address already in use' "$live/error.log" || break  # another failure: report it
    kill "$nginx_pid" 2>/dev/null; wait "$nginx_pid" 2>/dev/null
  done
  if ((up == 0)); then
    fail "nginx with peridyn.conf did not proxy /api/v1/health:"; sed 's/^/     /' "$live/error.log"
  else
    base="http://127.0.0.1:$nport"
    pass "nginx proxies /api/v1/health"
    code="$(curl -s -o "$tmp/index.html" -w '%{http_code}' "$base/")"
    [[ "$code" == 200 ]] && grep -q 'uPlot' "$tmp/index.html" && pass "nginx proxies / (the page)" || fail "GET / through nginx: $code"
    code="$(curl -s -o /dev/null -w '%{http_code}' "$base/metrics")"
    [[ "$code" == 403 ]] && pass "/metrics is closed through nginx (403)" || fail "/metrics through nginx: $code, want 403"
    token="$("$peridynd" token add deploycheck --db "$tmp/store/peridyn.db" | tail -1)"
    code="$(curl -s -o /dev/null -w '%{http_code}' -H "Authorization: Bearer $token" "$base/api/v1/me")"
    [[ "$code" == 200 ]] && pass "Authorization reaches peridynd (/api/v1/me 200)" || fail "/api/v1/me through nginx: $code"
    head -c $((body_bytes + 1024)) /dev/zero >"$tmp/big.body"
    code="$(curl -s -o /dev/null -w '%{http_code}' -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
      --data-binary @"$tmp/big.body" "$base/api/v1/cases")"
    [[ "$code" == 413 ]] && pass "a body above the limit gets 413" || fail "oversized body through nginx: $code, want 413"
    # What the page does: a stream ticket from an authenticated POST, then the stream
    # opened with it. The first frame must arrive at once, the stream stays open (curl
    # times out).
    tickets=()
    for stream in /api/v1/events /api/v1/jobs/1/events; do
      ticket="$(curl -s -X POST -H "Authorization: Bearer $token" "$base/api/v1/stream-tickets" |
        sed -n 's/.*"ticket":"\([0-9a-f]*\)".*/\1/p')"
      [[ -n "$ticket" ]] || fail "POST /api/v1/stream-tickets through nginx gave no ticket"
      tickets+=("$ticket")
      path="$stream?ticket=$ticket"
      start_ns=$(date +%s%N)
      curl -sN --max-time 3 -o "$tmp/sse.txt" -D "$tmp/sse.headers" "$base$path"
      rc=$?
      shown="${path%%\?*}"
      if [[ $rc == 28 ]] && grep -qi '^content-type: text/event-stream' "$tmp/sse.headers" && grep -q '^retry: ' "$tmp/sse.txt"; then
        pass "SSE $shown streams through nginx (first frame, stays open)"
      elif grep -q '^HTTP/1.1 404' "$tmp/sse.headers" && [[ "$shown" == */jobs/1/events ]]; then
        pass "SSE $shown reaches peridynd (no job 1: 404)"
      else
        fail "SSE $shown through nginx: curl rc $rc, headers: $(tr -d '\r' <"$tmp/sse.headers" | head -3 | tr '\n' ' ')"
      fi
    done
    code="$(curl -s -o /dev/null -w '%{http_code}' --max-time 3 "$base/api/v1/events?ticket=${tickets[0]}")"
    [[ "$code" == 401 ]] && pass "a spent stream ticket opens nothing (401)" || fail "a spent ticket through nginx: $code, want 401"
    kill "${pids[-1]}" 2>/dev/null; wait "${pids[-1]}" 2>/dev/null; unset 'pids[-1]'
    log="$live/peridyn.access.log" full="$live/full.access.log"
    if grep -q 'POST /api/v1/stream-tickets' "$log" && grep -q 'GET /api/v1/events' "$log" &&
      ! grep -qF "$token" "$log"; then
      pass "the site's access log has the ticket and stream requests and no token"
    else
      fail "$(basename "$log"): $(grep -c . "$log") lines, token present: $(grep -cF "$token" "$log")"
    fi
    # A proxy that logs whole request lines (nginx's combined format) records only spent tickets.
    if grep -qF "GET /api/v1/events?ticket=${tickets[0]}" "$full" && ! grep -qF "$token" "$full"; then
      pass "a combined-format access log holds the (spent) tickets and no token"
    else
      fail "full.access.log: $(grep -c . "$full") lines, ticket logged: $(grep -cF "${tickets[0]}" "$full"), token present: $(grep -cF "$token" "$full")"
    fi
  fi
fi

echo "== install.sh"
if bash -n "$deploy/install.sh"; then pass "bash -n install.sh"; else fail "bash -n install.sh"; fi
# A dry run against a build tree holding this peridynd (and the CLI beside it when there is one).
build="$(cd "$(dirname "$peridynd")/.." && pwd)"
if [[ ! -x "$build/tools/cli/peridyn" ]]; then
  build="$tmp/build"
  mkdir -p "$build/server" "$build/tools/cli"
  ln -s "$peridynd" "$build/server/peridynd"
  printf '#!/bin/sh\nexit 0\n' >"$build/tools/cli/peridyn"; chmod +x "$build/tools/cli/peridyn"
fi
prefix="$tmp/prefix"
if out="$(bash "$deploy/install.sh" --dry-run --nginx --prefix "$prefix" --build-dir "$build" 2>&1)"; then
  missing=()
  for want in "install -m 0755 $build/server/peridynd $prefix/bin/.peridynd.new" "mv -f $prefix/bin/.peridyn.new $prefix/bin/peridyn" \
    "$prefix/share/peridyn/web.new/node_modules/uplot/" "write /etc/systemd/system/peridynd.service" \
    "nginx -t" "systemctl daemon-reload" "systemctl enable --now peridynd.service" \
    "systemd-run --pipe --wait" "$prefix/bin/peridynd token add NAME --admin --db /var/lib/peridyn/peridyn.db"; do
    grep -qF -- "$want" <<<"$out" || missing+=("$want")
  done
  if grep -q 'node_modules/playwright' <<<"$out"; then missing+=("(copies only uplot from node_modules)"); fi
  if ((${#missing[@]})); then
    fail "install.sh --dry-run output lacks:"; printf '     %s\n' "${missing[@]}"; printf '%s\n' "$out" | sed 's/^/     | /'
  elif [[ -e "$prefix" ]]; then
    fail "install.sh --dry-run created $prefix"
  else
    pass "install.sh --dry-run --nginx --prefix $prefix (changes nothing)"
  fi
else
  fail "install.sh --dry-run:"; printf '%s\n' "$out" | sed 's/^/     /'
fi
if bash "$deploy/install.sh" --dry-run --prefix relative/path --build-dir "$build" >/dev/null 2>&1; then
  fail "install.sh accepts a relative --prefix"
else
  pass "install.sh refuses a relative --prefix"
fi

echo "== Containerfile"
has "$deploy/Containerfile" '^FROM debian:bookworm AS build$' '^FROM debian:bookworm-slim' 'cmake -S \. -B build' \
  'PERIDYN_NATIVE=OFF' 'npm ci --omit=dev' 'node_modules/uplot/dist' '^USER [a-z]' '^VOLUME' '^EXPOSE 8080$' \
  '"--listen", "0\.0\.0\.0:8080"' 'libgomp1' 'libsqlite3-0' 'libssl3'

echo
if ((failures)); then echo "deploy checks: $failures failed"; exit 1; fi
echo "deploy checks: all passed"
