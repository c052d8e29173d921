"""Choose the Vulkan driver SAPIEN renders with, before ``sapien`` is imported.

SAPIEN needs a Vulkan device. The order of preference:

1. a user-set ``VK_ICD_FILENAMES`` (always respected);
2. an NVIDIA GPU (SAPIEN then finds its own ICD; forcing a CPU driver there would be wrong);
3. Mesa's lavapipe, if SAPIEN accepts it: Mesa 25 (Debian 12's ``bookworm-backports``) does and
   renders this project's scene several times faster than SwiftShader; Debian 12's own Mesa 22
   lacks ``descriptorBindingPartiallyBound`` and is refused;
4. Google's SwiftShader (shipped by Debian's ``chromium``), the slow fallback.

"Accepts" is checked, not guessed from a version: a short subprocess asks SAPIEN for a device
through that ICD. The answer is cached per (ICD file, driver library, SAPIEN version), so the
check costs about two seconds once per machine, not per process. Pixels differ between
renderers, so ``renderer().identity`` (kind and Vulkan API version of the driver) is part of
every dataset's identity.
"""

from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, MutableMapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

log = logging.getLogger(__name__)

LAVAPIPE_GLOBS = ("/usr/share/vulkan/icd.d/lvp_icd*.json", "/etc/vulkan/icd.d/lvp_icd*.json")
SWIFTSHADER_GLOBS = (
    "/usr/lib/chromium/vk_swiftshader_icd.json",
    "/usr/lib/*/chromium/vk_swiftshader_icd.json",
    "/usr/lib/chromium*/vk_swiftshader_icd.json",
    "/opt/google/chrome/vk_swiftshader_icd.json",
)
INSTALL_HINT = (
    "SAPIEN found no usable Vulkan device. Without a GPU, install Mesa 25's lavapipe "
    "(Debian 12: add the bookworm-backports suite, then `apt-get install -t bookworm-backports "
    "mesa-vulkan-drivers`; tools/setup.sh does this), or SwiftShader as a slower fallback "
    "(`apt-get install chromium`), or point VK_ICD_FILENAMES at a Vulkan ICD json whose device "
    "supports descriptorBindingPartiallyBound. Checked: {checked}"
)
#: Lines a CPU driver prints on stderr when SAPIEN creates its device; they mean nothing to a user.
DRIVER_NOISE = ("UNSUPPORTED: pProperties->pNext",)
PROBE_CODE = "import sapien; print(sapien.render.RenderSystem().device.name)"
CACHE_FILE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mmlang" / "vulkan-probe.json"


@dataclass(frozen=True)
class Renderer:
    """The chosen driver: ``kind`` (nvidia, lavapipe, swiftshader, other), its ICD file (None when
    SAPIEN picks one itself), and ``identity``, which names the pixels it makes."""

    kind: str
    icd: str | None
    identity: str

    def describe(self) -> str:
        where = f" ({self.icd})" if self.icd else ""
        return f"{self.identity}{where}"


def icd_kind(icd: str) -> str:
    """Which driver an ICD json loads, from its library's name."""
    try:
        library = json.loads(Path(icd).read_text())["ICD"]["library_path"]
    except (OSError, ValueError, KeyError, TypeError):
        library = Path(icd).name
    library = library.lower()
    for kind, token in (("lavapipe", "lvp"), ("swiftshader", "swiftshader"), ("nvidia", "nvidia")):
        if token in library:
            return kind
    return "other"


def icd_identity(icd: str) -> str:
    """``<kind> vulkan <api_version>`` of an ICD json (e.g. ``lavapipe vulkan 1.4.305``)."""
    try:
        version = json.loads(Path(icd).read_text())["ICD"]["api_version"]
    except (OSError, ValueError, KeyError, TypeError):
        version = "unknown"
    return f"{icd_kind(icd)} vulkan {version}"


def nvidia_identity() -> str | None:
    """``nvidia <driver version>`` when ``nvidia-smi`` sees a GPU, else None."""
    if shutil.which("nvidia-smi") is None:
        return None
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=driver_version", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    version = out.stdout.strip().splitlines()[0] if out.returncode == 0 and out.stdout.strip() else None
    return f"nvidia {version}" if version else None


