#!/usr/bin/env bash
# Set up everything this project needs, doing only what is missing:
#   1. Debian build dependencies (apt-get),
#   2. the Python virtual environment .venv/ with the pinned requirements
#      (requirements.txt, every version fixed by constraints.txt); the
#      packages pip must build from source (cppyy-backend, CPyCppyy, cppyy) are built once into
#      $VTOPA_CACHE/wheels/<python>-<platform>/ and installed from there,
#   3. ns-3 built from source into $VTOPA_CACHE (default ~/.cache/vtopa),
#   4. the project's own ns-3 code (ns3-scripts/) built into build/ns3-scripts.
# A second call finishes in seconds, and so does a second clone's first call
# (it compiles nothing: every cache is outside the clone).  When .venv is made,
# ns-3 (3) is built in the background beside the pip steps of (2): its build
# needs only the venv's interpreter, not the packages pip installs (ns-3.37's
# configure writes the same build.ninja and install rules with cppyy installed
# or not: the bindings are one Python file, copied either way).
# VTOPA_SETUP_TIMES=FILE appends each step's wall and CPU time to FILE
# (./vtopa bench setup uses it).
#
# Options:
#   --ns3-source PATH   build ns-3 from this tree or release tarball instead of
#                       Debian's ns3 source package (also: VTOPA_NS3_SOURCE)
#   -j, --jobs N        parallel compile jobs (default: all cores)
#   --rebuild-ns3       rebuild ns-3 even if the cache holds it
#   --quiet             print only what is being done, not what is already there
#   --with-mitsuba      also install Mitsuba 3 (vision's second renderer, optional:
#                       67 MB download, 206 MB installed; also VTOPA_WITH_MITSUBA=1)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"

NS3_ARGS=()
QUIET=0
while [ $# -gt 0 ]; do
  case "$1" in
    --ns3-source) NS3_ARGS+=(--ns3-source "$2"); export VTOPA_NS3_SOURCE="$2"; shift 2 ;;
    --ns3-source=*) NS3_ARGS+=(--ns3-source "${1#*=}"); export VTOPA_NS3_SOURCE="${1#*=}"; shift ;;
    -j|--jobs) NS3_ARGS+=(--jobs "$2"); shift 2 ;;
    --rebuild-ns3) NS3_ARGS+=(--rebuild); shift ;;
    --quiet) QUIET=1; shift ;;
    --with-mitsuba) export VTOPA_WITH_MITSUBA=1; shift ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "setup.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

say() { [ "$QUIET" = 1 ] || echo "$@"; }
as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }

# Step times for ./vtopa bench setup: wall (microseconds) and the CPU time of
# finished children (fields 16-17 of /proc/$$/stat, in clock ticks).
TICKS="$(getconf CLK_TCK)"
step_begin() {
  STEP_NAME="$1"; STEP_T0="${EPOCHREALTIME/./}"
  local st; read -ra st < "/proc/$$/stat"; STEP_C0=$(( st[15] + st[16] ))
}
step_end() {
  [ -n "${VTOPA_SETUP_TIMES:-}" ] || return 0
  local st; read -ra st < "/proc/$$/stat"
  local now="${EPOCHREALTIME/./}"
  printf '%s\t%s\t%s\t%s\n' "$STEP_NAME" $(( now - STEP_T0 )) \
    $(( (st[15] + st[16] - STEP_C0) * 1000000 / TICKS )) "$now" >> "$VTOPA_SETUP_TIMES"
}

# ---- 1. Debian packages ----------------------------------------------------
step_begin "Debian packages (check, install if missing)"
DEB_PACKAGES=(cmake ninja-build g++ ccache pkg-config python3-dev python3-venv
              nlohmann-json3-dev libsqlite3-dev libxml2-dev dpkg-dev bzip2 xz-utils
              chromium chromium-driver)
missing=()
for pkg in "${DEB_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
APT_UPDATED=0
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  as_root apt-get update -qq
  APT_UPDATED=1
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  say "setup: Debian packages present"
fi

# deb-src entries for 'apt-get source ns3', derived from the machine's own
# apt sources (only when ns-3 comes from Debian and none exist yet).
if [ -z "${VTOPA_NS3_SOURCE:-}" ] && ! grep -rqsE '^(deb-src|Types:.*deb-src)' /etc/apt/sources.list /etc/apt/sources.list.d/; then
  echo "setup: adding deb-src entries derived from the apt sources"
  tmp="$(mktemp)"
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] && sed -E 's/^Types:.*\bdeb\b.*$/Types: deb-src/' "$f" >> "$tmp" && echo >> "$tmp"
  done
  grep -qs '^Types: deb-src' "$tmp" && as_root cp "$tmp" /etc/apt/sources.list.d/vtopa-deb-src.sources
  if [ -f /etc/apt/sources.list ] && grep -qE '^deb ' /etc/apt/sources.list; then
    sed -n -E 's/^deb (.*)$/deb-src \1/p' /etc/apt/sources.list > "$tmp"
    as_root cp "$tmp" /etc/apt/sources.list.d/vtopa-deb-src.list
  fi
  rm -f "$tmp"
  as_root apt-get update -qq
  APT_UPDATED=1
