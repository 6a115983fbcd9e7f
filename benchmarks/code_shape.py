"""The shape of the code: the largest modules (lines), the longest functions (lines from ``def`` to
their last line, the signature and docstring included, read with ``ast``) of the project's packages, and how
many function parameters carry one of the game's rules (:data:`RULES`) one by one.

    python benchmarks/code_shape.py [--top 10] [PATH ...]

PATH (default: arena agents tournaments) is a package folder or a single file.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("arena", "agents", "tournaments")
RULES = ("points_to_win", "points", "max_steps", "openings", "sticky")  # the rules' names in signatures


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


def rule_parameters(path: Path) -> list[str]:
    """The parameters of ``path``'s functions named for a game rule, as ``file:line function(parameter)``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            arguments = node.args
            for argument in [*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs]:
                if argument.arg in RULES:
                    found.append(f"{label(path)}:{node.lineno} {node.name}({argument.arg})")
    return found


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
    rules = [item for path in files for item in rule_parameters(path)]
    print(f"parameters named for a game rule ({', '.join(RULES)}): {len(rules)}")


if __name__ == "__main__":
    main()
