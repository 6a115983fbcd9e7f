"""The shape of the code: the largest modules (lines) and the longest functions (lines from ``def`` to
their last line, the signature and docstring included, read with ``ast``) of the project's packages.

    python benchmarks/code_shape.py [--top 10] [PATH ...]

PATH (default: arena agents tournaments) is a package folder or a single file.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("arena", "agents", "tournaments")


def sources(paths: list[str]) -> list[Path]:
    """The Python files under ``paths`` (folders are searched, files taken as they are)."""
    found: list[Path] = []
    for name in paths:
        path = ROOT / name if not Path(name).is_absolute() else Path(name)
        found.extend(sorted(path.rglob("*.py")) if path.is_dir() else [path])
    return found


def functions(path: Path) -> list[tuple[int, str]]:
    """Every function and method of ``path`` as (lines, ``file:line name``), nested ones too."""
    tree = ast.parse(path.read_text(), str(path))
    named = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            start = min([node.lineno, *(decorator.lineno for decorator in node.decorator_list)])
            assert node.end_lineno is not None
            named.append((node.end_lineno - start + 1, f"{label(path)}:{node.lineno} {node.name}"))
    return named


def label(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", default=list(PACKAGES))
    parser.add_argument("--top", type=int, default=10, help="how many of each to print")
    args = parser.parse_args()
    files = sources(args.paths)
    modules = sorted(((len(path.read_text().splitlines()), label(path)) for path in files), reverse=True)
    longest = sorted((item for path in files for item in functions(path)), reverse=True)
    print(f"largest modules (lines) of {len(files)}:")
    for lines, name in modules[: args.top]:
        print(f"  {lines:5d}  {name}")
    print(f"longest functions (lines) of {len(longest)}:")
    for lines, name in longest[: args.top]:
        print(f"  {lines:5d}  {name}")


if __name__ == "__main__":
    main()
