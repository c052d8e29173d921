#!/usr/bin/env bash
# Set up mmlang on a fresh Debian machine: Vulkan driver (SwiftShader when no NVIDIA GPU),
# a virtual environment in .venv, and the package with its test extras. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

if ! command -v nvidia-smi >/dev/null 2>&1 && ! ls /usr/lib/chromium/vk_swiftshader_icd.json >/dev/null 2>&1; then
  echo "[setup] no NVIDIA driver: installing SwiftShader (Debian's chromium package) for SAPIEN"
  as_root apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium libvulkan1 >/dev/null
fi

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv

stamp=.venv/.mmlang-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "[setup] installing mmlang and its dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e '.[dev]'
  touch "$stamp"
fi
echo "[setup] ready: $(.venv/bin/python -c 'import mmlang.sim.vulkan as v; print(v.RENDERER)')"
