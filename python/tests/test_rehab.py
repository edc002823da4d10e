"""The Python package against the CLI it wraps (docs/LIBRARY.md). Run by CTest with Debian's
/usr/bin/python3 and PYTHONPATH=build/python; REHAB_CLI is the build's rehab binary and
REHAB_PY_TREE the package tree the build assembled (for the virtual-environment install)."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import rehab

CLI = os.environ.get("REHAB_CLI", "")
PY_TREE = os.environ.get("REHAB_PY_TREE", "")


def cli_json(args, **kw):
    """`rehab ARGS --json` (`--json` goes before a `--` that ARGS holds)."""
    args = list(args)
    at = args.index("--") if "--" in args else len(args)
    args.insert(at, "--json")
    r = subprocess.run([CLI] + args, capture_output=True, text=True, **kw)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_clock_result_is_the_cli_json_bit_for_bit():
    assert CLI, "REHAB_CLI is not set"
    py = rehab.run("clock", device="cbm-motus", seed=3)
    cli = cli_json(["clock", "--device", "cbm-motus", "--seed", "3", "--no-db"])
    assert py["mean_error_m"] == cli["mean_error_m"]
    series = py.pop("time_series")
    py.pop("time_series_units")
    assert py == cli
    # Another seed is another unit: a different figure (the comparison above can fail).
    other = rehab.run("clock", device="cbm-motus", seed=4, series=False)
    assert other["mean_error_m"] != cli["mean_error_m"]
    assert "time_series" not in other


def test_time_series_are_numpy_arrays_with_units():
    r = rehab.run("clock", device="cbm-motus", seed=2)
    s = r["time_series"]["clock"]
    units = r["time_series_units"]["clock"]
    t = s["t"]
    assert isinstance(t, np.ndarray) and t.dtype == np.float64
    assert units["t"] == "s" and units["error_norm"] == "m"
    assert len(t) > 100 and all(len(v) == len(t) for v in s.values())
    assert np.allclose(np.diff(t), 0.01)  # the CBM-Motus control period
    # The logged error is the distance between the true and the desired hand position (to the
    # CSV's 10 significant digits).
    err = np.hypot(s["x_x"] - s["x_des_x"], s["x_y"] - s["x_des_y"])
    assert np.max(np.abs(err - s["error_norm"])) < 1e-9
    assert 0 < r["max_error_m"] <= np.max(s["error_norm"]) + 1e-9


def test_options_overrides_and_other_experiments():
    stiff = rehab.run("clock", seed=2, series=False, kp=3000)
    soft = rehab.run("clock", seed=2, series=False, set={"controller.kp": [300, 300]})
    assert soft["mean_error_m"] > stiff["mean_error_m"]
    e = rehab.run("ellipses", device="cbm-motus")
    assert e == cli_json(["ellipses", "--device", "cbm-motus"])


def test_errors_are_exceptions_with_the_cli_message():
    with pytest.raises(rehab.ConfigError) as bad_key:
        rehab.run("clock", set={"controller.no_such_key": 1})
    assert "controller.no_such_key" in str(bad_key.value)
    assert bad_key.value.exit_code == 2
    with pytest.raises(rehab.ConfigError, match="--format"):
        rehab.run("clock", format="xlsx", out="/nonexistent/never")
    with pytest.raises(rehab.ConfigError, match="no option --bogus"):
        rehab.run("clock", bogus=1)
    with pytest.raises(rehab.ConfigError, match="unknown experiment"):
        rehab.run("no-such-experiment")
    # The process goes on working after a failure.
    assert rehab.run("ellipses") == cli_json(["ellipses"])


def test_whole_numbers_are_refused_unless_whole():
    # Issue 34: seed=1.5 ran seed 1. A float or a bool is refused before anything runs, as the
    # CLI refuses "1.5" for --seed; an int (or a NumPy integer) is the CLI's digits.
    for bad in (1.5, 2.0, True, False, np.float64(3.0), np.bool_(True)):
        with pytest.raises(TypeError, match="seed must be a whole number"):
            rehab.run("ellipses", seed=bad)
    with pytest.raises(TypeError, match="seeds must be a whole number"):
        rehab.sweep("clock", seeds=2.5)
    with pytest.raises(TypeError, match="jobs must be a whole number"):
        rehab.sweep("clock", seeds=2, jobs=True)
    with pytest.raises(TypeError, match="first_seed must be a whole number"):
        rehab.sweep("clock", seeds=2, first_seed=0.5)
    with pytest.raises(TypeError, match="trial_id must be a whole number"):
        rehab.trial(1.0)
    # What is whole goes to the CLI, which checks the rest (a negative seed: exit 2).
    assert rehab.run("ellipses", seed=np.int64(2)) == rehab.run("ellipses", seed=2)
    assert rehab.run("ellipses", seed="2") == rehab.run("ellipses", seed=2)
    with pytest.raises(rehab.ConfigError, match="--seed"):
        rehab.run("ellipses", seed=-1)
    # An empty path is the CLI's empty value (refused), not the default file.
    with pytest.raises(rehab.ConfigError, match="--db.*empty"):
        rehab.sessions(db="")
    # A number option of the command gets the CLI's one number parser.
    with pytest.raises(rehab.ConfigError, match="--kp.*decimal"):
        rehab.run("clock", kp="0x10", series=False)


def test_all_names_the_public_api():
    public = {n for n, v in vars(rehab).items()
              if not n.startswith("_") and not isinstance(v, type(os))}
    assert set(rehab.__all__) == public
    assert len(rehab.__all__) == len(set(rehab.__all__))


def test_device_with_overrides():
    d = rehab.device("cbm-motus", set={"model.mass_scale": 1.1})
    assert d["model"]["mass_scale"] == 1.1
    assert rehab.device("cbm-motus")["model"]["mass_scale"] != 1.1
    with pytest.raises(rehab.ConfigError, match="model.mass_scale"):
        rehab.device("cbm-motus", set={"model.mass_scale": "heavy"})


def test_device_search_path(tmp_path, monkeypatch):
    names = {d["name"] for d in rehab.devices()}
    assert {"cbm-motus", "tti-exo"} <= names
    builtin = rehab.device_search_path()[-1]
    assert builtin == os.path.join(rehab.install_root(), "share", "rehab", "devices")
    mine = tmp_path / "lab"
    shutil.copytree(os.path.join(builtin, "cbm-motus"), mine / "my-motus")
    monkeypatch.setenv("REHAB_DEVICE_PATH", str(mine))
    found = {d["name"]: d for d in rehab.devices()}
    assert found["my-motus"]["folder"] == str(mine)
    assert rehab.run("ellipses", device="my-motus") == cli_json(
        ["ellipses", "--device", str(mine / "my-motus")])
    monkeypatch.setenv("REHAB_DEVICE_PATH", str(tmp_path / "missing"))
    with pytest.raises(rehab.ConfigError, match="missing.*does not exist"):
        rehab.devices()


def test_sweep_and_session_database(tmp_path):
    db = tmp_path / "sessions.db"
    one = rehab.run("clock", seed=5, series=False, db=str(db))
    sessions = rehab.sessions(db=db)
    trials = [t for s in sessions["sessions"] for t in s["trials"]]
    assert len(trials) == 1
    stored = rehab.trial(trials[0]["id"], db=db)
    assert stored["metrics"]["mean_error_m"] == one["mean_error_m"]
    sw = rehab.sweep("clock", seeds=2, jobs=2, device="cbm-motus")
    assert sw == cli_json(["sweep", "--seeds", "2", "--jobs", "2", "--", "clock", "--device",
                           "cbm-motus", "--no-db"])


def test_mat_output_through_python(tmp_path):
    out = tmp_path / "trial"
    r = rehab.run("clock", seed=2, out=str(out), format="mat")
    assert (out / "clock.mat").is_file() and not (out / "clock.csv").exists()
    assert "time_series" not in r and r["mean_error_m"] > 0


def test_install_into_a_virtual_environment(tmp_path):
    """pip install of build/python into a venv (offline: no build isolation, no deps), then the
    clock from a working folder outside the tree, with PYTHONPATH unset."""
    assert PY_TREE, "REHAB_PY_TREE is not set"
    venv = tmp_path / "venv"
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(venv)],
                   check=True)
    py = str(venv / "bin" / "python")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "REHAB_DEVICE_PATH")}
    # Build a copy: pip's in-tree build would leave build/ and *.egg-info in the package tree.
    src = tmp_path / "src"
    shutil.copytree(PY_TREE, src, symlinks=False)
    r = subprocess.run([py, "-m", "pip", "install", "--no-build-isolation", "--no-deps",
                        "--no-index", "-q", str(src)], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    code = ("import json, rehab; r = rehab.run('clock', device='cbm-motus', seed=3, "
            "series=False); print(json.dumps({'file': rehab.__file__, 'root': "
            "rehab.install_root(), 'exe': rehab._rehab.rehab_executable(), "
            "'mean': r['mean_error_m']}))")
    r = subprocess.run([py, "-c", code], env=env, cwd=str(tmp_path), capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["file"].startswith(str(venv))
    assert got["root"].startswith(str(venv))
    assert os.access(got["exe"], os.X_OK)
    cli = cli_json(["clock", "--device", "cbm-motus", "--seed", "3", "--no-db"])
    assert got["mean"] == cli["mean_error_m"]


def test_example_script_draws_the_figure(tmp_path):
    """python/examples/clock_figure.py (Zollo 2011 Fig. 9) runs and writes its PNG."""
    script = os.path.join(os.path.dirname(__file__), "..", "examples", "clock_figure.py")
    png = tmp_path / "fig9.png"
    r = subprocess.run([sys.executable, script, "--seed", "3", "--out", str(png)],
                       capture_output=True, text=True, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10000
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
