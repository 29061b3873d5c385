#!/usr/bin/env bash
# Checks the system tools sphbench needs and installs missing ones with
# apt-get (Debian) when run as root; otherwise says exactly what to install.
# `ensure-system.sh --optional TOOL...` also tries optional tools (ffmpeg for MP4
# animations, clang for make fuzz), warning instead of failing where it cannot.
set -euo pipefail

if [ "${1:-}" = "--optional" ]; then
  shift
  wanted=()
  for tool in "$@"; do
    command -v "$tool" >/dev/null 2>&1 || wanted+=("$tool")
  done
  if ((${#wanted[@]} == 0)); then
    exit 0
  fi
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "sphbench: installing optional system packages: ${wanted[*]}" >&2
    if apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${wanted[@]}" >&2; then
      exit 0
    fi
  fi
  echo "sphbench: warning: optional system packages missing: ${wanted[*]} (Debian: sudo apt-get install ${wanted[*]}); without ffmpeg animations are GIFs, without clang make fuzz cannot run" >&2
  exit 0
fi

missing=()
command -v gcc >/dev/null 2>&1 || missing+=(gcc)
command -v make >/dev/null 2>&1 || missing+=(make)
command -v python3 >/dev/null 2>&1 || missing+=(python3)
if command -v python3 >/dev/null 2>&1 && ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  missing+=(python3-venv)
fi
if command -v gcc >/dev/null 2>&1 && ! echo 'int main(void){return 0;}' | gcc -fopenmp -x c - -o /dev/null >/dev/null 2>&1; then
  missing+=(libgomp1)
fi

command -v g++ >/dev/null 2>&1 || missing+=(g++)
# Google Benchmark, for the kernel microbenchmarks (bin/sph-bench).
if [ ! -f /usr/include/benchmark/benchmark.h ] && [ ! -f /usr/local/include/benchmark/benchmark.h ]; then
  missing+=(libbenchmark-dev)
fi

if ((${#missing[@]} == 0)); then
  exit 0
fi
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "sphbench: installing missing system packages: ${missing[*]}" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >&2
else
  echo "sphbench: missing system packages: ${missing[*]}; install them (Debian: sudo apt-get install ${missing[*]}) and run make again" >&2
  exit 1
fi
