"""The package's layers (docs: workbench/__init__.py): every module's imports, read with ast, run one
way (top → output → study → dynamics → environment → numerics; atomic below them all), no two
modules import each other, and the physics imports none of the top layer's libraries."""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "workbench"
# rank of each layer: a module may import only modules of a lower rank or of its own
RANK = {"atomic": 0, "numerics": 1, "environment": 2, "dynamics": 3, "study": 4, "output": 5, "top": 6}


def layer_of(module: str) -> str:
    """'workbench.dynamics.orbit' -> 'dynamics'; 'workbench.cli' -> 'top'; 'workbench.atomic' -> 'atomic'."""
    parts = module.split(".")
    if len(parts) >= 2 and parts[1] in RANK and parts[1] != "top":
        return parts[1]
    return "top"


def module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, root: Path) -> list[tuple[str, int]]:
    """(imported workbench module, line) for every import of the file, at any depth (lazy imports
    inside functions count: they are dependencies too)."""
    me = module_name(path, root)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == root.name]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != root.name:
                continue
            for a in node.names:   # "from workbench.study import simulate": the module simulate
                sub = f"{mod}.{a.name}"
                found.append((sub if (root.parent / (sub.replace(".", "/") + ".py")).exists()
                              or (root.parent / sub.replace(".", "/")).is_dir() else mod, node.lineno))
    return found


def violations(root: Path) -> list[str]:
    """Upward imports and import cycles of two modules in the package at ``root``, each naming both files."""
    out, edges = [], {}
    for path in sorted(root.rglob("*.py")):
        me = module_name(path, root)
        if path.name == "__init__.py" and me == root.name:
            continue   # the top-level public API re-exports every layer, lazily
        for target, line in imports_of(path, root):
            if target == root.name or target == me:
                continue
            edges.setdefault(me, set()).add(target)
            if RANK[layer_of(target)] > RANK[layer_of(me)]:
                out.append(f"{path.relative_to(root.parent)}:{line} imports {target} "
                           f"({layer_of(target)} is above {layer_of(me)})")
    for a, targets in edges.items():
        for b in targets:
            if a < b and a in edges.get(b, ()):
                out.append(f"{a.replace('.', '/')}.py and {b.replace('.', '/')}.py import each other")
    return out


def test_imports_run_one_way_and_no_two_modules_import_each_other():
    assert violations(PACKAGE) == []


def test_every_module_is_in_a_layer_subpackage_or_named_top_level():
    top = sorted(p.stem for p in PACKAGE.glob("*.py"))
    assert top == ["__init__", "__main__", "atomic", "campaign_cli", "cli", "warmup"]
    for layer in ("numerics", "environment", "dynamics", "study", "output"):
        doc = ast.get_docstring(ast.parse((PACKAGE / layer / "__init__.py").read_text()))
        assert doc and "May import" in doc, layer


def _copy(tmp_path):
    import shutil
    root = tmp_path / "workbench"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "data"))
    return root


@pytest.mark.parametrize("file, planted, expected", [
    ("dynamics/orbit.py", "from workbench.study import merit\n",
     "workbench/dynamics/orbit.py:1 imports workbench.study.merit (study is above dynamics)"),
    ("environment/sun.py", "def f():\n    from ..output import recording\n",
     "workbench/environment/sun.py:2 imports workbench.output.recording (output is above environment)"),
    ("numerics/dense.py", "import workbench.dynamics.attitude\n",
     "workbench/numerics/dense.py:1 imports workbench.dynamics.attitude (dynamics is above numerics)"),
    ("study/merit.py", "from workbench import cli\n",
     "workbench/study/merit.py:1 imports workbench.cli (top is above study)"),
])
def test_a_planted_upward_import_is_caught_naming_both_files(tmp_path, file, planted, expected):
    root = _copy(tmp_path)
    target = root / file
    target.write_text(planted + target.read_text())
    assert expected in violations(root)


def test_a_planted_cycle_is_caught_naming_both_files(tmp_path):
    root = _copy(tmp_path)
    for a, b in (("claims", "theory"), ("theory", "claims")):
        p = root / "study" / f"{a}.py"
        p.write_text(f"def _f():\n    from workbench.study import {b}\n" + p.read_text())
    assert "workbench/study/claims.py and workbench/study/theory.py import each other" in violations(root)


PHYSICS = ["numerics", "environment", "dynamics"]


def test_physics_layers_import_no_top_layer_libraries():
    mods = [module_name(p, PACKAGE) for layer in PHYSICS for p in sorted((PACKAGE / layer).glob("*.py"))]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in mods)
            + "print(sorted(m for m in ('rerun', 'pandas', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_only_recording_imports_rerun():
    users = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                   if re.search(r"^\s*(import rerun|from rerun)", p.read_text(), re.M))
    assert users == ["output/recording.py"]


def test_public_api_from_the_top():
    code = ("import sys, workbench\n"
            "assert 'workbench.study.simulate' not in sys.modules   # nothing loads until asked for\n"
            "from workbench import Params, simulate, preset, Run, claims, recording, ORBIT_I\n"
            "from workbench.study.simulate import Params as P2\n"
            "assert Params is P2 and callable(simulate) and preset('I', 'solar').mode == 'solar'\n"
            "assert recording.__name__ == 'workbench.output.recording'\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "ok", out.stderr
