"""rehab from Python: run any experiment of the ``rehab`` command line and get its result.

Every function drives the very command code of the CLI in this process (the native module
``rehab._rehab`` calls ``rehab::cli::run``), so a result is the JSON that ``rehab COMMAND --json``
prints, bit for bit, turned into a dict. Time series (the CSV files the command writes under
``--out``) come as NumPy arrays. Errors raise :class:`ConfigError` (exit 2: bad usage or
configuration) or :class:`RunFailure` (exit 1: a run-time failure such as a safety stop), with the
CLI's message. See docs/LIBRARY.md.

    >>> import rehab
    >>> r = rehab.run("clock", device="cbm-motus", seed=3)
    >>> r["mean_error_m"], r["time_series"]["clock"]["t"][:3]
"""

import csv
import json
import numbers
import os
import shutil
import tempfile

import numpy as np

from .lib import _rehab

__all__ = [
    "Error",
    "ConfigError",
    "RunFailure",
    "cli",
    "run",
    "sweep",
    "device",
    "devices",
    "sessions",
    "trial",
    "load_series",
    "device_search_path",
    "install_root",
    "version",
]

install_root = _rehab.install_root
device_search_path = _rehab.device_search_path
version = _rehab.version


class Error(RuntimeError):
    """A rehab command failed; ``exit_code`` is the CLI's, ``stderr`` its message."""

    def __init__(self, message, exit_code, stderr):
        super().__init__(message)
        self.exit_code = exit_code
        self.stderr = stderr


class ConfigError(Error, ValueError):
    """Bad usage or configuration (the CLI's exit code 2): the message names the key."""


class RunFailure(Error):
    """A run-time failure (the CLI's exit code 1), e.g. a safety stop that aborted a run."""


