"""The mutants test/mutants/sitecustomize.py defines (read without applying any)."""
import ast
from pathlib import Path


def mutant_names() -> list[str]:
    tree = ast.parse((Path(__file__).parent / 'mutants' / 'sitecustomize.py').read_text())
    return [f.name[1:] for f in tree.body if isinstance(f, ast.FunctionDef)
            and f.name.startswith('_') and ast.get_docstring(f)]
