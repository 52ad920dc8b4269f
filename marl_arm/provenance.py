"""Where a figure came from: the machine, the package versions and the git commit."""
from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import os
import platform
import posixpath
import subprocess

PACKAGES = ("marl-arm", "pybullet", "numpy", "gymnasium", "pettingzoo", "torch", "torchrl",
            "tensordict", "supersuit")

# The checkout (or installed tree) this package lies in: where git and the code hash look.
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def machine_info() -> dict:
    """CPU model, its widest vector instructions torch uses (`cpu_capability`: "AVX2",
    "AVX512", ...; a bfloat16 encoder is fast only with AVX-512 BF16 or AMX, `bfloat16_native`),
    the kind of CPU seeded runs are bit-identical on (`numerics_kind`), logical cores, memory
    (GiB), OS and Python of this machine."""
    cpu = _cpuinfo("model name", platform.processor() or platform.machine())
    memory_gib = None
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory_gib = round(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**30, 1)
    try:  # the reference venv (benchmarks/reference_kukadiverse.py) has no torch
        import torch
    except ImportError:
        capability, native = None, None
    else:
        capability, native = torch.backends.cpu.get_cpu_capability(), bfloat16_native()
    return {"cpu": cpu, "cpu_capability": capability, "bfloat16_native": native,
            "numerics_kind": None if capability is None else numerics_kind(),
            "logical_cores": os.cpu_count(),
            "usable_cores": len(os.sched_getaffinity(0)), "memory_gib": memory_gib,
            "os": platform.platform(), "python": platform.python_version()}


def numerics_kind() -> str:
    """The CPU vendor and the widest vector instructions torch dispatches to, e.g.
    "GenuineIntel-AVX512" or "AuthenticAMD-AVX2".

    Seeded runs are bit-identical across processes on one kind of CPU, not across kinds: numpy,
    OpenBLAS and torch pick their kernels by CPU (AVX-512 or AVX2 transcendental functions,
    OpenBLAS's Haswell/SkylakeX/Zen kernels), and the last bits of their results differ. The
    recorded reference episodes and curves of the tests are kept per kind.
    """
    import torch

    vendor = _cpuinfo("vendor_id", platform.machine())
    return f"{vendor}-{torch.backends.cpu.get_cpu_capability()}"


def _cpuinfo(field: str, default: str) -> str:
    """The first `field` of /proc/cpuinfo (`default` where there is none, as off Linux)."""
    try:
        with open("/proc/cpuinfo") as stream:
            return next(line.split(":", 1)[1].strip() for line in stream
                        if line.startswith(field))
    except (OSError, StopIteration):
        return default


def bfloat16_native() -> bool:
    """Whether this CPU computes bfloat16 in hardware (AVX-512 BF16 or AMX); without it,
    oneDNN emulates it, several times slower than float32 (decisions.md)."""
    import torch

    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict:
    """Installed versions of `names` (by default the packages the figures depend on; None when
    absent)."""
    versions = {}
    for name in names:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_commit(root: str | None = None) -> str | None:
    """The commit of the working tree at `root` (default: this checkout), with `-dirty` when
    files it tracks outside `results/` have uncommitted changes (a study in flight rewrites its
    own tables there: that is not a change of the code that trains it)."""
    root = root or REPO_ROOT
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)results"],
                               cwd=root, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return commit + ("-dirty" if dirty.strip() else "")


# What a result depends on: the simulator, the tasks, the envs, the networks, the learners and
# the evaluation, and the reference controllers. Not the harness that plans studies and draws
# their tables (`marl_arm/bench`), the CLI or the provenance itself: a change there leaves every
# trained number as it was, and a run's configuration is recorded beside it anyway.
TRAINING_CODE = ("marl_arm/envs", "marl_arm/evaluation.py", "marl_arm/models", "marl_arm/robots",
                 "marl_arm/sim", "marl_arm/tasks", "marl_arm/trainers", "baselines")
# Of the algorithms, a run depends on its own only (`code_hash(algo)`): the modules its
# algorithm and config classes are defined in, along their bases. The registry is not code a
# run executes differently when another algorithm is added.
ALGORITHMS_DIR = os.path.join("marl_arm", "trainers", "algorithms")
SHARED_ALGORITHM_FILES = ("base.py",)