fi
step_end

# ---- 2. Python virtual environment (and 3, ns-3, beside it) -------------------
PYTHON="${PYTHON:-python3}"
export PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}"
# ns-3 in the background while pip works: the compile keeps the cores busy
# while pip downloads and unpacks (its own process group, so that a failure or
# an interrupt of this script stops the whole build, compilers included).
NS3_PID=""
ns3_background() {
  local args=("${NS3_ARGS[@]}")
  [ "$QUIET" = 1 ] && args+=(--quiet)
  setsid .venv/bin/python -m harness.ns3_install "${args[@]}" &
  NS3_PID=$!
}
stop_ns3_background() {
  if [ -n "$NS3_PID" ] && kill -0 "$NS3_PID" 2>/dev/null; then
    kill -TERM -- "-$NS3_PID" 2>/dev/null || kill -TERM "$NS3_PID" 2>/dev/null || true
    wait "$NS3_PID" 2>/dev/null || true
  fi
}
trap stop_ns3_background EXIT
CACHE="${VTOPA_CACHE:-$HOME/.cache/vtopa}"
stamp=".venv/.requirements.sha256"
want="$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)"
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: creating .venv with the pinned requirements (a few minutes the first time)"
  step_begin "venv (python -m venv, pip upgrade)"
  [ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
  ns3_background
  .venv/bin/python -m pip install -q --upgrade pip
  step_end
  # Packages that come only as source: built once per Python and platform,
  # then every clone installs the wheel (pip's own cache may be off or pruned).
  WHEELS="$CACHE/wheels/$(.venv/bin/python -c 'import sys, sysconfig; print(f"cp{sys.version_info[0]}{sys.version_info[1]}-{sysconfig.get_platform()}")')"
  mkdir -p "$WHEELS"
  for name in cppyy-backend CPyCppyy cppyy; do
    pin="$(grep -iE "^${name}==" constraints.txt || true)"
    [ -n "$pin" ] || continue
    file="$(echo "${pin%%==*}" | tr '-' '_')-${pin##*==}-"
    shopt -s nocaseglob nullglob; built=("$WHEELS/$file"*.whl); shopt -u nocaseglob nullglob
    if [ ${#built[@]} -eq 0 ]; then
      echo "setup: building $pin into a wheel, once for this machine (CPyCppyy: 2.2 CPU-min of compiling)"
      step_begin "pip wheel $pin (compile)"
      .venv/bin/python -m pip wheel -q --no-deps --find-links "$WHEELS" -w "$WHEELS" -c constraints.txt "$pin"
      step_end
    fi
  done
  step_begin "pip install -r requirements.txt (wheels: download, unpack)"
  .venv/bin/python -m pip install -q --find-links "$WHEELS" -r requirements.txt -c constraints.txt
  step_end
  echo "$want" > "$stamp"
else
  say "setup: .venv up to date"
fi

# Vision's second renderer (docs/vision.md), only when asked: pinned here, not in requirements.txt.
if [ -n "${VTOPA_WITH_MITSUBA:-}" ] && ! .venv/bin/python -c 'import mitsuba' 2>/dev/null; then
  echo "setup: installing Mitsuba 3 (vision's second renderer)"
  .venv/bin/python -m pip install -q mitsuba==3.9.1 drjit==1.5.0
fi

# ---- 3 and 4. ns-3 and the project's ns-3 code -------------------------------
BUILD_ARGS=("${NS3_ARGS[@]}")
if [ -n "$NS3_PID" ]; then
  # The background build of ns-3 (step 2): wait for it.  Its CPU time is this
  # step's (a child's CPU is counted when it is waited for); its wall time is
  # the part of the build that pip's steps did not hide.
  step_begin "wait for the ns-3 build (run beside the venv and pip)"
  ns3_status=0
  wait "$NS3_PID" || ns3_status=$?
  NS3_PID=""
  step_end
  if [ "$ns3_status" != 0 ]; then
    echo "setup: the ns-3 build failed (above); run ./setup.sh again once it is fixed" >&2
    exit 1
  fi
  # built (or rebuilt) by now: the call below must not rebuild it again
  BUILD_ARGS=()
  for a in "${NS3_ARGS[@]}"; do [ "$a" = --rebuild ] || BUILD_ARGS+=("$a"); done
fi
[ "$QUIET" = 1 ] && BUILD_ARGS+=(--quiet)
step_begin "ns-3 and ns3-scripts (python -m harness build)"
.venv/bin/python -m harness build "${BUILD_ARGS[@]}"
step_end