def find_icds(patterns: Sequence[str]) -> list[str]:
    return [hit for pattern in patterns for hit in sorted(glob.glob(pattern))]


def _probe_key(icd: str) -> str:
    """What decides whether SAPIEN accepts an ICD: the json, its driver library, SAPIEN's version."""
    parts = [icd, str(Path(icd).stat().st_mtime_ns)]
    try:
        library = json.loads(Path(icd).read_text())["ICD"]["library_path"]
        resolved = Path(library) if Path(library).is_absolute() else Path(icd).parent / library
        if resolved.exists():
            parts.append(str(resolved.stat().st_mtime_ns))
        parts.append(library)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    try:
        parts.append(metadata.version("sapien"))
    except metadata.PackageNotFoundError:
        parts.append("no-sapien")
    return hashlib.sha1("|".join(parts).encode()).hexdigest()


def sapien_accepts(icd: str, cache_file: Path = CACHE_FILE) -> bool:
    """Whether SAPIEN finds a rendering device through ``icd`` (checked in a subprocess, cached)."""
    key = _probe_key(icd)
    try:
        cache = json.loads(cache_file.read_text())
    except (OSError, ValueError):
        cache = {}
    if key in cache:
        return bool(cache[key])
    env = {**os.environ, "VK_ICD_FILENAMES": icd}
    try:
        result = subprocess.run([sys.executable, "-c", PROBE_CODE], env=env, capture_output=True, timeout=120)
        accepted = result.returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        accepted = False
    log.debug("SAPIEN %s the Vulkan ICD %s", "accepts" if accepted else "refuses", icd)
    with contextlib.suppress(OSError):
        cache_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache_file.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({**cache, key: accepted}))
        tmp.replace(cache_file)
    return accepted


def choose_renderer(environ: Mapping[str, str], nvidia: Callable[[], str | None], lavapipe_icds: Sequence[str],
                    swiftshader_icds: Sequence[str], accepts: Callable[[str], bool]) -> Renderer:
    """The first usable driver in the module's order of preference (pure: no side effects)."""
    if environ.get("VK_ICD_FILENAMES"):
        icd = environ["VK_ICD_FILENAMES"]
        kind = icd_kind(icd)
        return Renderer(kind, icd, icd_identity(icd))
    gpu = nvidia()
    if gpu is not None:
        return Renderer("nvidia", None, gpu)
    checked = []
    for icd in [*lavapipe_icds, *swiftshader_icds]:
        if accepts(icd):
            return Renderer(icd_kind(icd), icd, icd_identity(icd))
        checked.append(icd)
    raise RuntimeError(INSTALL_HINT.format(checked=", ".join(checked) or "no lavapipe or SwiftShader ICD found"))


def select_vulkan_driver(environ: MutableMapping[str, str] = os.environ) -> Renderer:
    """Choose the driver and set ``VK_ICD_FILENAMES`` for it (inherited by worker processes)."""
    renderer = choose_renderer(environ, nvidia_identity, find_icds(LAVAPIPE_GLOBS), find_icds(SWIFTSHADER_GLOBS),
                               sapien_accepts)
    if renderer.icd is not None:
        environ["VK_ICD_FILENAMES"] = renderer.icd
    log.info("mmlang renderer: %s", renderer.describe())
    return renderer


@contextlib.contextmanager
def quiet_driver_stderr() -> Iterator[None]:
    """Drop the driver's known noise (written by C code straight to file descriptor 2) while the
    Vulkan device is created; every other line still reaches stderr."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as capture:
        os.dup2(capture.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            kept = [line for line in capture.read().decode(errors="replace").splitlines(keepends=True)
                    if not any(noise in line for noise in DRIVER_NOISE)]
            if kept:
                sys.stderr.write("".join(kept))
                sys.stderr.flush()


@functools.cache
def renderer() -> Renderer:
    """This process's driver, chosen (and ``VK_ICD_FILENAMES`` set) on first use: by
    ``mmlang.sim.engine`` before SAPIEN is imported, or by a dataset spec that names it."""
    return select_vulkan_driver()
