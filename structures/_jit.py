"""Optional native compilation of the CasADi element functions, cached on disk.

The CasADi virtual machine evaluates the element functions correctly everywhere; where a C compiler
is found, the same functions are also generated as C, compiled once (``-O1``) into
``$AEROWARP_CACHE`` (default ``~/.cache/aerowarp``) and loaded as CasADi externals, which evaluate
several times faster (measured ratios in ``docs/beam.md``). The cache key is a hash of the generated source, so a change of the
equations or of CasADi compiles anew. ``AEROWARP_JIT=0`` turns this off.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

log = logging.getLogger(__name__)


def _compiler() -> str | None:
    if os.environ.get("AEROWARP_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
        return None
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _cache_dir() -> Path:
    root = os.environ.get("AEROWARP_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "aerowarp")
    path = Path(root) / "casadi"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiled(function: ca.Function) -> ca.Function:
    """``function`` as a compiled external if a compiler is available, else unchanged."""
    cc = _compiler()
    if cc is None:
        return function
    try:
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / f"{function.name()}.c"
            gen = ca.CodeGenerator(src.name, {"with_header": False})
            gen.add(function)
            gen.generate(tmp + os.sep)
            text = src.read_text()
        key = hashlib.sha256((text + ca.__version__).encode()).hexdigest()[:16]
        lib = _cache_dir() / f"{function.name()}_{key}.so"
        if not lib.exists():
            with tempfile.TemporaryDirectory() as tmp:
                c_file = Path(tmp) / "f.c"
                c_file.write_text(text)
                out = Path(tmp) / "f.so"
                subprocess.run([cc, "-O1", "-fPIC", "-shared", str(c_file), "-o", str(out)],
                               check=True, capture_output=True)
                tmp_lib = lib.with_suffix(f".{os.getpid()}.tmp")
                shutil.copy(out, tmp_lib)
                os.replace(tmp_lib, lib)
            log.info("compiled %s into %s", function.name(), lib)
        return ca.external(function.name(), str(lib))
    except (OSError, subprocess.CalledProcessError, RuntimeError) as err:  # fall back to the VM
        log.warning("could not compile %s (%s); using the CasADi virtual machine", function.name(), err)
        return function
