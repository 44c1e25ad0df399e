"""Installable anywhere: `python -m build` makes an sdist and a wheel that carry robots/, phantoms/
and scenarios/; the wheel, installed into a fresh venv, lists and runs the bundled scenarios from
an empty folder (no network: the build runs without isolation on the test extra's hatchling, the
fresh venv borrows this environment's installed dependencies through a .pth file)."""
import importlib.util
import os
import subprocess
import sys
import sysconfig
import tarfile
import venv
import zipfile

from surgisim import ROOT, __version__

DATA = ("robots", "phantoms", "scenarios")


def run(cmd, **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{' '.join(map(str, cmd))} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
    return done


def data_files() -> list[str]:
    """The repository's data files, relative to its root: what the sdist must carry, and the wheel
    too but for the generator scripts (*.py)."""
    return sorted(str(p.relative_to(ROOT)) for d in DATA for p in (ROOT / d).rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts)


def test_the_wheel_installs_into_a_fresh_venv_and_runs_from_an_empty_folder(tmp_path):
    missing = [m for m in ("build", "hatchling") if importlib.util.find_spec(m) is None]
    assert not missing, f"{', '.join(missing)} missing: install the test extra (pip install -c constraints.txt -e '.[test]')"
    dist = tmp_path / "dist"
    run([sys.executable, "-m", "build", "--no-isolation", "--outdir", dist, ROOT], timeout=300)
    wheel = dist / f"surgisim-{__version__}-py3-none-any.whl"
    sdist = dist / f"surgisim-{__version__}.tar.gz"
    files = data_files()
    assert len(files) > 10
    with zipfile.ZipFile(wheel) as z:
        missing = sorted(set(f"surgisim/data/{f}" for f in files if not f.endswith(".py")) - set(z.namelist()))
        assert not [n for n in z.namelist() if n.startswith("surgisim/data/") and n.endswith(".py")]
    assert not missing, f"the wheel lacks {missing}"
    with tarfile.open(sdist) as t:
        missing = sorted(set(f"surgisim-{__version__}/{f}" for f in files) - set(t.getnames()))
    assert not missing, f"the sdist lacks {missing}"

    env = tmp_path / "fresh"
    venv.create(env, with_pip=False)
    python = env / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps", "--no-index",
         "--disable-pip-version-check", wheel], timeout=300)
    site = run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    ours = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    with open(os.path.join(site, "_surgisim_test_dependencies.pth"), "w") as f:
        f.write("".join(f"import site; site.addsitedir({d!r})\n" for d in sorted(ours)))

    empty = tmp_path / "empty"
    empty.mkdir()
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    where = run([python, "-c", "import surgisim, surgisim.data as d; print(surgisim.__file__); print(d.root())"],
                cwd=empty, env=clean).stdout.split()
    assert all(p.startswith(str(env)) for p in where), f"not the installed package: {where}"
    listed = run([env / "bin" / "surgisim", "list"], cwd=empty, env=clean, timeout=120).stdout
    assert "laparoscope_centering" in listed and "(invalid" not in listed, listed
    (empty / "laparoscope_centering").write_bytes(b"\x7fELF\x02\x01\x01\x00\xff\xfe")   # a bare name is bundled
    out = run([env / "bin" / "surgisim", "run", "laparoscope_centering", "--no-record"], cwd=empty, env=clean,
              timeout=300).stdout
    assert "ok   final_error_px < 0.5" in out, out
    assert [p.name for p in empty.iterdir()] == ["laparoscope_centering"]   # --no-record writes nothing
