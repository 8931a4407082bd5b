"""Build ns-3 from source once and install it into a cache outside the clone.

The install lives in ``$VTOPA_CACHE`` (default ``~/.cache/vtopa``) under
``ns-<version>-<key>/``, where ``<key>`` hashes everything that changes the
binaries: the source's checksum, the module list, the build profile, the
Python bindings switch and the compiler.  A build is staged in a ``.partial``
directory and renamed into place only once it finished and its marker file
(``vtopa-ns3.json``) is written, so an interrupted or failed build is never
mistaken for a finished one.  ccache (``$VTOPA_CACHE/ccache``) makes rebuilds
after a cache miss cheap.

Sources, in order of precedence: ``--ns3-source PATH`` or ``$VTOPA_NS3_SOURCE``
(an ns-3 tree or a release tarball, e.g. ns-3.38), else Debian's ``ns3`` source
package fetched with ``apt-get source`` and checked against its ``.dsc``.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tarfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .atomic import write_text_atomic

#: Modules the project needs; ns-3 adds what they depend on (antenna, bridge,
#: energy, spectrum, stats, traffic-control).  The scenario (ns3-scripts/)
#: includes headers of exactly these; flow-monitor is no longer used (the
#: scenario counts packets with its own TrafficLedger).
NS3_MODULES = (
    "core",
    "network",
    "internet",
    "applications",
    "mobility",
    "propagation",
    "wifi",
)
#: ns-3's "release" profile: -O3, no -march=native (portable across x86-64).
BUILD_PROFILE = "release"
#: Source files per unity (jumbo) translation unit; 0 switches unity builds off.
#: Measured in bench/results/setup.md; needs the patch of _patch_for_unity.
UNITY_BATCH = 8
#: Bump when the build recipe changes in a way that changes the install.
RECIPE_VERSION = 3
MARKER = "vtopa-ns3.json"
LOCK_NAME = ".ns3-build.lock"
#: The measured cold builds (bench/results/setup.md), for the progress message:
#: 22.8 and 24.2 CPU-min, 14.0 and 14.4 min wall on 2 otherwise idle cores beside
#: setup's pip steps (2026-12-16, 2026-12-17); 21.9 CPU-min and 44.9 min wall on
#: 2 cores that other work kept busy.
MEASURED_BUILD = ("22-24 CPU-minutes from an empty ccache; measured: 14-14.5 min on 2 otherwise idle "
                  "cores beside setup's pip steps, 45 min on 2 cores shared with other work")
REPO_ROOT = Path(__file__).resolve().parent.parent
#: Where the clone records which ns-3 install it was set up against.
POINTER_FILE = REPO_ROOT / "build" / "ns3.json"


class BuildError(RuntimeError):
    """A step of the ns-3 set-up failed; the message says what and where."""


def cache_root() -> Path:
    """Where installs, ccache, downloads and logs live ($VTOPA_CACHE)."""
    return Path(os.environ.get("VTOPA_CACHE", Path.home() / ".cache" / "vtopa")).expanduser()


@dataclass
class Source:
    """An ns-3 source: a tarball or a tree, with its version and checksum."""

    kind: str  # "debian", "tarball" or "tree"
    path: Path
    version: str
    sha256: str
    origin: dict = field(default_factory=dict)


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _version_from_name(name: str) -> str | None:
    match = re.search(r"ns-(?:allinone-)?(3\.\d+(?:\.\d+)?(?:-rc\d+)?)", name)
    return match.group(1) if match else None


def _tree_fingerprint(tree: Path) -> str:
    """Hash of file names, sizes and modification times: cheap, and changes
    whenever the user edits their tree."""
    digest = hashlib.sha256()
    for sub in ("CMakeLists.txt", "VERSION", "build-support", "src", "contrib", "bindings"):
        root = tree / sub
        if root.is_file():
            files = [root]
        elif root.is_dir():
            files = sorted(p for p in root.rglob("*") if p.is_file())
        else:
            continue
        for path in files:
            stat = path.stat()
            digest.update(f"{path.relative_to(tree)}\0{stat.st_size}\0{stat.st_mtime_ns}\n".encode())
    return digest.hexdigest()


def _version_in_tarball(path: Path) -> str:
    """The ns-3 version from the VERSION file inside a release tarball."""
    try:
        with tarfile.open(path) as archive:
            for member in archive:
                parts = member.name.split("/")
                if parts[-1] == "VERSION" and member.isfile() and len(parts) <= 3:
                    text = archive.extractfile(member).read().decode().strip()
                    if re.fullmatch(r"3\.\d+(\.\d+)?(-rc\d+)?|3-dev", text):
                        return text
    except (tarfile.TarError, OSError) as exc:
        raise BuildError(f"{path}: not a readable tarball ({exc})") from exc
    raise BuildError(f"{path}: no ns-3 VERSION file found in the tarball; is it an ns-3 release?")


def find_ns3_tree(root: Path) -> Path:
    """The ns-3 source directory inside ``root`` (an allinone or a bare tree)."""
    candidates = [root] + sorted(p for p in root.glob("*") if p.is_dir()) + sorted(root.glob("*/*"))
    for candidate in candidates:
        if (candidate / "src" / "core").is_dir() and (candidate / "CMakeLists.txt").is_file() and (candidate / "ns3").is_file():
            return candidate
    raise BuildError(
        f"{root}: no ns-3 source tree found (expected a directory holding 'ns3', "
        "'CMakeLists.txt' and 'src/core'). ns-3.36 or later is needed (CMake build)."
    )


def _parse_dsc(dsc: Path) -> tuple[str, dict[str, str]]:
    """Upstream version and the SHA-256 of every file a Debian .dsc lists."""
    text = dsc.read_text()
    version = re.search(r"^Version:\s*(\S+)", text, re.M)
    block = re.search(r"^Checksums-Sha256:\n((?: .*\n)+)", text, re.M)
    if not version or not block:
        raise BuildError(f"{dsc}: not a Debian source control file (no Version or Checksums-Sha256)")
    sums = {}
    for line in block.group(1).splitlines():
        digest, _size, name = line.split()
        sums[name] = digest
    upstream = version.group(1).split(":")[-1].rsplit("-", 1)[0]
    return upstream, sums


def fetch_debian_source() -> Source:
    """Download Debian's ns3 source package (once) and verify its checksums."""
    downloads = cache_root() / "downloads" / "debian-ns3"
    downloads.mkdir(parents=True, exist_ok=True)
    if not list(downloads.glob("ns3_*.dsc")):
        print("ns-3: fetching Debian's ns3 source package with apt-get source ...", flush=True)
        proc = subprocess.run(
            ["apt-get", "source", "--download-only", "ns3"],
            cwd=downloads, capture_output=True, text=True,
        )
        if proc.returncode != 0:
            raise BuildError(
                "apt-get source ns3 failed:\n" + (proc.stderr or proc.stdout).strip() +
                "\nIs a deb-src entry configured? ./setup.sh adds one derived from the "
                "machine's own apt sources. Or give your own tree/tarball with "
                "--ns3-source PATH (or VTOPA_NS3_SOURCE)."
            )
    dsc = sorted(downloads.glob("ns3_*.dsc"))[-1]
    version, sums = _parse_dsc(dsc)
    orig = None
    for name, digest in sums.items():
        path = downloads / name
        if not path.is_file():
            raise BuildError(f"{path}: listed in {dsc.name} but missing; delete {downloads} and retry")
        actual = sha256_file(path)
        if actual != digest:
            raise BuildError(
                f"{path}: SHA-256 {actual} does not match {digest} from {dsc.name}; "
                f"the download is corrupt: delete {downloads} and retry"
            )
        if ".orig." in name:
            orig = path
    if orig is None:
        raise BuildError(f"{dsc}: no upstream (.orig) tarball listed")
    return Source("debian", orig, version, sums[orig.name], {"dsc": dsc.name, "checksums_verified": True})


