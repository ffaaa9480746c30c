"""Write a study's lock file from a clean virtual environment, or check that a lock installs exactly.

    python -m studies.tools.lock_environment --out results/STUDY/lock.txt           # make one, from HEAD
    python -m studies.tools.lock_environment --check results/STUDY/lock.txt         # check one

Making one: the commit (``--rev``, default HEAD) is exported with ``git archive`` into a temporary
directory (uncommitted edits of the working tree play no part), a fresh ``python -m venv`` of this
Python is made there, the project is installed the README's way (``pip install torch==2.13.0 &&
pip install -e ".[all]"``), and ``pip freeze --all --exclude-editable`` is written below a header
of comment lines: date, Python, platform, commit, pip and the package sources pip was configured
with, the files that came from this machine's own directories (with their sha256), and the
command that installs exactly the lock in a fresh venv. The project is no line; pip, setuptools
and wheel are lines only where the install changed the versions a bare venv comes with.

Checking one: the lock's commit is exported again, the lock put at the path its install command
names, a fresh venv made, the lock's own install command run there verbatim (the venv activated),
and its ``pip freeze`` compared with the lock's package lines; ``pip check`` is run too. Any
difference (a package missing, extra or at another version, another Python) is printed and the
exit status is 1.

Only the standard library is used, so a bare Python can run it.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import hashlib
import json
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
import urllib.parse
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# The README's install, step by step (studies/tools/test_lock_environment.py checks that the
# README still says this).
README_INSTALL = 'pip install torch==2.13.0 && pip install -e ".[all]"'
README_STEPS = (["torch==2.13.0"], ["-e", ".[all]"])
PROJECT = "tops"
# installed by venv itself; a line of the lock only where the install changed its version
BOOTSTRAP = ("pip", "setuptools", "wheel", "distribute")
# the pip settings that decide where packages come from
SOURCE_KEYS = ("index-url", "extra-index-url", "find-links", "no-index", "constraint")
# one thread per process while pip builds and compiles anything
QUIET_THREADS = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                  "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}
QUIET_THREADS["MAKEFLAGS"] = "-j1"

_NAME = re.compile(r"^([A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)(\[[^\]]*\])?\s*(==|===|@)\s*(\S.*)$")


# ---------------------------------------------------------------- pure parts


def canonical_name(name: str) -> str:
    """The PEP 503 form of a distribution name: ``Foo_Bar.baz`` -> ``foo-bar-baz``."""
    return re.sub(r"[-_.]+", "-", name).lower()


@dataclasses.dataclass(frozen=True)
class Requirement:
    name: str      # canonical
    op: str        # "==", "===" or "@"
    version: str   # the version, or the URL after "@"
    line: str      # the line as written

    @property
    def pin(self) -> str:
        return f"{self.op} {self.version}" if self.op == "@" else f"{self.op}{self.version}"


def parse_freeze(text: str) -> dict[str, Requirement]:
    """The package lines of ``pip freeze`` output (or of a lock file), keyed by canonical name.

    Comments, blank lines and editable installs (``-e ...``, which ``--exclude-editable`` drops
    anyway) are skipped; any other line must be ``name==version``, ``name===version`` or
    ``name @ url``. A line that is none of them, an option line (``--index-url ...``) or a name
    given twice raises ``ValueError`` naming the line."""
    out: dict[str, Requirement] = {}
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split(" #", 1)[0].strip() if not raw.lstrip().startswith("#") else ""
        if not line or line.startswith(("-e ", "--editable")):
            continue
        m = _NAME.match(line)
        if m is None:
            raise ValueError(f"line {number}: {raw!r} is not name==version or name @ url")
        name, _extras, op, version = m.groups()
        req = Requirement(canonical_name(name), op, version.strip(), line)
        if req.name in out:
            raise ValueError(f"line {number}: {name} is given twice ({out[req.name].line!r}, {line!r})")
        out[req.name] = req
    return out


def filter_packages(packages: dict[str, Requirement], project: str = PROJECT,
                    bare: dict[str, Requirement] | None = None) -> dict[str, Requirement]:
    """The lock's packages: without the project itself, and without pip/setuptools/wheel where
    they are what a bare venv came with (``bare``: the freeze of the venv before the install; with
    ``None`` they are always dropped)."""
    out = {}
    for name, req in packages.items():
        if name == canonical_name(project):
            continue
        if name in BOOTSTRAP and (bare is None or (name in bare and bare[name].pin == req.pin)):
            continue
        out[name] = req
    return out


def unreproducible(packages: dict[str, Requirement]) -> list[str]:
    """Lines a stranger cannot install: direct references to local files or directories."""
    return [r.line for r in packages.values() if r.op == "@" and r.version.startswith(("file:", "/", "."))]


def install_command(lock_path: str) -> str:
    """The command that installs exactly the lock at ``lock_path`` (relative to the repository
    root) into the activated fresh venv, from the repository root: every line as pinned, nothing
    resolved (``--no-deps``), then the project itself, editable and with nothing else."""
    return (f"python -m pip install --no-deps -r {shlex.quote(lock_path)} && "
            "python -m pip install --no-deps -e .")


@dataclasses.dataclass(frozen=True)
class LocalFile:
    """An installed file that came from this machine's disk (a ``file:`` URL)."""
    name: str
    version: str
    path: str
    sha256: str

    @property
    def not_on_an_index(self) -> bool:
        """A local version label (``2.13.0+cpu``): public indexes such as PyPI refuse those, so a
        stranger needs a source with this very file."""
        return "+" in self.version

    def __str__(self) -> str:
        return f"{self.name}=={self.version}: {self.path}, sha256={self.sha256}"


