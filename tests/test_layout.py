"""The layout is a picture of the pipeline: no module imports a later stage, and no import cycle."""

import ast
from pathlib import Path

import exoglove

#: The layers, lowest first; the package root and ``__main__``-like entry points stand outside.
LAYERS = ("errors", "files", "config", "sim", "references", "tasks", "envs", "training", "evaluation", "pipeline", "sweep",
          "cli")
PACKAGE = Path(exoglove.__file__).parent


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(("exoglove",) + (parts[:-1] if parts[-1] == "__init__" else parts))


def _imports() -> dict[str, set[str]]:
    """Every module's exoglove imports, including those inside functions."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("exoglove"):
                found.add(node.module)
            elif isinstance(node, ast.Import):
                found |= {alias.name for alias in node.names if alias.name.startswith("exoglove")}
        graph[_module(path)] = found
    return graph


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def test_no_module_imports_a_later_stage():
    upward = [(source, target) for source, targets in _imports().items() for target in targets
              if _layer(source) is not None and _layer(target) is not None and _layer(target) > _layer(source)]
    assert upward == []


def test_there_is_no_import_cycle():
    imports = _imports()
    graph = {module: {t for t in targets if t in imports} for module, targets in imports.items()}
    graph.pop("exoglove")  # the package root registers the environments; it is imported by nothing inside
    visiting, done, cycles = set(), set(), []

    def visit(module, path):
        visiting.add(module)
        for target in graph.get(module, ()):
            if target in visiting:
                cycles.append(path + [target])
            elif target not in done:
                visit(target, path + [target])
        visiting.discard(module)
        done.add(module)

    for module in graph:
        if module not in done:
            visit(module, [module])
    assert cycles == []