def resolve_source(user_source: str | None) -> Source:
    """The source to build: the user's tree or tarball if given, else Debian's."""
    if not user_source:
        return fetch_debian_source()
    path = Path(user_source).expanduser().resolve()
    if path.is_dir():
        tree = find_ns3_tree(path)
        version_file = tree / "VERSION"
        version = version_file.read_text().strip() if version_file.is_file() else _version_from_name(tree.name)
        if not version:
            raise BuildError(f"{tree}: cannot tell the ns-3 version (no VERSION file)")
        version = version.removeprefix("ns-").replace("3-dev", "dev")
        return Source("tree", tree, version, _tree_fingerprint(tree))
    if path.is_file():
        version = _version_from_name(path.name) or _version_in_tarball(path)
        return Source("tarball", path, version, sha256_file(path))
    raise BuildError(f"--ns3-source {user_source}: no such file or directory")


def compiler_id() -> str:
    cxx = os.environ.get("CXX", "c++")
    try:
        out = subprocess.run([cxx, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"no working C++ compiler ({cxx}): {exc}; run ./setup.sh") from exc
    return out.splitlines()[0].strip()


def build_options() -> dict:
    """Everything of the recipe that changes the binaries (hashed into the key)."""
    return {
        "modules": list(NS3_MODULES),
        "profile": BUILD_PROFILE,
        # What the compiled code may assume of the CPU: the platform's
        # baseline, never the build machine's own (-march=native is off).
        "native": False,
        "machine": platform.machine(),
        "cxxflags": os.environ.get("CXXFLAGS", ""),
        "unity_batch": UNITY_BATCH,
        "python_bindings": True,
        "examples": False,
        "tests": False,
        "compiler": compiler_id(),
        "recipe": RECIPE_VERSION,
    }


def install_key(source: Source, options: dict) -> str:
    """Short hash of the source and the options: the install's name in the cache."""
    blob = json.dumps({"source": source.sha256, "version": source.version, **options}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def prefix_for(source: Source, options: dict) -> Path:
    """The install directory for this source and options."""
    return cache_root() / f"ns-{source.version}-{install_key(source, options)}"


def read_marker(prefix: Path) -> dict | None:
    """The finished install's description, or None if ``prefix`` is no finished install."""
    marker = prefix / MARKER
    if not marker.is_file():
        return None
    try:
        return json.loads(marker.read_text())
    except json.JSONDecodeError:
        return None


def _unpack(source: Source, dest: Path) -> Path:
    dest.mkdir(parents=True)
    if source.kind == "tree":
        target = dest / source.path.name
        shutil.copytree(source.path, target, symlinks=True,
                        ignore=shutil.ignore_patterns("build", "cmake-cache", ".git", ".lock-ns3_*"))
        return target
    with tarfile.open(source.path) as archive:
        archive.extractall(dest, filter="tar") if hasattr(tarfile, "data_filter") else archive.extractall(dest)
    return find_ns3_tree(dest)


def first_error(text: str, context: int = 30) -> str:
    """The first compiler/CMake error of a build's output, with some context."""
    lines = text.splitlines()
    pattern = re.compile(r"(error:|CMake Error|FAILED:|fatal error|undefined reference)")
    for index, line in enumerate(lines):
        if pattern.search(line):
            return "\n".join(lines[max(0, index - 3): index + context])
    return "\n".join(lines[-context:])


def _run_logged(cmd: list[str], log, cwd: Path, env: dict, progress: bool = False) -> int:
    """Run ``cmd`` appending its output to ``log``; with ``progress``, echo
    ninja's ``[n/N]`` counter every few percent so a long build shows life."""
    log.write(f"\n$ {' '.join(cmd)}\n")
    log.flush()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    last_shown = -1.0
    started = time.monotonic()
    assert proc.stdout is not None
    for line in proc.stdout:
        log.write(line)
        if progress:
            match = re.match(r"\[(\d+)/(\d+)\]", line)
            if match:
                done, total = int(match.group(1)), int(match.group(2))
                percent = 100.0 * done / total
                if percent - last_shown >= 5 or done == total:
                    last_shown = percent
                    elapsed = time.monotonic() - started
                    eta = elapsed / done * (total - done) if done else 0
                    print(f"  ns-3 build {done}/{total} ({percent:3.0f} %), "
                          f"{elapsed / 60:4.1f} min elapsed, ~{eta / 60:4.1f} min left", flush=True)
    return proc.wait()


#: ns-3.37's log.h names every file's log component ``g_log``; in a unity
#: build several files share one translation unit, so with logging compiled
#: out (the release profile) each gets a unique name instead.
_LOG_DEFINE = (
    "#define NS_LOG_COMPONENT_DEFINE(name)                                                              \\\n"
    "    static ns3::LogComponent g_log = ns3::LogComponent(name, __FILE__)"
)
_LOG_DEFINE_UNITY = (
    "#define NS_LOG_UNITY_CAT2(a, b) a##b\n"
    "#define NS_LOG_UNITY_CAT(a, b) NS_LOG_UNITY_CAT2(a, b)\n"
    "#ifdef NS3_LOG_ENABLE\n" + _LOG_DEFINE + "\n#else\n"
    "#define NS_LOG_COMPONENT_DEFINE(name)                                                              \\\n"
    "    static ns3::LogComponent NS_LOG_UNITY_CAT(g_log_, __COUNTER__) = ns3::LogComponent(name, __FILE__)\n"
    "#endif"
)
#: The one place outside the log macros that reads ``g_log`` (only to decide
#: whether to compute a value that is logged; never true with logging off).
_HE_PHY_GLOG = "if (g_log.IsEnabled(ns3::LOG_FUNCTION))"
_HE_PHY_UNITY = ("#ifdef NS3_LOG_ENABLE\n    if (g_log.IsEnabled(ns3::LOG_FUNCTION))\n"
                 "#else\n    if (false)\n#endif")


#: Files that define a file-local helper of the same name as another file of
#: their module (or specialise a template after a neighbour instantiated it):
#: each is compiled on its own.  Found by compiling every unity unit of
#: ns-3.37; see docs/setup.md.
UNITY_EXCLUDED = {
    "network": ("src/network/utils/mac16-address.cc", "src/network/utils/mac64-address.cc"),
    "stats": ("src/stats/model/sqlite-output.cc",),
    "traffic-control": ("src/traffic-control/model/codel-queue-disc.cc",),
    "test": ("src/test/ns3tc/fq-cobalt-queue-disc-test-suite.cc", "src/test/ns3tc/fq-pie-queue-disc-test-suite.cc"),
}


def _unity_exclusions_cmake() -> str:
    """CMake that marks UNITY_EXCLUDED files SKIP_UNITY_BUILD_INCLUSION, for
    the end of ns-3's top-level CMakeLists.txt (every module known by then)."""
    lines = ["", "# Added by VTOPA's set-up (harness/ns3_install.py): files that cannot share",
             "# a unity translation unit with their neighbours."]
    for module, files in UNITY_EXCLUDED.items():
        lines += [f"if(TARGET lib{module}-obj OR TARGET lib{module})",
                  f"  set_source_files_properties({' '.join(files)} DIRECTORY src/{module}",
                  "                              PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)",
                  "endif()"]
    return "\n".join(lines) + "\n"


def _patch_for_unity(tree: Path) -> bool:
    """Make the tree build as unity translation units; False if this ns-3's
    sources are not the ones the patch knows (then build without unity)."""
    log_h = tree / "src" / "core" / "model" / "log.h"
    he_phy = tree / "src" / "wifi" / "model" / "he" / "he-phy.cc"
    version = (tree / "VERSION").read_text().strip() if (tree / "VERSION").is_file() else ""
    if version != "3.37" or not log_h.is_file() or _LOG_DEFINE not in log_h.read_text():
        return False
    log_h.write_text(log_h.read_text().replace(_LOG_DEFINE, _LOG_DEFINE_UNITY))
    if he_phy.is_file():
        he_phy.write_text(he_phy.read_text().replace(_HE_PHY_GLOG, _HE_PHY_UNITY))
    with open(tree / "CMakeLists.txt", "a") as cmakelists:
        cmakelists.write(_unity_exclusions_cmake())
    return True


def record_step(name: str, wall_s: float, cpu_s: float) -> None:
    """Append a set-up step's wall and CPU time to ``$VTOPA_SETUP_TIMES`` (if
    set), the file bench/bench_setup.py reads; same format as setup.sh's."""
    path = os.environ.get("VTOPA_SETUP_TIMES")
    if path:
        with open(path, "a") as handle:
            handle.write(f"{name}\t{round(wall_s * 1e6)}\t{round(cpu_s * 1e6)}\t{round(time.time() * 1e6)}\n")


def cpu_seconds() -> float:
    """User + system CPU seconds of this process and its finished children
    (a step's CPU time is the difference; unpacking runs in-process)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@contextlib.contextmanager
def build_lock(root: Path | None = None) -> Iterator[None]:
    """Hold the cache's build lock (``fcntl.flock`` on ``.ns3-build.lock``).

    Only the holder creates or deletes staging and build directories, so two
    set-ups (two clones, CI and a session) never delete each other's.  A
    second one waits; the kernel drops the lock if the holder dies."""
    root = root or cache_root()
    root.mkdir(parents=True, exist_ok=True)
    with open(root / LOCK_NAME, "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            print(f"ns-3: waiting for another set-up that is building into {root} ({holder}; "
                  f"lock {root / LOCK_NAME}) ...", flush=True)
            fcntl.flock(handle, fcntl.LOCK_EX)
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()} since {time.strftime('%H:%M:%S')}\n")
        handle.flush()
        try:
            yield
        finally:
            handle.seek(0)
            handle.truncate()
            fcntl.flock(handle, fcntl.LOCK_UN)


def install_once(prefix: Path, build: Callable[[], Path], rebuild: bool = False) -> tuple[Path, bool]:
    """The finished install at ``prefix``, calling ``build`` under the build
    lock if there is none; returns (prefix, whether this call built it).  A
    set-up that waited for another one's build reuses it (unless ``rebuild``)."""
    if not rebuild and read_marker(prefix) is not None:
        return prefix, False
    with build_lock(prefix.parent):
        if not rebuild and read_marker(prefix) is not None:
            print(f"ns-3: {prefix.name} was built by the other set-up meanwhile; using it", flush=True)
            return prefix, False
        return build(), True


def _relative_pkgconfig(staging: Path, prefix: Path) -> None:
    """Point ns-3's pkg-config files at their own location (``${pcfiledir}``)
    rather than at ``prefix``, so that a moved or restored cache still works
    (the libraries' run paths are ``$ORIGIN`` and the CMake files relative)."""
    for pc in (staging / "lib" / "pkgconfig").glob("*.pc"):
        pc.write_text(pc.read_text().replace(f'"{prefix}/', '"${pcfiledir}/../../').replace(f"{prefix}/", "${pcfiledir}/../../"))


def publish(staging: Path, prefix: Path, marker: dict) -> None:
    """Write the marker into a finished staging directory and rename it into
    place: until then no reader takes ``prefix`` for a finished install."""
    if not staging.is_dir():
        raise BuildError(f"{staging}: the staging directory vanished during the build; "
                         "was the cache deleted by hand?")
    (staging / MARKER).write_text(json.dumps(marker, indent=2) + "\n")
    if prefix.exists():
        shutil.rmtree(prefix)
    staging.rename(prefix)


def _timed_step(name: str, cmd: list[str], log, cwd: Path, env: dict, progress: bool = False) -> int:
    """Run one build step through ``_run_logged`` and record its wall/CPU time."""
    wall, cpu = time.monotonic(), cpu_seconds()
    code = _run_logged(cmd, log, cwd, env, progress)
    record_step(name, time.monotonic() - wall, cpu_seconds() - cpu)
    return code


def build_ns3(source: Source, options: dict, jobs: int) -> Path:
    """Configure, build and install ns-3 into its cache prefix; return it.
    Call it holding ``build_lock`` (``install_once`` does)."""
    prefix = prefix_for(source, options)
    staging = prefix.with_name(prefix.name + ".partial")
    work = cache_root() / "build" / prefix.name
    logs = cache_root() / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    log_path = logs / f"{prefix.name}.log"
    for stale in (staging, work):
        if stale.exists():
            shutil.rmtree(stale)

    env = dict(os.environ)
    env.setdefault("CCACHE_DIR", str(cache_root() / "ccache"))
    env.setdefault("CCACHE_MAXSIZE", "5G")
    # Paths relative to the build area, so that builds of another key (or in
    # another cache) reuse the same objects.
    env.setdefault("CCACHE_BASEDIR", str(work))
    env.setdefault("CCACHE_NOHASHDIR", "1")
    # Precompiled headers and __DATE__ would defeat ccache otherwise.
    env.setdefault("CCACHE_SLOPPINESS", "pch_defines,time_macros,include_file_mtime,include_file_ctime")

    started = time.time()
    steps_done: dict[str, float] = {}
    print(f"ns-3 {source.version}: building into {prefix} with {jobs} jobs "
          f"(log: {log_path}); {MEASURED_BUILD}", flush=True)
    with open(log_path, "w") as log:
        wall, cpu = time.monotonic(), cpu_seconds()
        tree = _unpack(source, work / "src")
        unity = bool(options.get("unity_batch")) and _patch_for_unity(tree)
        if options.get("unity_batch") and not unity:
            print(f"ns-3 {source.version}: not ns-3.37's sources, so no unity build (slower)", flush=True)
        record_step("ns-3 unpack", time.monotonic() - wall, cpu_seconds() - cpu)
        build_dir = work / "cmake-build"
        configure = [
            "cmake", "-S", str(tree), "-B", str(build_dir), "-G", "Ninja",
            "-DCMAKE_BUILD_TYPE=release",
            f"-DNS3_NATIVE_OPTIMIZATIONS={'ON' if options.get('native') else 'OFF'}",
            f"-DNS3_ENABLED_MODULES={';'.join(options['modules'])}",
            "-DNS3_EXAMPLES=OFF", "-DNS3_TESTS=OFF",
            "-DNS3_PYTHON_BINDINGS=ON",
            # ns-3's default; it precompiles the standard library headers.
            "-DNS3_PRECOMPILE_HEADERS=ON",
            f"-DCMAKE_UNITY_BUILD={'ON' if unity else 'OFF'}",
            f"-DCMAKE_UNITY_BUILD_BATCH_SIZE={options.get('unity_batch') or 8}",
            # Relative: installed under the prefix (staging dir included).
            "-DNS3_BINDINGS_INSTALL_DIR=lib/python",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DNS3_WARNINGS_AS_ERRORS=OFF",
            "-DNS3_GTK3=OFF", "-DNS3_VISUALIZER=OFF",
            f"-DCMAKE_INSTALL_PREFIX={prefix}",
            # The installed libraries find each other without LD_LIBRARY_PATH,
            # wherever the cache directory is moved.
            "-DCMAKE_INSTALL_RPATH=$ORIGIN",
        ]
        steps = [
            ("ns-3 configure", configure, False),
            ("ns-3 compile", ["cmake", "--build", str(build_dir), "-j", str(jobs)], True),
            ("ns-3 install", ["cmake", "--install", str(build_dir), "--prefix", str(staging)], False),
        ]
        for name, cmd, progress in steps:
            step_wall = time.monotonic()
            if _timed_step(name, cmd, log, tree, env, progress) != 0:
                log.flush()
                shutil.rmtree(staging, ignore_errors=True)
                raise BuildError(
                    f"ns-3 build step failed: {' '.join(cmd[:3])} ...\n"
                    f"---- first error ----\n{first_error(log_path.read_text(errors='replace'))}\n---------------------\n"
                    f"Full log: {log_path}\nNothing was installed; the next run starts this build again."
                )
            steps_done[name] = round(time.monotonic() - step_wall, 1)
    _relative_pkgconfig(staging, prefix)
    # Installed bindings expect the installed libraries one level up.
    if not (staging / "lib" / "python" / "ns" / "__init__.py").is_file():
        shutil.rmtree(staging, ignore_errors=True)
        raise BuildError(f"ns-3 installed no Python bindings (is cppyy importable by {sys.executable}?). Log: {log_path}")
    marker = {
        "version": source.version,
        "key": install_key(source, options),
        "source": {"kind": source.kind, "path": str(source.path), "sha256": source.sha256, **source.origin},
        "options": options,
        "unity_build": unity,
        "build_seconds": round(time.time() - started, 1),
        "step_seconds": steps_done,
        "jobs": jobs,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    publish(staging, prefix, marker)
    shutil.rmtree(work, ignore_errors=True)
    print(f"ns-3 {source.version}: installed in {prefix} ({marker['build_seconds'] / 60:.1f} min)", flush=True)
    return prefix


def ensure_ns3(user_source: str | None = None, jobs: int | None = None, rebuild: bool = False,
               quiet: bool = False) -> Path:
    """Return the prefix of a finished ns-3 install, building it if needed,
    and record it in ``build/ns3.json`` for the rest of the project."""
    wall, cpu = time.monotonic(), cpu_seconds()
    source = resolve_source(user_source or os.environ.get("VTOPA_NS3_SOURCE"))
    options = build_options()
    record_step("ns-3 source (apt-get source, checksums)", time.monotonic() - wall, cpu_seconds() - cpu)
    prefix = prefix_for(source, options)
    prefix, built = install_once(prefix, lambda: build_ns3(source, options, jobs or os.cpu_count() or 1), rebuild)
    if not built and not quiet:
        print(f"ns-3 {source.version}: found in cache {prefix}", flush=True)
    write_text_atomic(POINTER_FILE,
                      json.dumps({"prefix": str(prefix), **(read_marker(prefix) or {})}, indent=2) + "\n")
    return prefix


def installed_prefix() -> Path | None:
    """The ns-3 install this clone was set up against, if it still exists."""
    env = os.environ.get("VTOPA_NS3_PREFIX")
    if env:
        return Path(env)
    if not POINTER_FILE.is_file():
        return None
    prefix = Path(json.loads(POINTER_FILE.read_text())["prefix"])
    return prefix if read_marker(prefix) is not None else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.ns3_install", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ns3-source", help="an ns-3 source tree or release tarball (default: $VTOPA_NS3_SOURCE, else Debian's ns3 source package)")
    parser.add_argument("-j", "--jobs", type=int, default=None, help="parallel compile jobs (default: all cores)")
    parser.add_argument("--rebuild", action="store_true", help="build again even if the cache holds this install")
    parser.add_argument("--quiet", action="store_true", help="say nothing when the cache already holds the install")
    args = parser.parse_args(argv)
    try:
        ensure_ns3(args.ns3_source, args.jobs, args.rebuild, quiet=args.quiet)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