@dataclasses.dataclass
class Facts:
    """What the header records."""
    date: str
    python: str            # e.g. "CPython 3.11.7"
    platform: str          # platform.platform()
    machine: str           # platform.machine()
    commit: str
    pip: str
    sources: list[str]     # "key=value" from pip config
    local_files: list[LocalFile]  # files that came from this machine's disk
    lock_path: str         # relative to the repository root
    built_with: str = README_INSTALL


HEADER_KEYS = ("Date", "Python", "Platform", "Commit", "pip", "Install")


def header_lines(f: Facts) -> list[str]:
    """The lock's header: comment lines, the ``# Key: value`` ones read back by ``parse_header``."""
    lines = [
        f"# Package versions of a clean virtual environment with {PROJECT} installed the README's way",
        f"# ({f.built_with}), by studies/tools/lock_environment.py.",
        f"# Date: {f.date}",
        f"# Python: {f.python}",
        f"# Platform: {f.platform} (machine {f.machine})",
        f"# Commit: {f.commit}",
        f"# pip: {f.pip}",
        "# Package sources (pip config): " + "; ".join(
            f.sources + ([] if any(x.startswith("index-url=") for x in f.sources) else ["index-url: pip's default (PyPI)"])),
    ]
    special = [x for x in f.local_files if x.not_on_an_index]
    other = [x for x in f.local_files if not x.not_on_an_index]
    if special:
        lines.append("# Not on PyPI (a local version label), here from this machine's disk; elsewhere give pip")
        lines.append("# a --find-links or --index-url that has this very file:")
        lines += [f"#   {x}" for x in special]
    if other:
        lines += textwrap.wrap(f"From this machine's local indexes (the file: sources above), releases without a local label: "
                               f"{', '.join(x.name + '==' + x.version for x in other)}; the rest from "
                               "pip's default index.", 96, initial_indent="# ", subsequent_indent="#   ",
                               break_long_words=False, break_on_hyphens=False)
    lines += [
        f"# To install exactly these packages: a fresh virtual environment of {f.python} on {f.machine}",
        f"# (python -m venv ENV && . ENV/bin/activate), then from the root of a checkout of {f.commit[:12]}:",
        f"# Install: {install_command(f.lock_path)}",
        f"# Check that it does: python -m studies.tools.lock_environment --check {f.lock_path}",
    ]
    return lines


def render_lock(f: Facts, packages: dict[str, Requirement]) -> str:
    """Header, then one line per package, sorted by canonical name."""
    body = [packages[k].line for k in sorted(packages)]
    return "\n".join(header_lines(f) + body) + "\n"


