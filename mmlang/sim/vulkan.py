"""Choose the Vulkan driver SAPIEN renders with, before ``sapien`` is imported.

SAPIEN needs a Vulkan device. With an NVIDIA driver SAPIEN finds its own ICD; on a CPU-only
machine we point the loader at Google's SwiftShader (shipped by Debian's ``chromium``), since
Debian 12's lavapipe lacks features SAPIEN requires.
"""

from __future__ import annotations

import glob
import logging
import os
import shutil
import subprocess

log = logging.getLogger(__name__)

SWIFTSHADER_GLOBS = (
    "/usr/lib/chromium/vk_swiftshader_icd.json",
    "/usr/lib/*/chromium/vk_swiftshader_icd.json",
    "/usr/lib/chromium*/vk_swiftshader_icd.json",
    "/opt/google/chrome/vk_swiftshader_icd.json",
)
INSTALL_HINT = (
    "SAPIEN found no usable Vulkan device. On a machine without a GPU install SwiftShader with "
    "`sudo apt-get install chromium` (tools/setup.sh does this), or point VK_ICD_FILENAMES at a "
    "Vulkan ICD json that supports descriptorBindingPartiallyBound."
)


def _nvidia_present() -> bool:
    if shutil.which("nvidia-smi") is None:
        return False
    try:
        return subprocess.run(["nvidia-smi", "-L"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def find_swiftshader() -> str | None:
    """Path of SwiftShader's Vulkan ICD json, or None when it is not installed."""
    for pattern in SWIFTSHADER_GLOBS:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def select_vulkan_driver() -> str:
    """Set ``VK_ICD_FILENAMES`` if needed and return a description of the chosen renderer."""
    if os.environ.get("VK_ICD_FILENAMES"):
        choice = f"user-set VK_ICD_FILENAMES={os.environ['VK_ICD_FILENAMES']}"
    elif _nvidia_present():
        choice = "NVIDIA GPU Vulkan driver"
    else:
        icd = find_swiftshader()
        if icd is None:
            raise RuntimeError(INSTALL_HINT)
        os.environ["VK_ICD_FILENAMES"] = icd
        choice = f"SwiftShader CPU Vulkan ({icd})"
    log.info("mmlang renderer: %s", choice)
    return choice


RENDERER = select_vulkan_driver()
