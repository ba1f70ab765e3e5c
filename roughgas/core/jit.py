"""How roughgas compiles: numba's ``njit`` with one set of options, and a disk cache of its own.

One abstraction: :func:`jit`, the decorator every compiled function of the project goes
through.  Options: never fastmath (NaN checks and the engines' bit-for-bit agreement depend on
it); no NRT (``_nrt=False``: the kernels allocate nothing, and with it a third of the fast
engine's time went to atomic reference counts of array arguments, measured with perf);
``error_model="numpy"`` (a float division by zero gives inf or nan as IEEE says instead of a
check before every division, +3 % in chunk medians; no kernel divides by zero on a valid
state); ``ROUGHGAS_BOUNDSCHECK=1`` adds index checks (slow; for debugging and one test).

The cache: numba keys a cached function by its own file only, not by the files of the functions
it calls, so a change to ``core/physics.py`` once loaded stale machine code for the kernels.
Compiled functions of the project are therefore cached under
``~/.cache/roughgas/numba-<fingerprint>`` (``$NUMBA_CACHE_DIR/roughgas-numba-<fingerprint>``
where that is set), the fingerprint covering the function's file and every project source it
imports (:mod:`.sources`, found automatically).  This takes a cache locator that answers only for
the project's own files; numba's global configuration (``numba.config.CACHE_DIR``) is left alone
for other code in the same process.

Compilation is one process at a time per module (a variant is a module of its own), under a
file lock in the cache folder: processes started together on a cold cache (an ensemble's
workers, the test suite's) would otherwise each compile the same functions; the ones that wait
load the machine code the first one saved.
"""
from __future__ import annotations

import fcntl
import functools
import importlib.util
import os
import sys
from pathlib import Path

import numba
from llvmlite import ir
from numba.core import caching, cgutils, types
from numba.core.compiler_lock import global_compiler_lock
from numba.core.dispatcher import Dispatcher
from numba.extending import intrinsic

from . import sources

__all__ = ["jit", "prefetch", "JIT_OPTIONS", "cache_root", "cache_folder", "VARIANT_PREFIX", "variant_source",
           "load_variant"]

BOUNDSCHECK = bool(int(os.environ.get("ROUGHGAS_BOUNDSCHECK", "0") or 0))
JIT_OPTIONS = dict(cache=True, _nrt=False, error_model="numpy", boundscheck=BOUNDSCHECK)
#: generated modules (the fast engine's variants) are named so, and depend on their template
VARIANT_PREFIX = "roughgas_variant_"


def cache_root() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "roughgas"


def _extra() -> bytes:
    return f"{numba.__version__}|{sys.version}|{int(BOUNDSCHECK)}".encode()


_MODULE_OF_FILE: dict[str, str] = {}


@functools.lru_cache(maxsize=None)
def cache_folder(module: str) -> Path:
    """The cache folder for the compiled functions of project module ``module``."""
    prefix = "roughgas-numba-" if os.environ.get("NUMBA_CACHE_DIR") else "numba-"
    return cache_root() / f"{prefix}{sources.fingerprint([module], _extra())}"


def register_generated(path: Path, template_module: str):
    """A generated source file whose compiled code depends on what ``template_module`` does."""
    _MODULE_OF_FILE[str(Path(path).resolve())] = template_module


@functools.lru_cache(maxsize=1)
def _modules():
    return tuple(sources.project_modules())


def _project_module(py_file: str) -> str | None:
    p = str(Path(py_file).resolve())
    if p in _MODULE_OF_FILE:
        return _MODULE_OF_FILE[p]
    for name in _modules():
        f = sources.module_file(name)
        if f is not None and str(f.resolve()) == p:
            _MODULE_OF_FILE[p] = name
            return name
    return None


class _ProjectCacheLocator(caching.UserProvidedCacheLocator):
    """numba's user-provided-directory locator, with the folder chosen per project file and
    answering for nothing else."""

    def __init__(self, py_func, py_file, folder):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(folder / self.get_suitable_cache_subpath(py_file))

    @classmethod
    def from_function(cls, py_func, py_file):
        module = _project_module(py_file)
        if module is None or not os.path.exists(py_file):
            return None
        self = cls(py_func, py_file, cache_folder(module))
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


_impl = getattr(caching, "_CacheImpl", None) or caching.CacheImpl
if _ProjectCacheLocator not in _impl._locator_classes:
    _impl._locator_classes.insert(0, _ProjectCacheLocator)


def jit(fn=None, **options):
    """``numba.njit`` with the project's options (see the module docstring)."""
    opts = {**JIT_OPTIONS, **options}
    if fn is None:
        return lambda f: jit(f, **options)
    disp = numba.njit(**opts)(fn)
    module = fn.__module__
    _one_at_a_time(disp, module, lambda: _module_lock_path(module))
    return disp