def parse_header(text: str) -> dict[str, str]:
    """The ``# Key: value`` lines of a lock's header (keys of ``HEADER_KEYS``), up to the first
    package line. ``ValueError`` if Commit or Install is missing."""
    out: dict[str, str] = {}
    for line in text.splitlines():
        if line.strip() and not line.startswith("#"):
            break
        m = re.match(r"^# ([A-Za-z]+): (.*)$", line)
        if m and m.group(1) in HEADER_KEYS and m.group(1) not in out:
            out[m.group(1)] = m.group(2).strip()
    missing = [k for k in ("Commit", "Install") if k not in out]
    if missing:
        raise ValueError(f"the lock's header has no {' and no '.join(missing)} line")
    return out


def lock_path_of(command: str) -> str:
    """The ``-r PATH`` an install command reads."""
    words = shlex.split(command)
    for i, w in enumerate(words[:-1]):
        if w in ("-r", "--requirement"):
            return words[i + 1]
    raise ValueError(f"the install command {command!r} reads no -r file")


@dataclasses.dataclass(frozen=True)
class Difference:
    kind: str      # "missing" (in the lock, not installed), "extra" (installed, not in the lock), "changed"
    name: str
    lock: str      # the lock's pin, "" for extra
    env: str       # the environment's pin, "" for missing

    def __str__(self) -> str:
        if self.kind == "missing":
            return f"missing: {self.name}{self.lock} is in the lock, not in the environment"
        if self.kind == "extra":
            return f"extra: {self.name}{self.env} is in the environment, not in the lock"
        return f"changed: {self.name} is {self.lock} in the lock, {self.env} in the environment"


def compare(lock: dict[str, Requirement], env: dict[str, Requirement]) -> list[Difference]:
    """Every package where the environment differs from the lock, sorted by name. Versions are
    compared as written (``2.13.0+cpu`` is not ``2.13.0``)."""
    out = []
    for name in sorted(set(lock) | set(env)):
        a, b = lock.get(name), env.get(name)
        if b is None:
            out.append(Difference("missing", name, a.pin, ""))
        elif a is None:
            out.append(Difference("extra", name, "", b.pin))
        elif a.pin != b.pin:
            out.append(Difference("changed", name, a.pin, b.pin))
    return out


def pip_sources(config_list: str) -> list[str]:
    """The settings of ``pip config list`` output that decide where packages come from, as
    ``key=value`` (a key set in several places once, environment first, as pip reads them)."""
    found: dict[str, str] = {}
    for line in config_list.splitlines():
        m = re.match(r"^([^=]+)=(.*)$", line.strip())
        if not m:
            continue
        key = m.group(1).rsplit(".", 1)[-1]
        value = m.group(2).strip().strip("'\"")
        if key in SOURCE_KEYS:
            env = m.group(1).startswith(":env:")
            if key not in found or env:
                found[key] = value
    return [f"{k}={found[k]}" for k in SOURCE_KEYS if k in found]


def local_files(report: dict) -> list[LocalFile]:
    """From a ``pip install --report`` document: each installed archive that came from a
    ``file:`` URL, with its sha256 (the report's, else read from the file). The project itself
    (a directory) is left out."""
    out = []
    for item in report.get("install", []):
        meta = item.get("metadata", {})
        name, version = meta.get("name", "?"), meta.get("version", "?")
        info = item.get("download_info", {})
        url = info.get("url", "")
        if not url.startswith("file:") or "dir_info" in info or canonical_name(name) == canonical_name(PROJECT):
            continue
        path = Path(urllib.request.url2pathname(urllib.parse.urlparse(url).path))
        archive = info.get("archive_info", {})
        digest = archive.get("hashes", {}).get("sha256")
        if digest is None and str(archive.get("hash", "")).startswith("sha256="):
            digest = archive["hash"].split("=", 1)[1]
        if digest is None:
            digest = sha256_of(path) if path.is_file() else "?"
        out.append(LocalFile(name, version, str(path), digest))
    return sorted(out, key=lambda f: canonical_name(f.name))


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def format_check(lock_path: str, header: dict[str, str], python: str, diffs: list[Difference],
                 pip_check: tuple[int, str], n_lock: int, n_env: int, seconds: float, when: str = "") -> str:
    """The check's report, ending in one ``result:`` line."""
    lines = [f"checked: {when}"] if when else []
    lines += [f"lock: {lock_path}", f"commit: {header['Commit']}", f"install: {header['Install']}",
             f"python: {python} (the lock's: {header.get('Python', '?')})",
             f"packages: {n_lock} in the lock, {n_env} in the environment"]
    problems = len(diffs)
    if header.get("Python") and header["Python"] != python:
        lines.append(f"different Python: the lock's is {header['Python']}, this venv's {python}")
        problems += 1
    lines += [str(d) for d in diffs]
    code, text = pip_check
    lines.append(f"pip check: {text.strip() or 'exit ' + str(code)}")
    if code != 0:
        problems += 1
    lines.append(f"time: {seconds:.0f} s")
    lines.append("result: the environment equals the lock" if problems == 0
                 else f"result: {problems} difference(s)")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- venvs


