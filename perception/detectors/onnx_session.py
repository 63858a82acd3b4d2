"""One onnxruntime session the way every ONNX detector plugin opens it: the model file checked first (a clear
error naming the path), execution providers in order of preference filtered by what this onnxruntime offers
(TensorRT, CUDA, CPU), one intra-op pool of ``threads`` and no inter-op pool, and the provider that runs logged."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from perception.detectors.base import DetectorError

log = logging.getLogger(__name__)

DEFAULT_PROVIDERS = ("TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider")


def open_session(path: Path, providers: Sequence[str] | str, threads: int, who: str) -> Any:
    """The session of the model at ``path``; DetectorError for a missing, unreadable or invalid model, or when
    none of ``providers`` is available."""
    import onnxruntime as ort  # here, so the registry can list plugins without loading onnxruntime

    if not path.exists():
        raise DetectorError(f"no model file at {path}")
    if not path.is_file():
        raise DetectorError(f"{path} is not a model file (it is a directory or a special file)")
    try:
        with path.open("rb") as f:
            f.read(1)
    except OSError as exc:
        raise DetectorError(f"cannot read the model file {path}: {exc.strerror or exc}") from None
    if isinstance(providers, str):
        providers = [providers]
    available = ort.get_available_providers()
    chosen = [p for p in providers if (p[0] if isinstance(p, tuple | list) else p) in available]
    if not chosen:
        raise DetectorError(f"{path}: none of the execution providers {list(providers)} is available here; "
                            f"available: {available}")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    try:
        session = ort.InferenceSession(str(path), sess_options=opts, providers=chosen)
    except Exception as exc:  # onnxruntime raises its own types (InvalidProtobuf, Fail, InvalidGraph...)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DetectorError(f"{path} is not a readable ONNX model: {first[:300]}") from None
    log.info("%s: %s runs on %s (requested %s; available %s)", who, path.name, session.get_providers()[0],
             [p[0] if isinstance(p, tuple | list) else p for p in providers], available)
    return session