def code_hash(algo: str | None = None) -> str:
    """SHA-256 of the training code a run of `algo` executes (paths and contents, in sorted
    order): every `.py` file of `TRAINING_CODE` outside the algorithms, `base.py`, and the
    modules of `algo`'s classes; without `algo` (baselines, study metadata), none of theirs.

    Read from the files themselves, so it needs no git and tells uncommitted code apart too.
    """
    root = REPO_ROOT
    files = {}
    for path in set(_training_files(root)) | set(_algorithm_files(root, algo)):
        with open(path, "rb") as stream:
            files[os.path.relpath(path, root).replace(os.sep, "/")] = stream.read()
    return _digest(files)


def code_hash_at(commit: str, algo: str | None = None, root: str | None = None) -> str | None:
    """`code_hash(algo)` of the training code `commit` holds, read from git without checking it
    out (the files git tracks there; `algo`'s modules as the registry here names them), or
    None where git cannot tell (no git, a commit the clone lacks)."""
    root = root or REPO_ROOT
    try:
        listing = subprocess.run(["git", "ls-tree", "-r", "--name-only", commit, "--",
                                  *TRAINING_CODE], cwd=root, capture_output=True, check=True)
        paths = [path for path in listing.stdout.decode().splitlines()
                 if _is_training_file(path) or path in algorithm_modules(algo)]
        blobs = subprocess.run(["git", "cat-file", "--batch"], cwd=root, capture_output=True,
                               check=True,
                               input="".join(f"{commit}:{path}\n" for path in paths).encode())
    except (OSError, subprocess.CalledProcessError):
        return None
    files, out, at = {}, blobs.stdout, 0
    for path in paths:  # each blob: "<sha> blob <size>\n", its bytes, "\n"
        header_end = out.index(b"\n", at)
        size = int(out[at:header_end].split()[2])
        files[path] = out[header_end + 1:header_end + 1 + size]
        at = header_end + 1 + size + 1
    return _digest(files)


def _digest(files: dict[str, bytes]) -> str:
    """SHA-256 of `files` (repository-relative path, with "/", to contents), in sorted order."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.encode() + b"\0")
        digest.update(files[path] + b"\0")
    return digest.hexdigest()


def _is_training_file(path: str) -> bool:
    """Whether the repository-relative `path` is a `.py` file of `TRAINING_CODE` outside the
    algorithms' own modules (`base.py` is shared)."""
    folder, name = posixpath.split(path)
    return (path.endswith(".py")
            and any(path == entry or path.startswith(entry + "/") for entry in TRAINING_CODE)
            and (folder != ALGORITHMS_DIR.replace(os.sep, "/")
                 or name in SHARED_ALGORITHM_FILES))


def _training_files(root: str) -> list[str]:
    """`TRAINING_CODE`'s `.py` files under `root` but the algorithms' own modules
    (`_is_training_file`), absolute paths."""
    files = []
    for entry in TRAINING_CODE:
        path = os.path.join(root, entry)
        found = [path] if os.path.isfile(path) else [
            os.path.join(folder, name) for folder, _, names in os.walk(path) for name in names]
        files += [f for f in found
                  if _is_training_file(os.path.relpath(f, root).replace(os.sep, "/"))]
    return files


def _algorithm_files(root: str, algo: str | None) -> list[str]:
    """The files under `ALGORITHMS_DIR` that define `algo`'s classes and their bases."""
    return [os.path.join(root, path) for path in algorithm_modules(algo)]


def algorithm_modules(algo: str | None) -> set[str]:
    """The repository-relative paths (with "/") of the modules under `ALGORITHMS_DIR` that
    define `algo`'s classes and their bases; none without `algo`. Raises ValueError for an
    algorithm that is not registered."""
    if algo is None:
        return set()
    from marl_arm.trainers.algorithms import get_algorithm

    algorithm = get_algorithm(algo)
    package = ALGORITHMS_DIR.replace(os.sep, ".") + "."
    modules = {cls.__module__ for owner in (algorithm, algorithm.config_class)
               for cls in owner.__mro__ if cls.__module__.startswith(package)}
    folder = ALGORITHMS_DIR.replace(os.sep, "/")
    return {f"{folder}/{module[len(package):]}.py" for module in modules}


def provenance() -> dict:
    """Everything above plus the code's hash and the UTC time, for `meta` blocks beside
    results."""
    return {"machine": machine_info(), "versions": package_versions(), "git_commit": git_commit(),
            "code_hash": code_hash(),
            "utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