def _whole(name, value):
    """A whole-number argument (seed, seeds, jobs, trial id) as the CLI's digits: an int (or a
    NumPy integer), or a str the CLI checks itself. A float or a bool is refused, not cut:
    seed=1.5 would otherwise run seed 1, and True seed 1."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError("%s must be a whole number (an int), got the bool %r" % (name, value))
    if isinstance(value, str):
        return value
    if isinstance(value, numbers.Integral):
        return str(int(value))
    raise TypeError("%s must be a whole number (an int), got %s %r"
                    % (name, type(value).__name__, value))


def _decode(b):
    return b.decode("utf-8", errors="replace")


def cli(args):
    """Runs ``rehab ARGS...`` in this process; returns its standard output (text).

    Raises ConfigError or RunFailure with the command's error message if it fails.
    """
    args = [str(a) for a in args]
    rc, out, err = _rehab.cli(args)
    err = _decode(err)
    if rc != 0:
        lines = [l for l in err.splitlines() if l.strip()]
        message = "\n".join(lines) if lines else "rehab %s: exit code %d" % (" ".join(args), rc)
        raise (ConfigError if rc == 2 else RunFailure)(message, rc, err)
    return _decode(out)


def _json(args):
    out = cli(args)
    try:
        return json.loads(out)
    except ValueError as e:
        raise RunFailure("rehab %s printed no JSON object: %s" % (" ".join(args), e), 1, out)


def _command_words(experiment):
    words = experiment.split() if isinstance(experiment, str) else list(experiment)
    if not words:
        raise ConfigError("the experiment name is empty", 2, "")
    options = _rehab.subcommand_options(" ".join(words))
    if not options:
        raise ConfigError("unknown experiment %r (see `rehab --help`)" % experiment, 2, "")
    return words, set(options)


def _set_args(set_):
    """--set KEY=VALUE from a dict (values as the CLI reads them: lists as [a,b]) or a list."""
    if set_ is None:
        return []
    items = set_.items() if isinstance(set_, dict) else [tuple(s.split("=", 1)) for s in set_]
    args = []
    for key, value in items:
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (list, tuple, np.ndarray)):
            value = "[" + ",".join(repr(float(v)) if not isinstance(v, str) else v
                                   for v in value) + "]"
        args += ["--set", "%s=%s" % (key, value)]
    return args


def _option_args(options, accepted, command):
    """Keyword options as CLI options: kp=300 -> --kp 300, no_friction_comp=True -> the flag."""
    args = []
    for name, value in options.items():
        flag = "--" + name.replace("_", "-")
        if flag not in accepted:
            raise ConfigError("`rehab %s` has no option %s (from the keyword %s=)"
                              % (command, flag, name), 2, "")
        if value is None or value is False:
            continue
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            for v in value:
                args += [flag, str(v)]
        else:
            args += [flag, str(value)]
    return args


def load_series(path):
    """One time-series CSV of rehab (header cells ``name [unit]``) as (columns, units):
    dicts from column name to a float64 NumPy array and to its unit text."""
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    names, units = [], {}
    for cell in header:
        name, _, unit = cell.partition(" [")
        names.append(name)
        units[name] = unit[:-1] if unit.endswith("]") else unit
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
    if data.size == 0:
        data = np.zeros((0, len(names)))
    return {n: data[:, k].copy() for k, n in enumerate(names)}, units


def run(experiment, device=None, seed=None, set=None, series=True, out=None, **options):
    """Runs one experiment (any subcommand of ``rehab`` that prints a JSON result) and returns
    the result dict the CLI's ``--json`` prints.

    experiment: the subcommand, e.g. ``"clock"`` or ``"identify friction"``.
    device: a device name (searched on REHAB_DEVICE_PATH, then the built-in ones) or a folder.
    seed: the unit and subject drawn (default 1, as the CLI): an int (a float or a bool raises
        TypeError rather than being cut to a whole number).
    set: overrides ``{"controller.kp": [300, 300]}`` (``--set``), or a list of "key=value".
    series: when the command writes time series, run it with ``--out`` into a temporary folder
        and add them as ``result["time_series"][stem] = {column: array}`` with
        ``result["time_series_units"][stem] = {column: unit}`` (the folder is removed after;
        neither key is there when the command wrote no CSV time series).
    out: keep the command's output folder (``--out DIR``: CSV or MAT, metadata, plots) there.
    options: any other option of the command, ``kp=300`` for ``--kp 300``,
        ``no_friction_comp=True`` for a flag, ``format="mat"`` with ``out``.

    No session trial is recorded (``--no-db``) unless ``db=PATH`` is given.
    """
    words, accepted = _command_words(experiment)
    command = " ".join(words)
    if "--json" not in accepted:
        raise ConfigError("`rehab %s` prints no JSON result" % command, 2, "")
    args = list(words)
    if device is not None:
        args += ["--device", str(device)]
    if seed is not None:
        args += ["--seed", _whole("seed", seed)]
    args += _set_args(set)
    if "db" not in options and "--no-db" in accepted:
        args.append("--no-db")
    args += _option_args(options, accepted, command)
    args.append("--json")
    tmp = None
    if out is not None:
        args += ["--out", os.fspath(out)]
    elif series and "--out" in accepted:
        tmp = tempfile.mkdtemp(prefix="rehab-py-")
        args += ["--out", os.path.join(tmp, "out")]
    try:
        result = _json(args)
        folder = os.fspath(out) if out is not None else (os.path.join(tmp, "out") if tmp else None)
        if series and folder and os.path.isdir(folder):
            columns, units = {}, {}
            for name in sorted(os.listdir(folder)):
                if name.endswith(".csv"):
                    stem = name[:-4]
                    columns[stem], units[stem] = load_series(os.path.join(folder, name))
            if columns:
                result["time_series"] = columns
                result["time_series_units"] = units
        return result
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)


def sweep(experiment, seeds, device=None, set=None, first_seed=None, jobs=None, vary=None,
          **options):
    """``rehab sweep --seeds N --json -- EXPERIMENT ...``: the experiment over N drawn units,
    each a child ``rehab`` process; returns the sweep's JSON (median, p95, min, max of every
    numeric field, and the failures). ``vary``: {"key": (lo, hi)} or ["key=lo:hi"]. The runs
    record no session trials unless ``db=PATH`` is given."""
    words, accepted = _command_words(experiment)
    args = ["sweep", "--seeds", _whole("seeds", seeds), "--json"]
    if first_seed is not None:
        args += ["--first-seed", _whole("first_seed", first_seed)]
    if jobs is not None:
        args += ["--jobs", _whole("jobs", jobs)]
    if vary:
        items = vary.items() if isinstance(vary, dict) else [(v, None) for v in vary]
        for key, rng in items:
            args += ["--vary", key if rng is None else "%s=%r:%r" % (key, float(rng[0]),
                                                                    float(rng[1]))]
    args += ["--"] + words
    if device is not None:
        args += ["--device", str(device)]
    args += _set_args(set)
    if "db" not in options and "--no-db" in accepted:
        args.append("--no-db")
    args += _option_args(options, accepted, " ".join(words))
    return _json(args)


def device(name="cbm-motus", set=None):
    """A device's full parameter tree after the overrides (``rehab params --json``), validated
    exactly as every experiment validates it; bad keys or values raise ConfigError."""
    return _json(["params", "--device", str(name)] + _set_args(set) + ["--json"])


def devices():
    """The devices found by name, each with the folder of the search path it comes from."""
    return _json(["devices", "--json"])["devices"]


def sessions(db=None):
    """The session database's sessions and their trials (``rehab sessions list --json``);
    db: the SQLite file (default: the CLI's default file)."""
    return _json(["sessions", "list"] + (["--db", os.fspath(db)] if db is not None else [])
                 + ["--json"])


def trial(trial_id, db=None):
    """One stored trial in full: parameters, version, times, metrics, safety events
    (``rehab sessions show ID --json``)."""
    return _json(["sessions", "show", _whole("trial_id", trial_id)]
                 + (["--db", os.fspath(db)] if db is not None else []) + ["--json"])