def quiet_env(venv: Path | None = None) -> dict[str, str]:
    """This process's environment with one thread per library, no user site, no outside
    PYTHONPATH, and ``venv`` activated (first on PATH) if given."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(QUIET_THREADS)
    env["PYTHONNOUSERSITE"] = "1"
    if venv is not None:
        env["VIRTUAL_ENV"] = str(venv)
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def run(cmd, cwd: Path | None = None, venv: Path | None = None, shell: bool = False, log=None) -> str:
    """Run a command (quietly threaded, ``venv`` activated), return its stdout; raise on failure
    with the tail of its output."""
    shown = cmd if isinstance(cmd, str) else " ".join(shlex.quote(str(c)) for c in cmd)
    if log:
        log(f"$ {shown}")
    p = subprocess.run(cmd, cwd=cwd, env=quiet_env(venv), shell=shell, text=True,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if p.returncode != 0:
        tail = "\n".join((p.stdout + p.stderr).splitlines()[-30:])
        raise RuntimeError(f"{shown} failed (exit {p.returncode}):\n{tail}")
    return p.stdout


def make_venv(where: Path, python: str) -> Path:
    subprocess.run([python, "-m", "venv", str(where)], check=True, env=quiet_env())
    return where


def venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def freeze(venv: Path) -> dict[str, Requirement]:
    return parse_freeze(run([venv_python(venv), "-m", "pip", "freeze", "--all", "--exclude-editable"], venv=venv))


def export_commit(repo: Path, rev: str, dest: Path) -> str:
    """Write the tree of ``rev`` into ``dest`` (git archive); return the full commit hash."""
    commit = run(["git", "-C", str(repo), "rev-parse", "--verify", f"{rev}^{{commit}}"]).strip()
    dest.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(repo), "archive", "--format=tar", commit],
                             check=True, stdout=subprocess.PIPE).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return commit


def python_facts(venv: Path) -> dict[str, str]:
    code = ("import json, platform; print(json.dumps({'python': platform.python_implementation() + ' ' "
            "+ platform.python_version(), 'platform': platform.platform(), 'machine': platform.machine()}))")
    return json.loads(run([venv_python(venv), "-c", code], venv=venv))


def pip_version(venv: Path) -> str:
    return run([venv_python(venv), "-m", "pip", "--version"], venv=venv).split()[1]


# ---------------------------------------------------------------- the two modes


def build_lock(out: Path, rev: str = "HEAD", python: str = sys.executable, repo: Path = ROOT,
               name: str | None = None, log=print) -> tuple[Facts, dict[str, Requirement], float]:
    """Make the lock at ``out`` from a clean venv; return its facts, its packages and the seconds
    it took. ``name``: the path the install command reads it from, relative to the repository
    root (default: ``out``'s, which must then lie inside the repository)."""
    t0 = time.monotonic()
    lock_rel = name or os.path.relpath(out.resolve(), repo.resolve())
    if lock_rel.startswith("..") or os.path.isabs(lock_rel):
        raise ValueError(f"{out} is not inside the repository {repo}: give the path the install command names")
    with tempfile.TemporaryDirectory(prefix="lock-build-") as tmp:
        tmp = Path(tmp)
        src, venv = tmp / "src", tmp / "venv"
        commit = export_commit(repo, rev, src)
        log(f"commit {commit}, exported to {src}; venv at {venv}")
        make_venv(venv, python)
        bare = freeze(venv)
        reports = []
        for i, step in enumerate(README_STEPS):
            report = tmp / f"report-{i}.json"
            run([venv_python(venv), "-m", "pip", "install", *step, "--report", str(report)],
                cwd=src, venv=venv, log=log)
            reports.append(json.loads(report.read_text()))
        packages = filter_packages(freeze(venv), bare=bare)
        bad = unreproducible(packages)
        if bad:
            raise RuntimeError("pip freeze names local files a stranger cannot install: " + "; ".join(bad))
        py = python_facts(venv)
        facts = Facts(
            date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            python=py["python"], platform=py["platform"], machine=py["machine"], commit=commit,
            pip=pip_version(venv),
            sources=pip_sources(run([venv_python(venv), "-m", "pip", "config", "list"], venv=venv)),
            local_files=sorted((x for r in reports for x in local_files(r)), key=lambda x: canonical_name(x.name)),
            lock_path=lock_rel)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render_lock(facts, packages))
    return facts, packages, time.monotonic() - t0


