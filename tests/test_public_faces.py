"""The public faces kept by the grouping of the solver: ``solver.scaling`` and
``solver.bem`` give the implementation's own objects, and no project module
imports the scaling face (numba's cache dependencies must name the module
that holds the kernels, not a face that re-exports them)."""

import ast
from pathlib import Path

import solver.bem
import solver.laws.scaling
import solver.scaling

ROOT = Path(__file__).resolve().parents[1]


def test_scaling_face_reexports_the_laws():
    assert solver.scaling.__all__ == solver.laws.scaling.__all__
    for name in solver.scaling.__all__:
        assert getattr(solver.scaling, name) is getattr(solver.laws.scaling, name)


def test_bem_face_names_resolve():
    for name in solver.bem.__all__:
        assert getattr(solver.bem, name) is not None


def test_project_code_imports_no_face():
    faces = {"solver.scaling"}
    offenders = []
    for pkg in ("solver", "swimenv", "agents", "training"):
        for path in (ROOT / pkg).rglob("*.py"):
            if path == ROOT / "solver" / "scaling.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom) and node.module in faces:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
                elif isinstance(node, ast.Import):
                    if any(a.name in faces for a in node.names):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []
