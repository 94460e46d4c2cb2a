"""Strip a notebook's outputs, execution counts and saved widget state (the inline Rerun viewer's
~23 MB bundle): the git "clean" filter of ``.gitattributes``, so that a notebook run and saved in
JupyterLab stays unmodified for git.

usage:  python tools/strip_notebook.py < in.ipynb > out.ipynb      (as a filter)
        python tools/strip_notebook.py FILE.ipynb [...]             (in place)

Enable the filter once per clone (README, "Notebooks"):
    git config filter.strip-notebook.clean ".venv/bin/python tools/strip_notebook.py"
    git config filter.strip-notebook.smudge cat
"""
from __future__ import annotations

import sys

import nbformat

VOLATILE_METADATA = ("widgets", "execution")   # widget state (the viewer bundle); run timings


def strip(text: str) -> str:
    nb = nbformat.reads(text, as_version=nbformat.NO_CONVERT)
    for key in VOLATILE_METADATA:
        nb.metadata.pop(key, None)
    for cell in nb.cells:
        for key in VOLATILE_METADATA:
            cell.metadata.pop(key, None)
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    out = nbformat.writes(nb)
    return out if out.endswith("\n") else out + "\n"        # as nbformat.write leaves files


def main(argv) -> int:
    if not argv:
        sys.stdout.write(strip(sys.stdin.read()))
        return 0
    for path in argv:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        out = strip(text)
        if out != text:
            with open(path, "w", encoding="utf-8") as f:
                f.write(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
