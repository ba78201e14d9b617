#!/usr/bin/env bash
# Install the Debian packages hcsflow needs, only when missing (idempotent and quiet):
# LIGGGHTS (CFD-DEM), OpenFOAM v1912 (KT-TFM), Python's venv module, Mesa's EGL, with which
# the VTK wheel renders the 3D pictures off-screen without a display (hcsflow.figures.snapshot),
# Chromium, in which the tests open the report (tests/test_report.py), and SLURM with munge, of
# which tests/test_slurm.py starts a one-node cluster for the profile profiles/slurm.
set -euo pipefail

missing=()
command -v liggghts >/dev/null 2>&1 || missing+=(liggghts)
dpkg -s libliggghts3 >/dev/null 2>&1 || missing+=(libliggghts3)
command -v reactingTwoPhaseEulerFoam >/dev/null 2>&1 || missing+=(openfoam)
command -v mpirun >/dev/null 2>&1 || missing+=(openmpi-bin)
command -v make >/dev/null 2>&1 || missing+=(make)
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri slurm-wlm munge; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
py=$(command -v python3.11 || command -v python3 || true)
if [ -z "$py" ]; then
    missing+=(python3 python3-venv)
elif ! "$py" -c "import ensurepip, venv" >/dev/null 2>&1; then
    missing+=(python3-venv)
fi

if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi
echo "installing Debian packages: ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
    sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
