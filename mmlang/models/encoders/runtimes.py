"""Where a frozen backbone's read-out runs: PyTorch eager (the default) or ONNX Runtime.

Eager under mmlang's kernel pin (``mmlang.kernels``) gives the same feature bytes on any x86-64
CPU with AVX2. ONNX Runtime computes the same read-out several times as fast on this kind of
CPU (docs/performance.md, "The frozen backbone in other runtimes"), within one fp16 step of
eager's features, but its kernels (MLAS) are chosen by the CPU with no switch to cap them: its
features are reproducible on one CPU, not across CPU generations. So it is an opt-in
(``model.encoders.vision.backbone.runtime=onnxruntime``) for runs that need speed more than
bitwise equality across machines; its caches are fingerprinted with its version and the CPU's
kernel-deciding flags, so a cache made on another CPU is never read as this one's.

ONNX Runtime comes with the ``runtime`` extra: ``pip install -e '.[runtime]'``.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from mmlang.provenance import cpu_identity

#: The runtimes a backbone's read-out may run in.
RUNTIMES = ("eager", "onnxruntime")
INSTALL = "pip install -e '.[runtime]'"


def check_runtime(runtime: str) -> None:
    """Refuse an unknown runtime, or ONNX Runtime where it is not installed, before any data work."""
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime={runtime!r}: choose one of {list(RUNTIMES)}")
    if runtime == "onnxruntime":
        try:
            import onnxruntime  # noqa: F401
            import onnxscript  # noqa: F401
        except ImportError as error:
            raise ImportError(f"runtime=onnxruntime needs {error.name}, which is not installed: {INSTALL}") from error


def runtime_identity(runtime: str) -> dict[str, Any]:
    """What a runtime adds to a feature cache's fingerprint: nothing for eager (its kernels are
    in the fingerprint already), ONNX Runtime's version and the CPU flags its kernels follow."""
    if runtime == "eager":
        return {}
    return {"runtime": f"onnxruntime {metadata.version('onnxruntime')}",
            "cpu_kernel_flags": cpu_identity()["kernel_flags"]}


class ReadOutModule(nn.Module):
    """A backbone's ``read_out`` as a module, for ONNX export and ``torch.compile``."""

    def __init__(self, read_out: Callable[[Tensor], Tensor]) -> None:
        super().__init__()
        self.read_out = read_out

    def forward(self, images: Tensor) -> Tensor:
        return self.read_out(images)


class OnnxReadOut:
    """``read_out`` exported to ONNX (a dynamic frame count) and run by ONNX Runtime on the CPU
    with torch's intra-op thread count. One session per input size, made at its first call (the
    export takes seconds, once per process); sessions are not pickled (remade after)."""

    def __init__(self, read_out: Callable[[Tensor], Tensor]) -> None:
        self.module = ReadOutModule(read_out).eval()
        self._sessions: dict[tuple[int, ...], Any] = {}

    def __call__(self, images: Tensor) -> Tensor:
        shape = tuple(images.shape[1:])
        if shape not in self._sessions:
            self._sessions[shape] = self._session(shape)
        out = self._sessions[shape].run(None, {"images": images.detach().cpu().float().numpy()})[0]
        return torch.from_numpy(out).to(images.device)

    def _session(self, shape: tuple[int, ...]) -> Any:
        import onnxruntime

        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads, options.inter_op_num_threads = torch.get_num_threads(), 1
        with tempfile.TemporaryDirectory() as folder:  # the session reads the model (and its weights' file) whole
            path = Path(folder) / "read_out.onnx"
            torch.onnx.export(self.module, (torch.zeros(2, *shape),), str(path), dynamo=True, verbose=False,
                              input_names=["images"], output_names=["features"],
                              dynamic_shapes=({0: torch.export.Dim("frames")},))
            return onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_sessions": {}}
