"""studies/tools/lock_environment.py: reading freeze output and lock files, what the lock keeps, its
header, and comparing an environment with a lock. The default suite builds no venv; the one test
that does (a whole make-and-check) is marked slow."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "studies" / "tools" / "lock_environment.py"


def _load():
    spec = importlib.util.spec_from_file_location("lock_environment", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


L = _load()

FREEZE = """\
absl-py==2.5.1
Farama_Notifications==0.0.6
-e git+https://example.invalid/x.git@abc#egg=tops
# Editable install with no version control (tops==0.1.0)
-e /work/main
pip==23.2.1
setuptools==84.2.1
tops==0.1.0
torch==2.13.0+cpu
weird.name==1.0  # a trailing comment
"""


def facts(**kw):
    base = dict(date="2026-12-24T19:10:44Z", python="CPython 3.11.7",
                platform="Linux-7.3.0-x86_64-with-glibc2.36", machine="x86_64",
                commit="a1faeb8abf9d76686c7368b0a8a1f178854928a3", pip="23.2.1",
                sources=["find-links=/opt/wheels"],
                local_files=[L.LocalFile("torch", "2.13.0+cpu", "/opt/wheels/torch-2.13.0+cpu-cp311.whl", "ab" * 32),
                             L.LocalFile("numpy", "2.4.6", "/opt/pypi/files/numpy-2.4.6.whl", "cd" * 32)],
                lock_path="results/study/lock.txt")
    base.update(kw)
    return L.Facts(**base)


# ------------------------------------------------------------------ parsing


def test_parse_freeze_keys_by_canonical_name_and_skips_comments_and_editables():
    got = L.parse_freeze(FREEZE)
    assert sorted(got) == ["absl-py", "farama-notifications", "pip", "setuptools", "tops", "torch", "weird-name"]
    assert got["torch"].version == "2.13.0+cpu" and got["torch"].op == "=="
    assert got["farama-notifications"].line == "Farama_Notifications==0.0.6"   # written as pip wrote it
    assert got["weird-name"].line == "weird.name==1.0"                          # comment dropped


def test_parse_freeze_reads_direct_references_and_extras():
    got = L.parse_freeze("foo @ https://example.invalid/foo-1.0.tar.gz\nbar[baz]==2\n")
    assert got["foo"].op == "@" and got["foo"].version == "https://example.invalid/foo-1.0.tar.gz"
    assert got["foo"].pin == "@ https://example.invalid/foo-1.0.tar.gz"
    assert got["bar"].pin == "==2"


@pytest.mark.parametrize("text, says", [
    ("numpy>=1.0\n", "line 1"),                      # not a pin
    ("numpy\n", "line 1"),
    ("a==1\n--index-url https://x.invalid\n", "line 2"),
    ("Foo==1\nfoo==2\n", "given twice"),             # the same canonical name
    ("foo_bar==1\nfoo.bar==1\n", "given twice"),
])
def test_parse_freeze_refuses_what_is_no_pin(text, says):
    with pytest.raises(ValueError, match=says):
        L.parse_freeze(text)


def test_canonical_name():
    assert L.canonical_name("Foo_Bar.baz--Qux") == "foo-bar-baz-qux"
    assert L.canonical_name("PyYAML") == "pyyaml"


# ------------------------------------------------------------------ filtering


def test_filter_drops_the_project_and_the_bootstrap_a_bare_venv_came_with():
    bare = L.parse_freeze("pip==23.2.1\nsetuptools==65.5.0\n")
    kept = L.filter_packages(L.parse_freeze(FREEZE), bare=bare)
    # pip as the bare venv had it: no line; setuptools upgraded by the install: the venv needs it pinned
    assert sorted(kept) == ["absl-py", "farama-notifications", "setuptools", "torch", "weird-name"]
    assert kept["setuptools"].version == "84.2.1"


def test_filter_keeps_a_bootstrap_package_the_bare_venv_lacked():
    bare = L.parse_freeze("pip==23.2.1\n")
    kept = L.filter_packages(L.parse_freeze("pip==23.2.1\nwheel==0.45.1\nsetuptools==65.5.0\n"), bare=bare)
    assert sorted(kept) == ["setuptools", "wheel"]


def test_filter_without_a_bare_venv_drops_all_bootstrap_packages_and_another_project():
    pkgs = L.parse_freeze("pip==25.0\nsetuptools==80\nwheel==0.45\nfoo==1\nbar==2\n")
    assert sorted(L.filter_packages(pkgs)) == ["bar", "foo"]
    assert sorted(L.filter_packages(pkgs, project="Foo")) == ["bar"]


def test_unreproducible_names_local_direct_references_only():
    pkgs = L.parse_freeze("a @ file:///tmp/a.whl\nb @ https://example.invalid/b.whl\nc==1\n")
    assert L.unreproducible(pkgs) == ["a @ file:///tmp/a.whl"]


# ------------------------------------------------------------------ header


def test_header_gives_every_fact_and_reads_back():
    text = L.render_lock(facts(), L.parse_freeze("torch==2.13.0+cpu\nabsl-py==2.5.1\n"))
    lines = text.splitlines()
    assert all(line.startswith("#") for line in lines[:-2])
    assert lines[-2:] == ["absl-py==2.5.1", "torch==2.13.0+cpu"]           # sorted after the header
    head = L.parse_header(text)
    assert head["Date"] == "2026-12-24T19:10:44Z"
    assert head["Python"] == "CPython 3.11.7"
    assert head["Platform"] == "Linux-7.3.0-x86_64-with-glibc2.36 (machine x86_64)"
    assert head["Commit"] == "a1faeb8abf9d76686c7368b0a8a1f178854928a3"
    assert head["Install"] == ("python -m pip install --no-deps -r results/study/lock.txt && "
                               "python -m pip install --no-deps -e .")
    assert L.lock_path_of(head["Install"]) == "results/study/lock.txt"
    # the header is no package line, and the packages read back as written
    assert sorted(L.parse_freeze(text)) == ["absl-py", "torch"]


def test_header_names_the_torch_file_and_its_hash_and_the_sources():
    text = "\n".join(L.header_lines(facts()))
    assert "#   torch==2.13.0+cpu: /opt/wheels/torch-2.13.0+cpu-cp311.whl, sha256=" + "ab" * 32 in text
    assert "numpy==2.4.6" in text and "cd" * 32 not in text     # an ordinary release: named, no hash line
    assert "find-links=/opt/wheels" in text
    assert "index-url: pip's default (PyPI)" in text
    with_index = "\n".join(L.header_lines(facts(sources=["index-url=file:///x/simple"], local_files=[])))
    assert "pip's default" not in with_index and "Not on PyPI" not in with_index


def test_header_wraps_long_lists_into_comment_lines():
    many = [L.LocalFile(f"package-number-{i}", "1.0", f"/d/p{i}.whl", "0" * 64) for i in range(40)]
    lines = L.header_lines(facts(local_files=many))
    assert all(line.startswith("#") and len(line) <= 96 for line in lines if "package-number" in line)
    assert sum(line.count("package-number-") for line in lines) == 40


def test_parse_header_needs_commit_and_install_and_stops_at_the_packages():
    with pytest.raises(ValueError, match="no Commit and no Install"):
        L.parse_header("# Date: x\nfoo==1\n")
    head = L.parse_header("# Commit: abc\n# Install: python -m pip install -r l.txt\nfoo==1\n# Commit: later\n")
    assert head["Commit"] == "abc"
    with pytest.raises(ValueError, match="no -r"):
        L.lock_path_of("python -m pip install foo")


def test_the_readme_still_installs_the_way_the_script_does():
    readme = (ROOT / "README.md").read_text()
    assert L.README_INSTALL in readme
    assert L.README_INSTALL == "pip install " + " && pip install ".join(
        " ".join(f'"{w}"' if "[" in w else w for w in step) for step in L.README_STEPS)


def test_pip_sources_keeps_where_packages_come_from_environment_first():
    config = """\
