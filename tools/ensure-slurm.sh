#!/usr/bin/env bash
# make slurm-test's set-up: Debian's slurm-wlm (slurmctld, slurmd, the client commands) and
# munge, installed with apt-get where they are missing and this is root on Debian. Where that
# cannot be done it says why in one line and exits 0: tests/slurm then skips with that reason
# (it finds the commands missing), and the rest of the suite runs.
set -euo pipefail

needed=()
for tool in slurmctld slurmd sbatch scontrol munged; do
  command -v "$tool" >/dev/null 2>&1 || needed+=("$tool")
done
if ((${#needed[@]} == 0)); then
  exit 0
fi
if [ "$(id -u)" != 0 ]; then
  echo "sphbench: slurm-test: ${needed[*]} missing and not root: the SLURM tests will skip (Debian: sudo apt-get install slurm-wlm munge)" >&2
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "sphbench: slurm-test: ${needed[*]} missing and no apt-get (not Debian): the SLURM tests will skip (install SLURM and munge)" >&2
  exit 0
fi
echo "sphbench: installing slurm-wlm and munge for the SLURM tests" >&2
# The packages' own services are not started here (policy-rc.d 101): the tests start their own
# daemons, by PID, and stop exactly those.
policy=/usr/sbin/policy-rc.d
made_policy=
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod +x "$policy" && made_policy=1
fi
status=0
apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >&2 || status=$?
if [ -n "$made_policy" ]; then
  rm -f "$policy"
fi
if [ "$status" != 0 ]; then
  echo "sphbench: slurm-test: apt-get could not install slurm-wlm and munge (exit $status): the SLURM tests will skip" >&2
fi
exit 0
