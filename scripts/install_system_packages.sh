#!/usr/bin/env bash
# Install the Debian packages hcsflow needs (envs/debian-packages.txt: the one list, with what
# each is for), only those that are missing, quietly; and Python 3 with its venv module when no
# python3.11 or python3 can make a virtualenv. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=()
while read -r package check _; do
    case "$package" in ""|\#*) continue ;; esac
    if [ "$check" = "dpkg" ]; then
        dpkg -s "$package" >/dev/null 2>&1 || missing+=("$package")
    else
        command -v "$check" >/dev/null 2>&1 || missing+=("$package")
    fi
done < envs/debian-packages.txt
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
