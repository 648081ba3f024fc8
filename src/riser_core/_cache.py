"""Keep numba's on-disk cache of this package's kernels honest across modules.

numba decides whether a cached compilation is fresh from the stamp (mtime, size) of the one source file
that defines the function. Our kernels read index constants and law code from other modules (tables/layouts.py,
tables/registry.py, control/laws.py, plant/actuator.py): an edit there would leave plant/fd_kernels.py's cache
"fresh" with the old indices baked in, and columns would misalign silently. So every function of this package,
in any of its sub-folders, is cached with a stamp that also carries a digest of all the package's modules
(every sub-folder included): any edit to any of them recompiles.

Every kernel module imports this module before numba (and so before any @njit); numba itself is imported
here first (`_import_numba`).

Done by putting locators of our own in front of numba's (numba.core.caching.CacheImpl._locator_classes; a
private list of numba 0.68, pinned in the lock): they answer only for files of this package and otherwise
behave exactly like numba's own (same cache directories, NUMBA_CACHE_DIR honoured).
"""
from __future__ import annotations

import hashlib
import os
import sys
from functools import lru_cache
from pathlib import Path

from . import jitable

PACKAGE_DIR = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def sources_digest() -> str:
    """sha256 over the paths (relative to the package) and bytes of every module of the package and its
    sub-folders."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def in_package(py_file: str) -> bool:
    """Is `py_file` a module of this package (top level or any sub-folder)?"""
    return PACKAGE_DIR in Path(py_file).resolve().parents


def _install() -> None:
    from numba.core import caching

    class _PackageStamp:
        """Answer only for this package's files; stamp = numba's own stamp plus the package digest."""

        @classmethod
        def from_function(cls, py_func, py_file):
            if not in_package(py_file):
                return None
            return super().from_function(py_func, py_file)  # type: ignore[misc]

        def get_source_stamp(self):
            return (super().get_source_stamp(), sources_digest())  # type: ignore[misc]

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    ours = [type(f"Riser{base.__name__}", (_PackageStamp, base), {}) for base in bases]
    locators: list = caching.CacheImpl._locator_classes
    if not any(getattr(c, "__name__", "").startswith("Riser") for c in locators):
        locators[:0] = ours


def _import_numba() -> None:
    """Import numba without its optional coverage hook unless a coverage measurement may be running.

    numba imports `coverage` at its own import when that package is installed (numba.misc.coverage_support, so
    that lines it compiles reach a running measurement). coverage is in the lock (pytest-cov, which colcon needs,
    requires it), and importing it costs ~0.1 s of CPU in every process that imports numba: each node (part of
    its start-up), each command line run, each sweep worker, a few hundred processes in a suite run. So numba is
    imported here, first, with `coverage` hidden for the duration of that import, unless coverage is imported
    already (pytest-cov) or COVERAGE_PROCESS_START is set (coverage's measurement of subprocesses). `import
    coverage` works as usual afterwards; only numba's hook is off in such a process."""
    if "numba" in sys.modules or "coverage" in sys.modules or os.environ.get("COVERAGE_PROCESS_START"):
        return
    sys.modules["coverage"] = None  # type: ignore[assignment]  # `import coverage` raises ImportError meanwhile
    try:
        import numba  # noqa: F401
    finally:
        if "coverage" in sys.modules and sys.modules["coverage"] is None:
            del sys.modules["coverage"]


def _skip_scipy_at_registry_load() -> None:
    """Spare every process that loads a kernel the import of all of scipy.linalg (~85 modules, 0.29 s of CPU).

    The first compile or cache load of a process loads numba's implementation registries
    (CPUContext.load_additional_registries), which imports numba.np.arraymath, whose module level asks whether
    scipy's BLAS bindings are importable (`_HAVE_BLAS`, from `import scipy.linalg.cython_blas`: all of
    scipy.linalg). That answer decides one thing, how np.convolve and np.correlate compile (BLAS or a plain
    loop); no kernel of this package calls either (tests/core/test_numba_import.py checks). So the registries are
    loaded with scipy.linalg.cython_blas hidden, unless scipy.linalg is imported already (then the check costs
    nothing and keeps its real answer). np.dot, `@` and np.linalg in a kernel are unaffected: numba imports
    scipy's BLAS when it compiles such a call, not hidden then. The numba version is pinned in the lock."""
    from numba.core import cpu

    load = cpu.CPUContext.load_additional_registries
    if getattr(load, "_riser_wrapped", False):
        return

    def load_additional_registries(self) -> None:
        name = "scipy.linalg.cython_blas"
        if "scipy.linalg" in sys.modules or name in sys.modules:
            return load(self)
        sys.modules[name] = None  # type: ignore[assignment]  # `import scipy.linalg.cython_blas` raises ImportError
        try:
            return load(self)
        finally:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]

    load_additional_registries._riser_wrapped = True  # type: ignore[attr-defined]
    cpu.CPUContext.load_additional_registries = load_additional_registries  # type: ignore[method-assign]


_import_numba()
_install()
_skip_scipy_at_registry_load()
jitable.register_pending()  # the plain-Python functions the kernels call (riser_core.jitable)