:env:.cert='/etc/ssl/certs/ca-certificates.crt'
:env:.find-links='/opt/wheels'
global.find-links='/elsewhere'
global.constraint='/etc/xdg/pip/constraints.txt'
global.extra-index-url='file:///opt/pypi/simple file:///opt/pypi-more/simple'
user.timeout='60'
"""
    assert L.pip_sources(config) == ["extra-index-url=file:///opt/pypi/simple file:///opt/pypi-more/simple",
                                     "find-links=/opt/wheels", "constraint=/etc/xdg/pip/constraints.txt"]


def test_local_files_reads_a_pip_report(tmp_path):
    wheel = tmp_path / "b-1.0+cpu-py3-none-any.whl"
    wheel.write_bytes(b"not really a wheel")
    report = {"install": [
        {"metadata": {"name": "a", "version": "2.0"},
         "download_info": {"url": "https://files.example.invalid/a-2.0.whl", "archive_info": {"hashes": {"sha256": "1" * 64}}}},
        {"metadata": {"name": "b", "version": "1.0+cpu"},
         "download_info": {"url": wheel.as_uri(), "archive_info": {}}},
        {"metadata": {"name": "c", "version": "3"},
         "download_info": {"url": "file:///opt/pypi/files/c-3.whl", "archive_info": {"hash": "sha256=" + "2" * 64}}},
        {"metadata": {"name": "tops", "version": "0.1.0"},
         "download_info": {"url": "file:///work/main", "dir_info": {"editable": True}}},
    ]}
    got = L.local_files(json.loads(json.dumps(report)))
    assert [(f.name, f.not_on_an_index) for f in got] == [("b", True), ("c", False)]
    import hashlib
    assert got[0].sha256 == hashlib.sha256(b"not really a wheel").hexdigest()   # read from the file
    assert got[0].path == str(wheel)
    assert got[1].sha256 == "2" * 64                                            # the report's


# ------------------------------------------------------------------ comparing


def test_compare_names_every_difference():
    lock = L.parse_freeze("a==1\nb==2\ntorch==2.13.0+cpu\nsame==3\n")
    env = L.parse_freeze("A==1\nb==2.1\ntorch==2.13.0\nsame==3\nnew==0.1\n")
    diffs = L.compare(lock, env)
    assert [(d.kind, d.name, d.lock, d.env) for d in diffs] == [
        ("changed", "b", "==2", "==2.1"),
        ("extra", "new", "", "==0.1"),
        ("changed", "torch", "==2.13.0+cpu", "==2.13.0"),   # another torch build is a difference
    ]
    assert str(diffs[0]) == "changed: b is ==2 in the lock, ==2.1 in the environment"
    assert str(diffs[1]) == "extra: new==0.1 is in the environment, not in the lock"
    missing = L.compare(lock, L.parse_freeze("b==2\ntorch==2.13.0+cpu\nsame==3\n"))
    assert [str(d) for d in missing] == ["missing: a==1 is in the lock, not in the environment"]
    assert L.compare(lock, lock) == []


def test_format_check_fails_on_any_difference_a_python_or_pip_check():
    head = {"Commit": "abc", "Install": "python -m pip install --no-deps -r l.txt", "Python": "CPython 3.11.7"}
    ok = L.format_check("l.txt", head, "CPython 3.11.7", [], (0, "No broken requirements found.\n"), 3, 3, 12.0)
    assert ok.rstrip().endswith("result: the environment equals the lock")
    assert "pip check: No broken requirements found." in ok and "packages: 3 in the lock, 3 in the environment" in ok
    assert ok.startswith("lock: l.txt\n")
    dated = L.format_check("l.txt", head, "CPython 3.11.7", [], (0, ""), 3, 3, 1.0, when="2026-12-24T20:00:00Z")
    assert dated.startswith("checked: 2026-12-24T20:00:00Z\nlock: l.txt\n")
    diff = L.Difference("missing", "a", "==1", "")
    bad = L.format_check("l.txt", head, "CPython 3.11.7", [diff], (0, ""), 3, 2, 1.0)
    assert "missing: a==1" in bad and bad.rstrip().endswith("result: 1 difference(s)")
    other_python = L.format_check("l.txt", head, "CPython 3.12.1", [], (0, ""), 3, 3, 1.0)
    assert "different Python" in other_python and other_python.rstrip().endswith("result: 1 difference(s)")
    broken = L.format_check("l.txt", head, "CPython 3.11.7", [], (1, "a 1 requires b, which is not installed."), 3, 3, 1.0)
    assert broken.rstrip().endswith("result: 1 difference(s)")


def test_quiet_env_pins_threads_and_activates_the_venv(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/somewhere")
    env = L.quiet_env(tmp_path)
    assert env["OMP_NUM_THREADS"] == "1" and env["PYTHONNOUSERSITE"] == "1"
    assert "PYTHONPATH" not in env
    assert env["PATH"].split(os.pathsep)[0] == str(tmp_path / "bin") and env["VIRTUAL_ENV"] == str(tmp_path)


# ------------------------------------------------------------------ the whole thing (slow)


@pytest.mark.slow
def test_make_and_check_a_lock_in_fresh_venvs(tmp_path):
    """Builds two venvs with every extra (minutes, downloads): the lock installs exactly."""
    out = tmp_path / "lock.txt"
    made = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--name", "results/study/lock.txt"],
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stderr[-3000:]
    assert L.parse_freeze(out.read_text())["torch"].line == "torch==2.13.0+cpu"
    checked = subprocess.run([sys.executable, str(SCRIPT), "--check", str(out)], capture_output=True, text=True)
    assert checked.returncode == 0, checked.stdout + checked.stderr[-3000:]
    # a lock without a package that another needs (torch needs filelock): pip check fails it
    text = out.read_text()
    filelock = L.parse_freeze(text)["filelock"].line
    out.write_text(text.replace(filelock + "\n", ""))
    checked = subprocess.run([sys.executable, str(SCRIPT), "--check", str(out)], capture_output=True, text=True)
    assert checked.returncode == 1 and "filelock" in checked.stdout.split("pip check:")[1]