def variant_source(template: Path, flags: dict, law: str, laws) -> str:
    """The text of a variant: ``template`` with each ``NAME = False  # @flag`` line set from
    ``flags`` and the ``LAW = "constant_restitution"  # @law`` line set to ``law``.  Refuses
    (RuntimeError) if a line is not found exactly once or the law is not in ``laws``: a
    substitution that silently does not take place would compile the wrong physics."""
    text = Path(template).read_text()
    for name, value in flags.items():
        line = f"{name} = False  # @flag"
        if text.count(line) != 1:
            raise RuntimeError(f"variant template {template}: the flag line '{line}' occurs "
                               f"{text.count(line)} times, not once")
        text = text.replace(line, f"{name} = {bool(value)}  # @flag")
    line = 'LAW = "constant_restitution"  # @law'
    if text.count(line) != 1:
        raise RuntimeError(f"variant template {template}: the law line '{line}' is missing")
    if law not in laws:
        raise RuntimeError(f"unknown collision law {law!r}")
    return text.replace(line, f"LAW = {law!r}  # @law")


def load_variant(text: str, template_module: str, tag: str):
    """Write a variant's text into the cache folder of its template, as a module of its own (so
    that numba caches its machine code on disk; closures over compiled functions would be
    recompiled in every process), and import it."""
    folder = cache_folder(template_module)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{VARIANT_PREFIX}{tag}.py"
    if not path.exists() or path.read_text() != text:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    register_generated(path, template_module)
    spec = importlib.util.spec_from_file_location(f"{VARIANT_PREFIX}{tag}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    _compile_one_at_a_time(mod, path.with_suffix(".compile.lock"))
    return mod


class _CompileLock:
    """numba's compiler lock (re-entrant; one thread of a process compiles at a time), then an
    exclusive lock on a file, taken at the outermost entry of the thread that holds numba's:
    every thread takes the two in this order, so that two threads of one process (a dask
    worker's) cannot each hold one and wait for the other.  Re-entrant, as a kernel's callees
    compile inside its own compilation.  The file is named at the first use; None (no cache
    folder, or an unwritable one) or a file system without locks: numba's lock only."""

    def __init__(self, path_fn):
        self.path_fn = path_fn
        self.depth = 0
        self.fd = None

    def __enter__(self):
        global_compiler_lock.acquire()
        if self.depth == 0:
            try:
                path = self.path_fn()
                fd = None if path is None else os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError:
                fd = None
            if fd is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX)
                except OSError:         # a file system without locks: compile unlocked
                    os.close(fd)
                    fd = None
                except BaseException:   # Ctrl-C while waiting
                    os.close(fd)
                    global_compiler_lock.release()
                    raise
            self.fd = fd
        self.depth += 1
        return self

    def __exit__(self, *exc):
        self.depth -= 1
        if self.depth == 0 and self.fd is not None:
            os.close(self.fd)   # releases the flock
            self.fd = None
        global_compiler_lock.release()


#: one lock per module (a variant is a module of its own)
_LOCKS: dict[str, _CompileLock] = {}


def _module_lock_path(module: str):
    if module not in _modules():
        return None
    folder = cache_folder(module)
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{module}.compile.lock"


def _one_at_a_time(disp, module: str, path_fn):
    """Make ``disp`` compile under the lock of its module, across processes: a process that
    needs machine code another one is compiling waits for it and then loads it from the disk
    cache instead of compiling it too.  numba compiles a function at its first call with new
    argument types through ``Dispatcher.compile``, and a callee through the same method while
    its caller is typed; that method looks in the disk cache first.  Measured on 2026-12-22 in
    a cold run of the test suite: processes started together (a pool of two, the two test
    workers) compiled the same functions at the same time; of 990.8 CPU-seconds of compilation,
    669.9 were each function compiled once."""
    lock = _LOCKS.get(module)
    if lock is None:
        lock = _LOCKS[module] = _CompileLock(path_fn)
    disp.compile = functools.partial(_locked_compile, lock, disp.compile)


def _compile_one_at_a_time(mod, lock_path: Path):
    """:func:`_one_at_a_time` for every compiled function defined in a variant module."""
    for value in vars(mod).values():
        if isinstance(value, Dispatcher) and value.py_func.__module__ == mod.__name__:
            _one_at_a_time(value, mod.__name__, lambda: lock_path)


def _locked_compile(lock, compile_, sig):
    with lock:
        return compile_(sig)


@intrinsic
def prefetch(typingctx, arr, idx):
    """A hint to the processor to bring the cache line of arr[idx] (1D) or arr[idx, 0] (2D)
    into the cache (LLVM's llvm.prefetch, read, high locality): no effect on any value, only
    on when memory is read.  The DSMC loop issues it for the trials and candidates some steps
    ahead, the fast engine for the cells of a scan and the tree path of an event at large N."""
    if not isinstance(arr, types.Array) or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        index = context.cast(builder, args[1], signature.args[1], types.intp)
        indices = [index] + [context.get_constant(types.intp, 0)] * (aryty.ndim - 1)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, indices, wraparound=False)
        i32 = ir.IntType(32)
        vptr = builder.bitcast(ptr, ir.IntType(8).as_pointer())
        fnty = ir.FunctionType(ir.VoidType(), [vptr.type, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [vptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return sig, codegen
