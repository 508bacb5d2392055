"""``lqverify report`` from an install: the wheel ships the property tests
(``property_tests/`` of the checkout as ``lqverify/_property_tests``, see
``pyproject.toml``), ``find_property_tests`` finds that copy when there is
no checkout, and pytest run on it reads no configuration around the
environment and writes nothing beside it.

The wheel is built from a copy of the sources with the test environment's
own setuptools (``--no-build-isolation --no-index``: no network); the last
test runs pytest's collection on the unpacked wheel, not a full report.
"""

import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

import lqverify.report as report
from lqverify.errors import InvalidOptionError
from lqverify.report import INSTALLED_TESTS, PYTEST_INI, RESULTS, find_property_tests

ROOT = Path(__file__).resolve().parents[1]
#: The setuptools that [build-system] requires (pyproject.toml).
MIN_SETUPTOOLS = (77,)


def _fake_install(tmp_path, monkeypatch, *, checkout=False, installed=False, cwd=False):
    """A package folder ``site/lqverify`` (``report.__file__`` points into
    it) with the chosen property-test folders, each holding a conftest.py;
    the current directory is ``tmp_path/cwd``."""
    site = tmp_path / "site"
    dirs = {"checkout": site / "property_tests", "installed": site / "lqverify" / INSTALLED_TESTS,
            "cwd": tmp_path / "cwd" / "property_tests"}
    (site / "lqverify").mkdir(parents=True)
    (tmp_path / "cwd").mkdir()
    for name, wanted in (("checkout", checkout), ("installed", installed), ("cwd", cwd)):
        if wanted:
            dirs[name].mkdir(parents=True)
            (dirs[name] / "conftest.py").write_text("")
    monkeypatch.setattr(report, "__file__", str(site / "lqverify" / "report.py"))
    monkeypatch.chdir(tmp_path / "cwd")
    return dirs


def test_find_property_tests_takes_the_installed_copy_without_a_checkout(tmp_path, monkeypatch):
    dirs = _fake_install(tmp_path, monkeypatch, installed=True, cwd=True)
    assert find_property_tests() == dirs["installed"]


def test_find_property_tests_prefers_the_checkout_of_the_package(tmp_path, monkeypatch):
    dirs = _fake_install(tmp_path, monkeypatch, checkout=True, installed=True, cwd=True)
    assert find_property_tests() == dirs["checkout"]


def test_find_property_tests_falls_back_to_the_current_directory(tmp_path, monkeypatch):
    dirs = _fake_install(tmp_path, monkeypatch, cwd=True)
    assert find_property_tests() == dirs["cwd"]


def test_find_property_tests_without_any_copy_says_where_it_looked(tmp_path, monkeypatch):
    _fake_install(tmp_path, monkeypatch)
    # a folder without conftest.py (no hypothesis profiles) does not count
    (tmp_path / "site" / "lqverify" / INSTALLED_TESTS).mkdir()
    with pytest.raises(InvalidOptionError) as exc:
        find_property_tests()
    msg = str(exc.value)
    assert str(tmp_path / "site" / "lqverify" / INSTALLED_TESTS) in msg
    assert "pip install '<checkout>[test]'" in msg and "checkout" in msg


def test_pytest_invocation_in_a_checkout_uses_the_project_configuration(tmp_path):
    cmd, cwd, extra = report._pytest_invocation(ROOT / "property_tests", tmp_path / "j.xml",
                                                tmp_path)
    assert cwd == ROOT and extra == {} and "-c" not in cmd
    assert cmd[-2:] == [str(ROOT / "property_tests"), f"--junitxml={tmp_path / 'j.xml'}"]


def test_pytest_invocation_elsewhere_is_isolated(tmp_path):
    tests = tmp_path / "site" / "lqverify" / INSTALLED_TESTS
    cmd, cwd, extra = report._pytest_invocation(tests, tmp_path / "out" / "j.xml", tmp_path / "out")
    assert cwd == tmp_path / "out" and extra == {"PYTHONDONTWRITEBYTECODE": "1"}
    ini = Path(cmd[cmd.index("-c") + 1])
    assert ini == Path(report.__file__).resolve().parent / PYTEST_INI and ini.is_file()
    assert f"--rootdir={tests}" in cmd and f"--confcutdir={tests}" in cmd
    assert "no:cacheprovider" in cmd