def check_lock(lock: Path, python: str = sys.executable, repo: Path = ROOT, log=print) -> tuple[str, bool]:
    """Install the lock with its own command in a fresh venv and compare; return the report and
    whether the environment equals the lock."""
    t0 = time.monotonic()
    text = lock.read_text()
    header = parse_header(text)
    wanted = parse_freeze(text)
    command = header["Install"]
    with tempfile.TemporaryDirectory(prefix="lock-check-") as tmp:
        tmp = Path(tmp)
        src, venv = tmp / "src", tmp / "venv"
        export_commit(repo, header["Commit"], src)
        target = src / lock_path_of(command)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(lock, target)
        make_venv(venv, python)
        bare = freeze(venv)
        log(f"venv at {venv}; in {src}:")
        run(command, cwd=src, venv=venv, shell=True, log=log)
        got = filter_packages(freeze(venv), bare=bare)
        py = python_facts(venv)["python"]
        p = subprocess.run([str(venv_python(venv)), "-m", "pip", "check"], env=quiet_env(venv), text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        pip_check = (p.returncode, p.stdout)
    diffs = compare(wanted, got)
    shown = os.path.relpath(lock.resolve(), repo.resolve()) if lock.resolve().is_relative_to(repo.resolve()) else str(lock)
    when = (_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
            + f", in a fresh venv, by python -m studies.tools.lock_environment --check {shown}")
    report = format_check(shown, header, py, diffs, pip_check, len(wanted), len(got), time.monotonic() - t0, when)
    return report, report.rstrip().endswith("the environment equals the lock")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--out", type=Path, help="write a lock file here (inside the repository)")
    mode.add_argument("--check", type=Path, metavar="LOCK", help="check that LOCK's install command installs exactly it")
    ap.add_argument("--rev", default="HEAD", help="the commit to lock (with --out; default HEAD)")
    ap.add_argument("--name", help="with --out: the lock's path in the repository, which its install command "
                                   "reads (default: --out's)")
    ap.add_argument("--python", default=sys.executable, help="the Python the venv is made with (default: this one)")
    ap.add_argument("--report", type=Path, help="with --check: also write the report here")
    a = ap.parse_args(argv)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    if a.out:
        facts, packages, seconds = build_lock(a.out, a.rev, a.python, name=a.name, log=log)
        print(f"wrote {a.out}: {len(packages)} packages, commit {facts.commit[:12]}, {facts.python}, "
              f"{seconds:.0f} s")
        print("install: " + install_command(facts.lock_path))
        return 0
    report, ok = check_lock(a.check, a.python, log=log)
    print(report, end="")
    if a.report:
        a.report.parent.mkdir(parents=True, exist_ok=True)
        a.report.write_text(report)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
