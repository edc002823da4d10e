"""Keeps the tests off the user's files: the session database's default folder is a temporary
one, removed at exit (every call passes --no-db unless a test gives db=, but a slip must not
write to $HOME); REHAB_DEVICE_PATH from the caller's environment does not leak in."""
import atexit
import os
import shutil
import tempfile

_data = tempfile.mkdtemp(prefix="rehab-pytest-data-")
atexit.register(shutil.rmtree, _data, True)
os.environ["XDG_DATA_HOME"] = _data
os.environ.pop("REHAB_DEVICE_PATH", None)
