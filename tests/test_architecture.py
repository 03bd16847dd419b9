"""The layers (issue #14): core/ is pure numpy/scipy; sumo/ owns every SUMO call; study/ builds
studies on core/ and sumo/ without calling SUMO itself; app/ parses, calls the library and prints.
Importing the package does no work."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "sumo_pf"
SUMO_MODULES = ("libsumo", "traci", "sumolib")
#: study modules that still reach SUMO directly, with why; the list may only shrink.
STUDY_PENDING: dict[str, str] = {}


def _imports(f: Path) -> set[str]:
    """Top-level names of every module ``f`` imports (anywhere in the file)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(f.read_text(), str(f))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def _sumo_importers(folder: Path) -> dict[str, set[str]]:
    return {f.name: bad for f in sorted(folder.glob("*.py")) if (bad := _imports(f) & set(SUMO_MODULES))}


def test_core_imports_no_sumo():
    assert _sumo_importers(PKG / "core") == {}


def test_app_imports_no_sumo_directly():
    assert _sumo_importers(PKG / "app") == {}


def test_study_imports_no_sumo_directly():
    found = _sumo_importers(PKG / "study")
    assert set(found) <= set(STUDY_PENDING), f"study modules importing SUMO: {found}"
    assert set(found) == set(STUDY_PENDING), "a pending exception was fixed: drop it from STUDY_PENDING"


def test_app_holds_only_the_cli():
    """app/ is the CLI: every module there is the parser, options or a command module."""
    names = {f.name for f in (PKG / "app").glob("*.py")}
    assert names <= {"__init__.py", "cli.py", "options.py"} | {n for n in names if n.startswith("commands_")}, names


def test_only_sumo_layer_calls_sumo_and_only_the_backend_imports_traci():
    top = {f.name: b for f in PKG.glob("*.py") if (b := _imports(f) & set(SUMO_MODULES))}
    assert top == {}, top  # __init__.py, log.py
    in_sumo = _sumo_importers(PKG / "sumo")
    traci_users = {m for m, b in in_sumo.items() if b & {"traci", "libsumo"}}
    assert traci_users == {"backend.py"}, in_sumo  # the one seam (sumolib: network reading)


def test_core_imports_no_other_layer():
    for f in (PKG / "core").glob("*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                raise AssertionError(f"core/{f.name} imports from a layer above: {node.module}")


def test_lower_layers_import_no_layer_above():
    """sumo/ never imports study/ or app/; study/ never imports app/."""
    above = {"sumo": ("study", "app"), "study": ("app",)}
    for layer, banned in above.items():
        for f in (PKG / layer).glob("*.py"):
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, ast.ImportFrom) and node.level >= 2 and node.module:
                    assert node.module.split(".")[0] not in banned, f"{layer}/{f.name} imports {node.module}"


def test_importing_core_loads_no_sumo_module():
    code = (
        "import sys, sumo_pf.core.path, sumo_pf.core.model, sumo_pf.core.controllers, sumo_pf.core.pipeline, "
        "sumo_pf.core.stability, sumo_pf.core.simulate, sumo_pf.core.params\n"
        "bad=[m for m in sys.modules if m.split('.')[0] in ('libsumo','traci','sumolib')]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_importing_the_package_is_cheap_and_its_api_resolves():
    code = ("import sys, sumo_pf\n"
            "heavy = [m for m in ('pandas', 'scipy', 'libsumo', 'traci', 'sumolib', 'matplotlib', 'numpy')"
            " if m in sys.modules]\n"
            "print(','.join(heavy))\n"
            "missing = [n for n in sumo_pf.__all__ if getattr(sumo_pf, n, None) is None]\n"
            "print(','.join(missing))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    heavy, missing = out.stdout.split("\n")[:2]
    assert heavy == "" and missing == ""
    import sumo_pf

    assert set(sumo_pf.__all__) == {"__version__", *sumo_pf._EXPORTS}
    assert sumo_pf.SteeringCommand.__name__ == "Steering" and sumo_pf.Steering.__module__ == "sumo_pf.sumo.attach"
    assert (PKG / "py.typed").is_file()


def test_cli_import_is_light():
    code = "import sys, sumo_pf.app.cli\nprint(','.join(m for m in ('libsumo','traci','matplotlib','dask') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