def _setuptools_version():
    proc = subprocess.run([sys.executable, "-c", "import setuptools; print(setuptools.__version__)"],
                          capture_output=True, text=True)
    if proc.returncode:
        return None
    return tuple(int(p) for p in proc.stdout.strip().split(".")[:2] if p.isdigit())


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel built from a copy of the sources (the checkout gets no build/
    or egg-info), offline, with this environment's setuptools."""
    version = _setuptools_version()
    if version is None or version < MIN_SETUPTOOLS:
        pytest.skip(f"building the wheel offline needs setuptools>={MIN_SETUPTOOLS[0]} in this "
                    f"environment (found {version}); pip install 'lqverify[test]' brings it")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("lqverify", "property_tests"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
         "--quiet", "-w", str(tmp / "dist"), str(src)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = (tmp / "dist").glob("lqverify-*.whl")
    return whl


def _sources(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}


def test_wheel_ships_the_property_tests_and_every_module(wheel):
    with zipfile.ZipFile(wheel) as z:
        files = {n: z.read(n) for n in z.namelist() if not n.endswith("/")}
    shipped = {n.removeprefix(f"lqverify/{INSTALLED_TESTS}/"): data for n, data in files.items()
               if n.startswith(f"lqverify/{INSTALLED_TESTS}/")}
    # every file of property_tests/ -- test modules, conftest.py, the helpers
    # they import relatively, __init__.py -- byte for byte, and nothing else
    assert shipped == _sources(ROOT / "property_tests")
    for name in ("conftest.py", "__init__.py", "_record.py", "_operators.py", "_perturbation.py",
                 *(module for _, _, module in RESULTS)):
        assert name in shipped, name
    assert {n for n in shipped if n.startswith("test_")} == {m for _, _, m in RESULTS}
    # every file of the package (the package list in pyproject.toml is
    # explicit), the pytest configuration of an install among them
    package = {n.removeprefix("lqverify/"): data for n, data in files.items()
               if n.startswith("lqverify/") and not n.startswith(f"lqverify/{INSTALLED_TESTS}/")}
    assert package == _sources(ROOT / "lqverify")
    assert PYTEST_INI in package and "py.typed" in package
    # no top-level property_tests/ or tests/ in site-packages
    assert {n.split("/")[0] for n in files} == {"lqverify", wheel.name.split("-py3")[0] + ".dist-info"}


def test_unpacked_wheel_finds_and_collects_its_property_tests(wheel, tmp_path):
    """Like a site-packages without a checkout: the report finds the
    installed copy; pytest loads its conftest.py (the ``ci`` profile),
    imports every module with its relative imports, takes no configuration
    from a pyproject.toml around it and writes nothing into it."""
    site = tmp_path / "venv" / "site-packages"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    # a project configuration around the environment that would break the run
    (tmp_path / "pyproject.toml").write_text(textwrap.dedent("""\
        [tool.pytest.ini_options]
        addopts = "--no-such-option"
        """))
    work = tmp_path / "work"
    work.mkdir()
    before = sorted(site.rglob("*"))
    code = textwrap.dedent(f"""\
        import os, subprocess, sys
        from pathlib import Path
        import lqverify
        from lqverify import report
        tests = report.find_property_tests()
        print("PACKAGE", Path(lqverify.__file__).parent)
        print("TESTS", tests)
        work = Path({str(work)!r})
        cmd, cwd, extra = report._pytest_invocation(tests, work / "junit.xml", work)
        env = dict(os.environ, HYPOTHESIS_PROFILE="ci", **extra)
        proc = subprocess.run(cmd + ["--collect-only"], cwd=cwd, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print(proc.stdout)
        sys.exit(proc.returncode)
        """)
    # as a user's shell: no pytest/hypothesis settings and bytecode written
    # unless the report says otherwise
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTEST_", "HYPOTHESIS_", "PYTHONDONTWRITEBYTECODE",
                                "PYTHONPYCACHEPREFIX"))}
    env["PYTHONPATH"] = str(site)
    proc = subprocess.run([sys.executable, "-B", "-c", code], cwd=work, env=env,
                          capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert f"PACKAGE {site / 'lqverify'}\n" in out
    assert f"TESTS {site / 'lqverify' / INSTALLED_TESTS}\n" in out
    assert "hypothesis profile 'ci'" in out  # conftest.py registered and loaded it
    assert f"rootdir: {site / 'lqverify' / INSTALLED_TESTS}" in out
    for _, _, module in RESULTS:
        assert f"<Module {module}>" in out, module
    # no __pycache__ (bytecode, pytest's rewritten tests), .pytest_cache or
    # .hypothesis in the environment (this process ran with -B)
    assert sorted(site.rglob("*")) == before
