"""The physics layer is pure: no Rerun, pandas or matplotlib below the top layer; one module talks to Rerun."""
import re
import subprocess
import sys
from pathlib import Path

PHYSICS = ["timescales", "sun", "geodesy", "geopotential", "atmosphere_gost", "frames", "dense", "orbit",
           "control", "attitude", "attitude_stiff", "microaccel", "integrator", "trajectory", "analysis",
           "spaceweather", "atmosphere_msis", "atmosphere_compare", "density_table"]
PACKAGE = Path(__file__).resolve().parents[1] / "workbench"


def test_physics_modules_import_no_top_layer_libraries():
    code = ("import sys\n" + "".join(f"import workbench.{m}\n" for m in PHYSICS)
            + "print(sorted(m for m in ('rerun', 'pandas', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_only_recording_imports_rerun():
    users = sorted(p.name for p in PACKAGE.glob("*.py")
                   if re.search(r"^\s*(import rerun|from rerun)", p.read_text(), re.M))
    assert users == ["recording.py"]
