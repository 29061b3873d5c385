#!/usr/bin/env bash
# `make peers`: installs PySPH (requirements-peers.txt, every package pinned)
# into the venv given (default .venv) and touches VENV/.peers-installed. PySPH
# 1.0b2 is an sdist: pip builds it, and the sdists it needs (cyarray, compyle,
# Beaker), with Cython, each in an isolated build environment that
# PIP_CONSTRAINT pins to the same file, against the venv's numpy. It compiles
# its kernels at run time with gcc -fopenmp (checked by tools/ensure-system.sh)
# and needs Python's headers for that. When anything is missing or the install
# fails it says why in one line and exits 1; the full pip log stays in
# build/peers-install.log.
set -u
venv=${1:-.venv}
log=build/peers-install.log
mkdir -p build

if [ ! -x "$venv/bin/python" ]; then
  echo "sphbench: make peers: no Python at $venv/bin/python (make venv makes it)" >&2
  exit 1
fi
include=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])' 2>/dev/null)
if [ ! -f "$include/Python.h" ]; then
  echo "sphbench: make peers: PySPH compiles its kernels against Python's headers, and $venv's Python has none (no $include/Python.h; Debian: apt-get install python3-dev)" >&2
  exit 1
fi

echo "sphbench: installing PySPH 1.0b2 into $venv from requirements-peers.txt (pip builds it with Cython: about 7-12 minutes on 2 cores)" >&2
started=$(date +%s)
if ! PIP_CONSTRAINT=requirements-peers.txt "$venv/bin/python" -m pip install --disable-pip-version-check \
    -r requirements-peers.txt >"$log" 2>&1; then
  # pip's first top-level error says why (a version not found, a conflict, a wheel
  # that failed to build); else the last error line of a build's output.
  reason=$(grep -E '^ERROR:' "$log" | head -n 1)
  [ -n "$reason" ] || reason=$(grep -E '^ *(error|[A-Za-z.]*Error):' "$log" | tail -n 1 | sed 's/^ *//')
  echo "sphbench: make peers: PySPH could not be installed: ${reason:-pip failed} (full log: $log)" >&2
  exit 1
fi
echo "sphbench: PySPH installed in $(( $(date +%s) - started )) s (log: $log)" >&2
touch "$venv/.peers-installed"
