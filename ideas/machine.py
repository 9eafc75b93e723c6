"""The machine a run trains on, recorded with every run: throughput and bf16 results depend on it, so a number read
back from MLflow can say which machine it came from."""

import os
import platform
from pathlib import Path

import torch

CPUINFO = Path("/proc/cpuinfo")


def cpu_has_native_bf16() -> bool:
    """Whether this CPU computes bf16 natively (AVX-512 BF16), as torch detects it."""
    native = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
    return bool(native and native())


def cpu_model(cpuinfo: Path = CPUINFO) -> str:
    """The CPU's model name (``model name`` of ``/proc/cpuinfo``; where there is none, what ``platform`` says)."""
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    return platform.processor() or platform.machine() or "unknown CPU"


def describe(device: torch.device) -> str:
    """One line naming the machine: e.g. ``AMD EPYC, 2 CPUs, native bf16: no, torch 2.13.0+cpu``, and the GPU
    when ``device`` is one."""
    bf16 = "yes" if cpu_has_native_bf16() else "no"
    line = f"{cpu_model()}, {os.cpu_count()} CPUs, native bf16: {bf16}, torch {torch.__version__}"
    if device.type == "cuda":
        line += f", GPU {torch.cuda.get_device_name(device)}"
    return line
