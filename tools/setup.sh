#!/usr/bin/env bash
# Set up mmlang on a fresh Debian machine: a Vulkan driver for SAPIEN, a virtual environment in
# .venv, and the package with its test extras and ONNX Runtime (the opt-in backbone runtime the
# tests check). Idempotent and quiet on a second run.
# Without an NVIDIA GPU the renderer is Mesa's lavapipe, the newest the distribution offers
# (Debian 12: from bookworm-backports; its own Mesa 22 is refused by SAPIEN); SwiftShader
# (Debian's chromium) is installed only if SAPIEN accepts no lavapipe.
set -euo pipefail
cd "$(dirname "$0")/.."

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }
apt_install() { as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null; }
have_nvidia() { command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; }
mesa_version() { dpkg-query -W -f '${Version}' mesa-vulkan-drivers 2>/dev/null || true; }

if ! have_nvidia && ! dpkg --compare-versions "$(mesa_version)" ge 25 2>/dev/null; then
  suite=()
  if grep -q '^VERSION_CODENAME=bookworm' /etc/os-release 2>/dev/null; then
    if ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
      echo "[setup] adding Debian's bookworm-backports suite (Mesa 25's lavapipe)"
      printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
        | as_root tee /etc/apt/sources.list.d/bookworm-backports.sources >/dev/null
    fi
    suite=(-t bookworm-backports)
  fi
  echo "[setup] no NVIDIA driver: installing lavapipe (mesa-vulkan-drivers ${suite[*]:-}) for SAPIEN"
  as_root apt-get update -qq
  apt_install "${suite[@]}" mesa-vulkan-drivers libvulkan1
fi

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv

stamp=.venv/.mmlang-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  # torch with torchvision from PyPI is a CUDA build: the venv takes about 6.5 GB, and the
  # tests write about 2 GB more under the temp dir. Say so before pip fails halfway.
  read -r free_gb mount < <(df -P -k . | awk 'NR == 2 {print int($4 / 1048576), $6}')
  if [ "$free_gb" -lt 9 ]; then
    echo "[setup] only ${free_gb} GB free on ${mount}: .venv and the tests need about 9 GB" >&2
    exit 1
  fi
  echo "[setup] installing mmlang and its dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e '.[dev,runtime]'
  touch "$stamp"
fi

renderer() { .venv/bin/python -c 'import mmlang.sim.vulkan as v; print(v.renderer().describe())' 2>/dev/null; }
if ! chosen=$(renderer); then
  echo "[setup] SAPIEN accepts no lavapipe here: installing SwiftShader (Debian's chromium) as the fallback"
  as_root apt-get update -qq
  apt_install chromium libvulkan1
  chosen=$(renderer) || { .venv/bin/python -c 'import mmlang.sim.vulkan as v; v.renderer()'; exit 1; }
fi
echo "[setup] ready: renderer $chosen"
