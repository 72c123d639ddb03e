import os
import shutil
import subprocess
import sys

import pytest

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_mpi(args, n=2, timeout=600):
    """Run `python3 args...` under mpirun -n n from the checkout; returns stdout (fails the test on error)."""
    if shutil.which("mpirun") is None:
        pytest.fail("mpirun not found: the environment lacks openmpi-bin (scripts/packages.txt)")
    cmd = ["mpirun", "-n", str(n), sys.executable, *args]
    r = subprocess.run(cmd, cwd=TOP, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.fixture
def mpi():
    return run_mpi


def changed_scene(source, **changes):
    """A validated scene: a demo's name (demos/NAME.toml) or a scene dict, with dotted-key changes,
    e.g. changed_scene("confined_creep", **{"mesh.ny": 10, "boundary[top].value": 0.02})."""
    import copy

    from cartilage_contact import scene as scenes
    from cartilage_contact.sweep import set_key

    data = scenes.load(os.path.join(TOP, "demos", f"{source}.toml")) if isinstance(source, str) else source
    data = copy.deepcopy({k: v for k, v in data.items() if not k.startswith("_")})
    for key, value in changes.items():
        set_key(data, key, value)
    return scenes.validate(data)
